"""Rendering: deterministic noise, seamless strips, polarity of the palette."""

from __future__ import annotations

import numpy as np

from delineate.core.synth import make_layout
from delineate.core.synth.noise import block_normal, lattice_noise, rng, smooth_noise
from delineate.core.synth.palette import colour, make_style
from delineate.core.synth.render import Painter
from delineate.core.synth.scene import ORIGIN, scene_grids
from delineate.core.synth.surface import Surface
from delineate.core.synth.terrain import make_terrain


def test_rng_streams() -> None:
    a = rng(3, "x", 1).random(4)
    assert np.array_equal(a, rng(3, "x", 1).random(4))
    assert not np.array_equal(a, rng(3, "x", 2).random(4))
    assert not np.array_equal(a, rng(4, "x", 1).random(4))


def test_block_noise_does_not_depend_on_the_request() -> None:
    whole = block_normal(7, "t", -50, 400, 33, 2)
    part = block_normal(7, "t", 120, 260, 33, 2)
    assert np.array_equal(whole[:, 170:310], part)


def test_smooth_noise_is_seamless_and_unit() -> None:
    whole = smooth_noise(1, "s", 0, 300, 200, 2.5)
    a, b = smooth_noise(1, "s", 0, 137, 200, 2.5), smooth_noise(1, "s", 137, 300, 200, 2.5)
    assert np.allclose(np.concatenate([a, b], axis=1), whole, atol=1e-5)
    assert 0.8 < whole.std() < 1.2


def test_lattice_noise_smooth() -> None:
    z = lattice_noise(0, "z", (200, 300), (40.0,), (1.0,))
    second = np.abs(np.diff(z, 2, axis=1))
    assert second.max() < 0.02  # no fixed-point steps (they would stripe a hillshade)


def test_palette_polarities() -> None:
    fields = [colour(n, 1)[0] for n in ("crop", "ripe", "soil", "stubble", "meadow")]
    assert colour("asphalt", 1)[0] * 1.1 < min(fields) * 0.88
    assert colour("gravel", 1)[0] * 0.92 > max(fields) * 1.12
    assert colour("concrete", 3).shape == (3,)


def _painter(kind: str, size: int, res: float, rgb: bool = False) -> tuple[Painter, Surface]:
    image, dem = scene_grids(size, res)
    e = size * res
    layout = make_layout(kind, seed=2, extent_m=e, origin=(ORIGIN[0], ORIGIN[1] - e))
    style = make_style(kind, 2)
    terrain = make_terrain(layout, sun_azimuth=style.sun_azimuth,
                           sun_elevation=style.sun_elevation, shade_strength=style.shade_strength)
    return (Painter(layout, terrain, style, image, channels=3 if rgb else 1),
            Surface(layout, terrain, dem))


def test_strips_join_without_seams() -> None:
    painter, surface = _painter("rural", 256, 4.0, rgb=True)
    whole = painter.render(0, 256)
    parts = np.concatenate([painter.render(0, 100), painter.render(100, 256)], axis=1)
    assert whole.shape == (3, 256, 256) and whole.dtype == np.uint8
    assert np.array_equal(whole, parts)
    dem, dsm = surface.strip(0, 128)
    dem_a, dsm_a = surface.strip(0, 50)
    dem_b, dsm_b = surface.strip(50, 128)
    assert np.array_equal(dem, np.vstack([dem_a, dem_b]))
    assert np.array_equal(dsm, np.vstack([dsm_a, dsm_b]))


def test_pan_is_the_luma_structure_of_rgb() -> None:
    pan, _ = _painter("grid", 128, 4.0)
    rgb, _ = _painter("grid", 128, 4.0, rgb=True)
    a = pan.render(0, 128)[0].astype(float)
    b = rgb.render(0, 128).astype(float)
    luma = 0.299 * b[0] + 0.587 * b[1] + 0.114 * b[2]
    assert np.corrcoef(a.ravel(), luma.ravel())[0, 1] > 0.9


def test_coarse_resolution_renders() -> None:
    painter, _ = _painter("mountain", 128, 8.0)
    img = painter.render(0, 128)
    assert img.std() > 5.0
