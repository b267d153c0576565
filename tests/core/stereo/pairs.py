"""Synthetic stereo pairs with known geometry, written as real PNG files."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def texture(shape: tuple[int, int], seed: int, *, colour: tuple[float, float, float] = (1.0, 1.0, 1.0),
            ) -> np.ndarray:
    """(H, W, 3) uint8 RGB: multi-scale random texture, tinted by `colour`."""
    rng = np.random.default_rng(seed)
    h, w = shape
    out = np.zeros((h, w), np.float32)
    for sigma, amp in ((0.8, 30.0), (2.0, 40.0), (5.0, 40.0)):
        n = cv2.GaussianBlur(rng.standard_normal((h, w)).astype(np.float32), (0, 0), sigma)
        out += amp * n / n.std()
    grey = np.clip(128 + out, 0, 255)
    rgb = np.stack([grey * c for c in colour], axis=-1)
    return np.clip(rgb, 0, 255).astype(np.uint8)


def shift(img: np.ndarray, d: float) -> np.ndarray:
    """The right view of a fronto-parallel plane: right(x) = left(x + d), so left x ↔ right x − d."""
    h, w = img.shape[:2]
    M = np.float32([[1, 0, -d], [0, 1, 0]])
    return cv2.warpAffine(img, M, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101)


def write_png(path: Path, rgb: np.ndarray) -> Path:
    img = rgb[..., ::-1] if rgb.ndim == 3 else rgb
    assert cv2.imwrite(str(path), img)
    return path


def shifted_pair(folder: Path, *, d: float = 6.0, shape: tuple[int, int] = (120, 160), seed: int = 1,
                 colour: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> tuple[Path, Path]:
    """left.png, right.png of a textured plane at disparity `d`."""
    base = texture((shape[0], shape[1] + 32), seed, colour=colour)
    left = base[:, 16:16 + shape[1]]
    right = shift(base, d)[:, 16:16 + shape[1]]
    return write_png(folder / "left.png", left), write_png(folder / "right.png", right)


def layered_pair(folder: Path, *, shape: tuple[int, int] = (120, 160), d_back: int = 3, d_front: int = 9,
                 box: tuple[int, int, int, int] = (40, 30, 100, 90),
                 seed: int = 2) -> tuple[Path, Path, np.ndarray]:
    """A textured square (x0, y0, x1, y1) at `d_front` in front of a textured background at `d_back`.

    Returns the two paths and the left view's true disparity.
    """
    h, w = shape
    back = texture((h, w + 64), seed)
    front = texture((h, w + 64), seed + 100)
    x0, y0, x1, y1 = box
    left = back[:, 32:32 + w].copy()
    left[y0:y1, x0:x1] = front[y0:y1, 32 + x0:32 + x1]
    right = back[:, 32 + d_back:32 + d_back + w].copy()
    right[y0:y1, x0 - d_front:x1 - d_front] = front[y0:y1, 32 + x0:32 + x1]
    truth = np.full((h, w), float(d_back), np.float32)
    truth[y0:y1, x0:x1] = d_front
    return write_png(folder / "left.png", left), write_png(folder / "right.png", right), truth
