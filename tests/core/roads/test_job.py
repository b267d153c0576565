"""The road job end to end on synthetic scenes (issue 4's tests): the SNL grid pattern, erasures, T-junctions,
operating points."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely
from scipy.spatial import cKDTree

from delineate.core.evaluation import evaluate
from delineate.core.graph import RoadGraph
from delineate.core.roads.job import extract_roads, min_image_side_m, operating_point
from delineate.core.synth import generate_scene
from delineate.core.vector import read_lines, read_polygons, reproject

TOL_M = 8.0  # 2 LD pixels at 4 m


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    root = tmp_path_factory.mktemp("job-scenes")
    out = {}
    for name, kw in {"grid": {"kind": "grid"}, "erased": {"kind": "grid", "erase": 0.3},
                     "rural": {"kind": "rural"}}.items():
        out[name] = root / name
        generate_scene(out[name], seed=1, size=1024, resolution=2.0, **kw)
    return out


def _reference(scene, crs):
    ref = read_lines(scene / "reference.geojson")
    return reproject(ref.geometries, ref.crs, crs)


def _crossings(scene, extent, inset_m):
    """Reference vertices of degree 3 and 4 at least `inset_m` inside the image (shorter arms are unseen)."""
    ref = RoadGraph.read_geojson(scene / "reference.geojson")
    x0, y0, x1, y1 = extent
    out = {3: [], 4: []}
    for n in ref.graph.nodes:
        deg = ref.graph.degree(n)
        x, y = ref.xy(n)[:2]
        if deg in out and x0 + inset_m < x < x1 - inset_m and y0 + inset_m < y < y1 - inset_m:
            out[deg].append((x, y))
    return {k: np.array(v).reshape(-1, 2) for k, v in out.items()}, ref.crs


def _vertices(graph):
    nodes = list(graph.graph.nodes)
    xy = np.array([graph.xy(n)[:2] for n in nodes])
    deg = np.array([graph.graph.degree(n) for n in nodes])
    return xy, deg


def _wrong_links(result, reference, tol_m):
    """Link decisions whose middle lies farther than `tol_m` from every reference road."""
    ref = shapely.union_all(reference)
    wrong = 0
    for _, rc in result.linked.links:
        mid = rc[len(rc) // 2]
        x, y = result.ld.grid.xy(np.array([mid[0]]), np.array([mid[1]]))
        wrong += ref.distance(shapely.Point(float(x[0]), float(y[0]))) > tol_m
    return wrong, len(result.linked.links)


def _extent(scene):
    meta = json.loads((scene / "scene.json").read_text())
    return meta["extent"]


def test_complete_grid_recovered_exactly(scenes):
    """Every crossing a degree-4 vertex within 2 LD px, no false link (Appendix 2, Fig. 2).

    Crossings whose arm to the image border is shorter than the semantic filter's shortest seg
    (10 LD px, 40 m) are left out: that arm cannot be seen, the crossing is a T in the image."""
    r = extract_roads(scenes["grid"] / "image.tif", params=operating_point("balanced"))
    crossings, crs = _crossings(scenes["grid"], _extent(scenes["grid"]), inset_m=40.0)
    assert crs == r.graph.crs and len(crossings[4]) >= 40
    xy, deg = _vertices(r.graph)
    d, i = cKDTree(xy).query(crossings[4])
    assert (d <= TOL_M).all(), d.max()
    assert (deg[i] == 4).all(), np.bincount(deg[i])
    reference = _reference(scenes["grid"], r.graph.crs)
    rep = evaluate(r.graph.lines(), reference, tolerance_m=TOL_M)
    assert rep.completeness >= 0.99 and rep.correctness >= 0.99
    assert _wrong_links(r, reference, TOL_M)[0] == 0


def test_erased_grid_basic_makes_no_wrong_link_augmented_makes_more_right_ones(scenes):
    """Appendix 2, Fig. 4: the basic linker is conservative; the augmented one closes more gaps."""
    scene = scenes["erased"]
    basic = extract_roads(scene / "image.tif", params=operating_point("balanced", augmented=False))
    augmented = extract_roads(scene / "image.tif", params=operating_point("balanced", augmented=True))
    reference = _reference(scene, basic.graph.crs)
    wrong_b, n_b = _wrong_links(basic, reference, TOL_M)
    wrong_a, n_a = _wrong_links(augmented, reference, TOL_M)
    assert wrong_b == 0, (wrong_b, n_b)
    assert n_a - wrong_a > n_b - wrong_b, (n_a, wrong_a, n_b, wrong_b)
    rep_b = evaluate(basic.graph.lines(), reference, tolerance_m=TOL_M, with_apls=False)
    rep_a = evaluate(augmented.graph.lines(), reference, tolerance_m=TOL_M, with_apls=False)
    assert rep_a.completeness > rep_b.completeness


def test_t_junctions_become_degree_three_vertices(scenes):
    """The grid's border Ts and the rural scene's Ts: a degree-3 vertex within 2 px where the T is seen."""
    r = extract_roads(scenes["rural"] / "image.tif", params=operating_point("balanced"))
    ts, _ = _crossings(scenes["rural"], _extent(scenes["rural"]), inset_m=3 * TOL_M)
    xy, deg = _vertices(r.graph)
    tree = cKDTree(xy[deg >= 3])
    reference = shapely.union_all(_reference(scenes["rural"], r.graph.crs))
    graph_lines = shapely.union_all(r.graph.lines())
    # a T whose three arms were all found (each arm covered near the junction) must be a vertex
    seen = [p for p in ts[3]
            if graph_lines.buffer(TOL_M).contains(reference.intersection(shapely.Point(p).buffer(5 * TOL_M)))]
    assert len(seen) >= 3
    d, _ = tree.query(np.array(seen))
    assert (d <= TOL_M).mean() >= 0.9, d


def test_conservative_more_correct_than_complete(scenes):
    scene = scenes["rural"]
    reps = {}
    for op in ("conservative", "complete"):
        r = extract_roads(scene / "image.tif", params=operating_point(op))
        de = read_polygons(scene / "dont_evaluate.geojson")
        reps[op] = evaluate(r.graph.lines(), _reference(scene, r.graph.crs), tolerance_m=TOL_M,
                            dont_evaluate=reproject(de.geometries, de.crs, r.graph.crs), with_apls=False)
    assert reps["conservative"].correctness > reps["complete"].correctness
    assert reps["complete"].completeness > reps["conservative"].completeness


def test_ld_hands_on_only_the_gap_fillers_the_linker_can_reach(scenes):
    from dataclasses import replace

    from delineate.core.roads.semantic_filter import fills_gaps

    image = scenes["rural"] / "image.tif"
    p = operating_point("balanced")
    wide = replace(p, linker=replace(p.linker, continuation=replace(p.linker.continuation, search_px=14.0)))
    handed = {}
    for name, params in (("balanced", p), ("wide", wide)):
        r = extract_roads(image, params=params)
        assert r.ld.params.filler_touch_m == params.linker.touch.distance_m
        assert r.ld.params.filler_end_px == params.linker.continuation.search_px
        fillers = [s.rc for s in r.ld.rejected if fills_gaps(s.reasons)]
        ends = cKDTree(np.array([s.rc[k] for s in r.ld.segments for k in (0, -1)]))
        near = [min(ends.query(rc[0])[0], ends.query(rc[-1])[0]) for rc in fillers]
        assert fillers and max(near) <= params.linker.continuation.search_px + 1e-9
        handed[name] = len(fillers)
    assert handed["balanced"] < handed["wide"]


def test_a_finer_second_run_adds_the_arms_the_first_missed(scenes):
    """Multi-resolution: LD at 2 m (conservative) under the 4 m run adds narrow roads that branch off."""
    scene = scenes["rural"]
    dont = read_polygons(scene / "dont_evaluate.geojson")

    def scores(second):
        result = extract_roads(scene / "image.tif", params=operating_point(
            "balanced", resolution_m=4.0, second_resolution_m=second))
        crs = result.graph.crs
        regions = reproject(list(dont.geometries), dont.crs, crs) if len(dont.geometries) else None
        rep = evaluate(result.graph.lines(), _reference(scene, crs), tolerance_m=TOL_M, dont_evaluate=regions)
        return rep.completeness, rep.correctness, result.linked.counts["input_segs"]

    alone, both = scores(None), scores(2.0)
    assert both[2] > alone[2]  # segs were added
    assert both[0] > alone[0] + 0.01 and both[1] > alone[1] - 0.005


def _scored_seg(**over):
    from dataclasses import replace

    from shapely import LineString

    from delineate.core.roads.pipeline import RoadSeg
    from delineate.core.roads.semantic_filter import SegScores

    base = SegScores(length_px=26.0, direction_consistency=1.0, arc_rms_px=0.2, width_m=6.0, asymmetry=0.1,
                     contrast=0.3, contrast_consistency=0.8, uniformity=0.2, roughness=0.08, sidedness=0.9,
                     repetition=0.0, polarity=-1, snr=3.2, water_side=0.5, water_other_side=0.5,
                     water_centre=0.3)
    rc = np.column_stack([np.zeros(27), np.arange(27.0)])
    return RoadSeg(LineString(rc[:, ::-1]), rc, replace(base, **over))


@pytest.mark.parametrize(("over", "strong"), [
    ({}, True),  # a driveway at SNR 3.2 (rural seed 6) is strong evidence of its own
    ({"snr": 2.9}, False), ({"contrast_consistency": 0.65}, False), ({"length_px": 14.0}, False),
    ({"roughness": 0.11, "width_m": 8.0}, False),
    # a narrow dark track may be as rough as the filter lets narrow segs be (0.10 × 1.6)
    ({"roughness": 0.15}, True), ({"roughness": 0.17}, False), ({"roughness": 0.11, "polarity": 1}, False),
    # a strip 16 m wide or more (a river bank, a field margin) is no road's strong evidence
    ({"width_m": 14.0}, True), ({"width_m": 16.0}, False)])
def test_which_segs_are_strong_enough_to_spare_a_spur(over, strong):
    from delineate.core.roads.job import operating_point
    from delineate.core.roads.segments import StrongSegParams, is_strong
    from delineate.core.roads.semantic_filter import SemanticFilterParams

    assert is_strong(_scored_seg(**over), StrongSegParams(), SemanticFilterParams(), 4.0) is strong
    p = operating_point("balanced")
    assert is_strong(_scored_seg(**over), p.strong, p.ld.sf, p.ld.resolution_m) is strong


def test_gap_filling_reasons_per_operating_point_and_checked():
    from dataclasses import asdict

    from delineate.core.errors import InvalidParameterError
    from delineate.core.roads.job import RoadParams
    from delineate.core.roads.semantic_filter import GAP_FILLING

    assert set(operating_point("balanced").gap_filling) == GAP_FILLING
    assert set(operating_point("conservative").gap_filling) == GAP_FILLING
    assert operating_point("complete").gap_filling == ("too wide",)  # suburban one-sided clutter
    with pytest.raises(InvalidParameterError, match="gap_filling"):
        RoadParams(gap_filling=("water",))
    params = json.loads(json.dumps(asdict(operating_point("complete"))))  # as the GeoJSON carries it
    assert params["gap_filling"] == ["too wide"]


@pytest.mark.parametrize(("resolution_m", "second_m", "detector", "side_m"), [
    (4.0, None, "classic", 76.0),  # 2 × ceil(4 × 2.2 px) + 1 = 19 LD px
    (2.0, None, "classic", 38.0),
    (2.0, 8.0, "classic", 152.0),  # the coarse pass needs its 19 px too
    (2.0, None, "learned", 16.0),  # the shipped model's multiple, 16 px at 1 m
    (1.0, None, "learned", 16.0),
    (8.0, None, "learned", 24.0),  # a centre line's 3 LD px
])
def test_the_shortest_side_line_detection_needs(resolution_m, second_m, detector, side_m):
    from dataclasses import replace

    p = replace(operating_point(resolution_m=resolution_m, second_resolution_m=second_m), detector=detector)
    assert min_image_side_m(p) == pytest.approx(side_m)
