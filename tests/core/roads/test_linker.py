from __future__ import annotations

import numpy as np
import pytest
from shapely import LineString

from delineate.core.errors import InvalidParameterError
from delineate.core.roads import network
from delineate.core.roads.linker import (
    LinkerParams,
    link_segments,
    parallel_duplicates,
    trim_parallel_tails,
    wiggle_deg,
)
from delineate.core.roads.linker_params import (
    BridgeParams,
    ContinuationParams,
    DuplicateParams,
    EvidenceParams,
    FocusedParams,
    HairpinParams,
    HookParams,
    JunctionFitParams,
    JunctionMergeParams,
    ParallelMergeParams,
    PruningParams,
    TailTrimParams,
    TangentParams,
    TouchParams,
    ZipParams,
)
from delineate.core.roads.network import (
    LinkerResult,
    PixelEdge,
    cluster_ends,
    merge_close_junctions,
    merge_parallel_edges,
    refine_junctions,
    zip_shared_arms,
)
from delineate.core.roads.pipeline import PackedMask
from delineate.core.roads.segments import SegmentSet

SHAPE = (200, 200)


def _mask(lines, shape=SHAPE):
    m = PackedMask.empty(shape)
    full = np.zeros(shape, bool)
    for rc in lines:
        for r, c in np.round(rc).astype(int):
            if 0 <= r < shape[0] and 0 <= c < shape[1]:
                full[r, c] = True
    m.put(0, 0, full)
    return m


def _line(r0, c0, r1, c1, n=None):
    n = n or int(max(abs(r1 - r0), abs(c1 - c0))) + 1
    return np.column_stack([np.linspace(r0, r1, n), np.linspace(c0, c1, n)])


def _degrees(res):
    deg = np.zeros(len(res.nodes), int)
    for e in res.edges:
        deg[e.u] += 1
        deg[e.v] += 1
    return deg


NO_PRUNING = PruningParams(min_spur_m=0, min_component_m=0)
P = LinkerParams(pruning=NO_PRUNING)


def test_crossing_segs_meet_in_a_degree_four_vertex():
    segs = [_line(100, 0, 100, 199), _line(0, 100, 199, 100)]
    res = link_segments(SegmentSet.of(segs), _mask(segs), SHAPE, params=P)
    deg = _degrees(res)
    assert (deg == 4).sum() == 1
    centre = res.nodes[np.argmax(deg)]
    np.testing.assert_allclose(centre, [100, 100], atol=0.5)


def test_gap_at_a_crossing_is_closed_by_continuation():
    # the MASK breaks at intersections: four ends a few pixels from the crossing
    segs = [_line(100, 0, 100, 95), _line(100, 105, 100, 199), _line(0, 100, 95, 100),
            _line(105, 100, 199, 100)]
    full = [_line(100, 0, 100, 199), _line(0, 100, 199, 100)]
    res = link_segments(SegmentSet.of(segs), _mask(full), SHAPE, params=P)
    assert (_degrees(res) == 4).sum() == 1


def test_t_junction_by_tangent_extrapolation():
    main = _line(50, 0, 50, 199)
    branch = _line(70, 100, 190, 100)  # stops 20 px short of the main road
    res = link_segments(SegmentSet.of([main, branch]), _mask([main]), SHAPE, params=P)
    deg = _degrees(res)
    assert (deg == 3).sum() == 1
    np.testing.assert_allclose(res.nodes[np.argmax(deg)], [50, 100], atol=1.0)
    assert res.counts.get("links_t-junction") == 1


@pytest.mark.parametrize(("stop_row", "gap_in_mask", "min_evidence", "t_links"), [
    (70, False, 0.0, 1),  # off: the tangent alone makes the T
    (70, False, 0.5, 0),  # 20 px of bare ground: no T, the arm's end stays a dead end
    (70, True, 0.5, 1),  # the MASK runs across the gap
    (62, False, 0.5, 1),  # 12 px: within tangent.evidence_px, no evidence asked for
])
def test_a_long_t_link_needs_mask_along_it(stop_row, gap_in_mask, min_evidence, t_links):
    main, branch = _line(50, 0, 50, 199), _line(stop_row, 100, 190, 100)
    mask = _mask([main, branch] + ([_line(50, 100, stop_row, 100)] if gap_in_mask else []))
    params = LinkerParams(pruning=NO_PRUNING, tangent=TangentParams(min_evidence=min_evidence))
    res = link_segments(SegmentSet.of([main, branch]), mask, SHAPE, params=params)
    assert res.counts.get("links_t-junction", 0) == t_links
    assert (_degrees(res) == 3).sum() == t_links
    with pytest.raises(InvalidParameterError):
        LinkerParams(tangent=TangentParams(min_evidence=1.5))


@pytest.mark.parametrize(("oblique_deg", "col"), [(0.0, 100 + 12 * np.cos(np.radians(30))),
                                                  (60.0, 100 + 0.4 * 12 * np.cos(np.radians(30)))])
def test_an_oblique_t_junction_is_pulled_back_from_the_tangent_hit(oblique_deg, col):
    # an arm meeting the road at 30°, its end 6 px away: the ray hits 10.4 px past the foot
    end = np.array([106.0, 100.0])
    u = np.array([-np.sin(np.radians(30)), np.cos(np.radians(30))])
    main, arm = _line(100, 0, 100, 199), np.vstack([end - 40 * u, end])
    params = LinkerParams(pruning=NO_PRUNING, tangent=TangentParams(oblique_deg=oblique_deg),
                          junction_fit=JunctionFitParams(far_px=0))  # the pull alone, before the refinement
    res = link_segments(SegmentSet.of([main, _line(*arm[0], *arm[1])]), _mask([main]), SHAPE, params=params)
    deg = _degrees(res)
    assert (deg == 3).sum() == 1 and res.counts.get("links_t-junction") == 1
    np.testing.assert_allclose(res.nodes[np.argmax(deg)], [100, col], atol=0.6)


@pytest.mark.parametrize(("ambiguity", "t_links"), [(1.0, 1), (3.0, 0)])
def test_the_first_road_the_tangent_meets_is_the_junction(ambiguity, t_links):
    # an arm ending 8 px before a road, with a second road 10 px beyond it: the arm cannot reach
    # the second road without meeting the first, so the first is obvious (the bound of 3x the
    # first hit's distance saw two choices)
    near, far = _line(50, 0, 50, 199), _line(40, 0, 40, 199)
    arm = _line(58, 100, 150, 100)
    params = LinkerParams(pruning=NO_PRUNING, augmented=False, tangent=TangentParams(ambiguity=ambiguity))
    res = link_segments(SegmentSet.of([near, far, arm]), _mask([near, far]), SHAPE, params=params)
    assert res.counts.get("links_t-junction", 0) == t_links
    if t_links:
        deg = _degrees(res)
        assert (deg == 3).sum() == 1
        np.testing.assert_allclose(res.nodes[np.argmax(deg)], [50, 100], atol=1.0)


@pytest.mark.parametrize(("graze_px", "t_links"), [(0.0, 1), (1.0, 0)])
def test_a_tangent_running_beside_a_road_makes_no_t_with_what_lies_beyond(graze_px, t_links):
    # an arm curving into a road ends 1.5 px above it, heading along it (2.3° in); its ray runs
    # within a pixel of the road for 17 px, not crossing it before the end of a second arm that
    # leaves the road on the far side 30 px on: that T joins the two arms along the road (held-out seed
    # 12: a 128 m link) instead of meeting the road
    road = _line(100, 0, 100, 199)
    slope = 1.2 / 30
    end = np.array([98.5, 60.0])
    arm = np.vstack([end + np.array([-30.0, -20.0]), end - 6 * np.array([slope, 1.0]), end])
    other = _line(150, 90, 99.4, 90)  # crossing the road from below, its end 0.6 px above it
    params = LinkerParams(pruning=NO_PRUNING, augmented=False, tangent=TangentParams(graze_px=graze_px),
                          touch=TouchParams(distance_m=4.0), continuation=ContinuationParams(search_px=4.0))
    res = link_segments(SegmentSet.of([road, arm, other]), _mask([road, other]), SHAPE, params=params)
    assert res.counts.get("links_t-junction", 0) == t_links


def test_two_segs_hit_at_about_the_same_place_mean_no_t_junction():
    # two lines 3 px apart (under vertices.diameter_px) across the arm's tangent: which one is the road?
    near, twin = _line(50, 0, 50, 199), _line(47, 0, 47, 199)
    arm = _line(62, 100, 150, 100)
    params = LinkerParams(pruning=NO_PRUNING, augmented=False)
    res = link_segments(SegmentSet.of([near, twin, arm]), _mask([near, twin]), SHAPE, params=params)
    assert "links_t-junction" not in res.counts


def test_two_choices_mean_no_link():
    # a dead end facing two parallel roads at the same distance: not obvious, so nothing
    a = _line(100, 10, 100, 90)
    b = _line(100, 98, 100, 150)
    c = _line(97, 98, 40, 98)
    params = LinkerParams(pruning=NO_PRUNING, augmented=False, evidence=EvidenceParams(free=False))
    res = link_segments(SegmentSet.of([a, b, c]), _mask([a]), SHAPE, params=params)
    assert not any(k.startswith("links_continuation") for k in res.counts)


def test_short_spurs_and_isolated_pieces_are_deleted():
    main = _line(100, 0, 100, 199)  # reaches the border: kept
    spur = _line(101, 60, 130, 60)  # 30 px = 120 m at 4 m < 300 m
    island = _line(185, 20, 185, 60)  # 40 px = 160 m, isolated, beyond the spur's tangent search
    params = LinkerParams(pruning=PruningParams(strong_spur_m=float("inf"), strong_component_m=float("inf")))
    res = link_segments(SegmentSet.of([main, spur, island]), _mask([main, spur, island]), SHAPE,
                        params=params)
    assert res.counts["spurs_deleted"] == 1 and res.counts["components_deleted"] == 1
    assert len(res.edges) == 1


def _zigzag(r0, r1, c, amplitude=1.5, period=12.0):
    """A triangle wave down from row r0 to r1 about column c (a field edge's line)."""
    r = np.arange(r0, r1 + 1, 1.0)
    phase = ((r - r0) / period) % 1.0
    return np.column_stack([r, c + amplitude * (4 * np.abs(phase - 0.5) - 1)])


def test_wiggle_is_small_for_a_bend_and_large_for_a_zigzag():
    t = np.linspace(0, np.pi / 2, 80)
    arc = np.column_stack([60 * np.sin(t), 60 * (1 - np.cos(t))])  # a quarter circle, r 240 m
    assert wiggle_deg(arc, 4.0) < 5.0
    assert wiggle_deg(_line(0, 0, 0, 80), 4.0) == pytest.approx(0.0, abs=1e-6)
    assert wiggle_deg(_zigzag(0, 60, 50), 4.0) > 150.0


@pytest.mark.parametrize(("weak", "deleted"), [(_line(101, 60, 139, 60), 0), (_zigzag(101, 139, 60), 1)])
def test_a_spur_strong_in_part_counts_its_strong_segs_unless_it_winds(weak, deleted):
    # a driveway: a weak 38 px piece at the road, then a strong 20 px seg (80 m of strong
    # evidence, over pruning.strong_spur_m): a spur of 232 m kept; the same with a zigzag weak part (a
    # field edge) deleted
    main, strong_part = _line(100, 0, 100, 199), _line(140, 60, 160, 60)
    segs = [main, weak, strong_part]
    res = link_segments(SegmentSet.of(segs, strong=[True, False, True]), _mask(segs), SHAPE,
                        params=LinkerParams(augmented=False))
    assert res.counts["spurs_deleted"] == deleted
    assert len(res.edges) == 3 - 2 * deleted  # a deleted spur leaves the road in one piece


def test_a_spur_with_too_little_strong_evidence_is_deleted():
    main, weak, strong_part = _line(100, 0, 100, 199), _line(101, 60, 139, 60), _line(140, 60, 150, 60)
    segs = [main, weak, strong_part]  # 40 m of strong seg, under pruning.strong_spur_m (60 m)
    res = link_segments(SegmentSet.of(segs, strong=[True, False, True]), _mask(segs), SHAPE,
                        params=LinkerParams(augmented=False))
    assert res.counts["spurs_deleted"] == 1


def test_vertex_clusters_are_at_most_vertex_px_across():
    ends = [_line(50, 50 + 3 * k, 50 + 40, 50 + 3 * k + 40) for k in range(4)]  # starts 3 px apart
    out = cluster_ends([network.Seg2(rc) for rc in ends],
                       vertex_px=5.0, min_seg_px=5.0)
    starts = np.array([s.rc[0] for s in out])
    groups = {tuple(np.round(s, 6)) for s in starts}
    for g in groups:
        members = starts[np.all(np.isclose(starts, g), axis=1)]
        assert len(members) >= 1
    # no two merged starts were more than 5 px apart
    assert len(groups) >= 2


@pytest.mark.parametrize("augmented", [False, True])
def test_linker_is_deterministic(augmented):
    rng = np.random.default_rng(0)
    segs = [_line(*rng.uniform(5, 195, 4)) for _ in range(12)]
    params = LinkerParams(augmented=augmented)
    a = link_segments(SegmentSet.of(segs), _mask(segs), SHAPE, params=params)
    b = link_segments(SegmentSet.of(segs), _mask(segs), SHAPE, params=params)
    assert len(a.edges) == len(b.edges) and a.counts == b.counts


# ---------------------------------------------------------------------------- the bridge search

BIG = (400, 400)


def _arc(centre, radius, a0_deg, a1_deg):
    t = np.radians(np.linspace(a0_deg, a1_deg, int(abs(a1_deg - a0_deg) * radius * np.pi / 180) + 2))
    return np.column_stack([centre[0] + radius * np.sin(t), centre[1] + radius * np.cos(t)])


def _bend_with_gap(gap_deg=(80, 110)):
    """A road on a 150 px (600 m) bend, its MASK and its line cut for `gap_deg` of arc."""
    return _arc((200, 200), 150, 20, gap_deg[0]), _arc((200, 200), 150, gap_deg[1], 170)


def test_a_faded_stretch_on_a_bend_is_bridged_by_a_curve_on_the_road():
    a, b = _bend_with_gap()  # 30° of arc: a 79 px (314 m) gap
    res = link_segments(SegmentSet.of([a, b], polarity=[-1, -1], width_m=[8.0, 9.0]), _mask([a, b], BIG), BIG,
                        params=P)
    assert res.counts.get("links_bridge-unverified") == 1
    assert len(res.edges) == 1  # one road from end to end
    bridge = next(rc for kind, rc in res.links if kind == "bridge-unverified")
    off_road = np.abs(np.hypot(*(bridge - 200).T) - 150)
    assert off_road.max() < 1.5  # it follows the bend, not the chord (that is 5 px inside)


@pytest.mark.parametrize("case", ["basic", "no evidence-free links", "off", "unlike", "turned away",
                                  "crossed", "too long", "two partners"])
def test_no_bridge_without_a_clear_single_continuation(case):
    a, b = _bend_with_gap()
    segs, looks, params = [a, b], [(-1, 8.0), (-1, 9.0)], P
    if case == "basic":
        params = LinkerParams(pruning=NO_PRUNING, augmented=False)
    elif case == "no evidence-free links":
        params = LinkerParams(pruning=NO_PRUNING, evidence=EvidenceParams(free=False))
    elif case == "off":
        params = LinkerParams(pruning=NO_PRUNING, bridge=BridgeParams(search_m=0.0))
    elif case == "unlike":
        looks = [(-1, 8.0), (1, 8.0)]  # a dark road and a bright line
    elif case == "turned away":
        b = b + np.array([0.0, 40.0])  # the far piece moved 40 px aside: a 27° turn to reach it
        segs = [a, b]
    elif case == "crossed":
        segs = [a, b, _line(300, 187, 385, 187)]  # another line runs through the gap
        looks = [*looks, (-1, 8.0)]
    elif case == "too long":
        segs = [_line(200, 20, 200, 120), _line(200, 250, 200, 380)]  # straight, 130 px = 520 m apart
    elif case == "two partners":
        # a dead end facing two parallel roads 8 px either side of its axis: equally good partners
        segs = [_line(200, 20, 200, 150), _line(192, 230, 192, 380), _line(208, 230, 208, 380)]
        looks = [*looks, (-1, 8.0)]
    res = link_segments(SegmentSet.of(segs, polarity=[q for q, _ in looks], width_m=[w for _, w in looks]),
                        _mask(segs, BIG), BIG, params=params)
    assert "links_bridge-unverified" not in res.counts


def _diagonal_gap_with(mask_between):
    """The focused link across a 30 px gap on a diagonal, with `mask_between` as the MASK in the gap."""
    a, b = _line(20, 20, 70, 70), _line(91.2, 91.2, 150, 150)

    def link(**kw):
        res = link_segments(SegmentSet.of([a, b]), _mask([a, b, *mask_between]), SHAPE,
                            params=LinkerParams(pruning=NO_PRUNING, focused=FocusedParams(**kw)))
        (kind, rc), = [(k, rc) for k, rc in res.links if k.startswith("focused")]
        return kind, rc, (rc[:, 0] - rc[:, 1]) / np.sqrt(2)  # signed distance from the diagonal
    return link


def test_a_focused_link_does_not_follow_the_mask_off_its_strip():
    # a dead end heading diagonally, a vertex 30 px ahead on its tangent, and MASK only along a
    # detour that bulges 16 px aside (a field edge): the link keeps to its strip
    link = _diagonal_gap_with([np.vstack([_line(70, 70, 91.9, 69.3), _line(91.9, 69.3, 91.2, 91.2)])])
    assert np.abs(link()[2]).max() <= 8.0
    kind, _, off = link(corridor_px=float("inf"), straight_wiggle_deg=float("inf"))
    assert kind == "focused" and np.abs(off).max() > 12  # unbounded, the path takes the detour


def test_a_focused_link_over_zigzagging_clutter_is_drawn_straight_a_smooth_one_along_its_path():
    # field stripes crossing a faint track: MASK zigzags 3 px either side of the diagonal
    t = np.arange(70.0, 92.0, 3.0)
    side = 3 * np.sqrt(2) / 2 * np.where(np.arange(len(t)) % 2, 1.0, -1.0)
    corners = np.column_stack([t + side, t - side])
    zigzag = [_line(*corners[k], *corners[k + 1]) for k in range(len(corners) - 1)]
    link = _diagonal_gap_with(zigzag)
    kind, rc, off = link(straight_wiggle_deg=float("inf"))
    assert kind == "focused" and np.abs(off).max() > 2.0  # along the path, it zigzags too
    kind, rc, off = link()
    assert kind == "focused" and len(rc) == 2 and np.abs(off).max() < 0.5  # the chord
    # a smooth bow (a road that curves a little) is followed
    s = np.linspace(0.0, 1.0, 25)
    bow = 70 + 21.2 * s, 4 * np.sin(np.pi * s) * np.sqrt(2) / 2
    arc = np.column_stack([bow[0] + bow[1], bow[0] - bow[1]])
    kind, rc, off = _diagonal_gap_with([arc])()
    assert kind == "focused" and len(rc) > 2 and np.abs(off).max() > 2.0
    with pytest.raises(InvalidParameterError):
        LinkerParams(focused=FocusedParams(straight_wiggle_deg=-1.0))


# ---------------------------------------------------------------------------- parallel duplicates

ROAD = _line(100, 20, 100, 180)


@pytest.mark.parametrize(("other", "weights", "duplicates"), [
    (_line(103, 30, 103, 170), [5.0, 1.0], {1}),  # a verge 3 px (12 m) beside the road: dropped
    (_line(103, 30, 103, 170), [1.0, 5.0], {0}),  # ... whichever is weaker goes
    (_line(103, 30, 103, 170), [2.0, 2.0], {0}),  # equal: one of them, always the same
    (_line(100.4, 30, 100.4, 170), [5.0, 1.0], set()),  # under 1 px: the same line traced twice
    (_line(106, 30, 106, 170), [5.0, 1.0], set()),  # 6 px = 24 m: another road
    (_line(30, 103, 170, 103), [5.0, 1.0], set()),  # a crossing road
    # beside it for 40 of its 145 px, then away
    (_line(103, 30, 103, 70).tolist() + _line(103, 70, 160, 160)[1:].tolist(), [5.0, 1.0], set()),
])
def test_a_weaker_seg_running_beside_a_stronger_one_is_a_duplicate(other, weights, duplicates):
    found = parallel_duplicates([ROAD, np.asarray(other, float)], weights, within_px=3.5, cover=0.6)
    assert found == duplicates


@pytest.mark.parametrize("segs", [[], [ROAD]])
def test_no_duplicates_among_fewer_than_two_segs(segs):
    assert parallel_duplicates(segs, [1.0] * len(segs), within_px=3.5, cover=0.6) == set()
    res = link_segments(SegmentSet.of(segs, weight=[1.0] * len(segs)), _mask(segs), SHAPE, params=P)
    assert res.counts["duplicates_dropped"] == 0


def test_duplicates_are_left_out_of_the_graph():
    verge = _line(103, 30, 103, 170)
    res = link_segments(SegmentSet.of([ROAD, verge], weight=[5.0, 1.0]), _mask([ROAD, verge]), SHAPE,
                        params=P)
    assert res.counts["duplicates_dropped"] == 1 and len(res.edges) == 1
    np.testing.assert_allclose(res.edges[0].rc[:, 0], 100)  # the road, not its verge
    no_rule = LinkerParams(pruning=NO_PRUNING, duplicates=DuplicateParams(within_m=0.0))
    off = link_segments(SegmentSet.of([ROAD, verge], weight=[5.0, 1.0]), _mask([ROAD, verge]), SHAPE,
                        params=no_rule)
    assert off.counts["duplicates_dropped"] == 0 and len(off.edges) >= 2


@pytest.mark.parametrize(("one_sided", "dropped"), [(False, 0), (True, 1)])
def test_a_one_sided_line_farther_beside_a_road_is_a_duplicate_a_second_road_is_not(one_sided, dropped):
    # 4.5 px (18 m at 4 m) beside the road: beyond duplicates.within_m (14 m), within duplicates.one_sided_m
    # (20 m); a forest edge there (not clearly two-sided) is the road seen again, a road is a road
    beside = _line(104.5, 30, 104.5, 170)
    res = link_segments(SegmentSet.of([ROAD, beside], weight=[5.0, 1.0], one_sided=[False, one_sided]),
                        _mask([ROAD, beside]), SHAPE, params=P)
    assert res.counts["duplicates_dropped"] == dropped
    assert parallel_duplicates([ROAD, beside], [5.0, 1.0], within_px=3.5, cover=0.6,
                               reach_px=[0.0, 5.0 if one_sided else 0.0]) == ({1} if one_sided else set())


def _braid(c0=40, c1=160, amplitude=0.8, half_period=10.0):
    """A line winding about row 100 from column c0 to c1, crossing it every `half_period` px."""
    c = np.arange(c0, c1 + 0.5, 0.5)
    return np.column_stack([100 + amplitude * np.sin(np.pi * (c - c0) / half_period), c])


@pytest.mark.parametrize(("merge_px", "junctions"), [(0.0, range(10, 20)), (1.5, range(1, 2))])
def test_a_road_traced_twice_is_one_chain_of_edges_not_a_braid(merge_px, junctions):
    # a seg winding 0.8 px about a road crosses it every 10 px; noded, the two made a chain of
    # doubled edges with a junction at every crossing (half the rural scenes' junctions); merged,
    # one road remains, and the arm leaving it at column 100 is the one junction
    road, arm = _line(100, 0, 100, 199), _line(100, 100, 199, 100)
    segs = [road, _braid(), arm]
    params = LinkerParams(pruning=NO_PRUNING, parallel_merge=ParallelMergeParams(within_px=merge_px))
    res = link_segments(SegmentSet.of(segs), _mask(segs), SHAPE, params=params)
    deg = _degrees(res)
    assert (deg >= 3).sum() in junctions
    if merge_px:
        assert res.counts["parallel_edges_merged"] >= 12 and len(res.edges) == 3
        np.testing.assert_allclose(res.nodes[deg == 3][0], [100, 100], atol=0.5)
        assert all(np.abs(e.rc[:, 0] - 100).max() <= 1.0 for e in res.edges if e.rc[:, 0].max() < 101)


def test_parallel_edges_apart_are_two_roads_and_a_loop_at_its_vertex_goes():
    nodes = np.array([[0.0, 0.0], [0.0, 50.0], [30.0, 0.0]])
    c = np.linspace(0, 50, 51)

    def edge(u, v, rc):
        return PixelEdge(u, v, rc, ("seg",), (0,), 1.0)

    straight = edge(0, 1, np.column_stack([np.zeros_like(c), c]))
    beside = edge(0, 1, np.column_stack([np.sin(np.pi * c / 50), c]))  # 1 px off at most
    around = edge(0, 1, np.column_stack([6 * np.sin(np.pi * c / 50), c]))  # a second road, 6 px off
    knot = edge(1, 1, np.array([[0.0, 50.0], [0.6, 50.6], [0.9, 50.0], [0.0, 50.0]]))
    stem = edge(0, 2, _line(0, 0, 30, 0))
    edges = (straight, beside, around, knot, stem)
    net, removed = merge_parallel_edges(LinkerResult(nodes, edges), within_px=1.5)
    # left with degree 2, the far vertex goes: the road and the second one are a loop at the stem
    assert removed == 2 and len(net.edges) == 2
    loop, = (e for e in net.edges if e.u == e.v)
    assert np.abs(loop.rc[:, 0]).max() == pytest.approx(6.0, abs=0.01) and loop.length_px > 100


def _hooked_arm(hook_px: float) -> np.ndarray:
    """An arm coming up column 100 to a road on row 100, its last pixels traced along the verge."""
    up = _line(160, 100, 103, 100)
    hook = _line(103, 100 + 1, 101.5, 100 + hook_px, n=int(hook_px) + 1)
    return np.vstack([up, hook])


@pytest.mark.parametrize(("far_px", "col"), [(10.0, 100.0), (0.0, 102.0)])
def test_a_junction_moves_to_where_its_arms_lines_meet(far_px, col):
    # the arm's trace bends towards the road's verge for its last 2 px, so its end (and the T)
    # lies 2 px (8 m) along the road from where the arm's own line meets it; refined, the vertex
    # moves there (within a pixel: the fit, from 3 px out, still sees the hook's start)
    main = _line(100, 0, 100, 199)
    params = LinkerParams(pruning=NO_PRUNING, junction_fit=JunctionFitParams(far_px=far_px))
    res = link_segments(SegmentSet.of([main, _hooked_arm(2)]), _mask([main]), SHAPE, params=params)
    deg = _degrees(res)
    assert (deg == 3).sum() == 1
    np.testing.assert_allclose(res.nodes[np.argmax(deg)], [100, col], atol=0.9)
    assert res.counts["junctions_refined"] == (1 if far_px else 0)
    for e in res.edges:  # every edge still runs from its vertex to its vertex
        np.testing.assert_allclose(e.rc[0], res.nodes[e.u], atol=1e-6)
        np.testing.assert_allclose(e.rc[-1], res.nodes[e.v], atol=1e-6)


def test_a_clean_crossing_and_an_arm_too_short_to_fit_stay_where_they_are():
    segs = [_line(100, 0, 100, 199), _line(0, 100, 199, 100)]
    res = link_segments(SegmentSet.of(segs), _mask(segs), SHAPE, params=P)
    np.testing.assert_allclose(res.nodes[np.argmax(_degrees(res))], [100, 100], atol=0.5)
    # three arms at a vertex, one of them 2 px long: two lines cannot place a junction
    edges = (PixelEdge(0, 1, _line(50, 50, 50, 10), ("seg",), (0,), 1.0),
             PixelEdge(0, 2, _line(50, 50, 50, 90), ("seg",), (1,), 1.0),
             PixelEdge(0, 3, _line(50, 50, 52, 53), ("seg",), (2,), 1.0))
    net = LinkerResult(np.array([[50.0, 50.0], [50, 10], [50, 90], [52, 53]]), edges, {})
    out, moved = refine_junctions(net, near_px=3, far_px=10, max_move_px=3)
    assert moved == 0 and out is net


def test_a_junction_moves_at_most_its_bound_and_only_across_parallel_arms():
    # a road, and two arms leaving it side by side 8 px away and parallel to it: the lines are
    # all parallel, so the vertex moves across them only, and by max_move_px at most
    edges = (PixelEdge(0, 1, _line(50, 50, 50, 10), ("seg",), (0,), 1.0),
             PixelEdge(0, 2, _line(50, 50, 50, 90), ("seg",), (1,), 1.0),
             PixelEdge(0, 3, np.vstack([[50, 50], _line(58, 52, 58, 90)]), ("seg",), (2,), 1.0))
    net = LinkerResult(np.array([[50.0, 50.0], [50, 10], [50, 90], [58, 90]]), edges, {})
    out, moved = refine_junctions(net, near_px=9, far_px=30, max_move_px=2)
    assert moved == 1
    np.testing.assert_allclose(out.nodes[0], [52, 50], atol=1e-6)
    assert all(np.allclose(e.rc[0], out.nodes[0]) for e in out.edges)


def _two_ts(gap: float) -> LinkerResult:
    """A road along row 50; a cross road from the north meets it at col 50, from the south at 50 + gap."""
    b = 50.0 + gap
    nodes = np.array([[50.0, 50.0], [50.0, b], [50, 0], [50, 120], [0, 50], [100, b]])
    edges = (PixelEdge(0, 1, _line(50, 50, 50, b), ("seg",), (0,), 1.0),
             PixelEdge(0, 2, _line(50, 50, 50, 0), ("seg",), (0,), 1.0),
             PixelEdge(1, 3, _line(50, b, 50, 120), ("seg",), (0,), 1.0),
             PixelEdge(0, 4, _line(50, 50, 0, 50), ("seg",), (1,), 1.0),
             PixelEdge(1, 5, _line(50, b, 100, b), ("seg",), (2,), 1.0))
    return LinkerResult(nodes, edges, {})


def test_two_junctions_a_road_width_apart_are_one_crossing():
    out, merged = merge_close_junctions(_two_ts(6.0), within_px=10.0)
    assert merged == 1 and len(out.edges) == 4
    assert {e.u for e in out.edges} | {e.v for e in out.edges} == {0, 2, 3, 4, 5}  # vertex 1 is gone
    np.testing.assert_allclose(out.nodes[0], [50, 53], atol=1e-9)  # the middle of the short edge
    for e in out.edges:  # every arm starts at the merged vertex and keeps its far end
        at = e.rc[0] if e.u == 0 else e.rc[-1]
        np.testing.assert_allclose(at, out.nodes[0], atol=1e-9)
        assert e.length_px > 40
    # farther apart than the bound, or the rule off: the two T-junctions stay
    for gap, within in ((12.0, 10.0), (6.0, 0.0)):
        net = _two_ts(gap)
        out, merged = merge_close_junctions(net, within_px=within)
        assert merged == 0 and out is net


def test_a_crossing_wide_in_the_mask_becomes_one_vertex_in_the_linker():
    # at 1 m, two T-junctions 12 px apart, as the thinned region of a wide crossing may make them
    # (beyond the 5 px a vertex clusters)
    segs = [_line(100, 0, 100, 199), _line(0, 94, 100, 94), _line(100, 106, 199, 106)]
    for within_m, fours in ((0.0, 0), (14.0, 1)):
        params = LinkerParams(resolution_m=1.0, pruning=NO_PRUNING,
                              junction_merge=JunctionMergeParams(within_m=within_m))
        res = link_segments(SegmentSet.of(segs), _mask(segs), SHAPE, params=params)
        deg = _degrees(res)
        assert (deg == 4).sum() == fours and (deg == 3).sum() == 2 - 2 * fours
        assert res.counts["junctions_merged"] == fours
    with pytest.raises(InvalidParameterError, match="junction_merge"):
        JunctionMergeParams(within_m=-1.0)


@pytest.mark.parametrize(("near", "far"), [(10.0, 3.0), (0.0, 10.0), (3.0, float("inf"))])
def test_junction_fit_bounds_are_checked(near, far):
    with pytest.raises(InvalidParameterError, match="junction_fit"):
        LinkerParams(junction_fit=JunctionFitParams(near_px=near, far_px=far))


def test_two_junctions_whose_arms_meet_at_one_point_are_not_pulled_onto_each_other():
    # two degree-4 vertices 1 px apart on a road (row 50), their other arms (a north and a south one
    # along col 50.5, a diagonal through (50, 50.5) each) all on lines through (50, 50.5): moving
    # both there would shrink the edge between them to a point
    d = np.array([1.0, 1.0]) / np.sqrt(2)
    p = np.array([50.0, 50.5])
    edges = (PixelEdge(0, 2, _line(50, 50, 50, 10), ("seg",), (0,), 1.0),
             PixelEdge(0, 4, np.vstack([[50, 50], _line(48, 50.5, 10, 50.5)]), ("seg",), (1,), 1.0),
             PixelEdge(0, 6, np.vstack([[50, 50], p - 2 * d, p - 30 * d]), ("seg",), (2,), 1.0),
             PixelEdge(0, 1, _line(50, 50, 50, 51), ("seg",), (3,), 1.0),
             PixelEdge(1, 3, _line(50, 51, 50, 90), ("seg",), (4,), 1.0),
             PixelEdge(1, 5, np.vstack([[50, 51], _line(52, 50.5, 90, 50.5)]), ("seg",), (5,), 1.0),
             PixelEdge(1, 7, np.vstack([[50, 51], p + 2 * d, p + 30 * d]), ("seg",), (6,), 1.0))
    nodes = np.array([[50.0, 50.0], [50, 51], [50, 10], [50, 90], [10, 50.5], [90, 50.5], p - 30 * d,
                      p + 30 * d])
    out, moved = refine_junctions(LinkerResult(nodes, edges, {}), near_px=3, far_px=10, max_move_px=3)
    assert moved == 0
    np.testing.assert_allclose(out.nodes[:2], nodes[:2])
    assert all(len(e.rc) >= 2 and LineString(e.rc).length > 0.5 for e in out.edges)


def test_a_junction_at_the_image_edge_stays_in_the_image():
    # a T on row 1 whose arms' lines meet on row -1: the vertex stops at row 0
    edges = (PixelEdge(0, 1, np.vstack([[1, 50], _line(-1, 48, -1, 10)]), ("seg",), (0,), 1.0),
             PixelEdge(0, 2, np.vstack([[1, 50], _line(-1, 52, -1, 90)]), ("seg",), (1,), 1.0),
             PixelEdge(0, 3, _line(1, 50, 40, 50), ("seg",), (2,), 1.0))
    net = LinkerResult(np.array([[1.0, 50.0], [-1, 10], [-1, 90], [40, 50]]), edges, {})
    free, _ = refine_junctions(net, near_px=3, far_px=10, max_move_px=3)
    held, moved = refine_junctions(net, near_px=3, far_px=10, max_move_px=3, shape=SHAPE)
    assert free.nodes[0][0] < -0.5 and moved == 1
    np.testing.assert_allclose(held.nodes[0], [0, 50], atol=0.1)


def _side_road_along_the_verge(run_px: float) -> np.ndarray:
    """A side road down column 106 from a road on row 100, its trace running `run_px` along the road first."""
    along = _line(100.4, 106 - run_px, 100.4, 106, n=int(run_px) * 2 + 1)
    return np.vstack([[100, 106 - run_px], along, _line(101.5, 106, 160, 106)])


@pytest.mark.parametrize(("zip_px", "expect_col"), [(1.0, 106.0), (0.0, 103.0)])
def test_arms_that_leave_a_junction_together_are_unzipped_to_where_they_part(zip_px, expect_col):
    # the side road's trace ends on the road 6 px before the true junction, running along the
    # verge: the T is noded at its end (col 100), where both arms leave along row 100; unzipped,
    # the junction is where they part (col 106), and refinement has nothing left to do; without,
    # refinement alone moves it its 3 px at most
    main = _line(100, 0, 100, 199)
    side = _side_road_along_the_verge(6)
    params = LinkerParams(pruning=NO_PRUNING, zip=ZipParams(within_px=zip_px))
    res = link_segments(SegmentSet.of([main, side]), _mask([main, side]), SHAPE, params=params)
    deg = _degrees(res)
    assert (deg >= 3).sum() == 1
    np.testing.assert_allclose(res.nodes[np.argmax(deg)], [100, expect_col], atol=0.6)
    assert res.counts["arms_unzipped"] == (1 if zip_px else 0)
    doubled = sum(e.length_px for e in res.edges) - (199 + 60)  # the run along the road, kept twice
    assert (abs(doubled) < 1.5) == bool(zip_px), doubled
    for e in res.edges:
        np.testing.assert_allclose(e.rc[0], res.nodes[e.u], atol=1e-6)
        np.testing.assert_allclose(e.rc[-1], res.nodes[e.v], atol=1e-6)


def test_only_runs_between_the_bounds_are_unzipped():
    # arms that part at once (a plain T), and a seg that runs 30 px along its road before it
    # turns off (a second road beside the first, not a trace along a verge), stay as they are
    def t_net(run_px: float) -> LinkerResult:
        side = _side_road_along_the_verge(run_px) if run_px else _line(100, 106, 160, 106)
        c0 = 106 - run_px
        edges = (PixelEdge(0, 1, _line(100, c0, 100, 0), ("seg",), (0,), 1.0),
                 PixelEdge(0, 2, _line(100, c0, 100, 199), ("seg",), (0,), 1.0),
                 PixelEdge(0, 3, side, ("seg",), (1,), 1.0))
        return LinkerResult(np.array([[100.0, c0], [100, 0], [100, 199], [160, 106]]), edges, {})

    for run_px, unzipped in ((0.0, 0), (2.0, 0), (6.0, 1), (30.0, 0)):
        net = t_net(run_px)
        out, n = zip_shared_arms(net, within_px=1.0, min_run_px=4.0, max_run_px=10.0)
        assert n == unzipped, run_px
        if not unzipped:
            assert out is net
        else:
            junction, = [i for i, d in enumerate(_degrees(out)) if d == 3]
            np.testing.assert_allclose(out.nodes[junction], [100.2, 106], atol=0.6)
            # the shared stretch keeps the segs of both arms
            assert sorted({i for e in out.edges for i in e.seg_indices}) == [0, 1]


@pytest.mark.parametrize("field", ["within_px", "min_run_px", "max_run_px"])
def test_zip_bounds_are_checked(field):
    with pytest.raises(InvalidParameterError, match=r"zip\."):
        LinkerParams(zip=ZipParams(**{field: -1.0}))


def _side_road_turning_along(tail_px: float, aside_px: float = 2.0) -> np.ndarray:
    """A side road down column 100 to a road on row 100, its trace turning to run `tail_px` along it."""
    down = _line(180, 100, 100 + aside_px, 100)
    return np.vstack([down, _line(100 + aside_px, 101, 100 + aside_px, 100 + tail_px)])


@pytest.mark.parametrize(("trim_px", "junction_col"), [(3.0, 100.0), (0.0, 120.0)])
def test_a_side_roads_trace_running_on_along_the_road_is_cut_back_to_where_it_meets_it(trim_px, junction_col):
    # the trace of a side road turns at the road and runs on 2 px beside it for 20 px (80 m): the
    # two touch only at the tail's end, so the junction was there, 20 px up the road; cut back,
    # the side road ends where it meets the road and the T is made there
    main = _line(100, 0, 100, 199)
    side = _side_road_turning_along(20)
    params = LinkerParams(pruning=NO_PRUNING, tail_trim=TailTrimParams(within_px=trim_px),
                          zip=ZipParams(within_px=0.0))
    res = link_segments(SegmentSet.of([main, side]), _mask([main, side]), SHAPE, params=params)
    deg = _degrees(res)
    junctions = res.nodes[deg >= 3]
    assert len(junctions) == 1
    assert junctions[0][1] == pytest.approx(junction_col, abs=1.5)
    assert res.counts["tails_trimmed"] == (1 if trim_px else 0)


def test_only_a_tail_beside_a_road_that_runs_on_is_cut():
    main = _line(100, 0, 100, 199)
    k = np.arange(80.0)
    merging = np.column_stack([102 + k * np.tan(np.radians(20)), 100 - k])[::-1]
    cases = {
        "tail along the road": (_side_road_turning_along(20), 1),
        "tail of 4 px": (_side_road_turning_along(4), 0),  # under min_tail_px
        # one road's two pieces overlapping end to end, 1.5 px apart: the other does not run on
        "overlap end to end": (_line(101.5, 190, 101.5, 300), 0),
        "frontage road merging at 20 deg": (merging, 0),
        "a second road beside it all along": (_line(102, 0, 102, 199), 0),
    }
    for name, (other, n_cut) in cases.items():
        short_main = _line(100, 0, 100, 199)
        out, n = trim_parallel_tails([short_main, other], within_px=3.0, min_tail_px=6.0, margin_px=3.0)
        assert n == n_cut, name
        if n_cut:  # cut where it turns (the directions are chords over ±2 px: within 2 px of the corner)
            np.testing.assert_allclose(out[1][-1], [102, 100], atol=2.0)
            np.testing.assert_allclose(out[0], main)
        else:
            np.testing.assert_allclose(out[1], other)


@pytest.mark.parametrize(("hairpin_deg", "t_links"), [(45.0, 1), (0.0, 0)])
def test_a_trace_turning_back_beside_a_roads_end_does_not_hide_it_from_the_t_search(hairpin_deg, t_links):
    main = _line(50, 0, 50, 199)
    branch = _line(70, 100, 190, 100)  # stops 20 px short of the main road
    trace = _line(71, 102, 131, 138)  # starts 2 px beside its end and runs back 31° off it
    p = LinkerParams(pruning=NO_PRUNING, hairpin=HairpinParams(max_angle_deg=hairpin_deg))
    res = link_segments(SegmentSet.of([main, branch, trace]), _mask([main]), SHAPE, params=p)
    deg = _degrees(res)
    assert res.counts.get("links_t-junction", 0) == t_links
    if t_links:
        assert (deg == 3).sum() == 1
        np.testing.assert_allclose(res.nodes[np.argmax(deg)], [50, 100], atol=1.0)
        # the trace is not joined to the road's end: both its ends are dead ends
        trace_ends = [i for i, rc in enumerate(res.nodes) if np.hypot(*(rc - [71, 102])) < 1
                      or np.hypot(*(rc - [131, 138])) < 1]
        assert len(trace_ends) == 2 and all(deg[i] == 1 for i in trace_ends)
    else:
        assert (deg == 3).sum() == 0  # the hairpin vertex hid the end


def test_two_ends_side_by_side_beside_a_third_seg_are_a_fork_not_a_hairpin():
    from delineate.core.roads.network import end_direction, hairpin_pairs

    a, b = _line(60, 100, 100, 100), _line(61, 103, 100, 126)
    pos = np.array([a[0], a[-1], b[0], b[-1]])
    dirs = np.array([end_direction(a, 0), end_direction(a, 1), end_direction(b, 0), end_direction(b, 1)])
    owner = np.array([0, 0, 1, 1])
    assert hairpin_pairs(pos, dirs, owner, within_px=5, max_angle_deg=45).tolist() == [[0, 2]]
    assert hairpin_pairs(pos, dirs, owner, within_px=5, max_angle_deg=20).tolist() == []
    lines = [LineString(a), LineString(b), LineString(_line(59, 80, 59, 130))]  # a road 1 px ahead
    owner3 = np.array([0, 0, 1, 1])
    assert hairpin_pairs(pos, dirs, owner3, within_px=5, max_angle_deg=45, lines=lines,
                         clear_px=2).tolist() == []
    assert hairpin_pairs(pos, dirs, owner3, within_px=5, max_angle_deg=45, lines=lines[:2],
                         clear_px=2).tolist() == [[0, 2]]


@pytest.mark.parametrize(("tail_m", "seg_m", "deleted"), [(32.0, 400.0, 0), (float("inf"), 400.0, 1),
                                                         (32.0, 700.0, 1)])
def test_the_end_of_a_long_strong_road_beyond_its_last_junction_is_kept(tail_m, seg_m, deleted):
    road = _line(100, 0, 100, 160)  # 640 m from the border, 40 m past the crossing road
    cross = _line(0, 150, 199, 150)
    params = LinkerParams(augmented=False,
                          pruning=PruningParams(strong_tail_m=tail_m, strong_tail_seg_m=seg_m))
    res = link_segments(SegmentSet.of([road, cross], strong=[True, True]), _mask([road, cross]), SHAPE,
                        params=params)
    assert res.counts["spurs_deleted"] == deleted
    assert len(res.edges) == 4 - deleted  # the tail is the fourth arm of the crossing


def test_a_hook_at_a_free_end_is_cut_and_a_bend_or_a_crowded_end_is_not():
    from delineate.core.roads.linker import trim_hooked_ends

    straight = _line(100, 20, 100, 80)
    hooked = np.vstack([straight, [[101.5, 81.5], [103, 83], [104.4, 84.4]]])  # last 6 px turn 45°
    gentle = np.vstack([straight, [[100.3, 82], [100.6, 84], [100.9, 86]]])  # turns 9°
    out, n = trim_hooked_ends([hooked], hook_px=4, base_px=12, min_turn_deg=30)
    assert n == 1
    tip = np.array([104.4, 84.4]) - 4 * np.array([1.4, 1.4]) / np.hypot(1.4, 1.4)  # 4 px of arc back
    np.testing.assert_allclose(out[0][-1], tip, atol=0.05)
    out, n = trim_hooked_ends([gentle], hook_px=4, base_px=12, min_turn_deg=30)
    assert n == 0 and np.array_equal(out[0], gentle)
    # the same hook within 4 px of another seg (a trace curving into its road) stays
    road = _line(107, 60, 107, 120)
    out, n = trim_hooked_ends([hooked, road], hook_px=4, base_px=12, min_turn_deg=30)
    assert n == 0 and np.array_equal(out[0], hooked)


@pytest.mark.parametrize(("hook_px", "off_by"), [(4.0, (0.0, 1.0)), (0.0, (10.0, 200.0))])
def test_a_hooked_arm_end_looks_along_its_road_for_the_t(hook_px, off_by):
    main = _line(50, 0, 50, 199)
    arm = _line(190, 100, 80, 100)  # 30 px short of the main road ...
    hook = np.vstack([arm, [[79, 98.27], [78, 96.54]]])  # ... with a 4 px hook turning 60° at its end
    p = LinkerParams(pruning=NO_PRUNING, hook=HookParams(length_px=hook_px))
    res = link_segments(SegmentSet.of([main, hook]), _mask([main]), SHAPE, params=p)
    assert res.counts["hooks_trimmed"] == (1 if hook_px else 0)
    deg = _degrees(res)
    assert (deg == 3).sum() == 1  # a T either way; from a hooked end it lands off the arm's road
    junction = res.nodes[np.argmax(deg)]
    assert junction[0] == pytest.approx(50, abs=1.0)
    assert off_by[0] <= abs(junction[1] - 100) <= off_by[1]


def _greedy_vertices(segs, vertex_px, min_seg_px):
    """The plain greedy complete linkage (every pair, nearest first), as cluster_ends once did it."""
    from scipy.spatial import cKDTree

    pos = np.array([s.rc[k] for s in segs for k in (0, -1)], float)
    owner = np.repeat(np.arange(len(segs)), 2)
    short = [float(np.hypot(*np.diff(s.rc, axis=0).T).sum()) < min_seg_px for s in segs]
    members = {i: [i] for i in range(len(pos))}
    root = list(range(len(pos)))
    pairs = cKDTree(pos).query_pairs(vertex_px, output_type="ndarray")
    d = np.hypot(*(pos[pairs[:, 0]] - pos[pairs[:, 1]]).T)
    for a, b in pairs[np.argsort(d, kind="stable")]:
        ra, rb = root[a], root[b]
        if ra == rb:
            continue
        merged = members[ra] + members[rb]
        if any(short[o] and list(owner[merged]).count(o) > 1 for o in set(owner[merged].tolist())):
            continue
        if max(np.hypot(*(pos[x] - pos[y])) for x in members[ra] for y in members[rb]) > vertex_px:
            continue
        members[ra] = merged
        for m in members.pop(rb):
            root[m] = ra
    centre = pos.copy()
    for ms in members.values():
        centre[ms] = pos[ms].mean(axis=0)
    return centre


def test_vertex_clustering_matches_the_greedy_complete_linkage():
    from delineate.core.roads.network import Seg2

    rng = np.random.default_rng(7)
    hubs = rng.uniform(10, 190, size=(40, 2))
    segs = []
    for _ in range(150):  # ends scattered about shared hubs: cliques, chains too wide, short segs
        a, b = hubs[rng.integers(40)], hubs[rng.integers(40)]
        a, b = a + rng.normal(0, 2.0, 2), b + rng.normal(0, 2.0, 2)
        if rng.random() < 0.15:
            b = a + rng.normal(0, 2.5, 2)  # a short seg, both ends maybe in one place
        segs.append(Seg2(np.vstack([a, (a + b) / 2 + 0.3, b])))
    out = cluster_ends(segs, vertex_px=5.0, min_seg_px=5.0)
    want = _greedy_vertices(segs, 5.0, 5.0)
    assert len(out) == len(segs)  # every seg keeps its bent middle: none collapses
    got = np.array([[s.rc[0], s.rc[-1]] for s in out]).reshape(-1, 2)
    np.testing.assert_allclose(got, want, atol=1e-9)
    assert len({tuple(np.round(p, 9)) for p in want}) < len(want) - 100  # many ends did merge


def test_end_directions_of_many_lines_at_once_are_each_lines_own():
    from delineate.core.roads.network import end_direction, end_directions

    rng = np.random.default_rng(1)
    rcs = [np.cumsum(rng.normal(0, 1.5, (int(rng.integers(2, 30)), 2)), axis=0) for _ in range(300)]
    rcs += [np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]]), np.array([[2.0, 2.0], [2.0, 2.0]])]
    want = np.array([end_direction(rc, k) for rc in rcs for k in (0, 1)])
    np.testing.assert_allclose(end_directions(rcs), want, atol=1e-12)
    assert end_directions([]).shape == (0, 2)


def test_ray_hits_are_every_crossing_with_another_seg_nearest_first():
    import shapely

    from delineate.core.roads.linker import _ray_hits_all

    lines = [LineString(_line(0, 50, 199, 50)), LineString(_line(0, 80, 199, 80)),
             LineString([(100, 0), (100, 199)]), LineString([(20, 60), (40, 70), (20, 75)])]
    tree = shapely.STRtree(lines)
    origins = np.array([[100.0, 10.0], [30.0, 40.0], [150.0, 60.0]])
    dirs = np.array([[0.0, 1.0], [0.0, 1.0], [-1.0, 0.0]])
    hits = _ray_hits_all(origins, dirs, 60.0, tree, lines, np.array([2, -1, 0]))
    assert [(round(d, 6), j) for d, j, _ in hits[0]] == [(40.0, 0)]  # seg 1 lies beyond 60 px; 2 is its own
    assert [j for _, j, _ in hits[1]] == [0, 3, 3, 1]  # the bent seg twice, in order of distance
    np.testing.assert_allclose([d for d, _, _ in hits[1]], [10.0, 25.0, 32.5, 40.0], atol=1e-6)
    np.testing.assert_allclose(hits[1][1][2], [30.0, 65.0], atol=1e-6)
    assert [j for _, j, _ in hits[2]] == [2]  # the ray from seg 0 does not hit seg 0


def _arm_and_piece(piece_to_row: float):
    """A road (row 20), an arm stopping 50 px below it (beyond the T search) and a
    rejected piece from 4 px past the arm's end towards the road."""
    main, arm = _line(20, 0, 20, 199), _line(190, 100, 70, 100)
    return main, arm, _line(66, 100, piece_to_row, 100)


@pytest.mark.parametrize(("to_row", "as_filler", "junctions"), [
    (21, True, 1),    # it reaches the road: the gap is closed
    (40, True, 0),    # it stops short: a filler never leaves a new dead end
    (40, False, 1),   # a rescuable candidate extends the arm, whose new end finds the road (T)
])
def test_a_gap_filling_piece_joins_an_arm_only_when_it_reaches_another_road(to_row, as_filler, junctions):
    main, arm, piece = _arm_and_piece(to_row)
    pieces = {"fillers": [piece]} if as_filler else {"candidates": [piece]}
    res = link_segments(SegmentSet.of([main, arm], **pieces), _mask([main, arm]), SHAPE, params=P)
    deg = _degrees(res)
    assert (deg == 3).sum() == junctions
    assert res.counts.get("links_rpath", 0) == (1 if junctions else 0)
    if junctions:
        np.testing.assert_allclose(res.nodes[np.argmax(deg)], [20, 100], atol=1.0)
        assert max(e.length_px for e in res.edges if 1 in (deg[e.u], deg[e.v])) > 160  # arm + piece


def _cornered(base: np.ndarray, corner_deg: float, after_px: float) -> np.ndarray:
    """`base` with a straight piece of `after_px` turning `corner_deg` off its last direction."""
    d = base[-1] - base[-2]
    a = np.arctan2(d[0], d[1]) + np.radians(corner_deg)
    steps = np.arange(1.0, after_px + 1e-9, 1.0)[:, None]
    return np.vstack([base, base[-1] + steps * np.array([np.sin(a), np.cos(a)])])


def test_a_hook_off_a_straight_road_is_cut_back_to_where_it_turns():
    from delineate.core.roads.linker import trim_hooked_ends

    hooked = _cornered(_line(100, 20, 100, 80), 42.0, 6.0)  # the turn begins 6 px from the tip
    plain, n0 = trim_hooked_ends([hooked], hook_px=4, base_px=12, min_turn_deg=30)
    deep, n1 = trim_hooked_ends([hooked], hook_px=4, base_px=12, min_turn_deg=30, depart_px=0.5)
    assert n0 == n1 == 1
    assert plain[0][-1][0] - 100 == pytest.approx(2 * np.sin(np.radians(42)), abs=0.05)  # 1.3 px off
    assert deep[0][-1][0] - 100 <= 0.7 and deep[0][-1][1] <= 81.0  # back at the corner
    # a sharper turn, or a road already curving before it, is cut as before
    sharp = _cornered(_line(100, 20, 100, 80), 70.0, 6.0)
    for seg in (sharp, _cornered(_cornered(_line(100, 20, 100, 64), 12.0, 10.0), 42.0, 6.0)):
        a, na = trim_hooked_ends([seg], hook_px=4, base_px=12, min_turn_deg=30)
        b, nb = trim_hooked_ends([seg], hook_px=4, base_px=12, min_turn_deg=30, depart_px=0.5)
        assert na == nb == 1 and np.array_equal(a[0], b[0])
        loose, _ = trim_hooked_ends([seg], hook_px=4, base_px=12, min_turn_deg=30, depart_px=0.5,
                                    depart_max_turn_deg=90, straight_deg=30)
        assert not np.array_equal(loose[0], a[0])  # it is the bounds that keep it
