from __future__ import annotations

import numpy as np
from affine import Affine
from hypothesis import given, settings
from hypothesis import strategies as st
from pyproj import CRS
from shapely import LineString

from delineate.core.graph import RoadGraph
from delineate.core.raster import Grid
from delineate.core.roads.refine3d.elevation import ElevationGrid
from delineate.core.roads.refine3d.monoplot import generalize, monoplot, smooth_1d

UTM = CRS.from_epsg(32618)


def _dem(slope=0.03):
    grid = Grid(UTM, Affine(2.0, 0, 0, 0, -2.0, 400), 200, 200)
    rows, cols = np.mgrid[0:200, 0:200]
    x, _ = grid.xy(rows, cols)
    return ElevationGrid.from_array(50 + slope * x, np.ones((200, 200), bool), grid, unit_m=1.0,
                                    unit_source="given", source="ramp")


def _graph():
    g = RoadGraph(crs=UTM)
    a, b, c = g.add_vertex((20, 200)), g.add_vertex((200, 210)), g.add_vertex((380, 100))
    stairs = np.array([[20, 200], [60, 204], [60, 200], [100, 204], [100, 200], [140, 208], [200, 210]],
                      float)
    g.add_edge(a, b, LineString(stairs))
    g.add_edge(b, c, LineString([(200, 210), (300, 150), (380, 100)]))
    return g


def test_smooth_1d_hand_cases():
    t = np.array([0.0, 5.0, 2.0, -7.0, 4.0])
    w = np.array([1.0, 0.0, 1.0, 0.0, 1.0])
    x = smooth_1d(t, w, 1.0, order=2)
    np.testing.assert_allclose(x, [0, 1, 2, 3, 4], atol=1e-3)  # no data at 1 and 3: bridged by the spline
    fixed = np.array([True, False, False, False, True])
    y = smooth_1d(np.array([1.0, 3.0, -2.0, 4.0, 2.0]), np.ones(5), 1e6, order=2, fixed=fixed)
    np.testing.assert_allclose(y, np.linspace(1, 2, 5), atol=1e-3)  # stiff: a straight line between the ends
    z = smooth_1d(np.array([1.0, 2.0, 3.0]), np.ones(3), 1e6, order=1)
    np.testing.assert_allclose(z, 2.0, atol=1e-3)


def test_monoplot_resamples_smooths_and_lifts():
    g = _graph()
    cl = monoplot(g, _dem(), spacing_m=2.0, smoothing_m=4.0)
    assert len(cl.keys) == 2
    for e, (u, v, _) in enumerate(cl.keys):
        part = cl.xy[cl.part(e)]
        np.testing.assert_allclose(part[0], g.xy(u)[:2])  # the ends stay on their vertices
        np.testing.assert_allclose(part[-1], g.xy(v)[:2])
        steps = np.hypot(*np.diff(part, axis=0).T)
        assert steps.max() < 2.2
    np.testing.assert_allclose(cl.z, 50 + 0.03 * cl.xy[:, 0], atol=1e-6)
    assert not cl.gap.any()
    raw = monoplot(g, _dem(), spacing_m=2.0, smoothing_m=0.0)
    first = cl.part(0)
    # the snake takes the staircase's corners off: less lateral wander than the raw resampling
    assert np.abs(np.diff(cl.xy[first, 1], 2)).sum() < 0.5 * np.abs(np.diff(raw.xy[first, 1], 2)).sum()
    np.testing.assert_allclose(np.hypot(*cl.normal.T), 1.0)


def test_monoplot_follows_u_to_v_whatever_the_stored_direction():
    g = _graph()
    u, v, k, d = next(iter(g.edges()))
    d["geometry"] = LineString(np.asarray(d["geometry"].coords)[::-1])
    cl = monoplot(g, _dem(), spacing_m=2.0, smoothing_m=0.0)
    e = cl.keys.index((min(u, v), max(u, v), k))
    np.testing.assert_allclose(cl.xy[cl.part(e)][0], g.xy(cl.keys[e][0])[:2])


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(0, 20)), min_size=3, max_size=40),
       st.floats(0.05, 3.0))
def test_douglas_peucker_3d_keeps_every_point_within_the_tolerance(points, tol):
    pts = np.cumsum(np.asarray(points), axis=0)
    line = generalize(pts[:, :2], pts[:, 2], unit_m=1.0, tolerance_m=tol)
    kept = np.asarray(line.coords)
    assert kept.shape[1] == 3
    np.testing.assert_allclose(kept[0], pts[0])
    np.testing.assert_allclose(kept[-1], pts[-1])
    for p in pts:  # every dropped point lies within tol of some kept segment
        a, b = kept[:-1], kept[1:]
        ab = b - a
        t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12), 0, 1)
        assert np.min(np.linalg.norm(a + t[:, None] * ab - p, axis=1)) <= tol + 1e-6


def test_generalize_in_feet_uses_metres():
    xy = np.column_stack([np.linspace(0, 100, 11), np.r_[0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 0]])  # 1 ft bump
    z = np.zeros(11)
    assert len(generalize(xy, z, unit_m=0.3048, tolerance_m=0.5).coords) == 2  # 0.30 m < 0.5 m
    assert len(generalize(xy, z, unit_m=1.0, tolerance_m=0.5).coords) > 2
