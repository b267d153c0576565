"""The orthophoto of a layout, rendered strip by strip with bounded memory.

A strip is composed in world coordinates, bottom layer first: fields (tone,
furrows, patchiness, grain, faint boundaries), forest stands with their
shadows, the river with its banks, paved lots, buildings (gable roofs lit on
the sun side, shadows), road shoulders, bridge decks and road surfaces
(:mod:`delineate.core.synth.strokes`), then tree crowns with their shadows (the canopy
over roads among them); the terrain's hillshade modulates it all, a Gaussian
PSF blurs it, Gaussian sensor noise is added, and it is quantised to 8 bits.
Every source of randomness is a function of position (see
:mod:`delineate.core.synth.noise`), so strips join without seams and the image does
not depend on the strip height.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import shapely
from affine import Affine
from rasterio.features import rasterize
from shapely.geometry.base import BaseGeometry

from delineate.core.raster import Grid
from delineate.core.synth.brushes import road_strokes, water_strokes
from delineate.core.synth.layout import Building, Layout
from delineate.core.synth.noise import block_normal, lattice_noise, smooth_noise
from delineate.core.synth.palette import RenderStyle, colour
from delineate.core.synth.strokes import StripWindow, paint_strokes
from delineate.core.synth.terrain import Terrain

__all__ = ["Painter"]

_ROOFS = {"light": "roof_light", "dark": "roof_dark", "red": "roof_red", "grey": "roof_grey"}


def _roof_halves(b: Building, sun: np.ndarray) -> list[tuple[BaseGeometry, float]]:
    """The two planes of a gable roof with their lighting factors."""
    p = np.asarray(b.footprint.exterior.coords)[:4]
    m03, m12 = (p[0] + p[3]) / 2, (p[1] + p[2]) / 2
    a = shapely.Polygon([p[0], p[1], m12, m03])
    c = shapely.Polygon([m03, m12, p[2], p[3]])
    out_a = (p[0] + p[1]) / 2 - (m03 + m12) / 2  # outward direction of half a
    lit_a = float(np.dot(out_a, sun)) > 0
    return [(a, 1.12 if lit_a else 0.84), (c, 0.84 if lit_a else 1.12)]


class Painter:
    """Renders the orthophoto of a layout on an image grid, strip by strip.

    Parameters
    ----------
    layout : Layout
        In the grid's CRS coordinates.
    terrain : Terrain
        For the hillshade.
    style : RenderStyle
    grid : Grid
        The image grid (north-up).
    channels : {1, 3}
        Panchromatic or RGB.
    """

    def __init__(self, layout: Layout, terrain: Terrain, style: RenderStyle, grid: Grid, *,
                 channels: int) -> None:
        self.layout, self.terrain, self.style, self.grid = layout, terrain, style, grid
        self.channels = channels
        self.res = float(grid.transform.a)
        self.left, self.top = float(grid.transform.c), float(grid.transform.f)
        self.halo = math.ceil(3.0 * style.blur_sigma) + 2
        az = math.radians(style.sun_azimuth)
        self.sun = np.array([math.sin(az), math.cos(az)])
        self.strokes_water = water_strokes(layout, channels)
        self.strokes_roads = road_strokes(layout, channels, style)
        self._prepare_fields()
        self._prepare_objects()
        self._prepare_patchiness()

    # -- preparation ------------------------------------------------------------------------
    def _prepare_fields(self) -> None:
        fields = self.layout.fields
        c = self.channels
        self.field_geoms = [f.geometry for f in fields]
        self.field_tree = shapely.STRtree(self.field_geoms) if fields else None
        tone = np.zeros((c, len(fields) + 1), np.float32)
        tone[:, 0] = colour("meadow", c)
        k, fc, fs, ph, amp = (np.zeros(len(fields) + 1, np.float32) for _ in range(5))
        for i, f in enumerate(fields, start=1):
            tone[:, i] = colour(f.cover, c) * f.brightness
            if f.furrow_period_m > 0:
                k[i] = 2 * math.pi / f.furrow_period_m
                fc[i], fs[i] = -math.sin(f.furrow_angle), math.cos(f.furrow_angle)
                ph[i] = (i * 2.399963) % (2 * math.pi)
                # stripes finer than ~2.5 px cannot be drawn: fade them out (anti-aliasing)
                amp[i] = f.furrow_amp * float(np.clip((f.furrow_period_m / self.res - 2.5) / 1.5,
                                                      0.0, 1.0))
        self.field_tone, self.f_k, self.f_cos, self.f_sin = tone, k, fc, fs
        self.f_phase, self.f_amp = ph, amp

    def _prepare_objects(self) -> None:
        lay, c = self.layout, self.channels
        shift = self.style.shadow_per_m
        self.forest_geoms = [f.geometry for f in lay.forests]
        self.forest_shadows = [shapely.transform(f.geometry, lambda xy, f=f: xy + shift * f.height_m
                                                 * 0.6) for f in lay.forests]
        self.forest_tree = shapely.STRtree(self.forest_shadows + self.forest_geoms) \
            if lay.forests else None
        self.lots = [(lt.geometry, colour(f"lot_{lt.material}", c)) for lt in lay.lots]
        roofs: list[tuple[BaseGeometry, np.ndarray]] = []
        hulls: list[BaseGeometry] = []
        for b in lay.buildings:
            for half, light in _roof_halves(b, self.sun):
                roofs.append((half, colour(_ROOFS[b.roof], c) * light))
            moved = shapely.transform(b.footprint, lambda xy, b=b: xy + shift * b.height_m)
            hulls.append(shapely.union_all([b.footprint, moved]).convex_hull)
        self.roofs, self.hulls = roofs, hulls
        self.roof_tone = np.column_stack([np.zeros(c, np.float32)] + [t for _, t in roofs])
        self.lot_tone = np.column_stack([np.zeros(c, np.float32)] + [t for _, t in self.lots])
        self.roof_tree = shapely.STRtree([g for g, _ in roofs]) if roofs else None
        self.hull_tree = shapely.STRtree(hulls) if hulls else None
        crowns = [p.crowns for p in lay.canopy] + [lay.trees]
        trees = np.vstack([t for t in crowns if len(t)]) if any(len(t) for t in crowns) else \
            np.zeros((0, 4))
        self.trees = trees[np.argsort(trees[:, 1], kind="stable")] if len(trees) else trees

    def _prepare_patchiness(self) -> None:
        x0, y0, x1, y1 = self.layout.bounds
        self.patch_step = 25.0
        self.patch_x0, self.patch_y0 = x0 - 200.0, y1 + 200.0
        shape = (int((y1 - y0 + 400.0) / self.patch_step) + 2,
                 int((x1 - x0 + 400.0) / self.patch_step) + 2)
        self.patch = lattice_noise(self.layout.seed, "patchiness", shape, (16.0, 5.0, 2.0),
                                   (1.0, 0.6, 0.35))

    # -- strip layers ---------------------------------------------------------------------------
    def _sample_patch(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        mc = ((xs - self.patch_x0) / self.patch_step).astype(np.float32)
        mr = ((self.patch_y0 - ys) / self.patch_step).astype(np.float32)
        return cv2.remap(self.patch, np.broadcast_to(mc[None, :], (len(ys), len(xs))).copy(),
                         np.broadcast_to(mr[:, None], (len(ys), len(xs))).copy(),
                         cv2.INTER_CUBIC, borderMode=cv2.BORDER_REPLICATE)

    def _raster(self, shapes: list[tuple[BaseGeometry, int]], win: StripWindow,
                dtype: str = "uint8") -> np.ndarray:
        if not shapes:
            return np.zeros((win.rows, win.cols), dtype)
        tf = Affine(win.res, 0.0, win.left, 0.0, -win.res, win.top)
        return rasterize(shapes, out_shape=(win.rows, win.cols), transform=tf, fill=0, dtype=dtype)

    def _box(self, win: StripWindow, pad: float = 0.0) -> BaseGeometry:
        return shapely.box(win.left - pad, win.top - win.rows * win.res - pad,
                           win.left + win.cols * win.res + pad, win.top + pad)

    def _ground(self, win: StripWindow, row0: int, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        ids = self.field_tree.query(self._box(win)) if self.field_tree is not None else \
            np.zeros(0, int)
        labels = self._raster([(self.field_geoms[i], int(i) + 1) for i in ids], win, "int32")
        img = self.field_tone[:, labels]
        factor = 1.0 + 0.06 * self._sample_patch(xs, ys)
        k = self.f_k[labels]
        if np.any(k > 0):
            xl = (xs - self.left).astype(np.float32)[None, :]
            yl = (ys - self.top).astype(np.float32)[:, None]
            phase = (xl * self.f_cos[labels] + yl * self.f_sin[labels]) * k + self.f_phase[labels]
            factor += self.f_amp[labels] * np.tanh(2.0 * np.sin(phase)) / math.tanh(2.0)
        grain = smooth_noise(self.layout.seed, "grain", row0, row0 + win.rows, win.cols,
                             max(0.6, 1.0 / self.res))[0]
        factor += 0.035 * grain
        if self.res < 1.5:  # fine texture that coarser pixels average out
            factor += 0.03 * smooth_noise(self.layout.seed, "grain-fine", row0, row0 + win.rows,
                                          win.cols, 0.7)[0]
        img *= factor[None]
        self._boundaries(img, win, ids)
        return img

    def _boundaries(self, img: np.ndarray, win: StripWindow, ids: np.ndarray) -> None:
        rings = []
        for i in ids:
            ring = np.asarray(self.field_geoms[int(i)].exterior.coords)
            px = np.column_stack(win.pixel(ring[:, 0], ring[:, 1]))
            rings.append(np.round(px * 16.0).astype(np.int32))
        if not rings:
            return
        mask = np.zeros((win.rows, win.cols), np.uint8)
        cv2.polylines(mask, rings, True, 255, 1, cv2.LINE_AA, 4)
        img *= 1.0 - (0.14 * min(1.0, 1.5 / self.res) / 255.0) * mask[None].astype(np.float32)

    def _forests(self, img: np.ndarray, win: StripWindow, row0: int) -> None:
        if self.forest_tree is None:
            return
        n = len(self.forest_geoms)
        ids = self.forest_tree.query(self._box(win))
        shadows = [(self.forest_shadows[i], 1) for i in ids if i < n]
        stands = [(self.forest_geoms[i - n], 1) for i in ids if i >= n]
        inside = self._raster(stands, win).astype(bool)
        shade = self._raster(shadows, win).astype(bool) & ~inside
        img[:, shade] *= 0.58
        if inside.any():
            tex = smooth_noise(self.layout.seed, "canopy", row0, row0 + win.rows, win.cols,
                               max(0.5, 2.0 / self.res))[0]
            tone = colour("forest", self.channels)[:, None]
            img[:, inside] = tone * (1.0 + 0.3 * np.tanh(1.3 * tex[inside]))[None, :]

    def _built(self, img: np.ndarray, win: StripWindow, grain: np.ndarray) -> None:
        box = self._box(win)
        lots = [(g, i + 1) for i, (g, _) in enumerate(self.lots) if g.intersects(box)]
        if lots:
            lab = self._raster(lots, win, "int32")
            sel = lab > 0
            img[:, sel] = self.lot_tone[:, lab[sel]] * (1.0 + 0.03 * grain[sel])[None]
        if self.hull_tree is None:
            return
        hulls = [(self.hulls[i], 1) for i in self.hull_tree.query(box)]
        ids = self.roof_tree.query(box) if self.roof_tree is not None else []
        roof = self._raster([(self.roofs[i][0], int(i) + 1) for i in ids], win, "int32")
        shade = self._raster(hulls, win).astype(bool) & (roof == 0)
        img[:, shade] *= 0.5
        sel = roof > 0
        img[:, sel] = self.roof_tone[:, roof[sel]] * (1.0 + 0.02 * grain[sel])[None]

    def _crowns(self, img: np.ndarray, win: StripWindow, tex: np.ndarray) -> None:
        if not len(self.trees):
            return
        reach = 8.0 + 25.0 * float(np.hypot(*self.style.shadow_per_m))
        bottom = win.top - win.rows * win.res
        lo, hi = np.searchsorted(self.trees[:, 1], [bottom - reach, win.top + reach])
        if lo >= hi:
            return
        crown = np.zeros((win.rows, win.cols), np.uint8)
        shadow = np.zeros_like(crown)
        for x, y, r, h in self.trees[lo:hi]:
            cx, cy = (float(v) for v in win.pixel(x, y))
            rad = max(round(r / win.res * 16.0), 1)
            sx, sy = self.style.shadow_per_m * h * 0.8
            cv2.circle(crown, (round(cx * 16), round(cy * 16)), rad, 255, -1,
                       cv2.LINE_AA, 4)
            cv2.circle(shadow, (round((cx + sx / win.res) * 16),
                                round((cy - sy / win.res) * 16)), rad, 255, -1, cv2.LINE_AA, 4)
        a = crown.astype(np.float32) / 255.0
        s = shadow.astype(np.float32) / 255.0 * (1.0 - a)
        img *= (1.0 - 0.45 * s)[None]
        dome = cv2.GaussianBlur(a, (0, 0), max(0.7, 1.6 / win.res))
        gy, gx = np.gradient(dome)
        lit = -(gx * self.sun[0] - gy * self.sun[1]) * 2.5
        tone = colour("crown", self.channels)[:, None, None] * (
            0.9 + np.clip(lit, -0.35, 0.45) + 0.12 * np.tanh(tex))[None]
        img += (tone - img) * a[None]

    # -- the strip ------------------------------------------------------------------------------
    def render(self, row0: int, row1: int) -> np.ndarray:
        """The image rows ``row0 .. row1 - 1``.

        Parameters
        ----------
        row0, row1 : int
            Half-open row range of the image grid.

        Returns
        -------
        (C, row1 - row0, W) ndarray of uint8
        """
        a, b = row0 - self.halo, row1 + self.halo
        win = StripWindow(self.left, self.top - a * self.res, self.res, b - a, self.grid.width)
        xs, ys = win.centres()
        seed = self.layout.seed
        img = self._ground(win, a, xs, ys)
        self._forests(img, win, a)
        grain = smooth_noise(seed, "stroke", a, b, win.cols, 0.6)[0]
        paint_strokes(img, self.strokes_water, win, grain)
        self._built(img, win, grain)
        paint_strokes(img, self.strokes_roads, win, grain)
        self._crowns(img, win, grain)
        img *= self.terrain.illumination(xs, ys)[None]
        out = np.empty((self.channels, row1 - row0, win.cols), np.float32)
        for ch in range(self.channels):
            out[ch] = cv2.GaussianBlur(img[ch], (0, 0), self.style.blur_sigma,
                                       borderType=cv2.BORDER_REFLECT)[self.halo:self.halo + row1 - row0]
        out += self.style.noise_sigma * block_normal(seed, "sensor", row0, row1, win.cols,
                                                     self.channels)
        return np.clip(np.rint(out), 0, 255).astype(np.uint8)
