from __future__ import annotations

import numpy as np
import pytest
import shapely
import shapely.ops
from affine import Affine
from scenes import UTM, write_drawn
from shapely import LineString

from delineate.core.errors import InvalidInputError, InvalidParameterError
from delineate.core.graph import RoadGraph
from delineate.core.raster import Grid
from delineate.core.roads.editing import EditSession
from delineate.core.roads.tracing import FollowParams, TraceParams, follow, trace


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    # a 2 m scene: the drawn roads are 3–5 m wide here, clear and curving
    return write_drawn(tmp_path_factory.mktemp("trace") / "drawn.tif", resolution=2.0)


def _deviation(line, truth, n=200):
    return np.array([truth.distance(line.interpolate(f, normalized=True)) for f in np.linspace(0, 1, n)])


def test_trace_stays_within_a_pixel_of_a_clear_curving_road(drawn):
    path, roads = drawn
    for truth in roads:
        a, m, b = (truth.interpolate(f, normalized=True) for f in (0.15, 0.5, 0.85))
        result = trace(str(path), [(a.x, a.y), (m.x, m.y), (b.x, b.y)])
        sub = shapely.ops.substring(truth, 0.15 * truth.length, 0.85 * truth.length)
        dev = _deviation(result.line, sub)
        assert np.median(dev) < 1.0  # metres: half a pixel at 2 m
        assert np.percentile(dev, 95) < 2.0  # within a pixel nearly everywhere
        assert result.support > 0.8


def test_trace_reports_its_cost_and_reads_coarser_when_asked(drawn):
    path, roads = drawn
    truth = roads[0]
    a, b = (truth.interpolate(f, normalized=True) for f in (0.2, 0.8))
    fine = trace(str(path), [(a.x, a.y), (b.x, b.y)])
    coarse = trace(str(path), [(a.x, a.y), (b.x, b.y)], params=TraceParams(resolution_m=4.0))
    assert fine.resolution_m == 2.0 and coarse.resolution_m == 4.0
    # on a clear road the cost is close to one per pixel of path (more for the diagonal steps)
    assert fine.line.length / 2.0 <= fine.cost < 2.0 * fine.line.length / 2.0
    assert np.median(_deviation(coarse.line, truth)) < 2.0
    with pytest.raises(InvalidParameterError):
        TraceParams(resolution_m=0.0)


def test_trace_needs_two_points_on_the_image(drawn):
    path, roads = drawn
    p = roads[0].interpolate(0.5, normalized=True)
    with pytest.raises(InvalidInputError):
        trace(str(path), [(p.x, p.y)])
    with pytest.raises(InvalidInputError):
        trace(str(path), [(p.x, p.y), (p.x + 1e5, p.y)])


def test_follower_tracks_a_road_and_stops_at_its_dead_end(tmp_path):
    # a straight light road that ends in the middle of a field
    import rasterio  # noqa: F401  (the raster writer needs GDAL loaded)

    from delineate.core.raster import write_raster

    rng = np.random.default_rng(0)
    img = np.full((300, 300), 100.0) + rng.normal(0, 3, (300, 300))
    img[148:153, 20:200] = 190.0  # 5 px = 10 m road from x=20 to x=200 px
    grid = Grid(UTM, Affine(2, 0, 420000, 0, -2, 4510000), 300, 300)
    path = write_raster(tmp_path / "dead_end.tif", np.clip(img, 0, 255).astype(np.uint8), grid)
    x0, y = grid.xy(np.array([150.0]), np.array([40.0]))
    result = follow(str(path), (float(x0[0]), float(y[0])), (1.0, 0.0), params=FollowParams(step_m=4.0))
    assert result.stopped == "lost the road"
    end_x = result.line.coords[-1][0]
    true_end_x = 420000 + 2 * 200
    assert abs(end_x - true_end_x) <= 12.0  # stops within a few steps of the dead end
    assert max(abs(c[1] - float(y[0])) for c in result.line.coords) < 2.0  # on the road


def test_edit_session_add_delete_move_undo():
    g = RoadGraph.from_lines([LineString([(0, 0), (100, 0)])], crs=UTM)
    s = EditSession.start(g, snap_m=3.0)
    assert s.version == 0
    s.add_line(LineString([(50, 50), (50, 1)]))  # ends 1 m from the road: a T-junction
    assert s.current.n_edges == 3 and sorted(dict(s.current.graph.degree).values()) == [1, 1, 1, 3]
    eid = next(d["edge_id"] for *_, d in s.current.edges() if d.get("source") == "edit")
    s.delete_edge(eid)
    assert s.current.n_edges == 2
    s.undo()
    assert s.current.n_edges == 3
    tip = next(n for n in s.current.graph.nodes if s.current.xy(n)[:2] == (50.0, 50.0))
    s.move_vertex(tip, (60.0, 60.0))
    moved = next(d["geometry"] for u, v, _, d in s.current.edges() if tip in (u, v))
    assert (60.0, 60.0) in [tuple(c) for c in moved.coords]
    s.undo()
    s.undo()
    assert s.version == 0 and s.current.n_edges == 1
    with pytest.raises(InvalidInputError):
        s.undo()
    assert g.n_edges == 1  # the automatic result itself is never changed


@pytest.mark.parametrize("reverse", [False, True])
def test_split_edge_cuts_the_line_where_asked_whichever_way_it_runs(reverse):
    """networkx lists an undirected edge either way round: the pieces must still be the line's halves."""
    g = RoadGraph(crs=UTM)
    a, b = g.add_vertex((0.0, 0.0)), g.add_vertex((100.0, 0.0))
    line = LineString([(0, 0), (30, 20), (70, 20), (100, 0)])
    g.add_edge(b, a, line) if reverse else g.add_edge(a, b, line)
    s = EditSession.start(g)
    (eid,) = [d["edge_id"] for *_, d in s.current.edges()]
    s.split_edge(eid, (50.0, 25.0))
    w = max(s.current.graph.nodes)  # the new vertex
    assert s.current.xy(w)[:2] == pytest.approx((50.0, 20.0))
    pieces = [d["geometry"] for *_, d in s.current.edges()]
    assert sum(p.length for p in pieces) == pytest.approx(line.length)
    assert all(p.hausdorff_distance(line) < line.length / 2 and line.buffer(1e-6).contains(p) for p in pieces)


def test_added_road_crossing_an_edge_makes_a_crossing():
    g = RoadGraph.from_lines([LineString([(0, 0), (100, 0)])], crs=UTM)
    s = EditSession.start(g)
    s.add_line(LineString([(50, -40), (50, 40)]))
    assert sorted(dict(s.current.graph.degree).values()) == [1, 1, 1, 1, 4]


def test_added_road_grazing_an_edge_does_not_split_it():
    """A traced line beside an edge, crossing it back and forth at a few degrees, is not a crossing."""
    g = RoadGraph.from_lines([LineString([(0, 0), (100, 0)])], crs=UTM)
    s = EditSession.start(g)
    s.add_line(LineString([(-20, -1), (20, 1), (60, -1), (120, 1)]))  # crosses y=0 three times at ~3°
    assert s.current.n_edges == 2 and sorted(dict(s.current.graph.degree).values()) == [1, 1, 1, 1]
    s.undo()
    s.min_crossing_deg = 0.0  # every intersection a crossing: the old behaviour made a string of lenses
    s.add_line(LineString([(-20, -1), (20, 1), (60, -1), (120, 1)]))
    assert s.current.n_edges > 4


def test_a_join_does_not_split_the_edges_at_its_own_ends():
    """A traced join wavering across an edge of its end junction meets that edge at the junction."""
    g = RoadGraph.from_lines([LineString([(0, 0), (100, 0)]), LineString([(100, 0), (100, 80)]),
                              LineString([(-50, 30), (-10, 30)])], crs=UTM)
    a = next(n for n in g.graph.nodes if g.xy(n)[:2] == (-10.0, 30.0))
    b = next(n for n in g.graph.nodes if g.xy(n)[:2] == (100.0, 0.0))
    wavering = LineString([(-10, 30), (60, 10), (104, 12), (100, 0)])  # crosses the arm (100,0)-(100,80)
    s = EditSession.start(g)
    s.add_line(wavering, kind="join", between=(a, b))
    assert s.current.n_edges == g.n_edges + 1  # one new edge, nothing split
    s.undo()
    s.add_line(wavering, kind="join")  # an added road, not a join: the crossing is a crossing
    assert s.current.n_edges == g.n_edges + 3
