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
:func:`delineate.core.raster.read_raster` on a grid whose longest side is at most
``max_side`` pixels (the finest overview that suffices is used).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pyproj import CRS

from delineate.core.errors import InvalidParameterError
from delineate.core.evaluation.buffer import BufferPieces
from delineate.core.fileio import atomic_write_bytes
from delineate.core.raster import Grid
from delineate.core.render import (
    READABLE_SIDE,
    LegendRow,
    background,
    canvas_grid,
    draw_legend,
    draw_lines,
    image_grid,
    line_width,
    png_bytes,
)

__all__ = ["COLORS", "Overlay", "image_grid", "overlay_png", "render_overlay", "write_overlay"]

#: BGR colours of the classes.
COLORS: dict[str, tuple[int, int, int]] = {
    "tp": (0, 170, 0), "tp_reference": (0, 80, 0), "fp": (0, 0, 225), "fn": (225, 70, 0)}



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


def _draw_pieces(img: np.ndarray, pieces: BufferPieces, grid: Grid, src_crs: CRS | None) -> None:
    thick = line_width(img)
    layers = [("fn", pieces.fn, thick), ("tp_reference", pieces.tp_reference, max(1, thick // 2)),
              ("fp", pieces.fp, thick), ("tp", pieces.tp, thick)]
    for name, geoms, width in layers:
        if len(geoms):
            draw_lines(img, list(geoms), grid, colour=COLORS[name], width=width, src_crs=src_crs)


def _fmt(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3f}"


def _legend_rows(report: Any) -> list[LegendRow]:
    rows: list[LegendRow] = [
        (COLORS["tp"], "TP", "derived, matched", "line"),
        (COLORS["fp"], "FP", "derived, not in reference", "line"),
        (COLORS["fn"], "FN", "reference, missed", "line")]
    if report is not None:
        apls_value = report.apls.apls if report.apls is not None else None
        rows += [(None, "completeness", _fmt(report.completeness), ""),
                 (None, "correctness", _fmt(report.correctness), ""),
                 (None, "quality", _fmt(report.quality), ""),
                 (None, "APLS", _fmt(apls_value), ""),
                 (None, "tolerance", f"{report.inputs.tolerance_m:g} m", "")]
    return rows


def render_overlay(pieces: BufferPieces, *, crs: CRS | None, report: Any = None,
                   image: str | os.PathLike[str] | None = None, max_side: int = 2048,
                   canvas_side: int = 1600) -> Overlay:
    """Draw TP, FP and FN pieces, optionally over an orthophoto.

    Parameters
    ----------
    pieces : BufferPieces
        From :meth:`delineate.core.evaluation.buffer.BufferMatch.pieces`.
    crs : pyproj.CRS or None
        CRS of the pieces (the evaluation's metric CRS).
    report : EvaluationReport, optional
        Its numbers go into the legend.
    image : path-like, optional
        Orthophoto drawn faint behind the lines; its grid is the picture's.
    max_side : int
        Longest side of the picture over an image, in pixels (a small image is
        enlarged to :data:`delineate.core.render.READABLE_SIDE`).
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
        grid = image_grid(image, max_side=max_side, min_side=READABLE_SIDE)
        img = background(image, grid)
    else:
        geoms = np.concatenate([pieces.tp, pieces.fp, pieces.fn, pieces.tp_reference])
        grid = canvas_grid(list(geoms), crs, canvas_side)
        img = np.full((grid.height, grid.width, 3), 255, dtype=np.uint8)
    _draw_pieces(img, pieces, grid, crs)
    box = draw_legend(img, _legend_rows(report))
    return Overlay(img, grid, box)


def overlay_png(overlay: Overlay) -> bytes:
    """The picture encoded as PNG."""
    return png_bytes(overlay.image)


def write_overlay(path: str | os.PathLike[str], overlay: Overlay, *, overwrite: bool = False) -> Path:
    """Write the picture as PNG, atomically (nothing is left behind on failure)."""
    return atomic_write_bytes(path, overlay_png(overlay), overwrite=overwrite)
