from __future__ import annotations

import numpy as np
import pytest

from delineate.core.errors import InvalidInputError, InvalidParameterError
from delineate.core.roads.mst import spanning_forest
from delineate.core.roads.paths import PathParams, parse_paths


def _forest(mask):
    return spanning_forest(mask)


def test_straight_line_is_one_path():
    mask = np.zeros((10, 60), bool)
    mask[4, 5:55] = True
    paths = parse_paths(_forest(mask))
    assert len(paths) == 1 and paths[0].length_px == pytest.approx(49)


def test_t_junction_gives_through_road_and_side_road():
    mask = np.zeros((60, 80), bool)
    mask[20, 5:75] = True  # the through road
    mask[21:55, 40] = True  # the side road meets it from below
    paths = parse_paths(_forest(mask))
    assert len(paths) == 2
    main = paths[0]
    assert main.length_px == pytest.approx(69, abs=1.5)
    assert np.ptp(main.rc[:, 0]) <= 1  # stays on row 20
    assert paths[1].length_px == pytest.approx(34, abs=1.5)


def test_short_spur_is_pruned():
    mask = np.zeros((30, 60), bool)
    mask[10, 5:55] = True
    mask[11:13, 30] = True  # a 2 px twig
    paths = parse_paths(_forest(mask))
    assert len(paths) == 1
    assert paths[0].length_px == pytest.approx(49, abs=1)


def test_fork_pairs_the_smoothest_continuation():
    # a road that bends gently (20°) at a fork where a branch leaves at 90°
    mask = np.zeros((80, 100), bool)
    mask[40, 5:50] = True
    for i in range(40):
        mask[40 - round(i * np.tan(np.radians(20))), 50 + i] = True
    mask[41:75, 50] = True
    paths = parse_paths(_forest(mask), params=PathParams(prune_px=3))
    longest = paths[0]
    assert longest.rc[:, 1].min() <= 6 and longest.rc[:, 1].max() >= 88


def test_ragged_end_is_trimmed():
    mask = np.zeros((40, 80), bool)
    mask[20, 5:70] = True
    for k in range(1, 5):
        mask[20 + k, 69 + k] = False
    mask[21:25, 70] = True  # the end hooks down by 90° for 4 px
    paths = parse_paths(_forest(mask))
    assert len(paths) == 1
    assert paths[0].rc[:, 0].max() <= 21


def test_min_length_and_bad_inputs():
    mask = np.zeros((10, 10), bool)
    mask[2, 2:5] = True
    assert parse_paths(_forest(mask)) == []
    f = _forest(np.eye(10, dtype=bool))
    with pytest.raises(InvalidInputError):
        parse_paths(f, rc=np.zeros((3, 2)))
    with pytest.raises(InvalidInputError):
        parse_paths(f, intensity=np.zeros(3))
    with pytest.raises(InvalidParameterError):
        PathParams(max_turn_deg=190)


def test_input_not_modified():
    mask = np.zeros((60, 80), bool)
    mask[20, 5:75] = True
    mask[21:55, 40] = True
    f = _forest(mask)
    rc = f.points.astype(float) + 0.1
    before = rc.copy()
    parse_paths(f, rc=rc)
    np.testing.assert_array_equal(rc, before)
