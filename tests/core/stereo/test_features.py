from __future__ import annotations

import numpy as np
import pytest
import pywt

from delineate.core.stereo.features import (
    BAND_NAMES,
    homogeneous,
    noise_sigma,
    pywt_offsets,
    wavelet_features,
)


@pytest.fixture(scope="module")
def image() -> np.ndarray:
    rng = np.random.default_rng(0)
    return (rng.random((64, 80)) * 255).astype(np.float32)


def test_equals_pywavelets_swt2_db2_up_to_the_alignment(image):
    ours = wavelet_features(image)
    (a2, (h2, v2, d2)), (_a1, (h1, v1, d1)) = pywt.swt2(image.astype(float), "db2", level=2)
    for i, (band, off) in enumerate(zip((a2, h2, v2, d2, h1, v1, d1), pywt_offsets(), strict=True)):
        rolled = np.roll(band, off, axis=(0, 1))
        inner = (slice(12, -12), slice(12, -12))    # PyWavelets wraps around, we mirror
        np.testing.assert_allclose(ours[..., i][inner], rolled[inner], atol=1e-3, err_msg=BAND_NAMES[i])


def test_a_shifted_image_shifts_the_features(image):
    dy, dx = 3, 5
    f = wavelet_features(image)
    g = wavelet_features(np.roll(image, (dy, dx), axis=(0, 1)))
    np.testing.assert_allclose(g[12 + dy:-12, 12 + dx:-12], f[12:-12 - dy, 12:-12 - dx], atol=1e-3)


def test_an_impulse_answers_centred_on_its_pixel():
    img = np.zeros((41, 41), np.float32)
    img[20, 20] = 100.0
    f = wavelet_features(img)
    yy, xx = np.mgrid[:41, :41]
    for i in range(7):
        e = f[..., i] ** 2
        cy, cx = (e * yy).sum() / e.sum(), (e * xx).sum() / e.sum()
        assert abs(cy - 20) <= 0.5 and abs(cx - 20) <= 0.5, (BAND_NAMES[i], cy, cx)


def test_homogeneous_regions_are_excluded(image):
    img = image.copy()
    img[:, :40] = 120.0 + np.random.default_rng(1).normal(0, 1.0, (64, 40))  # flat with sensor noise
    f = wavelet_features(img)
    flat = homogeneous(f, snr=3.0)
    assert flat[8:-8, 8:30].mean() > 0.95
    assert flat[8:-8, 50:-8].mean() < 0.05


def test_noise_sigma_reads_white_noise():
    noise = np.random.default_rng(2).normal(100, 5.0, (128, 128))
    assert noise_sigma(wavelet_features(noise)) == pytest.approx(5.0, rel=0.1)


def test_input_not_modified(image):
    before = image.copy()
    wavelet_features(image)
    np.testing.assert_array_equal(image, before)
