"""Curves: the written centrelines follow the smooth curves within 0.05 m."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from delineate.core.synth.curves import (
    finish,
    graph_curve,
    hermite,
    menger_radii,
    min_radius,
    offset_along,
    turtle,
)
from delineate.core.synth.noise import rng


def _deviation(dense: np.ndarray, line: shapely.LineString) -> float:
    return float(shapely.distance(shapely.points(dense), line).max())


def test_menger_radius_of_a_circle() -> None:
    t = np.linspace(0, math.pi, 50)
    pts = 25.0 * np.column_stack([np.cos(t), np.sin(t)])
    assert np.allclose(menger_radii(pts), 25.0)
    assert min_radius(np.array([[0, 0], [1, 0], [2, 0]])) == math.inf


def test_finish_follows_the_curve() -> None:
    t = np.linspace(0, 2 * math.pi, 40_000)
    dense = 15.0 * np.column_stack([np.cos(t), np.sin(t)])  # a tight hairpin radius
    line = finish(dense)
    assert _deviation(dense, line) <= 0.05
    assert len(line.coords) < len(dense) / 10
    assert line.coords[0] == tuple(dense[0]) and line.coords[-1] == tuple(dense[-1])


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 1000), amp=st.floats(5.0, 120.0), radius=st.floats(40.0, 200.0))
def test_graph_curve_radius(seed: int, amp: float, radius: float) -> None:
    pts = graph_curve(rng(seed), origin=(10.0, 20.0), heading=0.7, length=900.0,
                      knot_spacing=200.0, amplitude=amp, min_radius_m=radius, flat_start=True)
    assert tuple(pts[0]) == (10.0, 20.0)
    assert min_radius(pts) >= radius * 0.98
    step = np.hypot(*np.diff(pts, axis=0).T)
    assert step.max() <= 0.51
    # leaves along its heading
    d = pts[1] - pts[0]
    assert abs(math.atan2(d[1], d[0]) - 0.7) < 0.01
    assert _deviation(pts, finish(pts)) <= 0.05


def test_hermite_ends() -> None:
    pts = hermite((0, 0), (1, 0), (100, 50), (0, 1))
    assert tuple(pts[0]) == (0.0, 0.0) and tuple(pts[-1]) == (100.0, 50.0)
    d0, d1 = pts[1] - pts[0], pts[-1] - pts[-2]
    assert abs(d0[1]) < 1e-2 * abs(d0[0]) and abs(d1[0]) < 1e-2 * abs(d1[1])


def test_turtle_hairpin() -> None:
    pts, centres = turtle((0.0, 0.0), 0.0, [("S", 50.0), ("A", 20.0, math.pi), ("S", 50.0)])
    assert np.allclose(pts[-1], [0.0, 40.0], atol=1e-6)
    assert np.allclose(centres[0], [50.0, 20.0])
    assert min_radius(pts) == pytest.approx(20.0, rel=1e-3)


def test_offset_along_is_parallel() -> None:
    line = shapely.LineString([(0, 0), (500, 0)])
    pts = offset_along(line, 100.0, 400.0, 30.0)
    assert np.allclose(pts[:, 1], 30.0) and pts[0, 0] == pytest.approx(100.0)
    right = offset_along(line, 0.0, 10.0, -5.0)
    assert np.allclose(right[:, 1], -5.0)
