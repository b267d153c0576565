from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from networks import networks
from shapely import LineString

from delineate.core.errors import InvalidParameterError
from delineate.core.evaluation.apls import APLSParams, apls
from delineate.core.linework import split_line

ROAD = LineString([(0, 0), (100, 0)])


def test_identical_graphs_score_one():
    net = [ROAD, LineString([(50, -80), (50, 80)]), LineString([(100, 0), (160, 40), (220, 0)])]
    r = apls(net, net)
    assert r.apls == pytest.approx(1.0, abs=1e-12)
    assert r.gt_onto_proposal.score == pytest.approx(1.0, abs=1e-12)
    assert r.proposal_onto_gt.score == pytest.approx(1.0, abs=1e-12)
    assert r.gt_onto_proposal.pairs > 10


def test_gap_worked_by_hand():
    # Ground truth: one 100 m road. Control points (δ = 50 m): its ends and one injected
    # point at x = 50 (an edge longer than δ gets ceil(100/50) − 1 = 1 point).
    #   GT pairs: (0,50) = 50, (0,100) = 100, (50,100) = 50 m.
    # Proposal: the same road with a gap from x = 60 to 70.
    #   GT → proposal: all three points snap; (0,50) = 50 → penalty 0; (0,100) and (50,100)
    #   have no path → 1 each.  C_gt→p = 1 − 2/3 = 1/3.
    #   Proposal → GT: edge 0–60 (60 m > δ: one point at 30), edge 70–100 (30 m < 0.75 δ:
    #   none). Points 0, 30, 60, 70, 100; connected pairs in the proposal: (0,30), (0,60),
    #   (30,60), (70,100), all ≥ 10 m, all the same length on the GT → C_p→gt = 1.
    # APLS = 2 (1/3)(1) / (1/3 + 1) = 1/2.
    prop = [LineString([(0, 0), (60, 0)]), LineString([(70, 0), (100, 0)])]
    r = apls(prop, [ROAD])
    assert r.gt_onto_proposal.score == pytest.approx(1 / 3)
    assert r.gt_onto_proposal.pairs == 3
    assert r.proposal_onto_gt.score == pytest.approx(1.0)
    assert r.proposal_onto_gt.pairs == 4
    assert r.apls == pytest.approx(0.5)


def test_detour_worked_by_hand():
    # Proposal: the road with a 10 × 15 m rectangular detour between x = 20 and 30:
    # 0 → (20,0) → (20,15) → (30,15) → (30,0) → (100,0), 130 m in all.
    # GT → proposal: GT points 0, 50, 100 snap onto the proposal at 0, 80 and 130 m along it.
    #   (0,50): |50 − 80| / 50 = 0.6;  (0,100): |100 − 130| / 100 = 0.3;  (50,100): 0.
    #   C_gt→p = 1 − 0.9 / 3 = 0.7.
    # Proposal → GT: one 130 m edge, points at 0, 130/3, 260/3, 130 m along it.
    #   130/3 lies on the top of the detour, 15 m from the GT: missing (> 4 m).
    #   260/3 lies at x = 30 + (260/3 − 60) = 56.67 on the GT.
    #   Pairs (all ≥ 10 m): three with the missing point → 1 each;
    #   (0, 260/3): |56.67 − 86.67| / 86.67 = 9/26;  (0, 130): |100 − 130| / 130 = 6/26;
    #   (260/3, 130): 43.33 both ways → 0.   C_p→gt = 1 − (3 + 15/26) / 6 = 21/52.
    # APLS = 2 (7/10)(21/52) / (7/10 + 21/52) = 21/41.
    prop = [LineString([(0, 0), (20, 0), (20, 15), (30, 15), (30, 0), (100, 0)])]
    r = apls(prop, [ROAD])
    assert r.gt_onto_proposal.score == pytest.approx(0.7)
    assert r.proposal_onto_gt.score == pytest.approx(21 / 52)
    assert r.proposal_onto_gt.snapped == 3
    assert r.apls == pytest.approx(21 / 41)


def test_nothing_within_the_snap_distance_scores_zero():
    r = apls([shapely.affinity.translate(ROAD, 0, 5.0)], [ROAD])  # 5 m > 4 m
    assert r.gt_onto_proposal.snapped == 0 and r.apls == 0.0
    r = apls([shapely.affinity.translate(ROAD, 0, 3.0)], [ROAD])  # within: same lengths
    assert r.apls == pytest.approx(1.0)


def test_empty_sides():
    r = apls([], [ROAD])
    assert r.apls == 0.0 and r.proposal_onto_gt.score is None and r.gt_onto_proposal.score == 0.0
    assert any("APLS is 0" in n for n in r.notes)
    r = apls([], [])
    assert r.apls is None and any("undefined" in n for n in r.notes)
    short = [LineString([(0, 0), (5, 0)])]  # no pair is 10 m apart
    assert apls(short, short).apls is None


def test_control_points_are_capped_deterministically_and_symmetrically():
    xs = np.arange(0, 1001, 100.0)
    grid = [LineString([(x, 0), (x, 1000)]) for x in xs] + [LineString([(0, y), (1000, y)]) for y in xs]
    other = [shapely.affinity.translate(g, 1.0, 1.0) for g in grid[:-3]]
    params = APLSParams(max_control_nodes=60, seed=7)
    a, b = apls(other, grid, params=params), apls(other, grid, params=params)
    assert a == b
    assert a.gt_onto_proposal.used == 60 < a.gt_onto_proposal.control_points
    assert any("60 of the" in n for n in a.notes)
    assert apls(grid, other, params=params).apls == pytest.approx(a.apls, abs=1e-12)
    assert 0.5 < a.apls < 1.0


def test_a_ring_scores_the_same_however_it_is_split():
    # a junction-free ring has no natural first vertex: it is anchored at its lowest one
    ring = LineString([(0, 0), (100, 0), (100, 80), (30, 120), (0, 0)])
    other = [LineString([(0, 0), (100, 0), (100, 80)])]
    expected = apls([ring], other).apls
    for frac in (0.1, 0.4, 0.77):
        assert apls(split_line(ring, [frac * ring.length]), other).apls == pytest.approx(expected)


@pytest.mark.parametrize("kwargs", [{"max_snap_dist_m": 0}, {"linestring_delta_m": -1},
                                    {"min_path_length_m": float("nan")}, {"max_control_nodes": 1}])
def test_bad_parameters_are_refused(kwargs):
    with pytest.raises(InvalidParameterError):
        APLSParams(**kwargs)


# -- properties ---------------------------------------------------------------------------

network = networks


@settings(max_examples=40, deadline=None)
@given(network, network)
def test_apls_is_symmetric(a, b):
    ab, ba = apls(a, b), apls(b, a)
    assert ab.gt_onto_proposal == ba.proposal_onto_gt
    if ab.apls is None:
        assert ba.apls is None
    else:
        assert ba.apls == pytest.approx(ab.apls, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(network, network, st.floats(0.2, 0.8))
def test_apls_does_not_depend_on_how_lines_are_split(a, b, frac):
    def split(lines):
        out = []
        for k, g in enumerate(lines):
            cut = g.interpolate(frac * g.length)
            others = [h for m, h in enumerate(lines) if m != k]
            # build_line_graph merges a cut within its 0.5 m snap of another road into
            # that road: keep the cuts clear of it
            assume(all(h.distance(cut) > 1.0 for h in others))
            out += split_line(g, [frac * g.length])
        return out

    whole, pieces = apls(a, b), apls(split(a), split(b))
    if whole.apls is None:
        assert pieces.apls is None
    else:
        # a cut a few metres from a crossing can move a control point by a millimetre (Hypothesis
        # found one: 1.3 mm, APLS 7e-9 apart); anything that matters is far above 1e-6
        assert pieces.apls == pytest.approx(whole.apls, abs=1e-6)
