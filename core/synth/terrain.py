"""Terrain of the synthetic scenes: a bare-earth height lattice, its hillshade, and sampling.

The terrain is computed once on a lattice of 4–32 m spacing covering the
scene with a margin; the DEM and DSM rasters and the image's hillshade are
sampled from it (bicubic for heights, bilinear for shading), strip by strip,
so that they agree wherever they are read and whatever their pixel size.

- rural: rolling fractal relief of some tens of metres, a shallow river valley;
- mountain: a valley floor along the river rising to slopes a few hundred
  metres high (``relief_m`` of the layout), with ridges and side valleys
  from fractal noise;
- grid: nearly flat.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from delineate.core.synth.layout import Layout
from delineate.core.synth.noise import lattice_noise

__all__ = ["Terrain", "make_terrain"]

_MARGIN = 200.0


@dataclass(frozen=True, eq=False)
class Terrain:
    """A height lattice, north-up.

    Attributes
    ----------
    z : (R, C) ndarray of float32
        Heights in metres; row 0 is the northernmost.
    x0, y0 : float
        Coordinates of node ``(0, 0)`` (north-west corner).
    spacing : float
        Node spacing, metres.
    shade : (R, C) ndarray of float32
        Illumination factor (1 on flat ground) for the scene's sun.
    """

    z: np.ndarray
    x0: float
    y0: float
    spacing: float
    shade: np.ndarray

    def _maps(self, xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        mc = ((np.asarray(xs, np.float64) - self.x0) / self.spacing).astype(np.float32)
        mr = ((self.y0 - np.asarray(ys, np.float64)) / self.spacing).astype(np.float32)
        return (np.broadcast_to(mc[None, :], (len(mr), len(mc))).copy(),
                np.broadcast_to(mr[:, None], (len(mr), len(mc))).copy())

    def heights(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Bare-earth heights on a grid of points (bicubic).

        Parameters
        ----------
        xs : (W,) ndarray
            Easting of the columns.
        ys : (H,) ndarray
            Northing of the rows.

        Returns
        -------
        (H, W) ndarray of float32
        """
        mc, mr = self._maps(xs, ys)
        return cv2.remap(self.z, mc, mr, cv2.INTER_CUBIC, borderMode=cv2.BORDER_REPLICATE)

    def illumination(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Hillshade factor on a grid of points (bilinear); arguments as :meth:`heights`."""
        mc, mr = self._maps(xs, ys)
        return cv2.remap(self.shade, mc, mr, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def _distance_to_lines(layout: Layout, shape: tuple[int, int], x0: float, y0: float,
                       dt: float) -> np.ndarray:
    """Distance in metres from each lattice node to the nearest river centreline."""
    if not layout.rivers:
        return np.full(shape, 1e6, np.float32)
    mask = np.full(shape, 255, np.uint8)
    for river in layout.rivers:
        c = np.asarray(river.geometry.coords)
        px = np.column_stack([(c[:, 0] - x0) / dt, (y0 - c[:, 1]) / dt])
        cv2.polylines(mask, [np.round(px * 16).astype(np.int32)], False, 0, 1, cv2.LINE_8, 4)
    return cv2.distanceTransform(mask, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * np.float32(dt)


def _octaves(e: float, dt: float, waves_m: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(max(w, 4.0 * dt) / dt for w in waves_m)


def _rural(layout: Layout, d: np.ndarray, shape: tuple[int, int], dt: float) -> np.ndarray:
    e = layout.bounds[2] - layout.bounds[0]
    waves = _octaves(e, dt, (max(e / 1.5, 800.0), max(e / 4, 400.0), 350.0, 150.0))
    n = lattice_noise(layout.seed, "terrain", shape, waves, (1.0, 0.5, 0.22, 0.08))
    z = 150.0 + layout.relief_m / 3.5 * n
    for river in layout.rivers[:1]:
        half = river.width_m / 2
        z -= 5.0 * np.exp(-((np.maximum(d - half, 0.0) / (half + 60.0)) ** 2))
    return z


def _mountain(layout: Layout, d: np.ndarray, shape: tuple[int, int], dt: float) -> np.ndarray:
    e = layout.bounds[2] - layout.bounds[0]
    h = layout.relief_m
    floor = 60.0 + (layout.rivers[0].width_m if layout.rivers else 0.0)
    de = np.maximum(d - floor, 0.0)
    base = h * (1.0 - np.exp(-de / (0.3 * e))) / (1.0 - math.exp(-1.0 / 0.6))
    waves = _octaves(e, dt, (e / 2.5, e / 6, e / 14, 120.0))
    ridges = lattice_noise(layout.seed, "terrain", shape, waves, (1.0, 0.55, 0.3, 0.06))
    rise = np.clip(de / 150.0, 0.0, 1.0)
    return 400.0 + base + 0.16 * h * ridges * rise + 1.5 * (1.0 - rise) * ridges


def _hillshade(z: np.ndarray, dt: float, azimuth: float, elevation: float,
               strength: float) -> np.ndarray:
    dz_dr, dz_dc = np.gradient(z.astype(np.float64), dt)
    gx, gy = dz_dc, -dz_dr  # east, north
    norm = np.sqrt(gx * gx + gy * gy + 1.0)
    az, el = math.radians(azimuth), math.radians(elevation)
    sun = (math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el))
    lit = np.clip((-gx * sun[0] - gy * sun[1] + sun[2]) / norm, 0.0, 1.0)
    return ((1.0 - strength) + strength * lit / sun[2]).astype(np.float32)


def make_terrain(layout: Layout, *, sun_azimuth: float, sun_elevation: float,
                 shade_strength: float) -> Terrain:
    """The terrain lattice of a layout, with its hillshade.

    Parameters
    ----------
    layout : Layout
    sun_azimuth, sun_elevation : float
        Degrees (azimuth clockwise from north).
    shade_strength : float
        0 (no shading) .. 1 (full Lambertian shading).

    Returns
    -------
    Terrain
    """
    left, bottom, right, top = layout.bounds
    e = right - left
    dt = float(np.clip(e / 1024.0, 4.0, 32.0))
    x0, y0 = left - _MARGIN, top + _MARGIN
    cols = math.ceil((e + 2 * _MARGIN) / dt) + 1
    rows = math.ceil((top - bottom + 2 * _MARGIN) / dt) + 1
    shape = (rows, cols)
    d = _distance_to_lines(layout, shape, x0, y0, dt)
    if layout.kind == "mountain":
        z = _mountain(layout, d, shape, dt)
    elif layout.kind == "rural":
        z = _rural(layout, d, shape, dt)
    else:
        z = 50.0 + 1.0 * lattice_noise(layout.seed, "terrain", shape,
                                       _octaves(e, dt, (e / 2, 300.0)), (1.0, 0.3))
    z = z.astype(np.float32)
    return Terrain(z, x0, y0, dt, _hillshade(z, dt, sun_azimuth, sun_elevation, shade_strength))
