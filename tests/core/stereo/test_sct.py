from __future__ import annotations

import numpy as np
import pytest

from delineate.core.errors import InvalidInputError
from delineate.core.stereo import StereoParams, run_stereo, self_consistency, transfer

from .pairs import shift, texture, write_png


@pytest.fixture(scope="module")
def views(tmp_path_factory):
    """Three views of a textured plane: view k sees it at disparity 4·k from view 0."""
    folder = tmp_path_factory.mktemp("views")
    base = texture((100, 150), 41)
    return [write_png(folder / f"v{k}.png", shift(base, 4.0 * k)) for k in range(3)]


def test_three_consistent_views_chain_to_the_same_point(views):
    report = self_consistency(views, params=StereoParams(semantic=False, n_matches=120))
    assert set(report["pairs"]) == {"0-1", "0-2", "1-2"}
    assert len(report["triples"]) == 1 and report["triples"][0]["views"] == [0, 1, 2]
    assert report["chains"] >= 50
    assert report["within_1px"] >= 0.97 and report["median_error_px"] < 0.3


def test_views_in_the_other_order_have_negative_disparities_and_still_chain(views):
    report = self_consistency(views[::-1], params=StereoParams(semantic=False, n_matches=120))
    assert report["chains"] >= 50 and report["within_1px"] >= 0.97


def test_transfer_uses_matches_then_the_disparity(views):
    r = run_stereo(views[0], views[1], params=StereoParams(semantic=False, n_matches=60))
    at_match = transfer(r, r.left[:3])
    np.testing.assert_allclose(at_match, r.right[:3])
    elsewhere = transfer(r, np.array([[75.0, 50.0], [-5.0, 3.0]]))
    assert elsewhere[0] == pytest.approx([71.0, 50.0], abs=0.5)
    assert np.isnan(elsewhere[1]).all()                             # outside the image


def test_needs_three_views(views):
    with pytest.raises(InvalidInputError, match="three"):
        self_consistency(views[:2])
