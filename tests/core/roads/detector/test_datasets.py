"""Finding, splitting and loading labelled tiles (core/roads/detector/datasets.py)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from delineate.core.errors import InvalidInputError, InvalidParameterError, RasterIOError
from delineate.core.roads.detector.datasets import (
    TilePair,
    find_pairs,
    load_tile,
    parse_source_resolutions,
    split_pairs,
    tile_resolution,
)

from .tilekit import deepglobe, images_masks, massachusetts, tile, write_png


def test_images_masks_layout(tmp_path):
    images_masks(tmp_path / "cil", n=4)
    pairs = find_pairs(tmp_path / "cil")
    assert [p.key for p in pairs] == [f"cil/tile_{i}" for i in range(4)]
    assert all(p.mask.parent.name == "masks" and p.resolution_m is None for p in pairs)


def test_deepglobe_layout(tmp_path):
    deepglobe(tmp_path / "dg" / "train", n=3)
    pairs = find_pairs(tmp_path / "dg")
    assert [p.key for p in pairs] == ["train/100", "train/101", "train/102"]
    assert all(p.image.name.endswith("_sat.jpg") and p.mask.name.endswith("_mask.png") for p in pairs)


def test_massachusetts_layout_reads_resolution_from_geotiff(tmp_path):
    massachusetts(tmp_path / "mass", n=3, resolution_m=1.0)
    pairs = find_pairs(tmp_path / "mass")
    assert {p.source for p in pairs} == {"tiff/train"}
    assert len(pairs) == 3 and all(p.resolution_m == pytest.approx(1.0) for p in pairs)
    assert all(p.mask.parent.name == "train_labels" for p in pairs)


def test_a_folder_of_sources(tmp_path):
    images_masks(tmp_path / "a", n=2)
    deepglobe(tmp_path / "b", n=2)
    pairs = find_pairs(tmp_path)
    assert sorted({p.source for p in pairs}) == ["a", "b"] and len(pairs) == 4


def test_empty_folder_and_image_without_mask(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(InvalidInputError, match="no image/mask pairs"):
        find_pairs(tmp_path / "empty")
    images_masks(tmp_path / "x", n=2)
    (tmp_path / "x" / "masks" / "tile_1.png").unlink()
    with pytest.raises(InvalidInputError, match=r"tile_1\.png: no mask"):
        find_pairs(tmp_path / "x")
    with pytest.raises(InvalidInputError, match="not a folder"):
        find_pairs(tmp_path / "missing")


def test_split_is_fixed_and_keeps_massachusetts_neighbours_together():
    names = [f"{x:04d}{y:04d}_15" for x in (2200, 2215, 2230, 2500) for y in (9080, 9095)]
    pairs = [TilePair("massachusetts", n, None, None) for n in names]  # type: ignore[arg-type]
    train, val = split_pairs(pairs, 0.25)
    assert {p.key for p in split_pairs(list(reversed(pairs)), 0.25)[1]} == {p.key for p in val}
    assert val and train
    blocks = {(int(p.name[:4]) // 45, int(p.name[4:8]) // 45) for p in val}
    for p in train:
        assert (int(p.name[:4]) // 45, int(p.name[4:8]) // 45) not in blocks
    assert split_pairs(pairs, 0.0) == (pairs, [])
    with pytest.raises(InvalidParameterError):
        split_pairs(pairs, 1.0)


def test_each_source_gives_validation_tiles():
    pairs = [TilePair(s, f"t{i}", None, None) for s in ("a", "b") for i in range(10)]  # type: ignore[arg-type]
    train, val = split_pairs(pairs, 0.2)
    assert sorted(p.source for p in val) == ["a", "a", "b", "b"] and len(train) == 16


def test_resolutions():
    assert parse_source_resolutions(["cil*=0.45", "massachusetts=1"]) == {"cil*": 0.45,
                                                                          "massachusetts": 1.0}
    for bad in ("cil", "=1", "cil=-1", "cil=x"):
        with pytest.raises(InvalidParameterError):
            parse_source_resolutions([bad])
    p = TilePair("data/cil2017", "t", None, None)  # type: ignore[arg-type]
    assert tile_resolution(p, {"cil*": 0.45}) == 0.45
    assert tile_resolution(p, {"mass*": 1.0}, default_m=0.5) == 0.5
    with pytest.raises(InvalidInputError, match="--source-resolution 'cil2017=METRES'"):
        tile_resolution(p, {})


def test_load_resamples_and_marks_white_nodata_invalid(tmp_path):
    images_masks(tmp_path / "s", n=1, size=64)
    img, mask = tile(0, 64)
    img[:, :32] = 255  # a blank half, as in the Massachusetts tiles
    mask[:, :32] = 0
    write_png(tmp_path / "s" / "images" / "tile_0.png", img)
    write_png(tmp_path / "s" / "masks" / "tile_0.png", mask)
    pair = find_pairs(tmp_path / "s")[0]
    t = load_tile(pair, 1.0, resolutions={"s": 0.5})
    assert t.shape == (32, 32) and t.image.dtype == np.uint8 and t.source_resolution_m == 0.5
    assert not t.valid[:, :15].any() and t.valid[:, 17:].all()
    assert t.road.any() and not (t.road & ~t.valid).any()
    assert img[0, 0, 0] == 255  # the input arrays are untouched


def test_load_errors(tmp_path):
    images_masks(tmp_path / "s", n=2, size=64)
    write_png(tmp_path / "s" / "masks" / "tile_0.png", np.zeros((60, 64), np.uint8))
    (tmp_path / "s" / "images" / "tile_1.png").write_bytes(b"not a png")
    p0, p1 = find_pairs(tmp_path / "s")
    with pytest.raises(InvalidInputError, match="mask is 64×60"):
        load_tile(p0, 1.0, default_resolution_m=1.0)
    with pytest.raises(RasterIOError, match="not a readable image"):
        load_tile(p1, 1.0, default_resolution_m=1.0)


def test_split_is_disjoint_stable_and_independent_of_other_sources():
    pairs = [TilePair(s, f"t{i:02d}", None, None)  # type: ignore[arg-type]
             for s, n in (("data/cil", 40), ("dg", 25), ("one", 1)) for i in range(n)]
    train, val = split_pairs(pairs, 0.12)
    keys_t, keys_v = {p.key for p in train}, {p.key for p in val}
    assert not keys_t & keys_v and keys_t | keys_v == {p.key for p in pairs}
    assert len(train) + len(val) == len(pairs)
    by_source = {s: sum(p.source == s for p in val) for s in ("data/cil", "dg", "one")}
    assert by_source == {"data/cil": 5, "dg": 3, "one": 0}  # round(0.12 n); a lone tile trains
    # the same split in any order, without the other sources, and however the folder is named
    assert {p.key for p in split_pairs(pairs[::-1], 0.12)[1]} == keys_v
    alone = split_pairs([p for p in pairs if p.source == "dg"], 0.12)[1]
    assert {p.key for p in alone} == {p.key for p in val if p.source == "dg"}
    moved = [TilePair("elsewhere/cil", p.name, None, None) for p in pairs if p.source == "data/cil"]  # type: ignore[arg-type]
    assert {p.name for p in split_pairs(moved, 0.12)[1]} == {p.name for p in val if p.source == "data/cil"}
    # a larger share holds out more of the same tiles first
    assert keys_v <= {p.key for p in split_pairs(pairs, 0.3)[1]}


def test_load_resamples_a_geotiff_by_its_own_resolution(tmp_path):
    massachusetts(tmp_path / "fine", n=1, size=64, resolution_m=0.5)
    massachusetts(tmp_path / "coarse", n=1, size=64, resolution_m=2.0)
    fine = load_tile(find_pairs(tmp_path / "fine")[0], 1.0, default_resolution_m=9.0)
    coarse = load_tile(find_pairs(tmp_path / "coarse")[0], 1.0, default_resolution_m=9.0)
    assert fine.shape == (32, 32) and fine.source_resolution_m == pytest.approx(0.5)
    assert coarse.shape == (128, 128) and coarse.source_resolution_m == pytest.approx(2.0)
    _, mask = tile(20, 64)
    # a 5 px road at 0.5 m is about 2.5 px at 1 m, at 2 m about 10 px: the road's ground area is kept
    for t, px_area_m2 in ((fine, 0.25), (coarse, 4.0)):
        assert t.road.sum() == pytest.approx((mask > 0).sum() * px_area_m2, rel=0.25)
        assert t.valid.all() and t.resolution_m == 1.0


def test_load_alpha_and_grey_images(tmp_path):
    img, mask = tile(3, 64)
    rgba = np.dstack([img, np.full((64, 64), 255, np.uint8)])
    rgba[:20, :, 3] = 0  # transparent: no data
    root = tmp_path / "s"
    root.joinpath("images").mkdir(parents=True)
    assert cv2.imwrite(str(root / "images" / "a.png"), rgba[:, :, [2, 1, 0, 3]])
    write_png(root / "masks" / "a.png", mask)
    write_png(root / "images" / "b.png", img[:, :, 1])  # one band
    write_png(root / "masks" / "b.png", (mask > 0).astype(np.uint8))  # a 0/1 mask
    a, b = (load_tile(p, 1.0, default_resolution_m=1.0) for p in find_pairs(root))
    assert not a.valid[:20].any() and a.valid[20:].all() and not a.road[:20].any()
    assert (a.image[20:] == img[20:]).all()
    assert (b.image == img[:, :, 1:2]).all() and b.valid.all()
    assert (b.road == (mask > 0)).all()
