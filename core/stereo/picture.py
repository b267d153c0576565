"""The stereo picture: matches as disparity vectors on the faint left image, beside the scene sketch.

As the paper's Figures 12–21 show them ("dark points are the matches
found, lines shown are the disparity vectors"): each certified match is a
line from its left point to where its conjugate lies, in its semantic
label's colour, with a dot coloured by certainty (red 0 → green 1). The
right panel is the scene sketch in the paper's colours over the same faint
image. A legend (:func:`delineate.core.render.draw_legend`) counts the matches per label.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from delineate.core.fileio import atomic_write_bytes, check_output
from delineate.core.render import FAINT, LegendRow, confidence_colour, draw_legend, png_bytes
from delineate.core.stereo.overlay import LABEL_COLOURS, LABELS

if TYPE_CHECKING:
    from delineate.core.stereo.api import StereoResult

__all__ = ["stereo_picture", "write_stereo_overlay"]

#: Smallest side the picture is enlarged to (integer factors) so that vectors and legend read.
MIN_SIDE = 640


def _bgr(rgb: tuple[int, int, int]) -> tuple[int, int, int]:
    return (rgb[2], rgb[1], rgb[0])


def _faint(grey: np.ndarray) -> np.ndarray:
    g = 255.0 * (1.0 - FAINT * (1.0 - grey.astype(np.float32) / 255.0))
    return np.repeat(np.clip(g, 0, 255).astype(np.uint8)[:, :, None], 3, axis=2)


def _sketch_panel(result: StereoResult, scale: int) -> np.ndarray:
    base = _faint(result.image).astype(np.float32)
    colours = np.zeros(base.shape, np.float32)
    for code, rgb in LABEL_COLOURS.items():
        colours[result.overlay_labels == code] = _bgr(rgb)
    panel = (0.35 * base + 0.65 * colours).astype(np.uint8)
    return cv2.resize(panel, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)


def _vector_panel(result: StereoResult, scale: int) -> np.ndarray:
    panel = cv2.resize(_faint(result.image), None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR)
    width = max(1, scale // 2 + 1)
    radius = max(2, scale)

    def px(pt: np.ndarray) -> tuple[int, int]:   # pixel centres at integers → fixed point, 4 bits
        return (round((pt[0] + 0.5) * scale * 16 - 8), round((pt[1] + 0.5) * scale * 16 - 8))

    for a, b, lab in zip(result.left, result.right, result.labels, strict=True):
        cv2.line(panel, px(a), px(b), _bgr(LABEL_COLOURS[int(lab)] if lab else (60, 60, 60)), width,
                 cv2.LINE_AA, 4)
    for a, c in zip(result.left, result.certainty, strict=True):
        cv2.circle(panel, px(a), radius * 16, confidence_colour(float(c)), -1, cv2.LINE_AA, 4)
    return panel


def stereo_picture(result: StereoResult) -> np.ndarray:
    """(H', 2·W' + gap, 3) uint8 BGR picture of a result (see the module docstring)."""
    h, w = result.image.shape
    scale = max(1, int(np.ceil(MIN_SIDE / max(h, w))))
    left = _vector_panel(result, scale)
    right = _sketch_panel(result, scale)
    gap = np.full((left.shape[0], max(4, 2 * scale), 3), 255, np.uint8)
    img = np.hstack([left, gap, right])
    rows: list[LegendRow] = []
    for code, name in LABELS.items():
        n = int((result.labels == code).sum())
        if n or (result.overlay_labels == code).any():
            rows.append((_bgr(LABEL_COLOURS[code]), name, f"{n} matches", "line"))
    rows.append((None, "certified matches", str(result.n_matches), "line"))
    if result.density is not None:
        rows.append((None, "dense disparity", f"{100 * result.density:.1f} %", "line"))
    draw_legend(img, rows)
    return img


def write_stereo_overlay(path: str | os.PathLike[str], result: StereoResult, *,
                         overwrite: bool = False) -> Path:
    """Write :func:`stereo_picture` as a PNG, atomically.

    Raises
    ------
    OutputExistsError
        The file exists and `overwrite` is False.
    """
    out = check_output(path, overwrite=overwrite)
    return atomic_write_bytes(out, png_bytes(stereo_picture(result)), overwrite=overwrite)
