from __future__ import annotations

import numpy as np
import pytest
from shapely import LineString

from delineate.core.errors import InvalidParameterError
from delineate.core.evaluation.topology import (
    contract_degree_two,
    junction_points,
    match_junctions,
    topology_counts,
)
from delineate.core.linework import build_line_graph


def _graph(lines):
    return contract_degree_two(build_line_graph(lines))


def test_contraction_merges_a_line_split_in_pieces():
    pieces = [LineString([(0, 0), (10, 0)]), LineString([(10, 0), (20, 5)]),
              LineString([(20, 5), (30, 5)])]
    raw = build_line_graph(pieces)
    g = contract_degree_two(raw)
    assert len(raw.edges) == 3 and len(g.edges) == 1 and len(g.nodes) == 2
    assert g.total_length == pytest.approx(raw.total_length)
    assert len(raw.edges) == 3  # input not modified
    e = g.edges[0]
    np.testing.assert_array_equal(np.asarray(e.geometry.coords)[[0, -1]], g.nodes[[e.u, e.v]])
    assert contract_degree_two(g) is g  # already contracted


def test_contraction_keeps_rings_and_junctions():
    ring = [LineString([(10, 0), (10, 10)]), LineString([(10, 10), (0, 10), (0, 0), (10, 0)])]
    g = _graph(ring)
    assert len(g.edges) == 1 and len(g.nodes) == 1 and g.edges[0].u == g.edges[0].v
    np.testing.assert_array_equal(g.nodes[0], [0, 0])  # anchored at the lowest vertex
    assert g.edges[0].geometry.coords[0] == (0, 0) and g.edges[0].length == pytest.approx(40)
    t = _graph([LineString([(0, 0), (20, 0)]), LineString([(10, 0), (10, 10)])])
    assert sorted(t.degree.tolist()) == [1, 1, 1, 3]


def test_topology_counts_by_hand():
    # a plus at (0,0), a T at (100,0), a 5-way star at (300,0), and a separate road
    lines = [LineString([(-50, 0), (150, 0)]), LineString([(0, -50), (0, 50)]),
             LineString([(100, 0), (100, 50)])]
    lines += [LineString([(300, 0), (300 + 40 * np.cos(a), 40 * np.sin(a))])
              for a in np.linspace(0, 2 * np.pi, 5, endpoint=False)]
    lines += [LineString([(0, 200), (100, 200)])]
    c = topology_counts(_graph(lines))
    assert (c.junctions_3, c.junctions_4, c.junctions_5_plus) == (1, 1, 1)
    assert c.components == 3
    assert c.dead_ends == 5 + 5 + 2  # plus/T ends, star ends, the separate road
    assert c.edges == 6 + 5 + 1 and c.vertices == 3 + 12
    assert c.length_m == pytest.approx(200 + 100 + 50 + 5 * 40 + 100)
    d = c.to_dict()
    assert d["junctions"] == {"total": 3, "degree_3": 1, "degree_4": 1, "degree_5_plus": 1}


def test_junction_matching_by_hand():
    # reference: a crossing at (0,0) (degree 4) and a T at (100,0)
    ref = [LineString([(-50, 0), (150, 0)]), LineString([(0, -50), (0, 50)]),
           LineString([(100, 0), (100, 50)])]
    # derived: the crossing 3 m off (found), the T 20 m off (not found), an extra T at x = 50
    der = [LineString([(-50, 0), (150, 0)]), LineString([(3, -50), (3, 50)]),
           LineString([(120, 0), (120, 50)]), LineString([(50, 0), (50, -30)])]
    m = match_junctions(junction_points(_graph(der)), junction_points(_graph(ref)), tolerance_m=8)
    assert (m.reference, m.derived, m.matched) == (2, 3, 1)
    assert m.recall == pytest.approx(1 / 2) and m.precision == pytest.approx(1 / 3)
    assert m.mean_distance_m == pytest.approx(3.0)


def test_junction_matching_is_one_to_one_and_maximal():
    ref = np.array([[0.0, 0.0], [5.0, 0.0]])
    der = np.array([[2.5, 0.0]])  # within 8 m of both: one match only
    m = match_junctions(der, ref, tolerance_m=8)
    assert m.matched == 1 and m.recall == 0.5 and m.precision == 1.0
    # greedy nearest would pair d0 with r1 (1 m) and leave r0 unmatched; the assignment
    # finds two pairs
    ref = np.array([[0.0, 0.0], [7.0, 0.0]])
    der = np.array([[6.0, 0.0], [14.5, 0.0]])
    m = match_junctions(der, ref, tolerance_m=8)
    assert m.matched == 2
    assert m.pairs == ((0, 0), (1, 1))


def test_junction_matching_edge_cases():
    m = match_junctions(np.zeros((0, 2)), np.array([[0.0, 0.0]]))
    assert m.recall == 0.0 and m.precision is None and m.mean_distance_m is None
    same = np.array([[0.0, 0.0], [50.0, 0.0]])
    m = match_junctions(same, same)
    assert m.matched == 2 and m.mean_distance_m == 0.0
    with pytest.raises(InvalidParameterError):
        match_junctions(same, same, tolerance_m=-1)
