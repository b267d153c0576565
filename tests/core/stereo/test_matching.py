from __future__ import annotations

import numpy as np
import pytest

from delineate.core.stereo.features import feature_image, wavelet_features
from delineate.core.stereo.geometry import Epipolar
from delineate.core.stereo.matching import initial_matches
from delineate.core.stereo.uniqueness import ambiguity

from .pairs import shift, texture

KW = {"snr": 3.0, "spacing": 4, "gamma": 12.0, "border": 8}


def prepared(left: np.ndarray, right: np.ndarray, step: int = 3):
    fa, fb = wavelet_features(left), wavelet_features(right)
    scale = np.concatenate([fa.reshape(-1, 7), fb.reshape(-1, 7)]).std(0)
    fl, fr = feature_image(fa, left, scale, **KW), feature_image(fb, right, scale, **KW)
    lattice = np.zeros(fl.shape, bool)
    lattice[::step, ::step] = True
    ys, xs = np.nonzero(fl.matchable & lattice)
    amb = ambiguity(fl, fr, xs, ys, Epipolar.rectified(fl.shape), s1=3, s2=3, lam=0.25, border=8)
    return fl, fr, amb


@pytest.fixture(scope="module")
def plane():
    left = texture((96, 144), 31)[..., 0].astype(np.float32)
    return left, shift(left, 4.0)


def test_n_pairs_in_order_of_increasing_ambiguity(plane):
    fl, fr, amb = prepared(*plane)
    init = initial_matches(fl, fr, amb, n=60, s2=3, step=3, min_separation=2)
    assert len(init.index) == 60
    scores = amb.score[init.index]
    assert np.all(np.diff(scores) >= 0)                            # steps 1 and 11
    assert np.all(np.isfinite(scores))
    np.testing.assert_array_equal(amb.xs[init.index] - amb.qx[init.index], 4)
    # step 6: the best left match of each q* is within 1 px of p
    assert np.all(np.abs(amb.back_x[init.index] - amb.xs[init.index]) <= 1)
    assert init.examined >= 60 and init.examined == 60 + sum(init.rejected.values())


def test_accepted_pairs_keep_their_distance(plane):
    fl, fr, amb = prepared(*plane)
    init = initial_matches(fl, fr, amb, n=400, s2=3, step=3, min_separation=5)
    p = np.c_[amb.xs[init.index], amb.ys[init.index]]
    cheb = np.abs(p[:, None] - p[None]).max(-1) + 100 * np.eye(len(p), dtype=int)
    assert cheb.min() > 5 and init.rejected["crowded"] > 0


def test_a_copy_elsewhere_in_the_right_image_fails_the_global_check(plane):
    left, right = plane
    _, _, amb = prepared(left, right)
    inner = (amb.xs >= 24) & (amb.xs <= 120) & (amb.ys >= 24) & (amb.ys <= 72)
    i = int(np.argmin(np.where(inner, amb.score, np.inf)))        # the least ambiguous candidate
    x, y = int(amb.xs[i]), int(amb.ys[i])
    qx = x - 4
    twin = right.copy()
    ty, tx = (75 if y < 48 else 21), (27 if x > 72 else 117)       # a lattice point outside the band
    twin[ty - 12:ty + 13, tx - 12:tx + 13] = right[y - 12:y + 13, qx - 12:qx + 13]
    fl2, fr2, amb2 = prepared(left, twin)
    j = int(np.flatnonzero((amb2.xs == x) & (amb2.ys == y))[0])
    assert np.isfinite(amb2.score[j])                              # unique within its band …
    init = initial_matches(fl2, fr2, amb2, n=10_000, s2=3, step=3, min_separation=0)
    assert j not in set(init.index.tolist())                       # … but not in the whole image (step 5)
    assert init.rejected["global"] > 0
