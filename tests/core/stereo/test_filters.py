from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from delineate.core.stereo.filters import (
    consensus_filter,
    fundamental_filter,
    mahalanobis_filter,
    occlusion_filter,
    semantic_filter,
)
from delineate.core.stereo.geometry import epipolar_distance

from .pairs import texture


def two_views(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Conjugate points of a random 3-D cloud seen by two cameras, and their true F."""
    rng = np.random.default_rng(seed)
    X = np.c_[rng.uniform(-2, 2, n), rng.uniform(-1.5, 1.5, n), rng.uniform(4, 9, n)]
    K = np.array([[400.0, 0, 200], [0, 400, 150], [0, 0, 1]])
    a = np.deg2rad(4.0)
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    t = np.array([-0.5, 0.03, 0.02])
    p1 = X @ K.T
    p2 = (X @ R.T + t) @ K.T
    tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
    Kinv = np.linalg.inv(K)
    F = Kinv.T @ tx @ R @ Kinv
    return p1[:, :2] / p1[:, 2:], p2[:, :2] / p2[:, 2:], F / np.abs(F).max()


def test_semantic_filter_drops_sky_and_water():
    left = np.full((20, 20), 3, np.uint8)
    left[:5] = 1                     # sky at the top
    right = np.full((20, 20), 3, np.uint8)
    right[15:] = 2                   # water at the bottom
    pl = np.array([[5, 2], [5, 10], [5, 10]], float)
    pr = np.array([[4, 10], [4, 10], [4, 17]], float)
    np.testing.assert_array_equal(semantic_filter(left, right, pl, pr), [False, True, False])


def test_fundamental_filter_removes_planted_outliers():
    p1, p2, F_true = two_views(200)
    rng = np.random.default_rng(1)
    bad = rng.choice(200, 20, replace=False)
    p2 = p2.copy()
    p2[bad, 1] += rng.choice([-1, 1], 20) * rng.uniform(4, 15, 20)   # off their epipolar lines
    for method in ("lmeds", "ransac"):
        keep, F = fundamental_filter(p1, p2, F=None, method=method, tolerance=1.0)
        assert not keep[bad].any()
        assert keep.sum() >= 175
        assert np.median(epipolar_distance(F, p1[keep], p2[keep])) < 0.2
    keep, F = fundamental_filter(p1, p2, F=F_true, method="lmeds", tolerance=1.0)
    assert F is F_true and not keep[bad].any() and keep.sum() == 180


def test_fundamental_filter_needs_eight_pairs():
    p1, p2, _ = two_views(6)
    keep, F = fundamental_filter(p1, p2, F=None, method="lmeds", tolerance=1.0)
    assert F is None and keep.all()


def test_occlusion_filter_rejects_a_half_occluded_block_and_keeps_a_match():
    img = texture((64, 96), 3)[..., 0].astype(np.float32)
    noisy = img + np.random.default_rng(4).normal(0, 2.0, img.shape).astype(np.float32)
    occluded = noisy.copy()
    occluded[:, 48:] = texture((64, 48), 9)[..., 0]           # another surface right of the point
    pts = np.array([[48.0, 32.0]])
    kw = {"chi2_bound": 0.15 * 128, "floor": 8.0, "gradient": 8.0}
    assert occlusion_filter(img, noisy, pts, pts, **kw)[0]
    assert not occlusion_filter(img, occluded, pts, pts, **kw)[0]
    assert not occlusion_filter(img, noisy, np.array([[3.0, 3.0]]), np.array([[3.0, 3.0]]), **kw)[0]  # border


def test_mahalanobis_filter_removes_planted_outliers():
    rng = np.random.default_rng(5)
    A = rng.normal(size=(7, 7))
    good = rng.normal(size=(400, 7)) @ A.T * 0.5
    outliers = rng.normal(size=(10, 7)) @ A.T * 4.0
    delta = np.r_[good, outliers]
    labels = np.r_[np.full(200, 3), np.full(200, 4), np.full(10, 4)]
    keep, d2 = mahalanobis_filter(delta, labels, alpha=0.02)
    assert not keep[400:].any()
    assert keep[:400].mean() > 0.95
    assert np.all(d2[keep] <= chi2.ppf(0.98, 7))


def test_mahalanobis_uses_pooled_covariance_for_small_labels():
    rng = np.random.default_rng(6)
    delta = rng.normal(size=(60, 7))
    labels = np.r_[np.full(50, 3), np.full(10, 5)]      # 10 < 21 pairs: pooled
    keep, d2 = mahalanobis_filter(delta, labels, alpha=0.02)
    assert np.isfinite(d2).all() and keep.mean() > 0.9


def test_consensus_filter():
    disp = np.full((40, 60), 5.0, np.float32)
    disp[:, 40:] = 12.0
    unstable = np.zeros(disp.shape, bool)
    unstable[:, 39:41] = True                              # the depth edge
    left = np.array([[10, 20], [10, 20], [37, 20], [55, 20]], float)
    right = left - [[5.2, 0], [8.0, 0], [5.0, 0], [12.0, 0]]
    keep = consensus_filter(disp, unstable, left, right, radius=4, tolerance=1.0)
    np.testing.assert_array_equal(keep, [True, False, False, True])


@pytest.mark.parametrize("fn", [semantic_filter])
def test_inputs_not_modified(fn):
    lab = np.zeros((5, 5), np.uint8)
    pts = np.array([[1.0, 1.0]])
    before = pts.copy()
    fn(lab, lab, pts, pts)
    np.testing.assert_array_equal(pts, before)
