from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely import LineString

from delineate.core.errors import InvalidParameterError
from delineate.core.linework import acute_angle_deg, build_line_graph, chord_at, split_line


def _degrees(graph):
    return sorted(graph.degree.tolist())


def test_crossing_becomes_degree_four_vertex():
    g = build_line_graph([LineString([(0, 0), (10, 0)]), LineString([(5, -5), (5, 5)])])
    assert len(g.nodes) == 5 and len(g.edges) == 4
    assert _degrees(g) == [1, 1, 1, 1, 4]
    centre = g.nodes[np.argmax(g.degree)]
    np.testing.assert_allclose(centre, [5, 0])


def test_t_junction_that_stops_short_is_snapped():
    main = LineString([(0, 0), (20, 0)])
    branch = LineString([(8, 0.3), (8, 10)])
    g = build_line_graph([main, branch], snap_tolerance=0.5)
    assert _degrees(g) == [1, 1, 1, 3]
    assert g.total_length == pytest.approx(20 + 10, abs=0.5)
    for e in g.edges:  # geometry ends sit exactly on their vertices
        np.testing.assert_array_equal(e.geometry.coords[0], g.nodes[e.u])
        np.testing.assert_array_equal(e.geometry.coords[-1], g.nodes[e.v])
    assert _degrees(build_line_graph([main, branch], snap_tolerance=0.1)) == [1, 1, 1, 1]


def test_close_endpoints_merge():
    a = LineString([(0, 0), (10, 0)])
    b = LineString([(10.2, 0.1), (20, 0)])
    g = build_line_graph([a, b], snap_tolerance=0.5)
    assert _degrees(g) == [1, 1, 2]


def test_loop_and_empty_input():
    ring = LineString([(0, 0), (10, 0), (10, 10), (0, 0)])
    g = build_line_graph([ring])
    assert len(g.nodes) == 1 and len(g.edges) == 1 and g.degree.tolist() == [2]
    assert len(build_line_graph([]).edges) == 0
    with pytest.raises(InvalidParameterError):
        build_line_graph([ring], snap_tolerance=-1)


def test_networkx_export():
    g = build_line_graph([LineString([(0, 0), (10, 0)]), LineString([(5, -5), (5, 5)])]).to_networkx()
    assert g.number_of_nodes() == 5 and g.number_of_edges() == 4
    assert sum(d["length"] for *_, d in g.edges(data=True)) == pytest.approx(20.0)


def test_split_line_at_distances():
    line = LineString([(0, 0), (10, 0), (10, 10)])
    parts = split_line(line, [5, 10, 15, 0, 20, 99])
    assert [p.length for p in parts] == pytest.approx([5, 5, 5, 5])
    assert parts[1].coords[-1] == (10.0, 0.0)
    assert split_line(line, []) == [line]


@settings(max_examples=50, deadline=None)
@given(cuts=st.lists(st.floats(0.01, 29.99), max_size=6))
def test_split_then_node_preserves_length_and_topology(cuts):
    line = LineString([(0, 0), (10, 0), (10, 10), (20, 10)])
    parts = split_line(line, cuts)
    assert sum(p.length for p in parts) == pytest.approx(line.length)
    g = build_line_graph(parts, snap_tolerance=1e-6)
    assert g.total_length == pytest.approx(line.length)
    deg = g.degree
    assert (deg == 1).sum() == 2 and (deg > 2).sum() == 0


def test_chord_and_acute_angle():
    line = LineString([(0, 0), (10, 0), (10, 10)])
    assert chord_at(line, 5.0).tolist() == [4.0, 0.0]
    assert chord_at(line, 0.0).tolist() == [2.0, 0.0]  # clipped at the start
    assert acute_angle_deg(chord_at(line, 15.0), np.array([0.0, -1.0])) == pytest.approx(0.0)
    assert acute_angle_deg(np.array([1.0, 0.0]), np.array([1.0, 1.0])) == pytest.approx(45.0)
    assert acute_angle_deg(np.array([1.0, 0.0]), np.array([-1.0, 0.1])) < 6.0  # acute, whichever way
    assert acute_angle_deg(np.zeros(2), np.array([1.0, 0.0])) == 90.0


# Four lines of a linker vertex on a 16,384² scene (pixel units) where GEOS's floating-point noding
# fails to converge ("Iterated noding failed to converge after 6 iterations").
UNNODABLE = [
    [(10242.71279602271, 15516.047758384455), (10242.836350142956, 15516.168879017234),
     (10243.837107121944, 15517.157904148102), (10244.804134539316, 15518.22711259577)],
    [(10242.723079393923, 15516.038438080068), (10243.349629491568, 15516.647061169147),
     (10244.350509494543, 15517.6842084229), (10244.804134539316, 15518.22711259577)],
    [(10244.804134539316, 15518.22711259577), (10245.271169811487, 15518.787672430277),
     (10244.77523984015, 15518.190106540918), (10244.813766105704, 15518.23944794739)],
    [(10244.804134539316, 15518.22711259577), (10245.627056837082, 15519.281046658754),
     (10246.113602727652, 15519.917391389608), (10246.607716669054, 15520.589831682233)],
]


def test_lines_that_geos_cannot_node_in_floating_point_still_make_a_graph():
    lines = [LineString(c) for c in UNNODABLE]
    with pytest.raises(shapely.errors.GEOSException):
        shapely.node(shapely.MultiLineString(lines))  # the failure this guards against
    # and, far from that vertex, two lines that cross: the repair there leaves them to GEOS
    cross = [LineString([(10000, 15000), (10100, 15100)]), LineString([(10000, 15100), (10100, 15000)])]
    g = build_line_graph(lines + cross, snap_tolerance=0.5)
    assert g.edges
    covered = shapely.union_all([e.geometry for e in g.edges])
    for line in lines + cross:
        assert line.hausdorff_distance(line.intersection(covered.buffer(0.51))) < 0.51  # nothing lost
    degree = np.bincount([v for e in g.edges for v in (e.u, e.v)], minlength=len(g.nodes))
    centre = int(np.argmin(np.hypot(*(g.nodes - [10050, 15050]).T)))
    assert degree[centre] == 4 and np.allclose(g.nodes[centre], [10050, 15050])
