from __future__ import annotations

import numpy as np
import pytest
import shapely
from affine import Affine
from scenes import UTM, write_drawn

from delineate.core.errors import CRSError, EmptyInputError, InvalidInputError, InvalidParameterError
from delineate.core.raster import Grid, write_raster
from delineate.core.roads.pipeline import LDParams, delineate_segments
from delineate.core.roads.semantic_filter import Rejection


def _union(result):
    return shapely.union_all([s.geometry for s in result.segments])


def _coverage(a, b, tol):
    return a.intersection(b.buffer(tol)).length / a.length


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    return write_drawn(tmp_path_factory.mktemp("ld") / "drawn.tif")


def test_segments_follow_the_drawn_roads(drawn):
    path, roads = drawn
    result = delineate_segments(path)
    ref = shapely.union_all(roads)
    der = _union(result)
    assert _coverage(ref, der, 8.0) >= 0.85  # completeness at 2 LD pixels
    assert _coverage(der, ref, 8.0) >= 0.95  # correctness
    c = result.counts
    assert c["pixels"] == 600 * 600
    assert c["pixels"] > c["mask_points"] > c["rpath_points"] > c["road_seg_points"] > 0
    assert set(result.timings) >= {"read", "mask", "mst", "paths", "sf", "wall"}


def test_tiled_run_matches_untiled_without_seams_or_duplicates(drawn):
    path, _ = drawn
    whole = delineate_segments(path, params=LDParams(tile_px=1024))
    tiled = delineate_segments(path, params=LDParams(tile_px=128))
    assert tiled.counts["tiles"] == 25 and whole.counts["tiles"] == 1
    a, b = _union(whole), _union(tiled)
    assert _coverage(a, b, 1.0) >= 0.98 and _coverage(b, a, 1.0) >= 0.98
    total = sum(s.geometry.length for s in tiled.segments)
    assert total <= 1.01 * b.length  # no piece counted twice
    assert abs(total - sum(s.geometry.length for s in whole.segments)) <= 0.02 * total
    # no seams: ends of tiled segments do not gather on the 128 px tile borders
    borders = [420000 + 4 * 128 * k for k in range(1, 5)]
    ends = np.array([s.geometry.coords[i][:2] for s in tiled.segments for i in (0, -1)])
    near = (np.min(np.abs(ends[:, 0:1] - np.array(borders)), axis=1) < 4).sum()
    whole_ends = np.array([s.geometry.coords[i][:2] for s in whole.segments for i in (0, -1)])
    near_whole = (np.min(np.abs(whole_ends[:, 0:1] - np.array(borders)), axis=1) < 4).sum()
    assert near <= near_whole + 2


def test_process_pool_gives_the_same_segments(drawn):
    path, _ = drawn
    serial = delineate_segments(path, params=LDParams(tile_px=256))
    pooled = delineate_segments(path, params=LDParams(tile_px=256), workers=2)
    assert len(serial.segments) == len(pooled.segments)
    assert shapely.equals_exact(_union(serial), _union(pooled), 1e-9)


def test_sixteen_bit_and_float_inputs(tmp_path):
    p16, roads = write_drawn(tmp_path / "u16.tif", dtype="uint16")
    pf, _ = write_drawn(tmp_path / "f32.tif", dtype="float32")
    ref = shapely.union_all(roads)
    for p in (p16, pf):
        assert _coverage(ref, _union(delineate_segments(p)), 8.0) >= 0.85


def test_blank_image_gives_empty_result(tmp_path):
    grid = Grid(UTM, Affine(4, 0, 420000, 0, -4, 4510000), 200, 200)
    path = write_raster(tmp_path / "blank.tif", np.full((200, 200), 90, np.uint8), grid)
    result = delineate_segments(path)
    assert result.segments == () and result.counts["mask_points"] == 0


def test_all_nodata_is_refused(tmp_path):
    grid = Grid(UTM, Affine(4, 0, 420000, 0, -4, 4510000), 200, 200)
    path = write_raster(tmp_path / "nodata.tif", np.zeros((200, 200), np.uint8), grid, nodata=0)
    with pytest.raises(EmptyInputError, match="no valid pixels"):
        delineate_segments(path)


def test_no_crs_refused_unless_assumed(tmp_path):
    from scenes import drawn_roads

    img, _ = drawn_roads(300)
    grid = Grid(None, Affine(4, 0, 0, 0, -4, 0), 300, 300)
    path = write_raster(tmp_path / "nocrs.tif", img, grid)
    with pytest.raises(CRSError):
        delineate_segments(path)
    assert delineate_segments(path, assume_crs="EPSG:32618").segments


def test_five_bands_and_bad_resolution(tmp_path):
    grid = Grid(UTM, Affine(4, 0, 420000, 0, -4, 4510000), 64, 64)
    path = write_raster(tmp_path / "five.tif", np.zeros((5, 64, 64), np.uint8), grid)
    with pytest.raises(InvalidInputError):
        delineate_segments(path)
    for bad in (0.5, 9.0):
        with pytest.raises(InvalidParameterError):
            LDParams(resolution_m=bad)


def test_the_line_detector_refuses_a_grid_finer_than_2_m(drawn):
    path, _ = drawn
    with pytest.raises(InvalidParameterError, match="line detector works at 2–8 m"):
        delineate_segments(path, params=LDParams(resolution_m=1.0))


def test_input_file_not_modified(drawn):
    path, _ = drawn
    before = path.read_bytes()
    delineate_segments(path)
    assert path.read_bytes() == before


def test_tree_rows_of_a_rural_scene_rejected_as_textured_roads_kept(tmp_path):
    """Rural scene 3 (2 m): its hedgerows pass every 4 m test; the texture on the 2 m image tells."""
    from dataclasses import replace

    from delineate.core.roads.job import operating_point
    from delineate.core.roads.pipeline import fine_texture_applies
    from delineate.core.synth import generate_scene
    from delineate.core.vector import read_lines, reproject

    generate_scene(tmp_path / "s", seed=3, kind="rural", size=1024, resolution=2.0)
    image = tmp_path / "s" / "image.tif"
    on = operating_point("balanced", resolution_m=4.0).ld
    off = replace(on, sf=replace(on.sf, texture=replace(on.sf.texture, max=float("inf"))))
    assert fine_texture_applies(image, on)
    assert not fine_texture_applies(image, off)
    assert not fine_texture_applies(image, replace(on, resolution_m=2.0))  # no image twice as fine
    res = delineate_segments(image, params=on, keep_debug=True)
    rows = [s.geometry for s in res.rejected if s.reasons == (Rejection.TEXTURED,)]
    ref = read_lines(tmp_path / "s" / "reference.geojson")
    near = shapely.union_all(reproject(ref.geometries, ref.crs, res.grid.crs)).buffer(8.0)
    total = sum(g.length for g in rows)
    assert total > 300
    assert sum(g.difference(near).length for g in rows) > 0.9 * total  # off the roads
    kept = shapely.union_all([s.geometry for s in delineate_segments(image, params=off).segments])
    # the test is what removed them
    assert kept.intersection(shapely.union_all(rows).buffer(1.0)).length > 0.9 * total
    assert sum(s.geometry.intersection(near).length for s in res.segments) > 0.99 * sum(
        g.intersection(near).length for g in shapely.get_parts(kept))  # and no road


def test_lit_verges_of_a_rural_scene_move_onto_their_roads(tmp_path):
    """Rural scene 3 (2 m): a road through a forest is found as its lit verge, 8 m off; moved, on it."""
    from dataclasses import replace

    from delineate.core.roads.job import operating_point
    from delineate.core.synth import generate_scene
    from delineate.core.vector import read_lines, reproject

    generate_scene(tmp_path / "s", seed=3, kind="rural", size=1024, resolution=2.0)
    image = tmp_path / "s" / "image.tif"
    on = operating_point("balanced", resolution_m=4.0).ld
    result = delineate_segments(image, params=on)
    moved = result.segments
    still = replace(on, sf=replace(on.sf, verge=replace(on.sf.verge, shift=False)))
    kept = delineate_segments(image, params=still).segments
    assert len(moved) == len(kept)
    ref = read_lines(tmp_path / "s" / "reference.geojson")
    road = shapely.union_all(reproject(ref.geometries, ref.crs, result.grid.crs))

    def off_road(g):
        at = np.linspace(0, 1, 11)
        return float(np.median([road.distance(g.interpolate(t, normalized=True)) for t in at]))
    # the segs that moved beside a road were its verges and are now on it; a light line far from
    # every road may move too (beside a forest at 0.025): it is off the roads either way
    pairs = [(a, b) for a, b in zip(moved, kept, strict=True)
             if a.scores.shift_px and off_road(b.geometry) < 50]
    assert pairs and sum(a.geometry.length for a, _ in pairs) > 100
    assert all(off_road(b.geometry) > 6 and off_road(a.geometry) < 3 for a, b in pairs)
    far = [a for a, b in zip(moved, kept, strict=True) if a.scores.shift_px and off_road(b.geometry) >= 50]
    assert all(off_road(a.geometry) >= 40 and a.geometry.length < 50 for a in far)  # stays off the roads
    same = [a.geometry.equals(b.geometry) for a, b in zip(moved, kept, strict=True) if not a.scores.shift_px]
    assert same and all(same)


def test_ld_hands_on_only_the_gap_filling_segs_that_could_close_a_gap():
    from delineate.core.roads.pipeline import _bridging

    road = np.column_stack([np.full(60, 20.0), np.arange(60.0)])  # row 20, cols 0-59
    arm = np.column_stack([np.arange(100.0, 60.0, -1.0), np.full(40, 30.0)])  # ends at row 61
    pieces = [np.column_stack([np.arange(58.0, 21.0, -1.0), np.full(37, 30.0)]),  # arm end -> road
              np.column_stack([np.arange(58.0, 40.0, -1.0), np.full(18, 30.0)]),  # stops short
              np.column_stack([np.arange(140.0, 121.0, -1.0), np.full(19, 30.0)])]  # far from both
    assert _bridging([road, arm], pieces, touch_px=2.0, end_px=10.0) == [True, False, False]
    assert _bridging([], pieces, touch_px=2.0, end_px=10.0) == [False, False, False]
