"""The evaluation as a picture: TP green, FP red, FN blue over the orthophoto.

A user should see at a glance where an extraction is wrong: the orthophoto
is drawn faint (grey, blended toward white) so the coloured lines stand out,
the derived pieces within the tolerance of the reference are green, the
derived pieces outside it red, the reference pieces that nothing derived
came near blue; the matched reference is a thin dark green line under the
green, so an offset between the two shows. A legend box names the classes
and gives completeness, correctness, quality and APLS.

The lines go through the picture grid's affine transform after being
reprojected from the metric CRS into the image's CRS; without an image the
picture is a white canvas over the data's extent. The image is read with
:func:`core.raster.read_raster` on a grid whose longest side is at most
``max_side`` pixels (the finest overview that suffices is used).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import shapely
from affine import Affine
from pyproj import CRS

from core.errors import InvalidParameterError, RasterIOError
from core.evaluation.buffer import BufferPieces
from core.fileio import atomic_write_bytes
from core.raster import Grid, inspect_raster, read_raster, stretch_to_unit, target_grid, to_panchromatic
from core.vector import reproject

__all__ = ["COLORS", "Overlay", "image_grid", "overlay_png", "render_overlay", "write_overlay"]

#: BGR colours of the classes.
COLORS: dict[str, tuple[int, int, int]] = {
    "tp": (0, 170, 0), "tp_reference": (0, 80, 0), "fp": (0, 0, 225), "fn": (225, 70, 0)}

#: How much of the orthophoto's contrast is kept (0: white page, 1: the image).
FAINT = 0.45


@dataclass(frozen=True, eq=False)
class Overlay:
    """A rendered picture and where it is.

    Attributes
    ----------
    image : (H, W, 3) ndarray of uint8
        BGR pixels (OpenCV order).
    grid : Grid
        The picture's georeferencing (the image's CRS, or the metric CRS).
    legend_box : (int, int, int, int)
        ``(x0, y0, x1, y1)`` pixel bounds of the legend.
    """

    image: np.ndarray
    grid: Grid
    legend_box: tuple[int, int, int, int]


def image_grid(path: str | os.PathLike[str], *, max_side: int = 2048) -> Grid:
    """The grid an orthophoto is drawn on: its extent, longest side at most `max_side` pixels.

    Raises
    ------
    RasterIOError, CRSError
        The image cannot be read or has no CRS.
    """
    info = inspect_raster(path)
    res = info.ground_resolution_m
    if res is None:
        raise RasterIOError(f"{os.fspath(path)}: the image has no CRS, so lines cannot be drawn on it")
    grid = target_grid(info, res)
    for _ in range(4):  # reprojection changes the size a little: refine until it fits
        side = max(grid.width, grid.height)
        if side <= max_side:
            break
        res *= side / max_side * 1.0001
        grid = target_grid(info, res)
    return grid


def _background(path: str | os.PathLike[str], grid: Grid) -> np.ndarray:
    raster = stretch_to_unit(to_panchromatic(read_raster(path, grid=grid)))
    grey = 255.0 * (1.0 - FAINT * (1.0 - raster.data[0]))
    grey[~raster.valid] = 255.0
    return np.repeat(np.clip(grey, 0, 255).astype(np.uint8)[:, :, None], 3, axis=2)


def _canvas_grid(pieces: BufferPieces, crs: CRS | None, side: int) -> Grid:
    geoms = np.concatenate([pieces.tp, pieces.fp, pieces.fn, pieces.tp_reference])
    if not len(geoms):
        return Grid(crs, Affine(1.0, 0, 0, 0, -1.0, float(side)), side, side)
    xmin, ymin, xmax, ymax = shapely.total_bounds(geoms)
    span = max(xmax - xmin, ymax - ymin, 1.0)
    pad = 0.05 * span
    res = (span + 2 * pad) / side
    width = max(1, math.ceil((xmax - xmin + 2 * pad) / res))
    height = max(1, math.ceil((ymax - ymin + 2 * pad) / res))
    return Grid(crs, Affine(res, 0.0, xmin - pad, 0.0, -res, ymax + pad), width, height)


def _pixel_lines(geoms: np.ndarray, grid: Grid) -> list[np.ndarray]:
    """Line coordinates as OpenCV fixed-point pixel arrays (4 fractional bits)."""
    out = []
    for g in geoms:
        xy = shapely.get_coordinates(g)
        rows, cols = grid.rowcol(xy[:, 0], xy[:, 1])  # pixel centres at .5
        px = np.column_stack([cols - 0.5, rows - 0.5])  # OpenCV: centres at integers
        out.append(np.round(np.clip(px, -1e6, 1e6) * 16).astype(np.int32).reshape(-1, 1, 2))
    return out


def _draw_lines(img: np.ndarray, pieces: BufferPieces, grid: Grid, src_crs: CRS | None) -> None:
    side = max(img.shape[:2])
    thick = max(2, round(side / 500))
    layers = [("fn", pieces.fn, thick), ("tp_reference", pieces.tp_reference, max(1, thick // 2)),
              ("fp", pieces.fp, thick), ("tp", pieces.tp, thick)]
    for name, geoms, width in layers:
        if not len(geoms):
            continue
        if src_crs is not None and grid.crs is not None and src_crs != grid.crs:
            geoms = np.asarray(reproject(list(geoms), src_crs, grid.crs), dtype=object)
        cv2.polylines(img, _pixel_lines(geoms, grid), False, COLORS[name], width,
                      cv2.LINE_AA, 4)


def _fmt(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3f}"


def _legend_rows(report: Any) -> list[tuple[str | None, str, str]]:
    rows: list[tuple[str | None, str, str]] = [
        ("tp", "TP", "derived, matched"), ("fp", "FP", "derived, not in reference"),
        ("fn", "FN", "reference, missed")]
    if report is not None:
        apls_value = report.apls.apls if report.apls is not None else None
        rows += [(None, "completeness", _fmt(report.completeness)),
                 (None, "correctness", _fmt(report.correctness)),
                 (None, "quality", _fmt(report.quality)),
                 (None, "APLS", _fmt(apls_value)),
                 (None, "tolerance", f"{report.inputs.tolerance_m:g} m")]
    return rows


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


def _draw_legend(img: np.ndarray, report: Any) -> tuple[int, int, int, int]:
    """A box in the corner with the fewest lines: class swatches, then the headline numbers."""
    side = max(img.shape[:2])
    scale = max(0.4, side / 1600 * 0.7)
    font, thick = cv2.FONT_HERSHEY_SIMPLEX, max(1, round(scale * 1.5))
    rows = _legend_rows(report)

    def width(text: str) -> int:
        return int(cv2.getTextSize(text, font, scale, thick)[0][0])

    (_, th), base = cv2.getTextSize("Ag", font, scale, thick)
    pad, swatch, line_h = round(th * 0.8), round(th * 2.5), round((th + base) * 1.6)
    col1 = max(width(label) for cls, label, _ in rows if cls is not None) + pad
    col2 = max(width(label) for cls, label, _ in rows if cls is None) + pad if report else 0
    text_w = max(max(col1 + width(v) for c, _, v in rows if c is not None) + swatch + pad,
                 max((col2 + width(v) for c, _, v in rows if c is None), default=0))
    x0, y0 = _quiet_corner(img, 2 * pad + text_w, 2 * pad + line_h * len(rows), pad)
    x1 = min(img.shape[1] - 1, x0 + 2 * pad + text_w)
    y1 = min(img.shape[0] - 1, y0 + 2 * pad + line_h * len(rows))
    box = img[y0:y1, x0:x1].astype(np.float32)
    img[y0:y1, x0:x1] = (0.15 * box + 0.85 * 255).astype(np.uint8)
    cv2.rectangle(img, (x0, y0), (x1, y1), (90, 90, 90), 1)
    ink = (30, 30, 30)
    for k, (cls, label, value) in enumerate(rows):
        y = y0 + pad + line_h * k + line_h // 2
        x = x0 + pad
        if cls is not None:
            cv2.line(img, (x, y), (x + swatch, y), COLORS[cls], max(2, round(side / 500)),
                     cv2.LINE_AA)
            x += swatch + pad
            value_x = x + col1
        else:
            value_x = x + col2
        cv2.putText(img, label, (x, y + th // 2), font, scale, ink, thick, cv2.LINE_AA)
        cv2.putText(img, value, (value_x, y + th // 2), font, scale, ink, thick, cv2.LINE_AA)
    return (x0, y0, x1, y1)


def render_overlay(pieces: BufferPieces, *, crs: CRS | None, report: Any = None,
                   image: str | os.PathLike[str] | None = None, max_side: int = 2048,
                   canvas_side: int = 1600) -> Overlay:
    """Draw TP, FP and FN pieces, optionally over an orthophoto.

    Parameters
    ----------
    pieces : BufferPieces
        From :meth:`core.evaluation.buffer.BufferMatch.pieces`.
    crs : pyproj.CRS or None
        CRS of the pieces (the evaluation's metric CRS).
    report : EvaluationReport, optional
        Its numbers go into the legend.
    image : path-like, optional
        Orthophoto drawn faint behind the lines; its grid is the picture's.
    max_side : int
        Longest side of the picture over an image, in pixels.
    canvas_side : int
        Longest side of the white canvas used without an image.

    Returns
    -------
    Overlay

    Raises
    ------
    RasterIOError, CRSError
        The image cannot be read, or has no CRS.
    InvalidParameterError
        Sizes below 16 pixels.
    """
    if min(max_side, canvas_side) < 16:
        raise InvalidParameterError(f"picture sizes must be >= 16 px, got {max_side}, {canvas_side}")
    if image is not None:
        grid = image_grid(image, max_side=max_side)
        img = _background(image, grid)
    else:
        grid = _canvas_grid(pieces, crs, canvas_side)
        img = np.full((grid.height, grid.width, 3), 255, dtype=np.uint8)
    _draw_lines(img, pieces, grid, crs)
    box = _draw_legend(img, report)
    return Overlay(img, grid, box)


def overlay_png(overlay: Overlay) -> bytes:
    """The picture encoded as PNG."""
    ok, buf = cv2.imencode(".png", overlay.image)
    if not ok:
        raise RasterIOError("OpenCV could not encode the overlay as PNG")
    return buf.tobytes()


def write_overlay(path: str | os.PathLike[str], overlay: Overlay, *, overwrite: bool = False) -> Path:
    """Write the picture as PNG, atomically (nothing is left behind on failure)."""
    return atomic_write_bytes(path, overlay_png(overlay), overwrite=overwrite)
