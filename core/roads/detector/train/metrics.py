"""Scores of a road probability against a mask: pixels, and centre lines within a tolerance.

numpy, OpenCV and scikit-image only (no PyTorch), so the benchmark can use them.

* **Pixel** precision / recall / F1 of ``probability ≥ threshold`` against the mask, over the
  valid pixels.
* **Centre lines**: the thresholded probability and the mask are both skeletonized; the
  completeness is the share of the mask's skeleton within `tolerance` of the predicted one, the
  correctness the share of the predicted skeleton within `tolerance` of the mask's (the buffer
  method of the SRI report's App. 1 §6, on pixels), F1 their harmonic mean.

Counts are returned, not ratios, so that tiles add up (micro averages).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import cv2
import numpy as np

__all__ = ["Counts", "centerline_counts", "pixel_counts", "skeleton", "summarize"]


@dataclass
class Counts:
    """Matched and total counts of a score; add them over tiles."""

    tp_ref: float = 0.0   # reference (mask) pixels matched
    n_ref: float = 0.0    # reference pixels
    tp_pred: float = 0.0  # predicted pixels matched
    n_pred: float = 0.0   # predicted pixels
    extra: dict[str, float] = field(default_factory=dict)

    def __iadd__(self, other: Counts) -> Counts:
        self.tp_ref += other.tp_ref
        self.n_ref += other.n_ref
        self.tp_pred += other.tp_pred
        self.n_pred += other.n_pred
        return self

    @property
    def recall(self) -> float:
        """Completeness: matched share of the reference (1 when it is empty)."""
        return self.tp_ref / self.n_ref if self.n_ref else 1.0

    @property
    def precision(self) -> float:
        """Correctness: matched share of the prediction (1 when it is empty)."""
        return self.tp_pred / self.n_pred if self.n_pred else 1.0

    @property
    def f1(self) -> float:
        """Harmonic mean of precision and recall."""
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r > 0 else 0.0

    def as_dict(self) -> dict[str, float]:
        """``precision``, ``recall``, ``f1`` rounded to 4 places."""
        return {"precision": round(self.precision, 4), "recall": round(self.recall, 4),
                "f1": round(self.f1, 4)}


def pixel_counts(prob: np.ndarray, road: np.ndarray, valid: np.ndarray | None = None,
                 threshold: float = 0.5) -> Counts:
    """Pixel counts of ``prob ≥ threshold`` against `road` over `valid` pixels."""
    pred = prob >= threshold
    if valid is not None:
        pred = pred & valid
        road = road & valid
    tp = float(np.count_nonzero(pred & road))
    return Counts(tp, float(np.count_nonzero(road)), tp, float(np.count_nonzero(pred)))


def skeleton(binary: np.ndarray) -> np.ndarray:
    """One-pixel centre lines of a binary image (scikit-image's skeletonize)."""
    from skimage.morphology import skeletonize

    return np.asarray(skeletonize(np.asarray(binary, dtype=bool)), dtype=bool)


def _near(lines: np.ndarray, tolerance_px: float) -> np.ndarray:
    if not lines.any():
        return np.zeros_like(lines, dtype=bool)
    dist = cv2.distanceTransform((~lines).astype(np.uint8), cv2.DIST_L2, 5)
    return dist <= tolerance_px


def centerline_counts(prob: np.ndarray, road: np.ndarray, valid: np.ndarray | None = None, *,
                      threshold: float = 0.5, tolerance_px: float = 8.0,
                      reference_skeleton: np.ndarray | None = None) -> Counts:
    """Centre-line counts: the skeleton of ``prob ≥ threshold`` against the skeleton of `road`.

    Skeleton pixels outside `valid` are not counted on either side.
    """
    pred = skeleton(prob >= threshold)
    ref = skeleton(road) if reference_skeleton is None else reference_skeleton
    if valid is not None:
        pred = pred & valid
        ref = ref & valid
    tp_ref = float(np.count_nonzero(ref & _near(pred, tolerance_px)))
    tp_pred = float(np.count_nonzero(pred & _near(ref, tolerance_px)))
    return Counts(tp_ref, float(np.count_nonzero(ref)), tp_pred, float(np.count_nonzero(pred)))


def summarize(counts: Mapping[str, Counts]) -> dict[str, dict[str, float]]:
    """``{name: {precision, recall, f1}}``."""
    return {k: v.as_dict() for k, v in counts.items()}
