"""Antialiased strokes: exact coverage, sub-pixel roads, square ends, seamless strips."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from delineate.core.synth.strokes import StripWindow, Stroke, paint_strokes


def _stroke(xy, width: float, *, butt: bool = False, alpha: float = 1.0) -> Stroke:
    xy = np.asarray(xy, float)
    n = len(xy)
    return Stroke(xy, np.full(n, width), np.full(n, alpha), np.ones(n), np.array([100.0]),
                  np.array([100.0]), butt=butt)


def _paint(strokes, rows: int = 40, cols: int = 40, res: float = 1.0, top: float = 40.0):
    img = np.zeros((1, rows, cols), np.float32)
    paint_strokes(img, strokes, StripWindow(0.0, top, res, rows, cols), np.zeros((rows, cols),
                                                                               np.float32))
    return img[0] / 100.0


def test_horizontal_coverage_hand_computed() -> None:
    # centreline at y = 20.25: the row whose centre is at 20.5 is 0.25 m away; width 1.5 m
    cov = _paint([_stroke([(-10, 20.25), (50, 20.25)], 1.5)])
    col = cov[:, 20]
    # row r has its centre at y = 39.5 - r
    assert col[19] == pytest.approx(1.0)  # centre 20.5: covers [20.0, 21.0] ∩ [19.5, 21.0]
    assert col[20] == pytest.approx(0.5)  # centre 19.5: [19.0, 20.0] ∩ [19.5, 21.0]
    assert col[18] == pytest.approx(0.0)  # centre 21.5: [21.0, 22.0]
    assert col.sum() == pytest.approx(1.5)


@pytest.mark.parametrize("res", [0.5, 2.0, 8.0])
@pytest.mark.parametrize("angle", [0.0, 0.3, 0.785])
def test_total_coverage_is_the_width(res: float, angle: float) -> None:
    """Any resolution, any direction, roads narrower than a pixel too: area = width × length."""
    w = 4.0
    d = np.array([np.cos(angle), np.sin(angle)])
    c = np.array([160.0, 160.0])
    cov = _paint([_stroke([c - 400 * d, c + 400 * d], w)], rows=int(320 / res), cols=int(320 / res),
                 res=res, top=320.0)
    # coverage in the central square, per unit length of road
    inner = slice(int(80 / res), int(240 / res))
    area = cov[inner, inner].sum() * res * res
    length = 160.0 / max(abs(np.cos(angle)), abs(np.sin(angle)))
    assert area / length == pytest.approx(w, rel=0.03)
    assert cov.max() <= 1.0 + 1e-6
    if res == 8.0:
        assert cov.max() <= 0.75  # a 4 m road never fills an 8 m pixel


@settings(max_examples=30, deadline=None)
@given(angle=st.floats(0.0, np.pi), shift=st.floats(-3.0, 3.0), w=st.floats(1.0, 14.0),
       res=st.sampled_from([0.5, 1.0, 2.0, 4.0, 8.0]))
def test_coverage_adds_up_to_the_road_area(angle: float, shift: float, w: float, res: float) -> None:
    d = np.array([np.cos(angle), np.sin(angle)])
    n = np.array([-d[1], d[0]])
    c = np.array([160.0, 160.0]) + shift * n
    cov = _paint([_stroke([c - 600 * d, c + 600 * d], w)], rows=int(320 / res),
                 cols=int(320 / res), res=res, top=320.0)
    # coverage inside a disc around c, whose chord through the road is known
    rows, cols = np.mgrid[0:cov.shape[0], 0:cov.shape[1]]
    x, y = (cols + 0.5) * res, 320.0 - (rows + 0.5) * res
    inside = np.hypot(x - 160.0, y - 160.0) < 100.0
    area = cov[inside].sum() * res * res
    expected = w * 2 * np.sqrt(100.0**2 - shift**2)
    assert area == pytest.approx(expected, rel=0.02, abs=2 * res * res)
    assert cov.max() <= 1.0 + 1e-6 and cov.min() >= 0.0


def test_profile_centred_on_the_line() -> None:
    y0 = 20.3
    cov = _paint([_stroke([(-10, y0), (50, y0)], 3.0)])
    ys = 39.5 - np.arange(40)
    centroid = (cov[:, 20] * ys).sum() / cov[:, 20].sum()
    assert centroid == pytest.approx(y0, abs=1e-6)


def test_butt_ends() -> None:
    round_ = _paint([_stroke([(10, 20), (30, 20)], 4.0)])
    butt = _paint([_stroke([(10, 20), (30, 20)], 4.0, butt=True)])
    assert butt[:, :10].sum() == pytest.approx(0.0)  # x < 10: nothing past the end
    assert round_[:, 8:10].sum() > 1.0
    assert butt[:, 10:30].sum() == pytest.approx(4.0 * 20.0, rel=1e-3)


def test_opacity_and_ordering() -> None:
    img = np.full((1, 20, 20), 50.0, np.float32)
    st = _stroke([(-5, 10.5), (30, 10.5)], 3.0, alpha=0.5)
    paint_strokes(img, [st], StripWindow(0.0, 20.0, 1.0, 20, 20), np.zeros((20, 20), np.float32))
    assert img.max() == pytest.approx(75.0)


def test_strips_join_seamlessly() -> None:
    st = _stroke([(0, 0), (40, 37), (13, 60)], 5.0)
    whole = _paint([st], rows=64, cols=48, top=64.0)
    top = _paint([st], rows=29, cols=48, top=64.0)
    bottom = _paint([st], rows=35, cols=48, top=64.0 - 29.0)
    assert np.array_equal(np.vstack([top, bottom]), whole)
