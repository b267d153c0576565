from __future__ import annotations

import numpy as np
import pytest

from delineate.core.stereo.features import feature_image, wavelet_features
from delineate.core.stereo.geometry import Epipolar
from delineate.core.stereo.uniqueness import ambiguity, grouped_squares, weighted_sq_distances

from .pairs import shift, texture

S1, S2, BORDER = 3, 3, 8


def features(left: np.ndarray, right: np.ndarray):
    fa, fb = wavelet_features(left), wavelet_features(right)
    scale = np.concatenate([fa.reshape(-1, 7), fb.reshape(-1, 7)]).std(0)
    kw = {"snr": 3.0, "spacing": 4, "gamma": 12.0, "border": BORDER}
    return feature_image(fa, left, scale, **kw), feature_image(fb, right, scale, **kw)


def run(left, right, xs, ys, lam=0.25):
    fl, fr = features(left, right)
    return ambiguity(fl, fr, np.asarray(xs), np.asarray(ys), Epipolar.rectified(left.shape), s1=S1, s2=S2,
                     lam=lam, border=BORDER)


@pytest.fixture(scope="module")
def plane():
    base = texture((96, 160), 5)[..., 0].astype(np.float32)
    return base, shift(base, 5.0)


def test_a_unique_point_finds_its_conjugate(plane):
    left, right = plane
    amb = run(left, right, [80], [48])
    assert amb.unambiguous[0]
    assert (amb.qx[0], amb.qy[0]) == (75, 48)
    assert amb.q_sub[0] == pytest.approx([75.0, 48.0], abs=0.3)
    assert amb.back_x[0] == 80 and amb.back_y[0] == 48          # q*'s best match in the left band is p


def test_a_repeated_structure_in_the_right_band_discards_the_point(plane):
    left, right = plane
    twin = right.copy()
    twin[36:61, 110:135] = right[36:61, 63:88]                  # the conjugate's surroundings, 47 px on
    amb = run(left, twin, [80], [48])
    assert not amb.unambiguous[0] and np.isinf(amb.score[0])


def test_a_repeated_structure_in_the_left_image_discards_the_point(plane):
    left, _ = plane
    twin = left.copy()
    twin[36:61, 115:140] = left[36:61, 68:93]                   # p's surroundings repeated in its own band
    amb = run(twin, shift(twin, 5.0), [80], [48])
    assert not amb.unambiguous[0]


def test_thresholds_are_computed_from_the_conjugates_neighbourhood(plane):
    left, right = plane
    xs, ys = np.meshgrid(np.arange(20, 140, 7), np.arange(16, 80, 7))
    strict = run(left, right, xs.ravel(), ys.ravel(), lam=0.0)
    loose = run(left, right, xs.ravel(), ys.ravel(), lam=0.5)
    np.testing.assert_allclose(strict.t2, strict.dstar, rtol=1e-6)     # λ = 0: t2 is d* itself
    assert np.all(loose.t2 >= loose.dstar - 1e-6)
    assert np.all(loose.t1 >= 0)
    # a larger tolerance can only discard more candidates
    assert loose.unambiguous.sum() <= strict.unambiguous.sum()
    assert loose.unambiguous.sum() > 0.5 * len(xs.ravel())
    # ambiguity scores: finite exactly where unambiguous, positive
    assert np.all(loose.score[loose.unambiguous] > 0)


def test_inputs_not_modified(plane):
    left, right = plane
    a, b = left.copy(), right.copy()
    run(left, right, [80], [48])
    np.testing.assert_array_equal(left, a)
    np.testing.assert_array_equal(right, b)


def test_weighted_distances_with_weights_shared_by_each_samples_bands():
    # Σ_c w_c (p_c − t_c)², the weight the same over the 7 bands of each of the 9 lattice samples
    rng = np.random.default_rng(4)
    P = rng.normal(size=(5, 63)).astype(np.float32)
    T = rng.normal(size=(11, 63)).astype(np.float32)
    Wq = np.repeat(rng.uniform(0.1, 2.0, size=(5, 9)), 7, axis=1).astype(np.float32)
    direct = (Wq[:, None, :] * (P[:, None, :] - T[None, :, :]) ** 2).sum(-1)
    Tt = np.ascontiguousarray(T.T)
    np.testing.assert_allclose(weighted_sq_distances(P, Wq, Tt, group=7), direct, rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(weighted_sq_distances(P, Wq, Tt, grouped_squares(Tt, 7), group=7), direct,
                               rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(weighted_sq_distances(P, Wq, Tt), direct, rtol=1e-4, atol=1e-4)
    assert grouped_squares(Tt, 7).shape == (9, 11)
