"""Labelled synthetic scenes: the training images of the built-in scene-sketch model.

The paper trained its classification tree on "seven training images
representing sky, stone, river/lake, grass and tree/forest" (Appendix 3
§4.4, Figure 9). We draw such images instead of shipping photographs: a
ground-level landscape with a sky above a wavy horizon (gradient, clouds or
overcast), a mountain ridge of rock, fields of grass and clumps of trees
that cross the horizon, a lake with ripples and glints, and buildings,
walls and roads, each region's texture drawn from the statistics that the
4 × 4-block features can see (colour, and variance at the scale of a block).
Every pixel's label is known. The scenes are deterministic in their seed.

:func:`synthetic_scene` makes one; :func:`class_patch` one texture alone
(what the tests classify).
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["class_patch", "synthetic_scene"]

SKY, WATER, VEGETATION, ROCK, MANMADE = 1, 2, 3, 4, 5


def _noise(rng: np.random.Generator, shape: tuple[int, int], sigma: float) -> np.ndarray:
    """Gaussian-blurred white noise of unit standard deviation."""
    n = rng.standard_normal(shape).astype(np.float32)
    if sigma > 0.3:
        n = np.asarray(cv2.GaussianBlur(n, (0, 0), sigma), np.float32)
    return np.asarray(n / max(float(n.std()), 1e-6), np.float32)


def _fractal(rng: np.random.Generator, shape: tuple[int, int], scales: tuple[float, ...] = (0.6, 1.5, 4, 10),
             beta: float = 0.5) -> np.ndarray:
    """Sum of noise octaves (weight ∝ scale^beta), unit standard deviation."""
    out = sum(s ** beta * _noise(rng, shape, s) for s in scales)
    return np.asarray(out / max(float(np.std(out)), 1e-6), np.float32)


def _colour(rng: np.random.Generator, lo: tuple[float, float, float],
            hi: tuple[float, float, float]) -> np.ndarray:
    return rng.uniform(np.asarray(lo, np.float32), np.asarray(hi, np.float32)).astype(np.float32)


def _sky(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    h, w = shape
    if rng.random() < 0.35:   # overcast
        top = _colour(rng, (165, 170, 180), (225, 228, 238))
        bottom = np.minimum(top + rng.uniform(0, 20), 250)
    else:
        top = _colour(rng, (30, 80, 160), (110, 160, 240))
        bottom = np.minimum(top + _colour(rng, (40, 40, 10), (110, 90, 30)), 250)
    t = np.linspace(0, 1, h, dtype=np.float32)[:, None, None]
    img = np.broadcast_to(top * (1 - t) + bottom * t, (h, w, 3)).copy()
    cover = rng.uniform(0.0, 0.6)
    clouds = np.clip((_noise(rng, shape, rng.uniform(6, 16)) - (1.2 - 2 * cover)) * 0.8, 0, 1)[..., None]
    img = img * (1 - 0.8 * clouds) + rng.uniform(215, 250) * 0.8 * clouds
    return img + rng.uniform(0.3, 1.5) * _noise(rng, shape, 0.0)[..., None]


def _water(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    h = shape[0]
    base = _colour(rng, (15, 50, 70), (90, 130, 175))
    if rng.random() < 0.3:
        base = np.full(3, rng.uniform(60, 130), np.float32) + _colour(rng, (-5, 0, 5), (5, 10, 20))
    noise = rng.standard_normal(shape).astype(np.float32)
    ripples = np.asarray(cv2.GaussianBlur(noise, (0, 0), sigmaX=rng.uniform(4, 9),
                                          sigmaY=rng.uniform(0.6, 1.2)), np.float32)
    ripples /= max(float(ripples.std()), 1e-6)
    t = np.linspace(0, 1, h, dtype=np.float32)[:, None, None]
    img = base * (1.1 - 0.25 * t) + rng.uniform(4, 14) * ripples[..., None]
    glints = rng.random(shape) < rng.uniform(0.0, 0.004)
    img[glints] = rng.uniform(200, 250)
    return img


def _vegetation(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    if rng.random() < 0.5:   # grass
        base = _colour(rng, (60, 100, 25), (150, 190, 85))
        amp = rng.uniform(14, 30)
    else:                    # trees
        base = _colour(rng, (15, 40, 10), (70, 115, 55))
        amp = rng.uniform(18, 40)
    shade = _fractal(rng, shape)[..., None]
    leaves = _noise(rng, shape, 0.7)[..., None]
    tint = _colour(rng, (0.75, 1.0, 0.6), (1.0, 1.0, 0.9))
    img = base * (1 + 0.35 * shade * tint) + amp * 0.6 * leaves * tint
    return np.asarray(img)


def _rock(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    kind = rng.integers(4)
    base = [_colour(rng, (105, 80, 55), (170, 130, 100)),      # earth
            np.full(3, rng.uniform(95, 175), np.float32) + _colour(rng, (-6, -6, -6), (8, 6, 4)),  # grey rock
            _colour(rng, (175, 150, 105), (225, 195, 150)),    # sand
            _colour(rng, (130, 70, 45), (180, 110, 75))][kind]  # red earth
    img = base * (1 + 0.12 * _fractal(rng, shape, (1.0, 3.0, 8.0, 20.0), 0.8)[..., None])
    img += rng.uniform(6, 18) * _noise(rng, shape, 0.6)[..., None]
    cracks = np.abs(_noise(rng, shape, 2.5)) < rng.uniform(0.0, 0.05)
    img[cracks] *= 0.6
    return np.asarray(img)


#: Facade colours: brick, concrete, render, paint (light blue and white are left to sky and water).
_PAINT = ((160, 70, 55), (185, 95, 70), (150, 150, 145), (200, 180, 140), (235, 215, 160), (120, 60, 70),
          (95, 95, 100), (210, 160, 120), (170, 40, 40))


def _manmade(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    h, w = shape
    colour = np.asarray(_PAINT[rng.integers(len(_PAINT))], np.float32) + rng.uniform(-15, 15, 3)
    img = np.broadcast_to(colour, (h, w, 3)).astype(np.float32).copy()
    pattern = rng.integers(3)
    yy, xx = np.mgrid[:h, :w]
    if pattern == 0:    # windows
        sx, sy = rng.integers(10, 24), rng.integers(12, 26)
        win = ((xx % sx) < sx * 0.5) & ((yy % sy) < sy * 0.55)
        img[win] = _colour(rng, (20, 25, 35), (90, 100, 120))
    elif pattern == 1:  # bricks, siding, panels
        period = rng.integers(3, 7)
        img[(yy % period) == 0] *= rng.uniform(0.55, 0.8)
        img[((xx + (yy // period) * period // 2) % rng.integers(6, 14)) == 0] *= rng.uniform(0.6, 0.85)
    else:               # road with markings
        img[:] = rng.uniform(55, 110)
        img[(np.abs(yy - h // 2) < 1) & ((xx // 12) % 2 == 0)] = 235
    img += rng.uniform(0.5, 2.5) * _noise(rng, shape, 0.0)[..., None]
    return img


_TEXTURES = {SKY: _sky, WATER: _water, VEGETATION: _vegetation, ROCK: _rock, MANMADE: _manmade}


def class_patch(label: int, *, seed: int, size: int = 64) -> np.ndarray:
    """(size, size, 3) uint8 texture of one class (1 sky … 5 man-made), camera blur and noise included."""
    rng = np.random.default_rng([seed, label, 7])
    return _camera(rng, _TEXTURES[label](rng, (size, size)))


def _camera(rng: np.random.Generator, img: np.ndarray) -> np.ndarray:
    out = cv2.GaussianBlur(img.astype(np.float32), (0, 0), rng.uniform(0.4, 0.9))
    out = out * rng.uniform(0.85, 1.15) + rng.uniform(0.5, 2.0) * rng.standard_normal(out.shape)
    return np.clip(out, 0, 255).astype(np.uint8)


def _ridge(rng: np.random.Generator, w: int, mean: float, amp: float) -> np.ndarray:
    line = np.cumsum(rng.standard_normal(w)) * amp / np.sqrt(w)
    line = cv2.GaussianBlur(line.astype(np.float32)[None], (0, 0), 3.0)[0]
    return np.asarray(mean + line - line.mean())


def _layout(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) label map: sky, mountain, fields, lake, trees, buildings."""
    h, w = shape
    lab = np.full(shape, VEGETATION if rng.random() < 0.6 else ROCK, np.uint8)
    yy, xx = np.mgrid[:h, :w]
    horizon = _ridge(rng, w, rng.uniform(0.3, 0.5) * h, 0.05 * h)
    lab[yy < horizon[None, :]] = SKY
    if rng.random() < 0.6:       # a mountain ridge
        ridge = _ridge(rng, w, horizon.mean() - rng.uniform(0.08, 0.2) * h, 0.25 * h)
        lab[(yy >= ridge[None, :]) & (yy < horizon[None, :])] = ROCK
    if rng.random() < 0.6:       # a lake below the horizon
        top = int(horizon.max()) + int(rng.integers(0, 15))
        depth = int(rng.uniform(0.12, 0.3) * h)
        lake = (yy >= top) & (yy < top + depth) & (np.abs(xx - rng.uniform(0, w)) < rng.uniform(0.3, 0.8) * w)
        lab[lake] = WATER
    for _ in range(int(rng.integers(0, 4))):  # soil/rock or grass patches on the ground
        cy, cx = rng.uniform(horizon.mean(), h), rng.uniform(0, w)
        blob = ((yy - cy) / rng.uniform(8, 30)) ** 2 + ((xx - cx) / rng.uniform(15, 60)) ** 2 < 1
        lab[blob & (lab != WATER) & (lab != SKY)] = ROCK if rng.random() < 0.5 else VEGETATION
    for _ in range(int(rng.integers(1, 5))):  # buildings standing on the horizon
        x0, bw = int(rng.uniform(0, w)), int(rng.uniform(20, 80))
        base = int(horizon[min(x0, w - 1)]) + int(rng.integers(2, 30))
        lab[max(base - int(rng.uniform(20, 80)), 0):base, x0:x0 + bw] = MANMADE
    if rng.random() < 0.5:       # a road or a wall across the ground
        y0 = int(rng.uniform(horizon.max() + 5, h - 10))
        lab[y0:y0 + int(rng.uniform(8, 30)), :] = MANMADE
    for _ in range(int(rng.integers(0, 5))):  # tree crowns crossing the horizon
        cy, cx, r = horizon.mean() + rng.uniform(-10, 10), rng.uniform(0, w), rng.uniform(8, 22)
        lab[((yy - cy) ** 2 + (xx - cx) ** 2 < r * r)] = VEGETATION
    return lab


def synthetic_scene(seed: int, *, shape: tuple[int, int] = (192, 256)) -> tuple[np.ndarray, np.ndarray]:
    """A labelled outdoor scene.

    Parameters
    ----------
    seed : int
        Everything follows from it.
    shape : (int, int)
        ``(H, W)``.

    Returns
    -------
    image : (H, W, 3) ndarray of uint8
        RGB.
    labels : (H, W) ndarray of uint8
        Codes of :data:`delineate.core.stereo.overlay.LABELS` (1–5).
    """
    rng = np.random.default_rng([seed, 1999])
    lab = _layout(rng, shape)
    img = np.zeros((*shape, 3), np.float32)
    for code in np.unique(lab):
        region = lab == code
        n_styles = 2 if code in (VEGETATION, ROCK, MANMADE) else 1
        styles = [_TEXTURES[int(code)](rng, shape) for _ in range(n_styles)]
        pick = _noise(rng, shape, 25.0) > 0 if n_styles > 1 else np.ones(shape, bool)
        tex = np.where(pick[..., None], styles[0], styles[-1])
        img[region] = tex[region]
    return _camera(rng, img), lab
