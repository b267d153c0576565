"""Elevation rasters of a layout: the bare-earth DEM and the surface model DSM, strip by strip.

DEM: the terrain lattice sampled bicubically at the pixel centres. DSM: the
DEM plus what stands on it — forest canopy (the stand's height with a crown
texture of a few metres), single trees and the crowns over roads (their
heights, 8–25 m, as discs), and buildings (4–12 m). DSM ≥ DEM everywhere.
"""

from __future__ import annotations

import cv2
import numpy as np
import shapely
from affine import Affine
from rasterio.features import rasterize

from delineate.core.raster import Grid
from delineate.core.synth.layout import Layout
from delineate.core.synth.noise import smooth_noise
from delineate.core.synth.strokes import StripWindow
from delineate.core.synth.terrain import Terrain

__all__ = ["Surface"]


class Surface:
    """Computes DEM and DSM strips on an elevation grid.

    Parameters
    ----------
    layout : Layout
    terrain : Terrain
    grid : Grid
        The elevation grid (north-up).
    """

    def __init__(self, layout: Layout, terrain: Terrain, grid: Grid) -> None:
        self.layout, self.terrain, self.grid = layout, terrain, grid
        self.res = float(grid.transform.a)
        self.left, self.top = float(grid.transform.c), float(grid.transform.f)
        self.forests = [(f.geometry, f.height_m) for f in layout.forests]
        self.forest_tree = shapely.STRtree([g for g, _ in self.forests]) if self.forests else None
        self.buildings = [(b.footprint, b.height_m) for b in layout.buildings]
        self.bld_tree = shapely.STRtree([g for g, _ in self.buildings]) if self.buildings else None
        parts = [p.crowns for p in layout.canopy if len(p.crowns)]
        if len(layout.trees):
            parts.append(layout.trees)
        trees = np.vstack(parts) if parts else np.zeros((0, 4))
        self.trees = trees[np.argsort(trees[:, 1], kind="stable")] if len(trees) else trees

    def _window(self, row0: int, row1: int) -> StripWindow:
        return StripWindow(self.left, self.top - row0 * self.res, self.res, row1 - row0,
                           self.grid.width)

    def _burn(self, shapes: list[tuple[object, float]], win: StripWindow) -> np.ndarray:
        if not shapes:
            return np.zeros((win.rows, win.cols), np.float32)
        tf = Affine(win.res, 0.0, win.left, 0.0, -win.res, win.top)
        return rasterize(shapes, out_shape=(win.rows, win.cols), transform=tf, fill=0.0,
                         dtype="float32")

    def _canopy(self, win: StripWindow, row0: int, row1: int) -> np.ndarray:
        box = shapely.box(win.left, win.top - win.rows * win.res,
                          win.left + win.cols * win.res, win.top)
        ids = self.forest_tree.query(box) if self.forest_tree is not None else []
        height = self._burn([self.forests[i] for i in ids], win)
        if np.any(height > 0):
            tex = smooth_noise(self.layout.seed, "dsm-canopy", row0, row1, win.cols,
                               max(0.5, 2.0 / self.res))[0]
            height = np.where(height > 0, np.maximum(height + 2.5 * tex, 0.6 * height), 0.0)
        if len(self.trees):
            bottom = win.top - win.rows * win.res
            lo, hi = np.searchsorted(self.trees[:, 1], [bottom - 10.0, win.top + 10.0])
            discs = np.zeros_like(height)
            for x, y, r, h in self.trees[lo:hi]:
                cx, cy = (float(v) for v in win.pixel(x, y))
                cv2.circle(discs, (round(cx * 16), round(cy * 16)),
                           max(round(r / win.res * 16.0), 1), float(h), -1, cv2.LINE_8, 4)
            height = np.maximum(height, discs)
        return height.astype(np.float32)

    def strip(self, row0: int, row1: int) -> tuple[np.ndarray, np.ndarray]:
        """DEM and DSM rows ``row0 .. row1 - 1`` of the elevation grid.

        Parameters
        ----------
        row0, row1 : int

        Returns
        -------
        dem, dsm : (row1 - row0, W) ndarray of float32
            Metres; ``dsm >= dem``.
        """
        win = self._window(row0, row1)
        xs, ys = win.centres()
        dem = self.terrain.heights(xs, ys).astype(np.float32)
        top = self._canopy(win, row0, row1)
        if self.bld_tree is not None:
            box = shapely.box(win.left, win.top - win.rows * win.res,
                              win.left + win.cols * win.res, win.top)
            roofs = self._burn([self.buildings[i] for i in self.bld_tree.query(box)], win)
            top = np.maximum(top, roofs)
        return dem, dem + top
