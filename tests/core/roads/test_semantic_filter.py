from __future__ import annotations

import functools
import json

import numpy as np
import pytest

from delineate.core.errors import InvalidInputError, InvalidParameterError
from delineate.core.params import with_overrides
from delineate.core.roads.line_mask import line_mask
from delineate.core.roads.mst import spanning_forest
from delineate.core.roads.paths import RPath, parse_paths
from delineate.core.roads.semantic_filter import (
    GAP_FILLING,
    PIECEWISE,
    RESCUABLE,
    Rejection,
    SemanticFilterParams,
    fills_gaps,
    semantic_filter,
    split_at_salient_points,
)


def _params(**groups):
    """SemanticFilterParams with overrides by group: ``_params(water={"max_level": 0.0})``."""
    return with_overrides(SemanticFilterParams(), groups)


def _run(img, **kw):
    lm = line_mask(img)
    f = spanning_forest(lm.mask, tangent=lm.tangent, polarity=lm.polarity)
    rc = f.points + lm.offset[:, f.points[:, 0], f.points[:, 1]].T
    paths = parse_paths(f, rc=rc, intensity=img[f.points[:, 0], f.points[:, 1]])
    return semantic_filter(paths, img, lm, resolution_m=4.0, params=_params(**kw)), lm


def _background(shape, seed=0, noise=0.015):
    rng = np.random.default_rng(seed)
    return np.full(shape, 0.45, np.float32) + rng.normal(0, noise, shape).astype(np.float32)


def test_rejections_write_their_text_and_the_sets_hold_members():
    assert [str(r) for r in Rejection] == [
        "short", "too wide", "too narrow", "edge", "inconsistent contrast", "repeated structure", "water",
        "one-sided and rough", "one-sided and wide", "rough", "no consistent direction", "not smooth",
        "textured", "low road probability"]
    assert json.dumps([Rejection.ONE_SIDED_AND_ROUGH]) == '["one-sided and rough"]'
    assert all(isinstance(r, Rejection) for r in PIECEWISE | RESCUABLE | GAP_FILLING)
    assert "too wide" in GAP_FILLING and Rejection("too wide") is Rejection.TOO_WIDE
    assert fills_gaps((Rejection.TOO_WIDE, Rejection.ROUGH))
    assert not fills_gaps((Rejection.TOO_WIDE, Rejection.WATER)) and not fills_gaps((Rejection.ROUGH,))


def test_split_at_a_corner_only():
    t = np.arange(0, 40, 1.0)
    corner = np.r_[np.column_stack([np.zeros_like(t), t]), np.column_stack([t[1:], np.full(39, 39.0)])]
    pieces = split_at_salient_points(corner)
    assert len(pieces) == 2
    np.testing.assert_array_equal(pieces[0][-1], pieces[1][0])
    assert pieces[0][-1].tolist() == pytest.approx([0, 39], abs=1.01)
    theta = np.linspace(0, np.pi / 2, 200)  # a smooth quarter circle of radius 60 px
    arc = np.column_stack([60 * np.sin(theta), 60 * np.cos(theta)])
    assert len(split_at_salient_points(arc)) == 1


def test_road_accepted_river_rejected_as_too_wide():
    img = _background((160, 300))
    yy = np.arange(160)[:, None]
    img += 0.25 * (np.abs(yy - 40) < 1.25)  # a 2.5 px (10 m) light road
    img -= 0.2 * (np.abs(yy - 110) < 4.0)  # an 8 px (32 m) dark river
    segs, _ = _run(img)
    accepted = [s for s in segs if s.accepted]
    assert accepted and all(abs(np.median(s.rc[:, 0]) - 40) < 1.5 for s in accepted)
    assert sum(s.scores.length_px for s in accepted) > 250
    river = [s for s in segs if abs(np.median(s.rc[:, 0]) - 110) < 3]
    assert all(not s.accepted for s in river)
    assert any(Rejection.TOO_WIDE in s.reasons for s in river)
    road = accepted[0].scores
    assert road.polarity == 1 and road.width_m == pytest.approx(10, abs=4)


def _near(segs, row, tol=2.0):
    return [s for s in segs if abs(np.median(s.rc[:, 0]) - row) < tol]


def test_river_bank_rejected_as_water_and_road_in_forest_kept():
    """The light bank between water and a dark forest looks like a road through the forest."""
    rng = np.random.default_rng(3)
    img = np.full((200, 300), 0.15, np.float32) + rng.normal(0, 0.02, (200, 300)).astype(np.float32)
    yy = np.arange(200)[:, None]
    img += 0.25 * (np.abs(yy - 40) < 1.25)  # a 10 m light road through the forest
    img[120:126] = 0.03 + rng.normal(0, 0.01, (6, 300))  # 24 m of water below ...
    img += 0.25 * (np.abs(yy - 118) < 1.25)  # ... its light bank
    segs, _ = _run(img)
    bank, road = _near(segs, 118), _near(segs, 40)
    assert bank and all(not s.accepted and Rejection.WATER in s.reasons for s in bank)
    assert bank[0].scores.water_side < 0.06
    assert bank[0].scores.water_other_side > 2.5 * bank[0].scores.water_side
    assert road and any(s.accepted for s in road) and all(Rejection.WATER not in s.reasons for s in road)
    # the test is what rejects the bank: without it the bank is a road
    segs, _ = _run(img, water={"max_level": 0.0})
    assert any(s.accepted for s in _near(segs, 118))


@pytest.mark.parametrize("dark, land, bank", [(0.03, 0.105, True), (0.035, 0.11, False)])
def test_bank_beside_a_dark_forest_is_water_a_road_by_a_shadow_is_not(dark, land, bank):
    """The land side of a bank may be forest, 2.3 times the water; a shadowed slope is nearer 2.1."""
    rng = np.random.default_rng(3)
    img = np.full((200, 300), land, np.float32) + rng.normal(0, 0.02, (200, 300)).astype(np.float32)
    img[120:140] = dark + rng.normal(0, 0.01, (20, 300))  # 80 m of water, or a slope's shadow
    img += 0.25 * (np.abs(np.arange(200)[:, None] - 118) < 1.25)  # the light line along it
    segs, _ = _run(img)
    line = _near(segs, 118)
    assert line and line[0].scores.water_side < 0.06
    ratio = line[0].scores.water_other_side / line[0].scores.water_side
    assert (ratio > 2.2) is bank
    assert all((Rejection.WATER in s.reasons) is bank for s in line)
    # the earlier bound of 2.5 kept both
    assert all(Rejection.WATER not in s.reasons for s in _near(_run(img, water={"side_ratio": 2.5})[0], 118))


def test_light_road_between_dark_fields_is_not_a_bank():
    """A scene dark all over: a side at 0.05 is not water when the other side is not much brighter."""
    rng = np.random.default_rng(5)
    img = np.full((160, 300), 0.08, np.float32) + rng.normal(0, 0.01, (160, 300)).astype(np.float32)
    img[:80] = 0.05 + rng.normal(0, 0.01, (80, 300))
    yy = np.arange(160)[:, None]
    img += 0.3 * (np.abs(yy - 80) < 1.25)
    segs, _ = _run(img)
    road = _near(segs, 80)
    assert road and road[0].scores.water_side < 0.06
    assert all(Rejection.WATER not in s.reasons for s in road) and any(s.accepted for s in road)


def test_water_line_rejected_but_asphalt_and_a_bridge_kept():
    rng = np.random.default_rng(4)
    img = _background((240, 300), seed=4)
    yy, xx = np.arange(240)[:, None], np.arange(300)[None, :]
    img[np.broadcast_to(np.abs(yy - 40) < 2.0, img.shape)] = 0.02  # a 16 m channel of water
    img -= 0.25 * (np.abs(yy - 90) < 1.25)  # a 10 m asphalt road
    img[140:230] = 0.03 + rng.normal(0, 0.01, (90, 300))  # a wide river ...
    img[140:230] += 0.5 * (np.abs(xx - 150) < 1.25)  # ... and a bridge over it
    segs, _ = _run(img)
    water = _near(segs, 40)
    assert water and all(not s.accepted and Rejection.WATER in s.reasons for s in water)
    assert water[0].scores.water_centre < 0.08
    assert any(s.accepted for s in _near(segs, 90))
    bridge = [s for s in segs if abs(np.median(s.rc[:, 1]) - 150) < 2 and np.median(s.rc[:, 0]) > 150]
    assert bridge and all(Rejection.WATER not in s.reasons for s in bridge)
    assert sum(s.scores.length_px for s in bridge if s.accepted) > 50


def test_bad_verge_bounds_refused():
    for bad in ({"dip_m": (10.0, 4.0)}, {"smooth": -0.01}, {"forest": -0.01}):
        with pytest.raises(InvalidParameterError, match="verge"):
            _params(verge=bad)


def test_bad_water_band_refused():
    with pytest.raises(InvalidParameterError):
        _params(water={"band_m": (10.0, 5.0)})
    with pytest.raises(InvalidParameterError):
        _params(water={"side_ratio": 0.5})


def test_dark_wide_one_sided_band_rejected_when_asked():
    """A 16 m dark band with a field on one side and a darker forest on the other: a shadow, not a road."""
    img = _background((200, 300), seed=6)
    yy = np.arange(200)[:, None]
    img[np.broadcast_to((yy >= 48) & (yy < 52), img.shape)] = 0.2  # the dark band (4 px)
    img[np.broadcast_to(yy >= 52, img.shape)] -= 0.1  # the darker side beyond it
    img -= 0.25 * (np.abs(yy - 150) < 2.0)  # a dark 16 m road with a field on both sides
    segs, _ = _run(img, one_sided={"max_width_dark_m": 14.0})
    band, road = _near(segs, 50), _near(segs, 150)
    assert band and all(Rejection.ONE_SIDED_AND_WIDE in s.reasons for s in band)
    assert band[0].scores.sidedness < 0.85 and band[0].scores.width_m >= 14
    assert road and any(s.accepted for s in road)
    segs, _ = _run(img)  # the bound is off by default: the band passes the other tests
    assert any(s.accepted for s in _near(segs, 50))


def test_furrows_rejected_as_repeated_structure():
    img = _background((300, 300))
    xx = np.arange(300)[None, :]
    img[100:200, 100:200] += (0.15 * ((xx % 5) < 2))[:, 100:200]  # a field furrowed every 5 px (20 m)
    segs, _ = _run(img)
    assert segs
    accepted_length = sum(s.scores.length_px for s in segs if s.accepted)
    total = sum(s.scores.length_px for s in segs)
    assert accepted_length < 0.1 * total
    assert any(Rejection.REPEATED_STRUCTURE in s.reasons for s in segs)


def test_step_edge_rejected():
    img = _background((120, 200))
    img[60:] += 0.3
    segs, _ = _run(img)
    assert not any(s.accepted and abs(np.median(s.rc[:, 0]) - 60) < 4 for s in segs)


def test_road_along_a_field_edge_kept():
    """A light road 6 px from a step (forest to field): unequal far sides, but two near sides.

    The far-background asymmetry test alone (the filter before sidedness) loses it."""
    img = _background((120, 300), seed=3)
    yy = np.arange(120)[:, None]
    img += np.where(yy >= 46, 0.3, 0.0).astype(np.float32)  # the field is brighter than the forest
    img += 0.3 * (np.abs(yy - 40) < 1.25)  # the road, in the forest, beside its edge
    segs, _ = _run(img)
    road = [s for s in segs if abs(np.median(s.rc[:, 0]) - 40) < 1.5]
    assert sum(s.scores.length_px for s in road if s.accepted) > 250
    assert all(s.scores.sidedness > 0.5 for s in road if s.accepted)
    old, _ = _run(img, edge={"max_asymmetry": 1.0, "min_sidedness": -np.inf})
    assert sum(s.scores.length_px for s in old if s.accepted and abs(np.median(s.rc[:, 0]) - 40) < 1.5) < 100


@pytest.mark.parametrize(("waived", "accepted"), [(np.inf, False), (0.9, True)])
def test_a_frontage_road_beside_a_brighter_road_is_not_an_edge_when_clearly_two_sided(waived, accepted):
    """A light road 7 px (28 m) from a brighter main road: the main road fills one far band, so
    the far-background asymmetry is over 3; the near sides show a line (sidedness 0.98)."""
    img = _background((140, 300), seed=5)
    yy = np.arange(140)[:, None]
    img += 0.25 * (np.abs(yy - 50) < 1.25)  # the frontage road, 10 m
    img += 0.35 * (np.abs(yy - 57) < 1.5)  # the main road, 12 m
    segs, _ = _run(img, edge={"asymmetry_waived_sidedness": waived})
    frontage = _near(segs, 50)
    assert frontage and all(s.scores.asymmetry > 3.0 and s.scores.sidedness > 0.9 for s in frontage)
    assert (sum(s.scores.length_px for s in frontage if s.accepted) > 250) == accepted
    assert all(s.reasons == (Rejection.EDGE,) for s in frontage if not s.accepted)


def test_a_step_edge_stays_an_edge_with_the_asymmetry_waived():
    img = _background((120, 200))
    img[60:] += 0.3
    segs, _ = _run(img, edge={"asymmetry_waived_sidedness": 0.9})
    assert not any(s.accepted and abs(np.median(s.rc[:, 0]) - 60) < 4 for s in segs)


def test_rough_line_along_a_field_boundary_rejected_when_asked():
    """A chain of light crowns (a hedge) on a field boundary: rough and not clearly two-sided.

    Light lines may be rougher than dark ones (cars, patches), so only the
    one-sided-and-rough test catches it; a clean road beside it is kept."""
    img = _background((160, 300), seed=5)
    yy, xx = np.mgrid[:160, :300]
    img += np.where(yy >= 61, 0.08, 0.0).astype(np.float32)
    rng = np.random.default_rng(1)
    for c in np.arange(10, 290, 1.3):
        c, d = c + rng.uniform(-0.6, 0.6), rng.uniform(0.2, 0.28)
        img += (d * np.exp(-((yy - 59.5) ** 2 + (xx - c) ** 2) / (2 * 0.7 ** 2))).astype(np.float32)
    img += 0.3 * (np.abs(yy - 120) < 1.25)  # a road in the field

    def on(segs, row):
        return [s for s in segs if abs(np.median(s.rc[:, 0]) - row) < 3 and s.scores.length_px > 20]
    loose, _ = _run(img)
    assert any(s.accepted for s in on(loose, 59.5))
    strict, _ = _run(img, one_sided={"max_roughness": 0.08})
    hedge = on(strict, 59.5)
    assert hedge and not any(s.accepted for s in hedge)
    assert all(Rejection.ONE_SIDED_AND_ROUGH in s.reasons for s in hedge)
    assert sum(s.scores.length_px for s in on(strict, 120) if s.accepted) > 250


def test_narrow_noisy_road_kept_by_the_narrow_slack():
    """A 1.2 px road in noise: its profile averages little across, so noise alone makes it rough."""
    img = _background((120, 300), seed=7, noise=0.04)
    yy = np.arange(120)[:, None]
    img += 0.12 * (np.abs(yy - 60.3) < 0.6)

    def road(segs):
        return [s for s in segs if abs(np.median(s.rc[:, 0]) - 60.3) < 1.5 and s.scores.length_px > 20]
    strict, _ = _run(img, roughness={"narrow_factor": 1.0})
    assert road(strict) and not any(s.accepted for s in road(strict))
    assert all(Rejection.ROUGH in s.reasons for s in road(strict))
    kept, _ = _run(img)
    assert sum(s.scores.length_px for s in road(kept) if s.accepted) > 250
    assert all(s.scores.width_m / 4.0 < SemanticFilterParams().roughness.narrow_px for s in road(kept))


def test_short_and_rough_segs_rejected():
    rng = np.random.default_rng(4)
    img = _background((100, 100))
    for _ in range(40):  # scattered blobs: short, random clutter
        r, c = rng.integers(5, 95, 2)
        img[r:r + 2, c:c + 3] += 0.3
    segs, _ = _run(img)
    assert not any(s.accepted for s in segs)


def test_empty_and_bad_inputs():
    img = _background((50, 50))
    lm = line_mask(img)
    assert semantic_filter([], img, lm, resolution_m=4.0) == []
    with pytest.raises(InvalidInputError):
        semantic_filter([], img[:10], lm, resolution_m=4.0)
    with pytest.raises(InvalidParameterError):
        semantic_filter([], img, lm, resolution_m=0)
    with pytest.raises(InvalidParameterError):
        _params(width={"min_m": 20, "max_m": 10})


def test_inputs_not_modified():
    img = _background((160, 300))
    img += 0.25 * (np.abs(np.arange(160)[:, None] - 40) < 1.25)
    lm = line_mask(img)
    path = RPath(nodes=np.arange(200), rc=np.column_stack([np.full(200, 40.0), np.arange(50, 250.0)]))
    before_img, before_rc = img.copy(), path.rc.copy()
    semantic_filter([path], img, lm, resolution_m=4.0)
    np.testing.assert_array_equal(img, before_img)
    np.testing.assert_array_equal(path.rc, before_rc)


def _run_fine(img, fine, fine_noise=0.0, **kw):
    lm = line_mask(img)
    f = spanning_forest(lm.mask, tangent=lm.tangent, polarity=lm.polarity)
    rc = f.points + lm.offset[:, f.points[:, 0], f.points[:, 1]].T
    paths = parse_paths(f, rc=rc, intensity=img[f.points[:, 0], f.points[:, 1]])
    return semantic_filter(paths, img, lm, resolution_m=4.0, params=_params(**kw),
                           fine=fine, fine_noise=fine_noise)


def _crown_scene():
    """Three smooth lines at 4 m (dark at rows 40 and 100, light at 140); at 2 m, rows 40 and 140
    are chains of crowns (mottled every 9 m), row 100 stays smooth."""
    img = _background((160, 300), seed=2)
    yy = np.arange(160)[:, None]
    for row, sign in ((40, -1), (100, -1), (140, 1)):
        img += sign * 0.3 * (np.abs(yy - row) < 1.25)
    fine = np.kron(img, np.ones((2, 2), np.float32))
    fine += _crowns(40) - _crowns(140)
    return img, fine


@functools.lru_cache(maxsize=1)
def _mottle():
    """Crowns every 4.5 px (9 m) across the 600 columns of the fine image (read-only)."""
    rng = np.random.default_rng(0)
    fx = np.arange(600)
    mottle = np.zeros(600, np.float32)
    for c in np.arange(4, 596, 4.5):
        c, d = c + rng.uniform(-0.6, 0.6), rng.uniform(0.1, 0.3)
        mottle = np.maximum(mottle, d * np.exp(-((fx - c) ** 2) / (2 * 1.5 ** 2)).astype(np.float32))
    mottle.setflags(write=False)
    return mottle


def _crowns(row):
    """On the 320 × 600 fine image: the crowns along LD row `row`, 0 elsewhere."""
    return np.where(np.abs(np.arange(320)[:, None] - (2 * row + 0.5)) < 2.5, _mottle()[None, :], 0)


def _line(segs, row):
    return [s for s in segs if abs(np.median(s.rc[:, 0]) - row) < 2 and s.scores.length_px > 50]


def test_dark_crown_row_rejected_as_textured_on_the_finer_image():
    img, fine = _crown_scene()
    segs = _run_fine(img, fine, texture={"max": 0.03})
    row = _line(segs, 40)
    assert row and all(s.reasons == (Rejection.TEXTURED,) for s in row)
    assert all(s.scores.texture > 0.03 for s in row)
    for r in (100, 140):  # the smooth dark road, and light crowns (light lines are not vegetation)
        assert _line(segs, r) and all(s.accepted for s in _line(segs, r))
    # without the finer image, or with the test off, all three lines are kept
    for segs in (_run_fine(img, None, texture={"max": 0.03}), _run_fine(img, fine)):
        assert all(s.accepted for r in (40, 100, 140) for s in _line(segs, r))
    assert all(np.isnan(s.scores.texture) for s in _run_fine(img, None, texture={"max": 0.03}))
    # a row shorter than texture.min_length_m is not judged (a canopy patch over a road)
    short = _run_fine(img, fine, texture={"max": 0.03, "min_length_m": 1300})
    assert all(s.accepted for s in _line(short, 40))


def test_pixel_noise_alone_does_not_make_a_road_textured():
    img, _ = _crown_scene()
    noisy = np.kron(img, np.ones((2, 2), np.float32)) \
        + np.random.default_rng(5).normal(0, 0.12, (320, 600)).astype(np.float32)
    road = _line(_run_fine(img, noisy, texture={"max": 0.03}), 100)
    assert road and all(s.scores.texture > 0.03 for s in road)  # the noise alone reaches the bound...
    assert all(s.reasons == (Rejection.TEXTURED,) for s in road)
    kept = _line(_run_fine(img, noisy, fine_noise=0.12, texture={"max": 0.03}), 100)
    assert kept and all(s.accepted for s in kept)  # ...but not twice what the noise level predicts


def _striped_track(half_px=0.6):
    """A dark track at row 40 whose contrast swings ±60 % every 12 px (48 m) as field stripes cross it,
    and a plain one at row 100; the fine image is the coarse one doubled, smooth at crown scale."""
    img = _background((160, 300), seed=2, noise=0.01)
    yy, xx = np.mgrid[:160, :300]
    img -= 0.10 * (1 + 0.6 * np.sin(2 * np.pi * xx / 12.0)) * (np.abs(yy - 40.3) < half_px)
    img -= 0.10 * (np.abs(yy - 100.3) < 0.6)
    return img, np.kron(img, np.ones((2, 2), np.float32))


def test_narrow_dark_track_across_stripes_is_not_rough_a_crown_row_or_a_wide_line_is():
    img, fine = _striped_track()
    plain = _run_fine(img, fine, texture={"max": 0.025})
    track = _line(plain, 40)
    assert track and all(s.reasons == (Rejection.ROUGH,) for s in track)
    assert all(s.scores.width_m / 4.0 < SemanticFilterParams().roughness.narrow_px and s.scores.snr > 3.0
               and s.scores.texture < 0.025 for s in track)
    assert _line(plain, 100) and all(s.accepted for s in _line(plain, 100))
    kept = _line(_run_fine(img, fine, texture={"max": 0.025}, track={"min_snr": 3.0}), 40)
    assert kept and all(s.accepted for s in kept) and sum(s.scores.length_px for s in kept) > 250
    # not when its line response is weaker than the bound, nor beyond the roughness bound
    for track in ({"min_snr": 20.0}, {"min_snr": 3.0, "max_roughness": 0.2}):
        segs = _line(_run_fine(img, fine, texture={"max": 0.025}, track=track), 40)
        assert all(Rejection.ROUGH in s.reasons for s in segs)
    # not without the finer image (no texture measured) ...
    assert all(Rejection.ROUGH in s.reasons for s in _line(_run_fine(img, None, texture={"max": 0.025},
                                                             track={"min_snr": 3.0}), 40))
    # ... nor when that image shows crowns along it, nor for a 12 m line
    row = _line(_run_fine(img, fine + _crowns(40), texture={"max": 0.025}, track={"min_snr": 3.0}), 40)
    assert row and all(Rejection.ROUGH in s.reasons and Rejection.TEXTURED in s.reasons for s in row)
    two, two_fine = _striped_track(half_px=1.0)  # 2 px: measured 8 m, a little wider than roughness.narrow_px
    row = _line(_run_fine(two, two_fine, texture={"max": 0.025}, track={"min_snr": 3.0}), 40)
    assert row and all(s.accepted and s.scores.width_m == pytest.approx(8.0) for s in row)
    wide, wide_fine = _striped_track(half_px=1.6)
    row = _line(_run_fine(wide, wide_fine, texture={"max": 0.025}, track={"min_snr": 3.0}), 40)
    assert row and all(s.reasons == (Rejection.ROUGH,) and s.scores.width_m >= 8.0 for s in row)
    with pytest.raises(InvalidParameterError):
        _params(track={"min_snr": -1.0})


def test_fine_image_must_be_twice_the_image():
    img = _background((50, 50))
    lm = line_mask(img)
    with pytest.raises(InvalidInputError, match="twice"):
        semantic_filter([RPath(nodes=np.arange(2), rc=np.array([[10.0, 10.0], [10.0, 40.0]]))], img, lm,
                        resolution_m=4.0,
                        fine=np.zeros((60, 100), np.float32))
    with pytest.raises(InvalidParameterError):
        _params(texture={"max": 0})
    with pytest.raises(InvalidParameterError):
        _params(texture={"band_m": (6.0, 1.5)})


#: Mean cross profile (LD px → stretch) of a lit verge between a forest (negative side) and a
#: dark asphalt road (positive side, its far verge in shade), as measured on the rural scenes
VERGE = {-6: 0.17, -5: 0.18, -4: 0.26, -3: 0.24, -2: 0.13, -1: 0.27, 0: 0.43, 1: 0.27, 2: 0.12, 3: 0.15,
         4: 0.17, 5: 0.14, 6: 0.13}


def _verge_scene(mottled_forest=True, mottled_road=False):
    rng = np.random.default_rng(0)
    offs = sorted(VERGE)
    col = np.interp(np.arange(160) - 60, offs, [VERGE[k] for k in offs])
    img = (np.repeat(col[:, None], 300, axis=1) + rng.normal(0, 0.004, (160, 300))).astype(np.float32)
    fine = np.kron(img, np.ones((2, 2), np.float32))
    fy, fx = np.mgrid[:320, :600]
    crowns = (0.06 * np.sin(fx / 1.6 + 3 * np.sin(fy / 5.0))).astype(np.float32)
    row = (fy + 0.5) / 2 - 0.5 - 60  # LD row offset of each fine row from the verge
    fine += np.where((row <= -1.5) & mottled_forest, crowns, 0)
    fine += np.where((row >= 1.5) & mottled_road, crowns, 0)
    return img, fine


def test_a_lit_verge_moves_onto_the_smooth_dark_road_beside_it():
    img, fine = _verge_scene()
    verge = [s for s in _run_fine(img, fine, texture={"max": 0.03})
             if s.accepted and s.scores.polarity > 0 and s.scores.length_px > 250]
    assert verge and all(1.5 <= s.scores.shift_px <= 2.5 for s in verge)
    assert all(abs(np.median(s.rc[:, 0]) - 62) < 0.6 for s in verge)  # on the road's dark centre
    # not when both sides are mottled (a light line between two stands), without the finer image,
    # without the texture test, or when asked not to
    for segs in (_run_fine(*_verge_scene(mottled_road=True), texture={"max": 0.03}),
                 _run_fine(img, None, texture={"max": 0.03}), _run_fine(img, fine),
                 _run_fine(img, fine, texture={"max": 0.03}, verge={"shift": False})):
        light = [s for s in segs if s.accepted and s.scores.polarity > 0 and s.scores.length_px > 250]
        assert light and all(s.scores.shift_px == 0 and abs(np.median(s.rc[:, 0]) - 60) < 0.6 for s in light)


def _corridor_scene(mottled=True, surround=0.15):
    """A forest road at 4 m: forest | lit verge | dark road | lit verge | forest, the verges 1 px
    wide 2 px from the road's centre (row 80), the road as dark as the forest; at 2 m the
    forest beyond 3.5 px is mottled."""
    rng = np.random.default_rng(0)
    off = np.arange(160) - 80.0
    prof = surround + 0.3 * np.exp(-((np.abs(off) - 2.0) ** 2) / (2 * 0.5 ** 2))
    img = (np.repeat(prof[:, None], 300, axis=1) + rng.normal(0, 0.004, (160, 300))).astype(np.float32)
    fine = np.kron(img, np.ones((2, 2), np.float32))
    fy, fx = np.mgrid[:320, :600]
    crowns = (0.06 * np.sin(fx / 1.6 + 3 * np.sin(fy / 5.0))).astype(np.float32)
    row = (fy + 0.5) / 2 - 0.5 - 80
    return img, fine + np.where((np.abs(row) >= 3.5) & mottled, crowns, 0)


def _road_at(segs, row=80):
    return [s for s in segs if s.scores.length_px > 100 and abs(np.median(s.rc[:, 0]) - row) < 1.5
            and s.scores.polarity < 0]


def test_a_dark_road_between_lit_verges_in_a_forest_is_a_corridor():
    img, fine = _corridor_scene()
    road = _road_at(_run_fine(img, fine, texture={"max": 0.03}, corridor={"min_ridges": 0.1}))
    assert road and all(s.accepted for s in road)
    assert all(s.scores.corridor_ridges > 0.2 and s.scores.corridor_far_texture > 0.025 for s in road)
    # no darker than the forest, it fails the far-background tests without the rule
    plain = _road_at(_run_fine(img, fine, texture={"max": 0.03}))
    assert plain and not any(s.accepted for s in plain)
    assert all(Rejection.INCONSISTENT_CONTRAST in s.reasons for s in plain)


@pytest.mark.parametrize(("mottled", "surround"), [(False, 0.15), (True, 0.45)])
def test_no_corridor_without_a_mottled_dark_forest_beyond_the_verges(mottled, surround):
    # smooth far sides (the strip between two light roads) or bright ones (a suburb's lawns)
    img, fine = _corridor_scene(mottled=mottled, surround=surround)
    road = _road_at(_run_fine(img, fine, texture={"max": 0.03}, corridor={"min_ridges": 0.1}))
    assert road and not any(s.accepted for s in road)


@pytest.mark.parametrize(("piece_px", "accepted_from"), [(100.0, 336), (0.0, None)])
def test_a_long_road_one_sided_along_a_forest_is_judged_again_in_pieces(piece_px, accepted_from):
    # a dark road along row 60, with a forest as dark as the road above it for its first 300 px: as
    # a whole it stands out from one side only and is an edge; in pieces of at most 100 px the
    # last one, clear of the forest, is a road
    img = _background((120, 420), seed=5)
    yy, xx = np.mgrid[:120, :420]
    img -= 0.25 * ((yy < 58) & (xx < 300))
    img -= 0.25 * (np.abs(yy - 60) < 1.25)
    rc = np.column_stack([np.full(420, 60.0), np.arange(420.0)])
    segs = semantic_filter([RPath(np.zeros(420, np.int64), rc)], img, line_mask(img), resolution_m=4.0,
                           params=_params(pieces={"max_px": piece_px}))
    accepted = [s for s in segs if s.accepted]
    assert all(set(s.reasons) == {Rejection.EDGE} for s in segs if not s.accepted)
    if accepted_from is None:
        assert len(segs) == 1 and not accepted
    else:
        assert len(segs) == 5 and len(accepted) == 1
        assert accepted[0].rc[0, 1] == pytest.approx(accepted_from, abs=2) and accepted[0].rc[-1, 1] == 419
        # the pieces cover the seg once: each cut point ends one piece and starts the next
        assert sum(s.scores.length_px for s in segs) == pytest.approx(419, abs=0.5)


def test_piece_bounds_are_checked():
    with pytest.raises(InvalidParameterError, match="pieces"):
        _params(pieces={"max_px": -1.0})
