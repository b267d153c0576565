"""run_stereo end to end on synthetic pairs with known disparity (real PNG files, no mocks)."""

from __future__ import annotations

import json
import subprocess

import cv2
import numpy as np
import pytest
import rasterio
from rasterio.errors import NotGeoreferencedWarning

from delineate.core.errors import (
    EmptyInputError,
    InvalidInputError,
    InvalidParameterError,
    OutputExistsError,
    RasterIOError,
)
from delineate.core.stereo import LABELS, StereoParams, run_stereo, write_disparity, write_stereo_overlay
from delineate.core.stereo.geometry import epipolar_distance

from .pairs import layered_pair, shift, shifted_pair, texture, write_png


@pytest.fixture(scope="module")
def plane(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plane")
    left, right = shifted_pair(folder, d=6.0)
    return left, right, run_stereo(left, right)


@pytest.fixture(scope="module")
def layered(tmp_path_factory):
    folder = tmp_path_factory.mktemp("layered")
    left, right, truth = layered_pair(folder)
    return left, right, truth, run_stereo(left, right, params=StereoParams(semantic=False))


def test_a_plane_at_six_pixels(plane):
    _, _, r = plane
    assert r.n_matches >= 150
    d = r.left[:, 0] - r.right[:, 0]
    assert np.abs(d - 6.0).max() < 0.6
    assert np.abs(r.left[:, 1] - r.right[:, 1]).max() < 0.6
    assert r.density is not None and r.density > 0.95
    known = np.isfinite(r.disparity)
    assert (np.abs(r.disparity[known] - 6.0) <= 1.0).mean() > 0.98


def test_document_has_the_matches_json_layout(plane):
    _, _, r = plane
    doc = json.loads(json.dumps(r.document(), allow_nan=False))
    assert set(doc) == {"matches", "fundamental_matrix", "counts", "timings"}
    assert len(doc["matches"]) == r.n_matches
    m = doc["matches"][0]
    assert set(m) == {"left", "right", "certainty", "label"}
    assert len(m["left"]) == 2 and len(m["right"]) == 2
    assert all(x["label"] in LABELS.values() for x in doc["matches"])
    assert all(0.0 <= x["certainty"] <= 1.0 for x in doc["matches"])
    F = np.asarray(doc["fundamental_matrix"])
    assert F.shape == (3, 3)
    assert np.median(epipolar_distance(F, r.left, r.right)) < 0.5
    counts = doc["counts"]
    chain = ["initial", "semantic", "fundamental", "occlusion", "mahalanobis", "consensus", "certified"]
    assert [counts[k] for k in chain] == sorted((counts[k] for k in chain), reverse=True)
    # N = "auto": one sought per candidate that passed the uniqueness test (under the cap of 14 per px)
    assert counts["sought"] == min(counts["unambiguous"], 14 * 160) and counts["initial"] <= counts["sought"]
    assert counts["certified"] == r.n_matches
    assert doc["timings"]["total"] > 0
    assert {"features", "uniqueness", "matching", "subpixel", "filters"} <= set(doc["timings"])


def test_left_points_are_pixels_and_right_points_sub_pixel(tmp_path):
    # a half-pixel disparity: the left point names a pixel by its index ((0, 0) the top-left pixel's
    # centre) and its conjugate is refined between the right image's pixels
    base = texture((96, 128), 11)
    left, right = write_png(tmp_path / "l.png", base), write_png(tmp_path / "r.png", shift(base, 5.5))
    r = run_stereo(left, right, params=StereoParams(semantic=False), dense=False)
    assert r.disparity is None and r.density is None
    assert r.n_matches >= 50 and np.all(r.left == np.rint(r.left))
    err = np.abs(r.left[:, 0] - r.right[:, 0] - 5.5)
    assert np.median(err) < 0.15 and err.max() < 0.5


def test_layered_scene_has_no_gross_error_and_a_good_dense_map(layered):
    _, _, truth, r = layered
    x, y = r.left[:, 0].astype(int), r.left[:, 1].astype(int)
    err = np.abs(r.left[:, 0] - r.right[:, 0] - truth[y, x])
    assert r.n_matches >= 100 and (err > 2).sum() == 0
    d = r.disparity
    assert np.isfinite(d).mean() > 0.99
    assert (np.abs(d - truth) > 2)[np.isfinite(d)].mean() < 0.03
    # both surfaces carry certified matches
    assert (truth[y, x] == 9).sum() >= 10 and (truth[y, x] == 3).sum() >= 10


def test_n_is_the_number_of_initial_matches_sought(tmp_path):
    left, right = shifted_pair(tmp_path, d=4.0, seed=3)
    r = run_stereo(left, right, params=StereoParams(n_matches=40, semantic=False), dense=False)
    assert r.counts["sought"] == r.counts["initial"] == 40
    assert r.n_matches <= 40
    assert r.counts["unambiguous"] > 40       # auto would have sought more


def _sought(left, right, **kw):
    r = run_stereo(left, right, params=StereoParams(semantic=False, **kw), dense=False)
    return r.counts["sought"], r


def test_auto_n_follows_the_area_and_the_texture(tmp_path):
    wide, flat = tmp_path / "wide", tmp_path / "flat"
    wide.mkdir(), flat.mkdir()
    small = _sought(*shifted_pair(tmp_path, d=4.0, shape=(96, 128), seed=5))
    big = _sought(*shifted_pair(wide, d=4.0, shape=(96, 256), seed=5))
    assert big[0] > 1.6 * small[0] and big[1].n_matches > 1.6 * small[1].n_matches
    # the same area with its right half homogeneous (a flat grey wall): about half the candidates
    base = texture((96, 256 + 32), 5)
    base[:, 16 + 128:] = 128
    left, right = base[:, 16:16 + 256], shift(base, 4.0)[:, 16:16 + 256]
    half = _sought(write_png(flat / "l.png", left), write_png(flat / "r.png", right))
    assert half[1].counts["candidates"] < 0.65 * big[1].counts["candidates"]
    assert half[0] < 0.7 * big[0] and half[1].n_matches < 0.7 * big[1].n_matches
    for n, r in (small, big, half):
        assert n == r.counts["unambiguous"] and r.counts["initial"] <= n


def test_auto_n_is_capped_per_pixel_of_the_longer_side(tmp_path):
    left, right = shifted_pair(tmp_path, d=4.0, shape=(96, 128), seed=5)
    n, r = _sought(left, right, auto_per_px=0.5)
    assert n == 64 and r.counts["unambiguous"] > 64 and r.counts["initial"] == 64


def test_a_given_fundamental_matrix_searches_along_its_lines(tmp_path):
    # a pure image translation t = (−5, −2): conjugates lie on the lines through x in direction t,
    # F = [e]× with the epipole e at infinity in that direction
    base = texture((140, 180), 21)
    M = np.float32([[1, 0, -5], [0, 1, -2]])
    moved = cv2.warpAffine(base, M, (180, 140), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101)
    left, right = write_png(tmp_path / "l.png", base), write_png(tmp_path / "r.png", moved)
    e = np.array([5.0, 2.0, 0.0])
    F = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
    r = run_stereo(left, right, fundamental=F, params=StereoParams(semantic=False), dense=False)
    assert r.n_matches >= 50 and not r.rectified
    np.testing.assert_allclose(r.right - r.left, np.broadcast_to([-5.0, -2.0], r.left.shape), atol=0.6)
    np.testing.assert_allclose(r.fundamental, F)
    # rows were not searched: the same pair taken as rectified finds nothing right
    rows = run_stereo(left, right, params=StereoParams(semantic=False), dense=False)
    assert not (np.abs(rows.right - rows.left - [-5.0, -2.0]) < 0.6).all(axis=1).any()


def test_fundamental_matrix_from_a_text_file(tmp_path, plane):
    left, right, _ = plane
    path = tmp_path / "F.txt"
    path.write_text("# rows\n0 0 0\n0 0 -1\n0 1 0\n")
    r = run_stereo(left, right, fundamental=path, dense=False)
    assert r.n_matches >= 100 and r.counts["fundamental"] <= r.counts["semantic"]
    (tmp_path / "bad.txt").write_text("1 2 3\n4 5 6\n")
    with pytest.raises(InvalidInputError, match="3×3"):
        run_stereo(left, right, fundamental=tmp_path / "bad.txt")


def test_bad_inputs(tmp_path, plane):
    left, _, _ = plane
    small = write_png(tmp_path / "small.png", texture((100, 160), 4))
    blank = write_png(tmp_path / "blank.png", np.full((120, 160, 3), 128, np.uint8))
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not an image")
    with pytest.raises(InvalidInputError, match="differ in size"):
        run_stereo(left, small)
    with pytest.raises(EmptyInputError, match="blank"):
        run_stereo(left, blank)
    with pytest.raises(RasterIOError):
        run_stereo(left, junk)
    with pytest.raises(RasterIOError):
        run_stereo(left, tmp_path / "missing.png")
    for bad in (0, 100_001, True, "many", 12.0):
        with pytest.raises(InvalidParameterError, match="n_matches"):
            StereoParams(n_matches=bad)
    assert StereoParams().n_matches == "auto" and StereoParams(n_matches=1).n_matches == 1
    with pytest.raises(InvalidParameterError, match="auto_per_px"):
        StereoParams(auto_per_px=0)


def test_write_disparity_geotiff_and_png(tmp_path, layered):
    r = layered[3]
    tif = write_disparity(tmp_path / "d.tif", r)
    # PNG views: pixel space, so no geotransform (GDAL's identity one would show it upside down)
    with pytest.warns(NotGeoreferencedWarning), rasterio.open(tif) as src:
        assert src.dtypes[0] == "float32" and np.isnan(src.nodata)
        np.testing.assert_array_equal(src.read(1), r.disparity)
    info = json.loads(subprocess.run(["gdalinfo", "-json", str(tif)], capture_output=True, text=True,
                                     check=True).stdout)
    assert "geoTransform" not in info and info["size"] == [r.disparity.shape[1], r.disparity.shape[0]]
    png = write_disparity(tmp_path / "d.png", r)
    stored = cv2.imread(str(png), cv2.IMREAD_UNCHANGED)
    assert stored.dtype == np.uint16
    np.testing.assert_allclose(stored / 16.0, r.disparity, atol=1 / 32 + 1e-6)
    with pytest.raises(OutputExistsError):
        write_disparity(tif, r)
    no_dense = run_stereo(*layered[:2], dense=False)
    with pytest.raises(InvalidInputError, match="no disparity"):
        write_disparity(tmp_path / "none.tif", no_dense)
    assert not (tmp_path / "none.tif").exists()


def test_stereo_overlay_picture(tmp_path, plane):
    *_, r = plane
    out = write_stereo_overlay(tmp_path / "o.png", r)
    img = cv2.imread(str(out))
    assert img.shape[1] >= 2 * 640 and img.shape[0] >= 480          # two enlarged panels: readable
    # the vectors panel shows coloured matches; the sketch panel the label colours
    left, right = img[:, :640], img[:, -640:]
    assert (np.ptp(left.astype(int), axis=2) > 60).mean() > 0.005
    assert (np.ptp(right.astype(int), axis=2) > 60).mean() > 0.3
    with pytest.raises(OutputExistsError):
        write_stereo_overlay(out, r)


def test_inputs_not_modified(tmp_path):
    left, right = shifted_pair(tmp_path, d=3.0, seed=8)
    before = left.read_bytes(), right.read_bytes()
    F = np.array([[0.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    F0 = F.copy()
    run_stereo(left, right, fundamental=F, dense=False)
    assert (left.read_bytes(), right.read_bytes()) == before
    np.testing.assert_array_equal(F, F0)
