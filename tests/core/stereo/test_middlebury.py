"""The matcher on two real Middlebury pairs with ground truth (skips without ../shared/data)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from delineate.core.stereo import StereoParams, run_stereo

#: name → (ground-truth file, scale, invalid border)
PAIRS = {"tsukuba": ("disp_left.pgm", 16.0, 18), "venus": ("disp_left.pgm", 8.0, 0)}


@pytest.mark.realdata
@pytest.mark.parametrize("name", sorted(PAIRS))
def test_certified_matches_have_no_gross_errors_and_the_dense_map_is_good(data_path, name):
    folder = data_path("stereo", name)
    fname, scale, border = PAIRS[name]
    gt = cv2.imread(str(folder / fname), cv2.IMREAD_UNCHANGED).astype(np.float32) / scale
    valid = gt > 0
    if border:
        valid[:border] = valid[-border:] = valid[:, :border] = valid[:, -border:] = False
    params = StereoParams(n_matches=800, semantic=False)
    r = run_stereo(folder / "left.png", folder / "right.png", params=params)
    x, y = r.left[:, 0].astype(int), r.left[:, 1].astype(int)
    ok = valid[y, x]
    err = np.abs(r.left[:, 0] - r.right[:, 0] - gt[y, x])[ok]
    assert r.n_matches >= 350                                   # SIFT + ratio + mutual + LMedS: 332 and 335
    assert (err > 2).mean() <= 0.005 and np.median(err) < 0.5
    d = r.disparity
    known = np.isfinite(d) & valid
    assert known.sum() > 0.95 * valid.sum()
    assert (np.abs(d - gt) > 2)[known].mean() < 0.04             # StereoSGBM: 3.4 % and 1.8 % bad-2.0
