"""The stereo matcher end to end: :func:`run_stereo` and its :class:`StereoResult`.

The stages, in the order of Appendix 3 Figure 4:

1. read the pair and match its brightness (:mod:`delineate.core.stereo.io`);
2. wavelet features and homogeneous regions (§4.1, §4.2 step 1);
3. the scene sketch of both images (§4.4);
4. the ambiguity matrix on the candidate lattice (§4.2);
5. initial matching of about N pairs by increasing ambiguity (§4.3), by
   default one per candidate that passed the uniqueness test
   (:func:`delineate.core.stereo.matching.auto_count`); the right points
   refined to sub-pixel (:mod:`delineate.core.stereo.subpixel`, not in the paper);
6. the filters: semantic, fundamental matrix, occlusion boundary,
   Mahalanobis (§4.4–4.7), then the dense model's consensus;
7. the dense disparity map (§4.8).

The document of a result is the ``matches.json`` layout: pixel coordinates
``[x, y]`` with (0, 0) at the centre of the top-left pixel; the left point
of a match is a pixel, the right one refined to sub-pixel.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.stats import chi2

from delineate.core.errors import EmptyInputError
from delineate.core.raster import Grid
from delineate.core.stereo import filters
from delineate.core.stereo._blas import single_blas_thread
from delineate.core.stereo.dense import dense_model, densify, disparity_range
from delineate.core.stereo.features import FeatureImage, feature_image, wavelet_features
from delineate.core.stereo.geometry import Epipolar
from delineate.core.stereo.io import StereoImage, load_pair, read_fundamental
from delineate.core.stereo.matching import auto_count, initial_matches
from delineate.core.stereo.overlay import LABELS, OverlayModel, load_model, scene_sketch
from delineate.core.stereo.params import StereoParams
from delineate.core.stereo.subpixel import refine_right
from delineate.core.stereo.uniqueness import ambiguity

__all__ = ["StereoResult", "run_stereo"]

PathOrArray = str | os.PathLike[str] | np.ndarray


@dataclass(frozen=True, eq=False)
class StereoResult:
    """Certified matches, the dense disparity and the scene sketch of a pair.

    Attributes
    ----------
    left, right : (n, 2) ndarray of float
        Matched points ``(x, y)``; (0, 0) is the centre of the top-left pixel.
    certainty : (n,) ndarray of float
        P(χ²₇ ≥ d²) of the pair's Mahalanobis distance within its semantic
        label: 1 for a perfectly typical pair, down to α at the filter's cut.
    labels : (n,) ndarray of uint8
        Semantic label of each left point (0 without the scene sketch).
    fundamental : (3, 3) ndarray or None
        The given F, or the one estimated from the matches (None: too few).
    counts : dict of str to int
        Survivors of each stage, and the dense pixels by origin.
    timings : dict of str to float
        Seconds per stage.
    disparity : (H, W) ndarray of float32 or None
        ``x_left − x_right`` per left pixel, NaN where unknown; None with ``dense=False``.
    confidence : (H, W) ndarray of float32 or None
        How each disparity was obtained (1 certified … 0.1 interpolated, 0 unknown).
    overlay_labels : (H, W) ndarray of uint8
        Scene sketch of the left image at full resolution.
    grid : Grid
        The left image's grid (for writing the disparity).
    rectified : bool
        Epipolar lines are the rows (no F was given).
    image : (H, W) ndarray of uint8
        The left image in grey, for pictures.
    """

    left: np.ndarray
    right: np.ndarray
    certainty: np.ndarray
    labels: np.ndarray
    fundamental: np.ndarray | None
    counts: dict[str, int]
    timings: dict[str, float]
    disparity: np.ndarray | None
    confidence: np.ndarray | None
    overlay_labels: np.ndarray
    grid: Grid
    rectified: bool
    image: np.ndarray = field(repr=False)

    @property
    def density(self) -> float | None:
        """Fraction of the pixels with a disparity (None without the dense stage)."""
        if self.disparity is None:
            return None
        return float(np.isfinite(self.disparity).mean())

    @property
    def n_matches(self) -> int:
        """Number of certified matches."""
        return len(self.left)

    def document(self) -> dict[str, Any]:
        """The ``matches.json`` document (JSON-ready, no NaN)."""
        matches = [{"left": [round(float(a), 3), round(float(b), 3)],
                    "right": [round(float(c), 3), round(float(d), 3)],
                    "certainty": round(float(k), 4), "label": LABELS[int(lab)]}
                   for (a, b), (c, d), k, lab in zip(self.left, self.right, self.certainty, self.labels,
                                                     strict=True)]
        fm = None if self.fundamental is None else [[float(v) for v in row] for row in self.fundamental]
        return {"matches": matches, "fundamental_matrix": fm, "counts": dict(self.counts),
                "timings": {k: round(float(v), 4) for k, v in self.timings.items()}}


class _Clock:
    """Seconds per stage."""

    def __init__(self) -> None:
        self.timings: dict[str, float] = {}
        self.start = time.perf_counter()

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        t = time.perf_counter()
        yield
        self.timings[name] = self.timings.get(name, 0.0) + time.perf_counter() - t

    def total(self) -> dict[str, float]:
        return {**self.timings, "total": time.perf_counter() - self.start}


def _features(a: StereoImage, b: StereoImage, p: StereoParams) -> tuple[FeatureImage, FeatureImage]:
    fa, fb = wavelet_features(a.grey), wavelet_features(b.grey)
    both = np.concatenate([fa[a.valid], fb[b.valid]])
    scale = np.maximum(both.std(axis=0), 1e-3)
    kw: dict[str, Any] = {"snr": p.homogeneity, "spacing": p.lattice_spacing, "gamma": p.support_gamma,
                          "border": p.border}
    return (feature_image(fa, a.picture, scale, valid=a.valid, **kw),
            feature_image(fb, b.picture, scale, valid=b.valid, **kw))


def _sketches(a: StereoImage, b: StereoImage, p: StereoParams) -> tuple[np.ndarray, np.ndarray]:
    if not p.semantic:
        return np.zeros(a.shape, np.uint8), np.zeros(b.shape, np.uint8)
    model: OverlayModel | None = load_model(p.overlay_model) if p.overlay_model else None
    return scene_sketch(a.picture, model), scene_sketch(b.picture, model)


@dataclass
class _Pairs:
    """The pairs still standing and their records while the filters run."""

    left: np.ndarray
    right: np.ndarray
    delta: np.ndarray
    counts: dict[str, int]
    d2: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def keep(self, mask: np.ndarray, stage: str) -> None:
        self.left, self.right, self.delta = self.left[mask], self.right[mask], self.delta[mask]
        if len(self.d2) == len(mask):
            self.d2 = self.d2[mask]
        self.counts[stage] = len(self.left)


def _match(fl: FeatureImage, fr: FeatureImage, geom: Epipolar, p: StereoParams, clock: _Clock,
           counts: dict[str, int]) -> _Pairs:
    """Stages 4–5: candidates, ambiguity, initial matching."""
    lattice = np.zeros(fl.shape, bool)
    lattice[::p.candidate_step, ::p.candidate_step] = True
    ys, xs = np.nonzero(fl.matchable & lattice)
    counts["candidates"] = len(xs)
    if len(xs) < 8:
        raise EmptyInputError(f"only {len(xs)} textured points to match; the images are nearly blank")
    with clock.stage("uniqueness"):
        amb = ambiguity(fl, fr, xs, ys, geom, s1=p.s1, s2=p.s2, lam=p.subpixel_tolerance, border=p.border)
    counts["unambiguous"] = int(amb.unambiguous.sum())
    sought = auto_count(amb, fl.shape, per_px=p.auto_per_px) if p.n_matches == "auto" else p.n_matches
    counts["sought"] = sought
    with clock.stage("matching"):
        init = initial_matches(fl, fr, amb, n=sought, s2=p.s2, step=p.candidate_step,
                               min_separation=p.min_separation)
    counts["examined"] = init.examined
    for reason, n in init.rejected.items():
        counts[f"rejected_{reason}"] = n
    i = init.index
    left = np.c_[amb.xs[i], amb.ys[i]].astype(float)
    right = np.c_[amb.qx[i], amb.qy[i]].astype(float)   # on the grid: refined by Lucas–Kanade next
    delta = (fl.features[amb.ys[i], amb.xs[i]] - fr.features[amb.qy[i], amb.qx[i]]).astype(float)
    counts["initial"] = len(i)
    return _Pairs(left, right, delta, counts)


def _filter(pairs: _Pairs, a: StereoImage, b: StereoImage, sketches: tuple[np.ndarray, np.ndarray],
            F: np.ndarray | None, p: StereoParams) -> np.ndarray | None:
    """Stage 6 up to Mahalanobis; returns the fundamental matrix used."""
    if p.semantic:
        pairs.keep(filters.semantic_filter(*sketches, pairs.left, pairs.right), "semantic")
    keep, F_used = filters.fundamental_filter(pairs.left, pairs.right, F=F, method=p.fundamental_method,
                                              tolerance=p.epipolar_tolerance)
    pairs.keep(keep, "fundamental")
    pairs.keep(filters.occlusion_filter(a.grey, b.grey, pairs.left, pairs.right, chi2_bound=p.chi2_occlusion,
                                        floor=p.occlusion_floor, gradient=p.occlusion_gradient), "occlusion")
    labels = sketches[0][pairs.left[:, 1].astype(int), pairs.left[:, 0].astype(int)]
    keep, pairs.d2 = filters.mahalanobis_filter(pairs.delta, labels, alpha=p.mahalanobis_alpha)
    pairs.keep(keep, "mahalanobis")
    return F_used


def run_stereo(left: str | os.PathLike[str], right: str | os.PathLike[str], *,
               fundamental: PathOrArray | None = None, params: StereoParams | None = None,
               dense: bool = True) -> StereoResult:
    """Certified correspondences, the scene sketch and the dense disparity of a stereo pair.

    Parameters
    ----------
    left, right : path-like
        The images (PNG, JPEG, TIFF; grey or RGB; the same size).
    fundamental : path-like or (3, 3) ndarray, optional
        F with ``x_rightᵀ F x_left = 0``, as a text file of 3 × 3 numbers or
        an array. Without it the pair is taken as rectified (conjugates on
        the same row) and F is estimated from the matches.
    params : StereoParams, optional
        Default ``StereoParams()``: the paper's values where it gives them, N = "auto".
    dense : bool
        Also build the disparity map (§4.8).

    Returns
    -------
    StereoResult

    Raises
    ------
    RasterIOError
        An image is missing or unreadable.
    InvalidInputError
        The images differ in size; a bad fundamental matrix.
    EmptyInputError
        A blank image, or nothing textured to match.
    InvalidParameterError
        Bad parameters.

    References
    ----------
    SRI report §6 and Appendix 3 §4 (Figures 3–4).
    """
    with single_blas_thread():
        return _run(left, right, fundamental, params or StereoParams(), dense)


def _run(left: str | os.PathLike[str], right: str | os.PathLike[str], fundamental: PathOrArray | None,
         p: StereoParams, dense: bool) -> StereoResult:
    clock = _Clock()
    with clock.stage("read"):
        a, b = load_pair(left, right, max_pixels=p.max_pixels)
        F_given = read_fundamental(fundamental) if fundamental is not None else None
        geom = (Epipolar.from_fundamental(F_given, a.shape) if F_given is not None
                else Epipolar.rectified(a.shape))
    with clock.stage("features"):
        fl, fr = _features(a, b, p)
    with clock.stage("overlay"):
        sketches = _sketches(a, b, p)
    counts: dict[str, int] = {}
    pairs = _match(fl, fr, geom, p, clock, counts)
    with clock.stage("subpixel"):
        pairs.right = refine_right(a.grey, b.grey, pairs.left, pairs.right, rows=geom.rows)
    with clock.stage("filters"):
        F_used = _filter(pairs, a, b, sketches, F_given, p)
    disparity = confidence = None
    if dense or p.consensus:
        with clock.stage("dense"):
            disparity, confidence = _dense(pairs, a, b, geom, sketches[0], p, dense=dense)
    certainty = chi2.sf(np.where(np.isfinite(pairs.d2), pairs.d2, 0.0), df=7) if len(pairs.d2) else pairs.d2
    labels = sketches[0][pairs.left[:, 1].astype(int), pairs.left[:, 0].astype(int)]
    counts["certified"] = len(pairs.left)
    return StereoResult(
        left=pairs.left, right=pairs.right, certainty=np.asarray(certainty, float), labels=labels,
        fundamental=F_used if F_used is not None else (None if geom.rows else geom.F),
        counts=counts, timings=clock.total(), disparity=disparity, confidence=confidence,
        overlay_labels=sketches[0], grid=a.grid, rectified=geom.rows,
        image=np.clip(a.grey, 0, 255).astype(np.uint8))


def _dense(pairs: _Pairs, a: StereoImage, b: StereoImage, geom: Epipolar, labels: np.ndarray,
           p: StereoParams, *, dense: bool) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Stage 6's consensus and stage 7; updates `pairs` and their counts."""
    dmin, dmax, lo, hi = disparity_range(pairs.left, pairs.right, a.shape, margin=p.disparity_margin)
    model = dense_model(a, b, geom, dmin, dmax, lo, hi, radius=p.census_radius, p1=p.sgm_p1, p2=p.sgm_p2,
                        ad_weight=p.ad_weight, ad_truncation=p.ad_truncation)
    if p.consensus:
        pairs.keep(filters.consensus_filter(np.where(model.consistent, model.disparity, np.nan),
                                            model.unstable, pairs.left, pairs.right,
                                            radius=p.consensus_radius, tolerance=p.consensus_tolerance),
                   "consensus")
    if not dense:
        return None, None
    disp, conf, dense_counts = densify(model, labels, pairs.left, pairs.right, semantic=p.semantic)
    pairs.counts.update({f"dense_{k}": v for k, v in dense_counts.items()})
    return disp, conf

