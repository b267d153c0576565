"""The matcher on two real Middlebury pairs with ground truth (skips without ../shared/data)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from delineate.core.stereo import StereoParams, run_stereo

#: name → (ground-truth file, scale, invalid border)
PAIRS = {"tsukuba": ("disp_left.pgm", 16.0, 18), "venus": ("disp_left.pgm", 8.0, 0)}


def _truth(folder, name):
    fname, scale, border = PAIRS[name]
    gt = cv2.imread(str(folder / fname), cv2.IMREAD_UNCHANGED).astype(np.float32) / scale
    valid = gt > 0
    if border:
        valid[:border] = valid[-border:] = valid[:, :border] = valid[:, -border:] = False
    return gt, valid


def _errors(r, gt, valid):
    x, y = r.left[:, 0].astype(int), r.left[:, 1].astype(int)
    ok = valid[y, x]
    return np.abs(r.left[:, 0] - r.right[:, 0] - gt[y, x])[ok]


@pytest.mark.realdata
@pytest.mark.parametrize("name", sorted(PAIRS))
def test_certified_matches_have_no_gross_errors_and_the_dense_map_is_good(data_path, name):
    folder = data_path("stereo", name)
    gt, valid = _truth(folder, name)
    r = run_stereo(folder / "left.png", folder / "right.png", params=StereoParams(semantic=False))
    err = _errors(r, gt, valid)
    # N = auto; SIFT + ratio test (+ mutual) + LMedS keeps 332–333 on tsukuba, 335–367 on venus
    assert r.counts["sought"] == r.counts["unambiguous"] > 3000
    assert r.n_matches >= 1000
    assert (err > 2).mean() <= 0.005 and np.median(err) < 0.5
    d = r.disparity
    known = np.isfinite(d) & valid
    assert known.sum() > 0.95 * valid.sum()
    assert (np.abs(d - gt) > 2)[known].mean() < 0.04             # StereoSGBM: 3.4 % and 1.8 % bad-2.0


@pytest.mark.realdata
def test_auto_n_grows_with_the_pair_and_a_fixed_n_does_not(data_path, tmp_path):
    # the left 40 % of tsukuba (both views, the same columns) against the whole pair
    folder = data_path("stereo", "tsukuba")
    gt, valid = _truth(folder, "tsukuba")
    left, right = cv2.imread(str(folder / "left.png")), cv2.imread(str(folder / "right.png"))
    w = int(0.4 * left.shape[1])
    cv2.imwrite(str(tmp_path / "l.png"), left[:, :w])
    cv2.imwrite(str(tmp_path / "r.png"), right[:, :w])
    crop_l, crop_r = tmp_path / "l.png", tmp_path / "r.png"
    full_l, full_r = folder / "left.png", folder / "right.png"
    indoor = StereoParams(semantic=False)
    crop = run_stereo(crop_l, crop_r, params=indoor, dense=False)
    full = run_stereo(full_l, full_r, params=indoor, dense=False)
    assert crop.counts["sought"] < 0.6 * full.counts["sought"]
    assert crop.n_matches < 0.6 * full.n_matches
    assert (_errors(crop, gt[:, :w], valid[:, :w]) > 2).mean() <= 0.005
    fixed = StereoParams(semantic=False, n_matches=300)
    for a, b in ((crop_l, crop_r), (full_l, full_r)):
        r = run_stereo(a, b, params=fixed, dense=False)
        assert r.counts["sought"] == r.counts["initial"] == 300
