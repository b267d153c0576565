"""Pictures: an orthophoto drawn faint, lines and points on top, a legend in the quietest corner.

Every picture Delineate writes (the evaluation's TP/FP/FN, the road graph
on its image, the LD stages) is built from these parts, so they look alike:

* :func:`image_grid` / :func:`background` — the orthophoto on a grid whose
  longest side is at most ``max_side`` pixels (read through overviews) and,
  for the pictures, at least :data:`READABLE_SIDE` (a small image is
  enlarged), grey, blended toward white so coloured lines stand out;
* :func:`canvas_grid` — a white page over some geometries' extent when
  there is no image;
* :func:`draw_lines` / :func:`draw_points` — geometries in any CRS drawn
  through the grid's transform (reprojected first), antialiased, solid or
  dashed;
* :func:`draw_legend` — swatches and numbers in a box placed in the corner
  that hides the fewest drawn pixels;
* :func:`png_bytes` — OpenCV's PNG encoding.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np
import shapely
from affine import Affine
from pyproj import CRS
from shapely.geometry.base import BaseGeometry

from delineate.core.errors import RasterIOError
from delineate.core.raster import (
    MAX_UPSAMPLING,
    Grid,
    ground_resolution,
    inspect_raster,
    read_raster,
    stretch_to_unit,
    target_grid,
    to_panchromatic,
)
from delineate.core.vector import reproject

__all__ = [
    "FAINT", "READABLE_SIDE", "LegendRow", "background", "canvas_grid", "confidence_colour", "draw_legend",
    "draw_lines", "draw_points", "image_grid", "line_width", "png_bytes",
]

#: How much of the orthophoto's contrast is kept (0: white page, 1: the image).
FAINT = 0.45

#: The smallest longest side of a picture over an image: a smaller image is enlarged to it.
READABLE_SIDE = 800

#: A legend row: (BGR colour or None for a text-only row, label, value, style "line"|"dash"|"dot").
LegendRow = tuple[tuple[int, int, int] | None, str, str, str]


def image_grid(path: str | os.PathLike[str], *, max_side: int = 2048, min_side: int = 0,
               assume_crs: Any = None) -> Grid:
    """The grid an orthophoto is drawn on: its extent, longest side at most `max_side` pixels.

    Parameters
    ----------
    path : path-like
        The orthophoto.
    max_side : int
        Longest side at most this many pixels (a larger image is read coarser).
    min_side : int
        Longest side at least this many pixels (a smaller image is enlarged, so that
        lines and the legend stay readable; :data:`READABLE_SIDE` for a picture).
    assume_crs : CRS or str, optional
        The CRS to take for an image that has none (as the job was given it).

    Raises
    ------
    RasterIOError, CRSError
        The image cannot be read or has no CRS.
    """
    info = inspect_raster(path, assume_crs=assume_crs)
    res = info.ground_resolution_m
    if res is None:
        raise RasterIOError(f"{os.fspath(path)}: the image has no CRS, so lines cannot be drawn on it")
    grid = target_grid(info, res)
    for _ in range(4):  # reprojection changes the size a little: refine until it fits
        side = max(grid.width, grid.height)
        if side > max_side:
            res *= side / max_side * 1.0001
        elif side < min(min_side, max_side):
            res *= side / min(min_side, max_side) * 0.9999
        else:
            break
        grid = target_grid(info, res)
    return grid


def background(path: str | os.PathLike[str], grid: Grid, *, assume_crs: Any = None) -> np.ndarray:
    """(H, W, 3) uint8 BGR: the image on `grid`, grey and faint; no-data white.

    A grid more than ``MAX_UPSAMPLING`` times finer than the image (a tiny
    image enlarged to a readable picture, see :func:`image_grid`) is read on
    a grid coarser by a whole factor and its pixels repeated, since the
    reader refuses to invent that much detail. `assume_crs` as for
    :func:`image_grid`.
    """
    src_m = ground_resolution(inspect_raster(path, assume_crs=assume_crs).grid)
    dst_m = ground_resolution(grid)
    k = max(1, math.ceil(src_m / (dst_m * MAX_UPSAMPLING) * 1.001)) if src_m and dst_m else 1
    coarse = grid if k == 1 else Grid(grid.crs, grid.transform * Affine.scale(k),
                                      -(-grid.width // k), -(-grid.height // k))
    raster = stretch_to_unit(to_panchromatic(read_raster(path, grid=coarse, assume_crs=assume_crs)))
    grey = 255.0 * (1.0 - FAINT * (1.0 - raster.data[0]))
    grey[~raster.valid] = 255.0
    if k > 1:
        grey = np.repeat(np.repeat(grey, k, axis=0), k, axis=1)[:grid.height, :grid.width]
    return np.repeat(np.clip(grey, 0, 255).astype(np.uint8)[:, :, None], 3, axis=2)


def canvas_grid(geoms: Sequence[BaseGeometry], crs: CRS | None, side: int) -> Grid:
    """A grid over the geometries' extent (5 % margin), longest side `side` pixels."""
    arr = np.asarray(list(geoms), dtype=object)
    if not arr.size:
        return Grid(crs, Affine(1.0, 0, 0, 0, -1.0, float(side)), side, side)
    xmin, ymin, xmax, ymax = shapely.total_bounds(arr)
    span = max(xmax - xmin, ymax - ymin, 1.0)
    pad = 0.05 * span
    res = (span + 2 * pad) / side
    width = max(1, math.ceil((xmax - xmin + 2 * pad) / res))
    height = max(1, math.ceil((ymax - ymin + 2 * pad) / res))
    return Grid(crs, Affine(res, 0.0, xmin - pad, 0.0, -res, ymax + pad), width, height)


def line_width(img: np.ndarray) -> int:
    """A line width readable at this picture size."""
    return max(2, round(max(img.shape[:2]) / 500))


def _to_grid(geoms: Sequence[BaseGeometry], src_crs: CRS | None, grid: Grid) -> list[BaseGeometry]:
    if src_crs is not None and grid.crs is not None and src_crs != grid.crs:
        return reproject(list(geoms), src_crs, grid.crs)
    return list(geoms)


def _pixels(geom: BaseGeometry, grid: Grid) -> np.ndarray:
    """Coordinates as OpenCV fixed-point pixels (4 fractional bits)."""
    xy = shapely.get_coordinates(geom)
    rows, cols = grid.rowcol(xy[:, 0], xy[:, 1])  # pixel centres at .5
    px = np.column_stack([cols - 0.5, rows - 0.5])  # OpenCV: centres at integers
    return np.round(np.clip(px, -1e6, 1e6) * 16).astype(np.int32).reshape(-1, 1, 2)


def draw_lines(img: np.ndarray, geoms: Sequence[BaseGeometry], grid: Grid, *,
               colour: tuple[int, int, int], width: int, src_crs: CRS | None = None,
               dashed: bool = False) -> None:
    """Draw line geometries (LineStrings, multi-parts) onto `img` in place."""
    for g in _to_grid(geoms, src_crs, grid):
        for part in shapely.get_parts(g):
            pts = _pixels(part, grid)
            if not dashed:
                cv2.polylines(img, [pts], False, colour, width, cv2.LINE_AA, 4)
                continue
            _dashes(img, pts.reshape(-1, 2) / 16.0, colour, width)


def _dashes(img: np.ndarray, pts: np.ndarray, colour: tuple[int, int, int], width: int) -> None:
    dash = 4.0 * width
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cum = np.r_[0.0, np.cumsum(seg)]
    for start in np.arange(0.0, cum[-1], 2 * dash):
        at = np.linspace(start, min(start + dash, cum[-1]), 4)
        xy = np.column_stack([np.interp(at, cum, pts[:, 0]), np.interp(at, cum, pts[:, 1])])
        cv2.polylines(img, [np.round(xy * 16).astype(np.int32).reshape(-1, 1, 2)], False, colour,
                      width, cv2.LINE_AA, 4)


def draw_points(img: np.ndarray, points: Sequence[BaseGeometry], grid: Grid, *,
                colours: Sequence[tuple[int, int, int]], radius: int,
                src_crs: CRS | None = None) -> None:
    """Draw filled circles (one colour per point) with a dark rim."""
    for p, colour in zip(_to_grid(points, src_crs, grid), colours, strict=True):
        c = _pixels(p, grid).reshape(-1, 2)[0]
        cv2.circle(img, (int(c[0]), int(c[1])), radius * 16, colour, -1, cv2.LINE_AA, 4)
        cv2.circle(img, (int(c[0]), int(c[1])), radius * 16, (40, 40, 40), 1, cv2.LINE_AA, 4)


def confidence_colour(confidence: float) -> tuple[int, int, int]:
    """BGR from red (0) through yellow (0.5) to green (1)."""
    c = float(np.clip(confidence, 0.0, 1.0))
    if c < 0.5:
        return (0, round(400 * c), 220)
    return (0, 200, round(220 * (1 - 2 * (c - 0.5))))


def _quiet_corner(img: np.ndarray, width: int, height: int, pad: int) -> tuple[int, int]:
    """Top-left pixel of the corner box (of this size) that hides the fewest drawn lines."""
    h, w = img.shape[:2]
    inked = (img.max(axis=2).astype(int) - img.min(axis=2)) > 60  # coloured, not grey
    best: tuple[int, int] = (pad, pad)
    least = None
    for x0, y0 in ((pad, pad), (w - width - pad, pad), (pad, h - height - pad),
                   (w - width - pad, h - height - pad)):
        x0, y0 = max(0, x0), max(0, y0)
        count = int(inked[y0:y0 + height, x0:x0 + width].sum())
        if least is None or count < least:
            best, least = (x0, y0), count
    return best


def draw_legend(img: np.ndarray, rows: Sequence[LegendRow]) -> tuple[int, int, int, int]:
    """A box in the corner with the fewest lines: swatch rows, then text rows.

    Returns
    -------
    (x0, y0, x1, y1)
        The box in pixels.
    """
    side = max(img.shape[:2])
    scale = max(0.4, side / 1600 * 0.7)
    font, thick = cv2.FONT_HERSHEY_SIMPLEX, max(1, round(scale * 1.5))

    def width(text: str) -> int:
        return int(cv2.getTextSize(text, font, scale, thick)[0][0])

    (_, th), base = cv2.getTextSize("Ag", font, scale, thick)
    pad, swatch, line_h = round(th * 0.8), round(th * 2.5), round((th + base) * 1.6)
    swatched = [r for r in rows if r[0] is not None]
    plain = [r for r in rows if r[0] is None]
    col1 = max((width(r[1]) for r in swatched), default=0) + pad
    col2 = max((width(r[1]) for r in plain), default=0) + pad
    text_w = max(max((col1 + width(r[2]) for r in swatched), default=0) + swatch + pad,
                 max((col2 + width(r[2]) for r in plain), default=0))
    x0, y0 = _quiet_corner(img, 2 * pad + text_w, 2 * pad + line_h * len(rows), pad)
    x1 = min(img.shape[1] - 1, x0 + 2 * pad + text_w)
    y1 = min(img.shape[0] - 1, y0 + 2 * pad + line_h * len(rows))
    box = img[y0:y1, x0:x1].astype(np.float32)
    img[y0:y1, x0:x1] = (0.15 * box + 0.85 * 255).astype(np.uint8)
    cv2.rectangle(img, (x0, y0), (x1, y1), (90, 90, 90), 1)
    ink = (30, 30, 30)
    lw = line_width(img)
    for k, (colour, label, value, style) in enumerate(rows):
        y = y0 + pad + line_h * k + line_h // 2
        x = x0 + pad
        if colour is not None:
            if style == "dot":
                cv2.circle(img, (x + swatch // 2, y), max(3, lw + 1), colour, -1, cv2.LINE_AA)
            elif style == "dash":
                for dx in range(0, swatch, 3 * lw):
                    cv2.line(img, (x + dx, y), (x + min(dx + 2 * lw, swatch), y), colour, lw, cv2.LINE_AA)
            else:
                cv2.line(img, (x, y), (x + swatch, y), colour, lw, cv2.LINE_AA)
            x += swatch + pad
            value_x = x + col1
        else:
            value_x = x + col2
        cv2.putText(img, label, (x, y + th // 2), font, scale, ink, thick, cv2.LINE_AA)
        cv2.putText(img, value, (value_x, y + th // 2), font, scale, ink, thick, cv2.LINE_AA)
    return (x0, y0, x1, y1)


def png_bytes(img: np.ndarray) -> bytes:
    """The picture encoded as PNG."""
    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise RasterIOError("OpenCV could not encode the picture as PNG")
    return buf.tobytes()
