"""Small drawn test images for the LD tests (independent of core.synth)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from affine import Affine
from pyproj import CRS
from shapely import LineString

from delineate.core.raster import Grid, write_raster

UTM = CRS.from_epsg(32618)


def drawn_roads(size: int = 600, seed: int = 0, *, noise: float = 6.0) -> tuple[np.ndarray, list[np.ndarray]]:
    """A textured grey image (uint8) with light and dark roads; the roads' pixel (row, col) centrelines."""
    rng = np.random.default_rng(seed)
    field = cv2.GaussianBlur(rng.normal(0, 1, (size, size)).astype(np.float32), (0, 0), 12)
    img = 110 + 25 * field / field.std()
    t = np.linspace(0, 1, 400)
    lines = [
        np.column_stack([size * (0.2 + 0.1 * np.sin(3 * t)), size * t]),  # light, gently curving
        np.column_stack([size * t, size * (0.55 + 0.15 * t**2)]),  # dark, crossing the first
        np.column_stack([size * (0.75 - 0.2 * t), size * (0.05 + 0.6 * t)]),  # light diagonal
    ]
    values = [185.0, 45.0, 175.0]
    widths = [2.5, 2.0, 1.5]  # pixels
    k = 4  # draw at 4× and average down: exact widths at sub-pixel precision
    for rc, value, width in zip(lines, values, widths, strict=True):
        canvas = np.zeros((size * k, size * k), np.uint8)
        pts = np.round((rc[:, ::-1] + 0.5) * k * 16 - 8).astype(np.int32)
        cv2.polylines(canvas, [pts], False, 255, round(width * k), lineType=cv2.LINE_8, shift=4)
        cover = cv2.resize(canvas.astype(np.float32) / 255, (size, size), interpolation=cv2.INTER_AREA)
        img = img * (1 - cover) + value * cover
    img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 0.7)
    img += rng.normal(0, noise, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8), lines


def write_drawn(path: Path, *, size: int = 600, seed: int = 0, resolution: float = 4.0,
                dtype: str = "uint8") -> tuple[Path, list[LineString]]:
    """Write a drawn scene as a GeoTIFF at `resolution` m; return it and the roads in map coordinates."""
    img, lines = drawn_roads(size, seed)
    grid = Grid(UTM, Affine(resolution, 0, 420000, 0, -resolution, 4510000), size, size)
    data = img.astype(dtype) * (257 if dtype == "uint16" else 1)
    write_raster(path, data, grid, overwrite=True)
    roads = []
    for rc in lines:
        x, y = grid.xy(rc[:, 0], rc[:, 1])
        roads.append(LineString(np.column_stack([x, y])))
    return path, roads
