"""Helpers shared by the synth tests: the session's scenes and cross-section sampling."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np
import rasterio
import shapely
from scipy.ndimage import map_coordinates
from shapely import LineString
from shapely.geometry.base import BaseGeometry

from delineate.core.synth import SceneFiles, make_layout
from delineate.core.synth.layout import Layout
from delineate.core.synth.scene import ORIGIN

SIZE = 512
RES = 2.0


@dataclass
class Scene:
    files: SceneFiles
    layout: Layout
    doc: dict[str, Any]
    image: np.ndarray  # (B, H, W) uint8
    dem: np.ndarray
    dsm: np.ndarray
    transform: Any
    dem_transform: Any

    @property
    def pan(self) -> np.ndarray:
        img = self.image.astype(np.float64)
        if img.shape[0] == 3:
            return 0.299 * img[0] + 0.587 * img[1] + 0.114 * img[2]
        return img[0]


def layout_for(kind: str, seed: int, erase: float = 0.0) -> Layout:
    """The layout a scene of the session was drawn from (in scene CRS coordinates)."""
    e = SIZE * RES
    return make_layout(kind, seed=seed, extent_m=e, origin=(ORIGIN[0], ORIGIN[1] - e), erase=erase)


def load(files: SceneFiles, kind: str, seed: int, erase: float = 0.0) -> Scene:
    with rasterio.open(files.image) as ds:
        image, tf = ds.read(), ds.transform
    with rasterio.open(files.dem) as ds:
        dem, dtf = ds.read(1), ds.transform
    with rasterio.open(files.dsm) as ds:
        dsm = ds.read(1)
    return Scene(files, layout_for(kind, seed, erase), json.loads(files.scene.read_text()),
                 image, dem, dsm, tf, dtf)


def sample(img: np.ndarray, transform: Any, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear image values at world points."""
    inv = ~transform
    col = inv.a * x + inv.b * y + inv.c - 0.5
    row = inv.d * x + inv.e * y + inv.f - 0.5
    return map_coordinates(img, [row, col], order=1, mode="nearest")


def stations(line: LineString, step: float, keep_out: BaseGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Points every `step` along a line (outside `keep_out`) and the unit normals there."""
    s = np.arange(step / 2, line.length, step)
    if not len(s):
        return np.zeros((0, 2)), np.zeros((0, 2))
    pts = shapely.get_coordinates(shapely.line_interpolate_point(line, s))
    ahead = shapely.get_coordinates(shapely.line_interpolate_point(line, np.minimum(s + 0.5, line.length)))
    back = shapely.get_coordinates(shapely.line_interpolate_point(line, np.maximum(s - 0.5, 0.0)))
    t = ahead - back
    t /= np.hypot(*t.T)[:, None]
    normal = np.column_stack([-t[:, 1], t[:, 0]])
    keep = ~shapely.contains_xy(keep_out, pts[:, 0], pts[:, 1]) if not keep_out.is_empty else \
        np.ones(len(pts), bool)
    return pts[keep], normal[keep]


def profiles(img: np.ndarray, transform: Any, pts: np.ndarray, normal: np.ndarray,
             offsets: np.ndarray) -> np.ndarray:
    """(n_points, n_offsets) image values across the line."""
    x = pts[:, 0:1] + offsets[None, :] * normal[:, 0:1]
    y = pts[:, 1:2] + offsets[None, :] * normal[:, 1:2]
    return sample(img, transform, x.ravel(), y.ravel()).reshape(x.shape)
