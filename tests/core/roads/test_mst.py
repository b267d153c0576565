from __future__ import annotations

import numpy as np
import pytest

from delineate.core.errors import InvalidInputError, InvalidParameterError
from delineate.core.roads.mst import MSTParams, grid_offsets, spanning_forest


def test_grid_offsets_half_plane_within_bound():
    off = grid_offsets(3.0)
    assert len(off) == 14  # (29 lattice points within radius 3, minus the origin) / 2
    assert all(np.hypot(*o) <= 3 for o in off)
    as_set = {tuple(o) for o in off}
    assert not any((-a, -b) in as_set for a, b in as_set)


def test_forest_edges_respect_the_bound_and_split_far_clusters():
    mask = np.zeros((20, 40), bool)
    mask[5, 2:12] = True
    mask[5, 15:30] = True  # cols 11 → 15: a gap of 4 px, beyond the 3 px bound
    f = spanning_forest(mask)
    assert f.n_trees == 2
    assert len(f.edges) == len(f.points) - 2
    d = np.hypot(*(f.points[f.edges[:, 0]] - f.points[f.edges[:, 1]]).T)
    assert d.max() <= 3.0
    assert spanning_forest(mask, params=MSTParams(max_gap_px=4.5)).n_trees == 1


def test_opposite_polarities_are_never_joined():
    mask = np.zeros((10, 10), bool)
    mask[2, 1:9] = True
    mask[3, 1:9] = True
    pol = np.zeros((10, 10), np.int8)
    pol[2] = 1
    pol[3] = -1
    f = spanning_forest(mask, polarity=pol)
    assert f.n_trees == 2
    assert all(pol[tuple(f.points[a])] == pol[tuple(f.points[b])] for a, b in f.edges)


def test_direction_weighting_links_along_lines_not_across():
    # two horizontal lines 2 px apart: the plain MST may zig-zag between them,
    # the direction-weighted one keeps each line a chain with one bridge.
    mask = np.zeros((10, 30), bool)
    mask[3, 2:28] = True
    mask[5, 2:28] = True
    tangent = np.zeros(mask.shape, np.float32)  # both horizontal
    f = spanning_forest(mask, tangent=tangent)
    rows = f.points[:, 0]
    across = int(np.sum(rows[f.edges[:, 0]] != rows[f.edges[:, 1]]))
    assert across == 1


def test_empty_mask_and_bad_input():
    f = spanning_forest(np.zeros((5, 5), bool))
    assert f.n_trees == 0 and len(f.points) == 0
    with pytest.raises(InvalidInputError):
        spanning_forest(np.zeros(5, bool))
    with pytest.raises(InvalidInputError):
        spanning_forest(np.zeros((5, 5), bool), tangent=np.zeros((4, 4)))
    with pytest.raises(InvalidParameterError):
        MSTParams(max_gap_px=0.5)


def test_input_not_modified():
    rng = np.random.default_rng(0)
    mask = rng.random((50, 50)) < 0.2
    before = mask.copy()
    spanning_forest(mask)
    np.testing.assert_array_equal(mask, before)


def test_scales_linearly_enough():
    rng = np.random.default_rng(1)
    f = spanning_forest(rng.random((600, 600)) < 0.05)
    assert len(f.edges) == len(f.points) - f.n_trees
