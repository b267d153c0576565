from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely import LineString, MultiLineString, Polygon

from delineate.core.errors import InvalidParameterError
from delineate.core.evaluation.buffer import (
    buffer_match,
    buffer_metrics,
    stadium_intervals,
    tp_fp_fn_pieces,
)
from delineate.core.evaluation.lines import as_lines, remove_regions
from delineate.core.linework import split_line

H = LineString([(0, 0), (100, 0)])


def test_identical_networks_score_one():
    lines = [H, LineString([(50, -50), (50, 50)]), LineString([(0, 0), (0, 80), (30, 120)])]
    m = buffer_metrics(lines, lines)
    assert m.completeness == m.correctness == m.quality == 1.0
    assert m.fp_m == m.fn_m == 0.0


@pytest.mark.parametrize(("shift", "expected"), [(8.5, 0.0), (7.5, 1.0), (8.0, 1.0)])
def test_parallel_shift_against_tolerance(shift, expected):
    m = buffer_metrics([shapely.affinity.translate(H, 0, shift)], [H], tolerance_m=8.0)
    assert m.completeness == pytest.approx(expected, abs=1e-12)
    assert m.correctness == pytest.approx(expected, abs=1e-12)
    assert m.quality == pytest.approx(expected, abs=1e-12)


def test_half_of_the_reference_covered_exactly():
    # two parallel 100 m roads 100 m apart; the extraction found one of them
    far = shapely.affinity.translate(H, 0, 100)
    m = buffer_metrics([H], [H, far])
    assert m.completeness == pytest.approx(0.5, abs=1e-6)
    assert m.correctness == 1.0
    assert m.quality == pytest.approx(100 / (100 + 100), abs=1e-6)  # tp_d / (|D| + fn)


def test_round_caps_count_as_in_the_buffer_method():
    # derived covers x in [0, 42]; its buffer's round cap reaches x = 50 along the road
    m = buffer_metrics([LineString([(0, 0), (42, 0)])], [H], tolerance_m=8.0)
    assert m.tp_reference_m == pytest.approx(50.0, abs=1e-9)
    assert m.completeness == pytest.approx(0.5, abs=1e-9)


def test_crossing_and_disc_by_hand():
    # a perpendicular road crossing at x = 50 matches 2 r = 16 m of either side
    m = buffer_metrics([LineString([(50, -50), (50, 50)])], [H], tolerance_m=8.0)
    assert m.tp_reference_m == pytest.approx(16.0, abs=1e-9)
    assert m.tp_derived_m == pytest.approx(16.0, abs=1e-9)
    # a road ending 6 m short of H: H is matched where it is within 8 m of the end point,
    # a chord of half-length sqrt(8² − 6²)
    m = buffer_metrics([LineString([(50, 6), (50, 30)])], [H], tolerance_m=8.0)
    assert m.tp_reference_m == pytest.approx(2 * math.sqrt(28.0), abs=1e-9)
    assert m.tp_derived_m == pytest.approx(2.0, abs=1e-9)  # derived y in [6, 8]


def test_stadium_intervals_agree_with_fine_shapely_buffers():
    rng = np.random.default_rng(3)
    a, b, c, d = (rng.uniform(0, 30, (500, 2)) for _ in range(4))
    d[:50] = c[:50]  # point-like segments
    b[50:100] = a[50:100] + (d[50:100] - c[50:100])  # parallel ones
    lo, hi = stadium_intervals(a, b, c, d, 5.0)
    mine = np.maximum(hi - lo, 0) * np.hypot(*(b - a).T)
    other = np.where((c == d).all(axis=1), shapely.points(c), shapely.linestrings(np.stack([c, d], 1)))
    ref = shapely.length(shapely.intersection(shapely.linestrings(np.stack([a, b], 1)),
                                              shapely.buffer(other, 5.0, quad_segs=128)))
    np.testing.assert_allclose(mine, ref, atol=5e-3)


def test_undefined_ratios_are_none_with_a_note():
    m = buffer_metrics([], [H])
    assert m.completeness == 0.0 and m.correctness is None and m.quality == 0.0
    assert any("correctness is undefined" in n for n in m.notes())
    m = buffer_metrics([H], [])
    assert m.completeness is None and m.correctness == 0.0
    m = buffer_metrics([], [])
    assert m.completeness is m.correctness is m.quality is None
    assert len(m.notes()) == 3


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), float("inf"), "x"])
def test_bad_tolerance_is_refused(bad):
    with pytest.raises(InvalidParameterError):
        buffer_metrics([H], [H], tolerance_m=bad)


def test_pieces_partition_both_networks():
    ref = [H, LineString([(0, 50), (100, 50)])]
    der = [LineString([(0, 3), (60, 3), (60, 40)]), LineString([(200, 0), (250, 0)])]
    match = buffer_match(der, ref, tolerance_m=8.0)
    pieces = match.pieces()
    m = match.metrics
    assert sum(g.length for g in pieces.tp) == pytest.approx(m.tp_derived_m, abs=1e-6)
    assert sum(g.length for g in pieces.fp) == pytest.approx(m.fp_m, abs=1e-6)
    assert sum(g.length for g in pieces.fn) == pytest.approx(m.fn_m, abs=1e-6)
    assert sum(g.length for g in pieces.tp_reference) == pytest.approx(m.tp_reference_m, abs=1e-6)
    # every TP point is within the tolerance of the reference, every FP point outside it
    ref_union = shapely.union_all(ref)
    for g in pieces.tp:
        assert ref_union.distance(g.interpolate(0.5, normalized=True)) <= 8
    for g in pieces.fp:
        assert ref_union.distance(g.interpolate(0.5, normalized=True)) > 8
    feats = tp_fp_fn_pieces(der, ref)
    assert {f.properties["class"] for f in feats} == {"tp", "fp", "fn"}
    assert all(f.properties["length_m"] > 0 for f in feats)
    with_ref = tp_fp_fn_pieces(der, ref, include_reference_tp=True)
    assert len(with_ref) == len(feats) + len(pieces.tp_reference)


def test_dont_evaluate_region_removes_length_from_both_sides():
    ref = [H]
    der = [shapely.affinity.translate(H, 0, 20)]  # all FP and FN
    region = Polygon([(-1, -5), (50, -5), (50, 30), (-1, 30)])
    feats = tp_fp_fn_pieces(der, ref, dont_evaluate=region)
    fn = sum(f.properties["length_m"] for f in feats if f.properties["class"] == "fn")
    fp = sum(f.properties["length_m"] for f in feats if f.properties["class"] == "fp")
    assert fn == pytest.approx(50.0) and fp == pytest.approx(50.0)
    kept = remove_regions(as_lines(ref), np.array([region]))
    assert len(kept) == 1 and kept[0].length == pytest.approx(50.0)


def test_input_types_and_inputs_not_modified():
    ring = shapely.LinearRing([(0, 0), (10, 0), (10, 10)])
    multi = MultiLineString([[(0, 0, 5), (100, 0, 5)]])  # z is ignored
    coll = shapely.GeometryCollection([H, shapely.Point(1, 1)])
    lines = [multi, coll, ring, None]
    before = [g.wkt if g is not None else None for g in lines]
    m = buffer_metrics(lines, [H, ring])
    assert m.completeness == 1.0 and m.correctness == 1.0
    assert [g.wkt if g is not None else None for g in lines] == before
    assert len(as_lines(lines)) == 3


def test_tens_of_thousands_of_lines_are_fast():
    # a 71 × 71 grid of 100 m blocks: ~10,000 lines, 1,000 km, against a shifted copy
    xs = np.arange(71) * 100.0
    lines = [LineString([(x, y0), (x, y0 + 100)]) for x in xs for y0 in xs[:-1]]
    lines += [LineString([(x0, y), (x0 + 100, y)]) for y in xs for x0 in xs[:-1]]
    moved = [shapely.affinity.translate(g, 3, 3) for g in lines]
    m = buffer_metrics(moved, lines)
    assert m.completeness == pytest.approx(1.0, abs=1e-3)


# -- properties ---------------------------------------------------------------------------

coord = st.floats(0, 200, allow_nan=False, allow_infinity=False)
polyline = st.lists(st.tuples(coord, coord), min_size=2, max_size=5).filter(
    lambda pts: LineString(pts).length > 1)
network = st.lists(polyline, min_size=1, max_size=4).map(lambda ls: [LineString(p) for p in ls])


def _split(line: LineString, fracs: list[float]) -> list[LineString]:
    return split_line(line, [f * line.length for f in fracs])


@settings(max_examples=40, deadline=None)
@given(network, network, st.lists(st.floats(0.05, 0.95), min_size=1, max_size=3))
def test_splitting_lines_into_pieces_changes_nothing(der, ref, fracs):
    whole = buffer_metrics(der, ref)
    split = buffer_metrics([p for g in der for p in _split(g, fracs)],
                           [p for g in ref for p in _split(g, fracs)])
    for name in ("tp_reference_m", "tp_derived_m", "reference_m", "derived_m"):
        assert getattr(split, name) == pytest.approx(getattr(whole, name), abs=1e-6)


@settings(max_examples=40, deadline=None)
@given(network, network, st.floats(1.0, 20.0))
def test_completeness_and_correctness_are_mirror_images(a, b, tol):
    ab, ba = buffer_metrics(a, b, tolerance_m=tol), buffer_metrics(b, a, tolerance_m=tol)
    assert ab.completeness == pytest.approx(ba.correctness, abs=1e-12)
    assert ab.correctness == pytest.approx(ba.completeness, abs=1e-12)
    assert ab.quality is not None and 0.0 <= ab.quality <= 1.0


@settings(max_examples=30, deadline=None)
@given(network, network)
def test_matched_length_agrees_with_a_fine_polygon_buffer(der, ref):
    m = buffer_metrics(der, ref, tolerance_m=6.0)
    cover = shapely.union_all(der).buffer(6.0, quad_segs=64)
    coords = [np.asarray(g.coords) for g in ref]  # segment by segment: a line may double back
    segments = [LineString(c[k:k + 2]) for c in coords for k in range(len(c) - 1)]
    expected = sum(shapely.intersection(s, cover).length for s in segments if s.length > 0)
    assert m.tp_reference_m == pytest.approx(expected, abs=0.02 * len(ref) + 1e-6)


def test_a_line_that_doubles_back_counts_every_pass():
    # Douglas–Peucker alone would drop the turning points of 0 → 1 → 0 → 1 (found by Hypothesis)
    m = buffer_metrics([LineString([(0, 0), (0, 2)])], [LineString([(0, 0), (0, 1), (0, 0), (0, 1)])],
                       tolerance_m=6.0)
    assert m.reference_m == pytest.approx(3.0) and m.tp_reference_m == pytest.approx(3.0)
