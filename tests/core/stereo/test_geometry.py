from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from delineate.core.errors import InvalidInputError
from delineate.core.stereo.geometry import RECTIFIED_F, Epipolar, epipolar_distance


def test_rectified_lines_are_rows():
    g = Epipolar.rectified((50, 80))
    rows = g.band_rows(np.array([10]), np.array([20]), 2)
    assert rows.shape == (1, 5, 80)
    np.testing.assert_array_equal(rows[0, :, 0], [18, 19, 20, 21, 22])
    d = epipolar_distance(RECTIFIED_F, np.array([[5.0, 7.0]]), np.array([[1.0, 9.0]]))
    assert d[0] == pytest.approx(2.0)


def test_lines_of_a_translation_matrix():
    # epipole at infinity in direction (5, 2): lines through x with slope 0.4
    F = np.array([[0.0, 0.0, 2.0], [0.0, 0.0, -5.0], [-2.0, 5.0, 0.0]])
    g = Epipolar.from_fundamental(F, (60, 100))
    rows = g.line_rows(np.array([40.0]), np.array([30.0]))[0]
    assert rows[40] == pytest.approx(30.0) and rows[50] == pytest.approx(34.0)
    assert g.row_at(np.array([40.0]), np.array([30.0]), np.array([45.0]))[0] == pytest.approx(32.0)
    pts = np.array([[40.0, 30.0]])
    assert epipolar_distance(F, pts, pts + np.array([5.0, 2.0]))[0] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("F", [np.zeros((3, 3)), np.full((3, 3), np.nan),
                               np.array([[0.0, 0, -1], [0, 0, 0], [1, 0, 0]])])   # vertical lines
def test_bad_matrices_are_refused(F):
    with pytest.raises(InvalidInputError):
        Epipolar.from_fundamental(F, (60, 100))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=9, max_size=9), st.floats(0, 200), st.floats(0, 150),
       st.floats(-20, 20), st.floats(-20, 20))
def test_epipolar_distance_is_symmetric_and_zero_on_the_line(f, x, y, dx, dy):
    F = np.asarray(f).reshape(3, 3)
    if np.linalg.norm(F[:2]) < 1e-3 or np.linalg.norm(F[:, :2]) < 1e-3:
        return
    p, q = np.array([[x, y]]), np.array([[x + dx, y + dy]])
    np.testing.assert_allclose(epipolar_distance(F, p, q), epipolar_distance(F.T, q, p), rtol=1e-9, atol=1e-9)
    a, b, c = F @ [x, y, 1.0]                              # the right line of p
    if abs(b) > 1e-3:
        on_line = np.array([[x + dx, -(a * (x + dx) + c) / b]])
        if np.all(np.abs(on_line) < 1e6):
            assert epipolar_distance(F, p, on_line)[0] <= 1e-6 * max(1.0, float(np.abs(on_line).max()))
