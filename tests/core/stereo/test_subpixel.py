from __future__ import annotations

import cv2
import numpy as np
import pytest

from delineate.core.stereo.subpixel import refine_right

from .pairs import shift, texture


@pytest.mark.parametrize("d", [5.0, 5.25, 5.5, 5.8])
def test_rectified_refinement_recovers_fractional_disparities(d):
    left = texture((80, 120), 13)[..., 0].astype(np.float32)
    right = shift(left, d)
    ys, xs = np.mgrid[20:60:7, 20:100:7]
    p = np.c_[xs.ravel(), ys.ravel()].astype(float)
    start = p - [[round(d), 0]]                                    # the grid conjugate
    q = refine_right(left, right, p, start, rows=True)
    np.testing.assert_allclose(q[:, 1], p[:, 1])                    # stays on the row
    assert np.median(np.abs(p[:, 0] - q[:, 0] - d)) < 0.05
    assert np.all(np.abs(q - start) <= 0.75 + 1e-9)                # never moves more than the bound


def test_two_dimensional_refinement_and_flat_windows():
    left = texture((80, 120), 14)[..., 0].astype(np.float32)
    M = np.float32([[1, 0, -4.3], [0, 1, -1.6]])
    right = cv2.warpAffine(left, M, (120, 80), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT_101)
    p = np.array([[40.0, 30.0], [70.0, 50.0], [90.0, 40.0]])
    q = refine_right(left, right, p, np.rint(p - [4.3, 1.6]), rows=False)
    np.testing.assert_allclose(q, p - [4.3, 1.6], atol=0.1)
    flat = np.full((40, 40), 100.0, np.float32)
    start = np.array([[20.0, 20.0]])
    np.testing.assert_array_equal(refine_right(flat, flat, start, start, rows=True), start)
    assert refine_right(flat, flat, np.zeros((0, 2)), np.zeros((0, 2)), rows=True).shape == (0, 2)


def test_inputs_not_modified():
    left = texture((40, 60), 15)[..., 0].astype(np.float32)
    p, q = np.array([[30.0, 20.0]]), np.array([[27.0, 20.0]])
    before = left.copy(), p.copy(), q.copy()
    refine_right(left, left, p, q, rows=True)
    for a, b in zip((left, p, q), before, strict=True):
        np.testing.assert_array_equal(a, b)
