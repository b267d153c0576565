"""Layouts: the geometry of each kind, without drawing (what later stages' tests use)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely import LineString

from delineate.core.errors import InvalidParameterError
from delineate.core.linework import build_line_graph
from delineate.core.synth import make_layout, translate_layout
from delineate.core.synth.curves import menger_radii

E = 1024.0


def _graph(layout):
    return build_line_graph([g for _, g in layout.reference_lines()])


def _radii(line: LineString, step: float = 5.0) -> np.ndarray:
    s = np.arange(0.0, line.length, step)
    pts = shapely.get_coordinates(shapely.line_interpolate_point(line, s))
    return menger_radii(pts)


@pytest.fixture(scope="module", params=[0, 1, 2])
def rural(request):
    return make_layout("rural", seed=request.param, extent_m=E)


def test_deterministic() -> None:
    a = make_layout("rural", seed=5, extent_m=E)
    b = make_layout("rural", seed=5, extent_m=E)
    assert [r.geometry.wkb for r in a.roads] == [r.geometry.wkb for r in b.roads]
    assert np.array_equal(a.trees, b.trees)
    c = make_layout("rural", seed=6, extent_m=E)
    assert [r.geometry.wkb for r in a.roads] != [r.geometry.wkb for r in c.roads]


def test_rural_junctions(rural) -> None:
    g = _graph(rural)
    inner = rural.extent.buffer(-1.0)
    deg = g.degree
    assert (deg == 4).sum() >= 1, "an X-junction"
    assert (deg == 3).sum() >= 2, "T-junctions"
    assert any(d == 1 and inner.contains(shapely.Point(p)) for p, d in zip(g.nodes, deg,
                                                                            strict=True))


def test_rural_spur(rural) -> None:
    """A driveway of 300 m or more: the report's least spur that counts as a road (§6)."""
    g = _graph(rural)
    inner = rural.extent.buffer(-1.0)
    deg = g.degree
    spurs = [e.length for e in g.edges
             if sorted((deg[e.u], deg[e.v]))[0] == 1 and max(deg[e.u], deg[e.v]) >= 3
             and all(inner.contains(shapely.Point(g.nodes[i])) for i in (e.u, e.v))]
    assert max(spurs) >= 300.0


def test_rural_parallel_pair(rural) -> None:
    """Two roads closer than 50 m over 300 m (the report's ambiguous case, §6)."""
    assert rural.parallel_pairs
    pair = rural.parallel_pairs[0]
    a, b = rural.road(pair.road_a).geometry, rural.road(pair.road_b).geometry
    s = np.arange(0.0, b.length, 2.0)
    pts = shapely.line_interpolate_point(b, s)
    near = shapely.distance(pts, a) < 50.0
    runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], near.astype(int), [0]]))))[::2]
    assert runs.max() * 2.0 >= 300.0
    assert 20.0 <= pair.separation_m <= 40.0
    run = shapely.distance(pts[s > 2.0 * pair.separation_m], a)  # past the connector
    assert run.min() > 15.0 and run[:150].max() < 50.0  # parallel, not merged


def test_rural_curvature(rural) -> None:
    for r in rural.roads:
        radius = _radii(r.geometry).min()
        if r.road_class == "main":
            assert radius >= 80.0
        elif r.road_class == "secondary":
            assert radius >= 35.0


def test_rural_widths_and_polarities(rural) -> None:
    ranges = {"main": (7, 12), "secondary": (3.5, 7), "driveway": (3, 4.5), "frontage": (4, 7)}
    for r in rural.roads:
        lo, hi = ranges[r.road_class]
        assert lo <= r.width_m <= hi
    visible = {r.surface for r in rural.roads if r.road_class in ("main", "secondary")}
    assert visible == {"light", "dark"}


def test_rural_river_not_a_road(rural) -> None:
    assert rural.rivers
    river = rural.rivers[0]
    assert 20.0 <= river.width_m <= 40.0
    roads = shapely.union_all([g for _, g in rural.reference_lines()])
    s = np.arange(0.0, river.geometry.length, 5.0)
    pts = shapely.line_interpolate_point(river.geometry, s)
    far = shapely.distance(pts, roads) > river.width_m / 2
    assert far.mean() > 0.85  # only bridges come near the river's centreline


def test_rural_occlusions(rural) -> None:
    assert rural.canopy and rural.low_contrast
    for p in rural.canopy:
        assert p.occluded_m > 0
        assert np.all((p.crowns[:, 3] >= 8.0) & (p.crowns[:, 3] <= 25.0))
    for st in rural.low_contrast:
        assert 100.0 <= st.end_m - st.start_m <= 300.0
    assert rural.buildings and rural.fields and rural.forests and len(rural.trees)
    periods = [f.furrow_period_m for f in rural.fields if f.furrow_period_m > 0]
    assert periods and min(periods) >= 4.0 and max(periods) <= 12.0
    assert {a.reason for a in rural.ambiguities} >= {"parking lot", "road fades out"}


def test_rural_density_scales() -> None:
    """Roads cover roughly 1/50 of the scene or less (report §4), whatever its size."""
    for e in (2048.0, 4096.0):
        lay = make_layout("rural", seed=0, extent_m=e)
        area = sum(g.length * lay.road(i).width_m for i, g in lay.reference_lines())
        assert 0.008 < area / e**2 < 0.03


def test_mountain_switchbacks() -> None:
    lay = make_layout("mountain", seed=0, extent_m=E)
    assert lay.relief_m > 150.0
    assert len(lay.switchbacks) >= 3
    bends = 0
    for r in lay.roads:
        if r.road_class != "switchback":
            continue
        tight = _radii(r.geometry, 3.0) < 40.0
        bends += int(np.sum(np.diff(tight.astype(int)) == 1))
    assert bends >= 3
    assert lay.rivers and lay.canopy and lay.forests


def test_translate_and_origin() -> None:
    a = make_layout("grid", seed=3, extent_m=512.0)
    b = make_layout("grid", seed=3, extent_m=512.0, origin=(1000.0, 2000.0))
    assert b.bounds == (1000.0, 2000.0, 1512.0, 2512.0)
    moved = translate_layout(a, 1000.0, 2000.0)
    assert [r.geometry.wkt for r in moved.roads] == [r.geometry.wkt for r in b.roads]
    assert a.bounds == (0.0, 0.0, 512.0, 512.0)  # not modified


@pytest.mark.parametrize("kind", ["rural", "grid", "mountain"])
def test_small_extents_do_not_fail(kind: str) -> None:
    lay = make_layout(kind, seed=0, extent_m=64.0)
    assert lay.bounds == (0.0, 0.0, 64.0, 64.0)


@pytest.mark.parametrize("kw", [{"kind": "urban"}, {"extent_m": 0.0}, {"seed": -1},
                                {"erase": 0.1}, {"kind": "grid", "erase": 0.61}])
def test_layout_arguments(kw) -> None:
    args = {"kind": "rural", "extent_m": E, "seed": 0} | kw
    kind = args.pop("kind")
    with pytest.raises(InvalidParameterError):
        make_layout(kind, **args)
