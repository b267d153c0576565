from __future__ import annotations

import numpy as np
import pytest

from delineate.core.errors import InvalidInputError, InvalidParameterError
from delineate.core.roads.line_mask import LineMaskParams, estimate_noise, line_mask


def _scene(noise=0.02, seed=0):
    """A bright 3 px line at row 50.3, a dark 2 px slanted line, a step edge at col 250."""
    rng = np.random.default_rng(seed)
    h, w = 200, 300
    yy, xx = np.mgrid[0:h, 0:w]
    img = np.full((h, w), 0.5, np.float32)
    img += 0.2 * (np.abs(yy - 50.3) < 1.5)
    d = np.abs((yy - 120) - 0.3 * (xx - 150)) / np.hypot(1, 0.3)
    img -= 0.2 * (d < 1.0)
    img += 0.2 * (xx > 250)
    img += rng.normal(0, noise, (h, w)).astype(np.float32)
    return img, d


def test_light_and_dark_lines_with_polarity_position_and_direction():
    img, d = _scene()
    lm = line_mask(img)
    on_light = lm.mask[45:56, 10:230]
    assert on_light.sum() >= 200  # nearly every column of the bright line has a centre point
    rows = np.nonzero(on_light)[0] + 45 + lm.offset[0, 45:56, 10:230][on_light]
    assert abs(np.median(rows) - 50.0) < 0.2  # the bar covers rows 49–51: centre 50
    assert set(np.unique(lm.polarity[45:56, 10:230][on_light])) == {1}
    assert np.median(np.abs(np.sin(lm.tangent[45:56, 10:230][on_light]))) < 0.05  # horizontal
    dark = lm.mask & (d < 2) & (np.arange(300)[None, :] < 230)
    assert dark.sum() >= 150
    assert set(np.unique(lm.polarity[dark])) == {-1}
    assert np.median(lm.tangent[dark]) == pytest.approx(np.arctan(0.3), abs=0.03)


def test_the_edge_ratio_refuses_step_edges_not_lines():
    img, _ = _scene()
    loose = line_mask(img)
    strict = line_mask(img, params=LineMaskParams(max_edge_ratio=0.2))
    assert strict.mask[:, 245:256].sum() < 0.5 * loose.mask[:, 245:256].sum()
    assert strict.mask[45:56, 10:230].sum() >= 0.9 * loose.mask[45:56, 10:230].sum()


def test_pure_noise_gives_a_sparse_mask_of_short_pieces():
    # the MASK is dense by design (the paper's held 11 % of the pixels); on noise
    # it must stay sparse and in short pieces that the later stages drop
    from scipy import ndimage

    rng = np.random.default_rng(3)
    lm = line_mask(rng.normal(0.5, 0.05, (256, 256)).astype(np.float32))
    assert lm.count < 0.02 * 256 * 256
    labels, n = ndimage.label(lm.mask, structure=np.ones((3, 3), bool))
    assert n == 0 or np.bincount(labels.ravel())[1:].max() < 60
    strict = line_mask(rng.normal(0.5, 0.05, (256, 256)).astype(np.float32),
                       params=LineMaskParams(low_snr=3.5, high_snr=7.0))
    assert strict.count < 0.01 * 256 * 256


def test_constant_image_gives_empty_mask():
    lm = line_mask(np.full((64, 64), 0.3, np.float32))
    assert lm.count == 0


def test_nodata_border_makes_no_line():
    img, _ = _scene()
    valid = np.ones(img.shape, bool)
    valid[:, :60] = False
    img = img.copy()
    img[:, :60] = 1.0  # white nodata, as in the Massachusetts tiles
    lm = line_mask(img, valid)
    assert not lm.mask[:, :64].any()
    assert lm.mask[45:56, 80:230].sum() >= 130


def test_inputs_are_not_modified():
    img, _ = _scene()
    valid = np.ones(img.shape, bool)
    before, vbefore = img.copy(), valid.copy()
    line_mask(img, valid)
    estimate_noise(img, valid)
    np.testing.assert_array_equal(img, before)
    np.testing.assert_array_equal(valid, vbefore)


def test_polarity_selection():
    img, _d = _scene()
    light = line_mask(img, params=LineMaskParams(polarity="light"))
    dark = line_mask(img, params=LineMaskParams(polarity="dark"))
    assert set(np.unique(light.polarity[light.mask])) == {1}
    assert set(np.unique(dark.polarity[dark.mask])) == {-1}


def test_tiles_with_shared_noise_match_the_whole():
    img, _ = _scene()
    noise = estimate_noise(img)
    whole = line_mask(img, noise=noise)
    halo = LineMaskParams().halo_px
    part = line_mask(img[:, 100 - halo:200 + halo], noise=noise)
    np.testing.assert_array_equal(part.mask[:, halo:-halo], whole.mask[:, 100:200])


@pytest.mark.parametrize("bad", [np.zeros((4, 4, 3)), np.zeros((2, 50))])
def test_bad_images(bad):
    with pytest.raises(InvalidInputError):
        line_mask(bad)


def test_bad_parameters():
    with pytest.raises(InvalidParameterError):
        LineMaskParams(low_snr=5, high_snr=3)
    with pytest.raises(InvalidParameterError):
        LineMaskParams(sigmas_px=())
    with pytest.raises(InvalidParameterError):
        LineMaskParams(polarity="both-ish")
    with pytest.raises(InvalidInputError):
        line_mask(np.zeros((10, 10)), np.ones((5, 5), bool))
