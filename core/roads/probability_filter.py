"""MASK and SF on learned evidence: centre lines of a road probability, and segs scored by it.

With the learned detector (:mod:`delineate.core.roads.detector`) the evidence
is a road probability per pixel instead of a line-detector response. The
chain keeps the report's stages (Appendix 1 §4.1–4.3):

* **MASK** (:func:`centre_lines`): the pixels of probability at least
  ``threshold``, grown by hysteresis over pixels of at least
  ``threshold × low_factor`` that touch them, thinned to one-pixel centre
  lines. The grown region itself is the *evidence* the linker searches for
  gap-closing paths in (Appendix 2 §3: "an acceptably dense path").
* **MST → RPATHS**: unchanged (:mod:`~delineate.core.roads.mst`,
  :mod:`~delineate.core.roads.paths`), on the centre-line pixels.
* **SF** (:func:`probability_filter`): a path's mean probability along its
  centre line is its score, as the report scores a seg by its attributes;
  a seg scoring under ``threshold × accept_factor`` or shorter than
  ``min_length_m`` (unless the image border cuts it) is rejected. The
  hand-set photometric tests of the classic filter (width, sidedness,
  roughness, water, texture) are left out: they measure how a road looks,
  which the detector has learned from labelled imagery.

Every bound is in LD pixels or metres as named; probabilities in [0, 1].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from skimage.filters import apply_hysteresis_threshold
from skimage.morphology import skeletonize

from delineate.core.errors import InvalidParameterError
from delineate.core.roads.paths import RPath
from delineate.core.roads.semantic_filter import Rejection, Seg, SegScores

__all__ = ["ProbabilityParams", "centre_lines", "probability_filter", "sample"]


@dataclass(frozen=True)
class ProbabilityParams:
    """MASK and SF bounds on a road-probability raster.

    Attributes
    ----------
    threshold : float or None
        Probability at which a pixel is road; None: the model's own
        (``delineate.threshold`` in its metadata).
    low_factor : float
        Hysteresis: pixels of at least ``threshold × low_factor`` join the
        road region where they touch a pixel of at least ``threshold``.
    accept_factor : float
        A seg whose mean probability along its centre line is under
        ``threshold × accept_factor`` is rejected (``low road probability``).
    min_length_m : float
        Shorter segs are rejected (``short``), unless an end lies on the image border.
    min_region_px : int
        Road regions of fewer pixels (LD grid) are dropped before thinning.
    """

    threshold: float | None = None
    low_factor: float = 0.6
    accept_factor: float = 1.0
    min_length_m: float = 16.0
    min_region_px: int = 12

    def __post_init__(self) -> None:
        if self.threshold is not None and not 0.0 < self.threshold < 1.0:
            raise InvalidParameterError(f"probability threshold must be in (0, 1), got {self.threshold}")
        if not (0.0 < self.low_factor <= 1.0 and self.accept_factor > 0 and self.min_length_m >= 0
                and self.min_region_px >= 0):
            raise InvalidParameterError("probability: need 0 < low_factor <= 1, accept_factor > 0, "
                                        "min_length_m >= 0 and min_region_px >= 0")

    def high(self, model_threshold: float) -> float:
        """The threshold in use: this one, else the model's."""
        return self.threshold if self.threshold is not None else model_threshold


def centre_lines(prob: np.ndarray, valid: np.ndarray | None, *, threshold: float,
                 params: ProbabilityParams) -> tuple[np.ndarray, np.ndarray]:
    """The MASK (one-pixel centre lines) and the road region of a probability array.

    Parameters
    ----------
    prob : (H, W) ndarray of float
        Road probability in [0, 1] on the LD grid.
    valid : (H, W) ndarray of bool, optional
        Pixels with data; nothing is road elsewhere.
    threshold : float
        The high hysteresis threshold.

    Returns
    -------
    mask, region : (H, W) ndarray of bool
    """
    p = np.asarray(prob, dtype=np.float32)
    region = apply_hysteresis_threshold(p, threshold * params.low_factor, threshold)
    if valid is not None:
        region &= valid
    if params.min_region_px > 1 and region.any():
        labels, n = ndimage.label(region, structure=np.ones((3, 3)))
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        region &= (sizes >= params.min_region_px)[labels]
    # fill pinholes so that the thinning does not make loops around them
    filled = ndimage.binary_closing(region, structure=np.ones((3, 3)), border_value=0) | region
    return skeletonize(filled), region


def sample(prob: np.ndarray, rc: np.ndarray) -> np.ndarray:
    """Bilinear samples of `prob` at sub-pixel (row, col) points (clamped to the array)."""
    h, w = prob.shape
    r = np.clip(rc[:, 0], 0, h - 1)
    c = np.clip(rc[:, 1], 0, w - 1)
    return np.asarray(ndimage.map_coordinates(prob, [r, c], order=1, mode="nearest"), float)


def _scores(length_px: float, probability: float, width_m: float) -> SegScores:
    nan = math.nan
    return SegScores(length_px=length_px, direction_consistency=nan, arc_rms_px=nan, width_m=width_m,
                     asymmetry=nan, contrast=nan, contrast_consistency=nan, uniformity=nan, roughness=nan,
                     sidedness=nan, repetition=nan, polarity=0, snr=nan, water_side=nan,
                     water_other_side=nan, water_centre=nan, probability=probability)


def probability_filter(paths: list[RPath], prob: np.ndarray, region: np.ndarray, *, threshold: float,
                       resolution_m: float, params: ProbabilityParams,
                       image_box: tuple[int, int, int, int]) -> list[Seg]:
    """Judge each RPATH by its mean road probability and its length.

    Parameters
    ----------
    paths : list of RPath
        In the pixels of `prob`.
    prob : (H, W) ndarray of float
        Road probability on the LD grid.
    region : (H, W) ndarray of bool
        The road region (:func:`centre_lines`); twice a centre pixel's
        distance to its edge is the seg's width.
    threshold : float
        The high threshold in use.
    resolution_m : float
        Metres per pixel of the LD grid.
    image_box : (r0, c0, r1, c1)
        The image's extent in these pixels (an end within two pixels of it is on the border).

    Returns
    -------
    list of Seg
        One per path, with ``scores.probability`` its mean probability.
    """
    if not paths:
        return []
    half_width = ndimage.distance_transform_edt(region)
    r0, c0, r1, c1 = image_box
    least = threshold * params.accept_factor
    out = []
    for q in paths:
        rc = np.asarray(q.rc, float)
        steps = np.hypot(*np.diff(rc, axis=0).T) if len(rc) > 1 else np.zeros(0)
        length = float(steps.sum())
        mean = float(sample(prob, rc).mean())
        ri = np.clip(np.round(rc).astype(int), 0, np.array(prob.shape) - 1)
        width = float(2.0 * np.median(half_width[ri[:, 0], ri[:, 1]]) * resolution_m)
        ends = rc[[0, -1]]
        on_border = bool(((ends[:, 0] - r0 < 2) | (r1 - 1 - ends[:, 0] < 2)
                          | (ends[:, 1] - c0 < 2) | (c1 - 1 - ends[:, 1] < 2)).any())
        reasons = []
        if length * resolution_m < params.min_length_m and not on_border:
            reasons.append(Rejection.SHORT)
        if mean < least:
            reasons.append(Rejection.LOW_PROBABILITY)
        out.append(Seg(rc, _scores(length, mean, width), not reasons, tuple(reasons)))
    return out
