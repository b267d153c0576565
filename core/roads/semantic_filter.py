"""SF: split RPATHS at salient points and keep the segs that could be roads (SRI report, Appendix 1 §4.3).

The filter "first partitions the path at its salient points" and then judges
each *seg* "on an accept or reject basis". Its bounds are
:class:`~delineate.core.roads.semantic_filter_params.SemanticFilterParams`,
one group per test (pixels of the LD grid unless ``_m``; brightness in the LD
stretch, 0–1).

The report's four attributes, as it defines them:

* **length** (``length``) and **coherence**;
* **directional consistency** (``shape``): a histogram of the chain-code directions;
* **smoothness** (``shape``): the RMS deviation from a best-fitting circular arc;
* **randomness** (``repetition``): repeated structure, made concrete as the
  share of the seg with parallel MASK lines of its polarity on *both* sides
  (furrows, crop rows, roof ridges).

Ours, measured on the image across the seg, which a road extractor at 2–8 m
needs at once where the report leaves it to later stages:

* **width** (``width``): the full width at half contrast of the cross profile;
* **sidedness** (``edge``, ``one_sided``): a line stands out from both near
  sides, a step edge (field boundary, bank, forest edge) from one only; the
  score is the contrast to the weaker side over the mean contrast (1 for a
  symmetric line, ≤ 0 for a step);
* **contrast consistency** (``contrast``): the share of the seg whose centre
  stands out from both sides with the seg's polarity;
* **roughness** (``roughness``, ``track``): the spread of the brightness along
  the centre line against its contrast (tree crowns, roofs, shadows);
* **water** (``water``): the report expects "non-road structures (e.g., a
  river)" to pass the earlier filters. Open water is the darkest thing in the
  stretched scene, so a light seg with water on one side only (a bank) and a
  dark seg whose centre is water are rejected;
* **texture** (``texture``), where the image is at least twice as fine as the
  LD grid: a long dark seg mottled at crown scale is a row of trees;
* **verges** (``verge``, ``corridor``): along a road through a forest the lit
  verge is the clean line and the asphalt hardly one; such a seg is moved onto
  the smooth dark dip beside it.

A long seg rejected only for a reason one stretch can cause alone
(:data:`PIECEWISE`) is judged again in pieces (``pieces``; the report judges a
seg once). Salient points are local maxima of the turning angle over
``split.window_px`` of arc on each side, a robust stand-in for the
Fischler–Wolf partitioning the report cites. Every rejection reason is a
:class:`Rejection`.

References
----------
.. [1] SRI report, Appendix 1 §4.3 "The Semantic Filter (SF)".
.. [2] M. A. Fischler, H. C. Wolf, "Locating perceptually salient points on
       planar curves", IEEE PAMI 16(2), 1994.
"""

from __future__ import annotations

import enum
import itertools
import math
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from functools import lru_cache

import cv2
import numpy as np

from delineate.core.errors import InvalidInputError, InvalidParameterError
from delineate.core.linework import arc_lengths
from delineate.core.roads.line_mask import LineMask
from delineate.core.roads.paths import RPath
from delineate.core.roads.ragged import Polylines, grouped_mean, grouped_median
from delineate.core.roads.semantic_filter_params import SemanticFilterParams

__all__ = ["GAP_FILLING", "PIECEWISE", "RESCUABLE", "Rejection", "Seg", "SegScores", "SemanticFilterParams",
           "fills_gaps", "semantic_filter", "split_at_salient_points"]


class Rejection(enum.StrEnum):
    """Why the filter rejected a seg; the value is the text written to every output."""

    #: shorter than the least length, and not cut by the image border
    SHORT = "short"
    #: wider than a road (a river, a field margin)
    TOO_WIDE = "too wide"
    #: narrower than a road
    TOO_NARROW = "too narrow"
    #: stands out from one near side only, or its far sides differ too much: a step edge
    EDGE = "edge"
    #: the centre does not stand out from both sides with the seg's polarity along enough of it
    INCONSISTENT_CONTRAST = "inconsistent contrast"
    #: parallel lines of the same polarity on both sides: furrows, crop rows, roof ridges
    REPEATED_STRUCTURE = "repeated structure"
    #: a light line with water on one side only (a bank), or a dark line that is water
    WATER = "water"
    #: not clearly two-sided and rougher than a one-sided seg may be (a hedge along a field)
    ONE_SIDED_AND_ROUGH = "one-sided and rough"
    #: dark, not clearly two-sided and wide (the dark band along a forest edge, a shadow)
    ONE_SIDED_AND_WIDE = "one-sided and wide"
    #: brightness varies too much along it for its contrast (tree crowns, roofs, shadows)
    ROUGH = "rough"
    #: too few chain-code steps in one direction
    NO_CONSISTENT_DIRECTION = "no consistent direction"
    #: too far from the best-fitting circular arc or line
    NOT_SMOOTH = "not smooth"
    #: dark, long and mottled at crown scale on the finer image: a row of trees
    TEXTURED = "textured"
    #: learned evidence: the mean road probability along it is under the acceptance bound
    LOW_PROBABILITY = "low road probability"


#: Reasons that one stretch of a long seg can bring about alone; a long seg rejected only for
#: these is judged again in pieces (``SemanticFilterParams.pieces``).
PIECEWISE = frozenset({Rejection.EDGE, Rejection.ROUGH, Rejection.INCONSISTENT_CONTRAST,
                       Rejection.ONE_SIDED_AND_ROUGH})

#: Reasons that do not rule a seg out as a road's continuation (the linker may extend a road
#: along such a seg; it never starts one from it).
RESCUABLE = frozenset({Rejection.ROUGH, Rejection.EDGE, Rejection.NOT_SMOOTH,
                       Rejection.NO_CONSISTENT_DIRECTION, Rejection.INCONSISTENT_CONTRAST,
                       Rejection.SHORT, Rejection.LOW_PROBABILITY})

#: Reasons that leave a seg fit to close a gap between two roads' segs and nothing else (the
#: linker extends a dead end along it only when its far end touches another seg): a road
#: beside a field as bright as itself measures too wide and one-sided; by the junction, a
#: side road's profile takes in the road it meets.
GAP_FILLING = frozenset({Rejection.TOO_WIDE, Rejection.ONE_SIDED_AND_ROUGH, Rejection.ONE_SIDED_AND_WIDE})


def fills_gaps(reasons: Iterable[Rejection], filling: frozenset[Rejection] = GAP_FILLING) -> bool:
    """Whether a seg rejected for `reasons` may close a gap and nothing else.

    Some reason is in `filling` (a subset of :data:`GAP_FILLING`), the rest
    are :data:`RESCUABLE`.
    """
    why = set(reasons)
    return bool(why & filling) and why <= RESCUABLE | filling


@dataclass(frozen=True)
class SegScores:
    """What the filter measured on a seg (all lengths in pixels unless ``_m``)."""

    length_px: float
    direction_consistency: float
    arc_rms_px: float
    width_m: float
    asymmetry: float
    contrast: float
    contrast_consistency: float
    uniformity: float
    roughness: float
    sidedness: float
    repetition: float
    polarity: int
    snr: float
    water_side: float
    water_other_side: float
    water_centre: float
    texture: float = float("nan")
    shift_px: float = 0.0
    corridor: float = float("nan")
    corridor_ridges: float = float("nan")
    corridor_far_texture: float = float("nan")
    #: mean road probability along the seg (learned evidence only)
    probability: float = float("nan")


@dataclass(frozen=True, eq=False)
class Seg:
    """A coherent sub-path of an RPATH with the filter's verdict.

    Attributes
    ----------
    rc : (n, 2) ndarray of float
        Sub-pixel (row, col) along the seg.
    scores : SegScores
    accepted : bool
    reasons : tuple of Rejection
        Why it was rejected (empty when accepted).
    """

    rc: np.ndarray
    scores: SegScores
    accepted: bool
    reasons: tuple[Rejection, ...] = field(default=())


def _salient_cuts(lines: Polylines, turn_deg: float, window_px: float) -> np.ndarray:
    """Global point indexes where lines turn most (local maxima of turning above the limit)."""
    n = len(lines.points)
    if n == 0:
        return np.zeros(0, np.int64)
    s, starts = lines.global_arc()
    lid = lines.line_of_point
    first, last = lines.offsets[:-1][lid], lines.offsets[1:][lid] - 1
    back = np.clip(np.searchsorted(s, s - window_px, side="right") - 1, first, last)
    ahead = np.clip(np.searchsorted(s, s + window_px, side="left"), first, last)
    pts = lines.points
    v1, v2 = pts - pts[back], pts[ahead] - pts
    norm = np.hypot(v1[:, 0], v1[:, 1]) * np.hypot(v2[:, 0], v2[:, 1])
    cos = np.where(norm > 0, (v1 * v2).sum(axis=1) / np.where(norm > 0, norm, 1), 1.0)
    turn = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    local = s - starts[lid]
    length = lines.lengths()[lid]
    turn[(local < window_px) | (local > length - window_px)] = 0.0  # ends have no turn of their own
    hot = turn > turn_deg
    if not hot.any():
        return np.zeros(0, np.int64)
    # runs of consecutive hot points within one line; cut at each run's sharpest point
    brk = np.r_[True, ~hot[:-1] | (lid[1:] != lid[:-1])] & hot
    run_id = np.cumsum(brk) - 1
    idx = np.flatnonzero(hot)
    runs = run_id[idx]
    order = np.lexsort((-turn[idx], runs))
    firsts = np.r_[True, runs[order][1:] != runs[order][:-1]]
    return idx[order][firsts]


def split_at_salient_points(rc: np.ndarray, *, turn_deg: float = 40.0,
                            window_px: float = 4.0) -> list[np.ndarray]:
    """Cut a path at its high-curvature points.

    Parameters
    ----------
    rc : (n, 2) ndarray of float
        Path points.
    turn_deg : float
        Turning (over `window_px` of arc on each side) that makes a point salient.
    window_px : float

    Returns
    -------
    list of (m, 2) ndarray
        The pieces; neighbouring pieces share their cut point.
    """
    lines = Polylines.from_list([np.asarray(rc, float)])
    return lines.split(_salient_cuts(lines, turn_deg, window_px)).to_list()


@dataclass(frozen=True)
class _Batch:
    """Per-seg measurements of a whole batch, as arrays."""

    length: np.ndarray
    direction: np.ndarray
    arc_rms: np.ndarray
    width_m: np.ndarray
    asymmetry: np.ndarray
    contrast: np.ndarray
    consistency: np.ndarray
    uniformity: np.ndarray
    roughness: np.ndarray
    sidedness: np.ndarray
    repetition: np.ndarray
    polarity: np.ndarray
    snr: np.ndarray
    water: np.ndarray  # (k, 3): darker side band, brighter side band, centre
    texture: np.ndarray  # NaN without a finer image
    corridor: np.ndarray  # (k, 2): centre below the lower verge ridge; ridges above the far sides


def _direction_consistency(segs: Polylines) -> np.ndarray:
    """Per seg: share of chain-code steps (length-weighted) in the best 3 adjacent of 8 bins."""
    d, lid = segs.steps()
    length = np.hypot(d[:, 0], d[:, 1])
    bins = np.mod(np.round(np.arctan2(d[:, 0], d[:, 1]) / (np.pi / 4)).astype(np.int64), 8)
    hist = np.bincount(lid * 8 + bins, weights=length, minlength=8 * len(segs)).reshape(-1, 8)
    window = hist + np.roll(hist, 1, axis=1) + np.roll(hist, -1, axis=1)
    total = hist.sum(axis=1)
    return np.where(total > 0, window.max(axis=1) / np.maximum(total, 1e-12), 0.0)


def _arc_rms(segs: Polylines) -> np.ndarray:
    """Per seg: RMS distance from the best-fitting circle (Kåsa) or line, whichever is closer."""
    k = len(segs)
    lid = segs.line_of_point
    n = np.maximum(segs.sizes, 1).astype(float)

    def mean(v: np.ndarray) -> np.ndarray:
        return np.bincount(lid, weights=v, minlength=k) / n

    x = segs.points[:, 1] - mean(segs.points[:, 1])[lid]
    y = segs.points[:, 0] - mean(segs.points[:, 0])[lid]
    sxx, syy, sxy = mean(x * x), mean(y * y), mean(x * y)
    lam_min = 0.5 * (sxx + syy) - np.sqrt(0.25 * (sxx - syy) ** 2 + sxy**2)
    line_rms = np.sqrt(np.maximum(lam_min, 0.0))
    z = x * x + y * y
    a = np.stack([np.stack([sxx, sxy, np.zeros(k)], -1), np.stack([sxy, syy, np.zeros(k)], -1),
                  np.stack([np.zeros(k), np.zeros(k), np.ones(k)], -1)], axis=1)
    b = -np.stack([mean(x * z), mean(y * z), mean(z)], axis=-1)
    det = np.linalg.det(a)
    ok = np.abs(det) > 1e-9
    sol = np.zeros((k, 3))
    if ok.any():
        sol[ok] = np.linalg.solve(a[ok], b[ok][..., None])[..., 0]
    cx, cy = -sol[:, 0] / 2, -sol[:, 1] / 2
    r2 = cx**2 + cy**2 - sol[:, 2]
    ok &= r2 > 0
    radius = np.sqrt(np.where(ok, r2, 1.0))
    resid = (np.hypot(x - cx[lid], y - cy[lid]) - radius[lid]) ** 2
    circle_rms = np.where(ok, np.sqrt(mean(resid)), np.inf)
    out = np.minimum(line_rms, circle_rms)
    return np.where(segs.sizes >= 3, out, 0.0)


def _profiles(image: np.ndarray, pts: np.ndarray, normal: np.ndarray,
              half: float) -> tuple[np.ndarray, np.ndarray]:
    """Image values along the normals: offsets (K,) and values (M, K)."""
    offsets = np.arange(-half, half + 1e-9, 0.5, dtype=np.float32)
    rows = (pts[:, :1] + normal[:, :1] * offsets[None, :]).astype(np.float32)
    cols = (pts[:, 1:] + normal[:, 1:] * offsets[None, :]).astype(np.float32)
    return offsets, _remap(image, rows, cols)


def _cross_section(offsets: np.ndarray, v: np.ndarray, polarity: np.ndarray) -> dict[str, np.ndarray]:
    """Per profile: contrast, side asymmetry and full width at half contrast (px)."""
    v = v.astype(np.float64)
    centre = v[:, np.abs(offsets) <= 0.5].mean(axis=1)
    half = offsets.max()
    left = np.median(v[:, offsets <= -(half - 2.5)], axis=1)
    right = np.median(v[:, offsets >= half - 2.5], axis=1)
    background = 0.5 * (left + right)
    contrast = polarity * (centre - background)
    asym = np.abs(left - right) / np.maximum(np.abs(contrast), 1e-6)
    above = polarity[:, None] * (v - background[:, None]) >= 0.5 * np.maximum(contrast, 1e-6)[:, None]
    mid = len(offsets) // 2
    left_run = np.where(above[:, :mid + 1].all(axis=1), mid + 1,
                        np.argmin(above[:, :mid + 1][:, ::-1], axis=1))
    right_run = np.where(above[:, mid:].all(axis=1), len(offsets) - mid, np.argmin(above[:, mid:], axis=1))
    width = 0.5 * (left_run + right_run - 1).clip(min=0)  # samples are 0.5 px apart
    # the near sides (2.5–4 px out): a line stands out from both, a step edge lies between them
    near_l = np.median(v[:, (offsets <= -2.5) & (offsets >= -4.0)], axis=1)
    near_r = np.median(v[:, (offsets >= 2.5) & (offsets <= 4.0)], axis=1)
    near_contrast = polarity * (centre - 0.5 * (near_l + near_r))
    worst_side = np.minimum(polarity * (centre - near_l), polarity * (centre - near_r))
    sided = worst_side / np.maximum(np.abs(near_contrast), 1e-6)
    return {"contrast": contrast, "asym": asym, "width": width, "sided": sided}


def _repetition(lm: LineMask, pts: np.ndarray, normal: np.ndarray, polarity: np.ndarray) -> np.ndarray:
    """Per sample: whether parallel same-polarity MASK lines lie on both sides (2–8 px away)."""
    h, w = lm.mask.shape
    theta0 = lm.tangent[np.clip(np.round(pts[:, 0]).astype(int), 0, h - 1),
                        np.clip(np.round(pts[:, 1]).astype(int), 0, w - 1)]
    sides = []
    for sign in (-1, 1):
        found = np.zeros(len(pts), bool)
        for d in range(2, 9):
            rr = np.round(pts[:, 0] + sign * d * normal[:, 0]).astype(int)
            cc = np.round(pts[:, 1] + sign * d * normal[:, 1]).astype(int)
            inside = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
            rr, cc = np.clip(rr, 0, h - 1), np.clip(cc, 0, w - 1)
            hit = inside & lm.mask[rr, cc] & (lm.polarity[rr, cc] == polarity)
            hit &= np.abs(np.cos(lm.tangent[rr, cc] - theta0)) > 0.9
            found |= hit
        sides.append(found)
    return sides[0] & sides[1]


def _along_spread(v: np.ndarray, sid: np.ndarray, k: int, small: float, big: float) -> np.ndarray:
    """Per seg: robust spread of a band-passed signal sampled along the segs.

    `v` holds the samples of all segs (``sid``: whose), in order along each;
    the band is the difference of Gaussian smoothings of σ `small` and `big`
    samples. All segs go in one signal, separated
    by gaps wider than the kernels' reach; normalised convolution
    (filter(v·w) / filter(w)) keeps each seg to itself. Only the middle of a
    seg (a kernel's reach from its ends) counts where it is long enough; the
    spread is 1.4826 × the median absolute deviation, so a canopy patch over
    part of a road does not make it rough, crowns all along do. NaN for segs
    with fewer than 8 samples.
    """
    from scipy.ndimage import gaussian_filter1d

    counts = np.bincount(sid, minlength=k)
    gap = int(np.ceil(4 * big)) + 1
    start = np.r_[0, np.cumsum(counts + gap)][:-1]
    pos = start[sid] + (np.arange(len(sid)) - np.repeat(np.r_[0, np.cumsum(counts)][:-1], counts))
    signal = np.zeros(int(start[-1] + counts[-1] + gap) if k else 0)
    weight = np.zeros_like(signal)
    signal[pos], weight[pos] = v, 1.0

    def smooth(sigma: float) -> np.ndarray:
        num = gaussian_filter1d(signal, sigma, mode="constant")
        den = gaussian_filter1d(weight, sigma, mode="constant")
        return (num / np.maximum(den, 1e-9))[pos]

    bp = smooth(small) - smooth(big)
    local = pos - start[sid]
    trim = int(big)
    inner = (local >= trim) & (local < counts[sid] - trim)
    use = np.where((counts > 2 * trim + 8)[sid], inner, True)
    use &= (counts >= 8)[sid]
    med = grouped_median(np.where(use, bp, np.nan), sid, k)
    dev = np.abs(bp - med[sid])
    out = 1.4826 * grouped_median(np.where(use, dev, np.nan), sid, k)
    out[counts < 8] = np.nan
    return out


def _roughness(segs: Polylines, image: np.ndarray, width_px: np.ndarray, contrast: np.ndarray,
               resolution_m: float, band_m: tuple[float, float]) -> np.ndarray:
    """Per seg: band-passed variation of the brightness along the line, over its contrast.

    The line's middle third is sampled every metre (or every quarter pixel)
    and averaged across; the along-line signal is band-passed between
    ``band_m`` (Gaussian σ in metres) and its spread is divided by the seg's
    contrast. Asphalt and gravel vary little at the 2–8 m scale; a row of
    tree crowns (a hedgerow), a line of roofs or a chain of shadows varies a
    lot: this is our measure of the paper's "randomness" of a seg.
    """
    k = len(segs)
    step = min(0.25, 1.0 / resolution_m)
    pts, normal, sid = segs.sample(step)
    quarter = np.maximum(np.nan_to_num(width_px[sid], nan=1.0) / 4, 0.25)[:, None]
    offs = np.array([-1.0, 0.0, 1.0])[None, :] * quarter
    rows = (pts[:, :1] + normal[:, :1] * offs).astype(np.float32)
    cols = (pts[:, 1:] + normal[:, 1:] * offs).astype(np.float32)
    vals = _remap(image, rows, cols)
    v = vals.mean(axis=1).astype(np.float64)
    spread = _along_spread(v, sid, k, band_m[0] / resolution_m / step, band_m[1] / resolution_m / step)
    return spread / np.maximum(np.abs(contrast), 1e-6)


def _remap(image: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Bilinear samples of `image` at float32 (rows, cols) of any (n, m) shape."""
    vals = np.empty(rows.shape, np.float32)
    for a in range(0, len(rows), 30000):  # OpenCV maps are limited to 32767 rows
        vals[a:a + 30000] = cv2.remap(image, cols[a:a + 30000], rows[a:a + 30000],
                                      interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    return vals


def _texture(segs: Polylines, fine: np.ndarray, resolution_m: float,
             band_m: tuple[float, float], offset_px: np.ndarray | None = None) -> np.ndarray:
    """Per seg: crown-scale variation along the centre line on the image at twice the resolution.

    `fine` is the tile at twice the LD resolution (LD pixel index ``r`` lies
    at ``2r + 0.5`` on it). The centre line is sampled every metre and the
    texture is the robust spread of that signal band-passed between
    ``band_m`` (Gaussian σ, metres), in the LD stretch (0–1), not over the
    contrast: a chain of crowns varies by a share of the image's range,
    whatever the row's contrast to its field. With `offset_px` (per seg), the
    line is read that far beside the seg, along its normals.
    """
    k = len(segs)
    pts, normal, sid = segs.sample(1.0 / resolution_m)  # one metre, in LD pixels
    if offset_px is not None:
        pts = pts + np.asarray(offset_px, float)[sid, None] * normal
    rows = (2 * pts[:, :1] + 0.5).astype(np.float32)
    cols = (2 * pts[:, 1:] + 0.5).astype(np.float32)
    v = _remap(fine, rows, cols)[:, 0].astype(np.float64)
    return _along_spread(v, sid, k, band_m[0], band_m[1])


@lru_cache(maxsize=16)
def noise_texture(resolution_m: float, band_m: tuple[float, float]) -> float:
    """The texture (:func:`_texture`) that unit white pixel noise of the fine image gives.

    Measured once per resolution on a deterministic noise image, along
    straight lines at several angles and sub-pixel offsets: multiplied by the
    fine image's noise level it is what a perfectly smooth seg would score.
    """
    rng = np.random.default_rng(0)
    n = 160
    fine = rng.normal(0.0, 1.0, (2 * n, 2 * n)).astype(np.float32)
    lines = []
    for k, angle in enumerate(np.linspace(0.0, np.pi / 2, 9)):
        d = np.array([np.sin(angle), np.cos(angle)])
        start = np.array([20.0 + 0.37 * k, 20.0 + 0.61 * k])
        lines.append(start + np.outer(np.linspace(0.0, 100.0, 101), d))
    return float(np.nanmedian(_texture(Polylines.from_list(lines), fine, resolution_m, band_m)))


def _verge_shifts(rcs: list[np.ndarray], image: np.ndarray, fine: np.ndarray | None, b: _Batch,
                  accepted: np.ndarray, resolution_m: float, p: SemanticFilterParams) -> np.ndarray:
    """Per seg: how far (px, along its normals) a lit verge line lies from the dark road beside it.

    A candidate is an accepted light seg in dark surroundings (its brighter
    side band under ``verge.max_side``) that is not clearly two-sided (under
    ``verge.max_sidedness``). On each side, the darkest point of its mean
    cross profile ``verge.dip_m`` out must lie at least 0.05 below the line,
    and beyond it (up to 3 px farther) the profile must rise again (a dark
    band, not a step into a dark area) but not to the line's brightness
    less 0.3 of that drop (a wide light road with two bright edges has its
    other edge as bright). The road is the side whose dip, read at twice the
    resolution, is smooth (texture under ``verge.smooth``) while the other
    side's is mottled (over ``verge.forest``: the forest); the seg moves onto
    that dip. Without the finer image nothing moves.
    """
    out = np.zeros(len(rcs))
    if fine is None or not np.isfinite(p.texture.max):
        return out
    cand = np.flatnonzero(accepted & (b.polarity > 0) & (b.water[:, 1] < p.verge.max_side)
                          & (b.sidedness < p.verge.max_sidedness))
    if not len(cand):
        return out
    lo, hi = (m / resolution_m for m in p.verge.dip_m)
    sub = Polylines.from_list([rcs[i] for i in cand])
    pts, normal, sid = sub.sample(1.0)
    offsets, vals = _profiles(image, pts, normal, np.ceil(hi + 3.0))
    prof = np.stack([grouped_median(vals[:, j].astype(float), sid, len(cand)) for j in range(len(offsets))],
                    axis=1)
    centre = prof[:, np.argmin(np.abs(offsets))]
    dips = np.zeros((len(cand), 2))
    ok = np.zeros((len(cand), 2), bool)
    for m, side in enumerate((-1.0, 1.0)):
        o = side * offsets
        near = np.flatnonzero((o >= lo) & (o <= hi))
        if not len(near):
            continue
        j_dip = near[np.argmin(prof[:, near], axis=1)]
        dip = prof[np.arange(len(cand)), j_dip]
        beyond = (o[None, :] >= o[j_dip][:, None] + 1.0) & (o[None, :] <= o[j_dip][:, None] + 3.0)
        far = np.where(beyond, prof, -np.inf).max(axis=1)
        drop = centre - dip
        dips[:, m] = offsets[j_dip]
        ok[:, m] = (drop >= 0.05) & (far >= dip) & (far <= centre - 0.3 * drop)
    # the road is the smooth side (at twice the resolution), the forest the mottled one
    tex = np.stack([_texture(sub, fine, resolution_m, p.texture.band_m, dips[:, m]) for m in (0, 1)], axis=1)
    for m in (0, 1):
        move = ok[:, m] & (tex[:, m] < p.verge.smooth) & (tex[:, 1 - m] > p.verge.forest)
        out[cand[move]] = dips[move, m]
    return out


def _water(image: np.ndarray, pts: np.ndarray, normal: np.ndarray, sid: np.ndarray, k: int,
           resolution_m: float, band_m: tuple[float, float]) -> np.ndarray:
    """Per seg: median brightness of the darker and the brighter side band, and of the centre.

    The bands run from ``band_m[0]`` to ``band_m[1]`` metres out on each
    side (at least 2 px out, and 2 px wide); the sides keep their meaning
    along a seg because the normals follow its direction.
    """
    near = max(2.0, band_m[0] / resolution_m)
    far = max(near + 2.0, band_m[1] / resolution_m)
    offsets, v = _profiles(image, pts, normal, far)
    left = grouped_median(v[:, offsets <= -near].mean(axis=1).astype(float), sid, k)
    right = grouped_median(v[:, offsets >= near].mean(axis=1).astype(float), sid, k)
    centre = grouped_median(v[:, np.abs(offsets) <= 0.5].mean(axis=1).astype(float), sid, k)
    return np.stack([np.minimum(left, right), np.maximum(left, right), centre], axis=1)


def _measure(segs: Polylines, image: np.ndarray, lm: LineMask, resolution_m: float,
             p: SemanticFilterParams, fine: np.ndarray | None = None) -> _Batch:
    k = len(segs)
    texture = _texture(segs, fine, resolution_m, p.texture.band_m) if fine is not None else np.full(k, np.nan)
    h, w = lm.mask.shape
    lid = segs.line_of_point
    ri = np.clip(np.round(segs.points[:, 0]).astype(int), 0, h - 1)
    ci = np.clip(np.round(segs.points[:, 1]).astype(int), 0, w - 1)
    polarity = np.where(np.bincount(lid, weights=lm.polarity[ri, ci], minlength=k) >= 0, 1, -1)
    snr = grouped_mean(lm.snr[ri, ci].astype(float), lid, k)
    pts, normal, sid = segs.sample(2.0)
    half = max(p.profile_half_px, p.width.max_m / resolution_m / 2 + 3)
    offsets, values = _profiles(image, pts, normal, half)
    xs = _cross_section(offsets, values, polarity[sid].astype(float))
    corridor = _corridor(offsets, values, sid, k)
    corridor[:, 2] = _far_texture(segs, fine, resolution_m, p.texture.band_m,
                                  (polarity < 0) & (corridor[:, 1] >= p.corridor.min_ridges))
    contrast = grouped_median(xs["contrast"], sid, k)
    stands_out = (xs["contrast"] > np.maximum(1e-6, 0.25 * np.abs(contrast[sid]))) \
        & (xs["asym"] <= 2 * p.edge.max_asymmetry)
    spread = grouped_median(np.abs(xs["contrast"] - contrast[sid]), sid, k) * 1.4826
    width_m = grouped_median(xs["width"], sid, k) * resolution_m
    return _Batch(
        length=segs.lengths(),
        direction=_direction_consistency(segs),
        arc_rms=_arc_rms(segs),
        width_m=width_m,
        asymmetry=grouped_median(xs["asym"], sid, k),
        contrast=contrast,
        consistency=grouped_mean(stands_out.astype(float), sid, k),
        uniformity=spread / np.maximum(np.abs(contrast), 1e-6),
        roughness=_roughness(segs, image, width_m / resolution_m, contrast, resolution_m, p.roughness.band_m),
        sidedness=grouped_median(xs["sided"], sid, k),
        repetition=grouped_mean(_repetition(lm, pts, normal, polarity[sid]).astype(float), sid, k),
        polarity=polarity,
        snr=snr,
        water=_water(image, pts, normal, sid, k, resolution_m, p.water.band_m),
        texture=texture,
        corridor=corridor,
    )


def _corridor(offsets: np.ndarray, v: np.ndarray, sid: np.ndarray, k: int) -> np.ndarray:
    """Per seg: the profile of a road between lit verges.

    Columns: how far the centre lies below the verge ridges (the brightest
    point 1–3 px out on each side, the lower of the two), how far the lower
    ridge stands above its far side (4–6 px out), and NaN for the far sides'
    texture (:func:`_far_texture` fills it in).
    """
    v = v.astype(np.float64)
    centre = v[:, np.abs(offsets) <= 0.5].mean(axis=1)
    ridge_l = v[:, (offsets <= -1.0) & (offsets >= -3.0)].max(axis=1)
    ridge_r = v[:, (offsets >= 1.0) & (offsets <= 3.0)].max(axis=1)
    far_l = np.median(v[:, (offsets <= -4.0) & (offsets >= -6.0)], axis=1)
    far_r = np.median(v[:, (offsets >= 4.0) & (offsets <= 6.0)], axis=1)
    below = np.minimum(ridge_l, ridge_r) - centre
    above = np.minimum(ridge_l - far_l, ridge_r - far_r)
    return np.column_stack([grouped_median(below, sid, k), grouped_median(above, sid, k), np.full(k, np.nan)])


def _far_texture(segs: Polylines, fine: np.ndarray | None, resolution_m: float,
                 band_m: tuple[float, float], which: np.ndarray) -> np.ndarray:
    """Per seg: the lesser texture of the lines 5 px out on either side, at twice the resolution.

    NaN unless `which` and a finer image (see :func:`_texture`).
    """
    out = np.full(len(segs), np.nan)
    cand = np.flatnonzero(which)
    if fine is None or not len(cand):
        return out
    lines = segs.to_list()
    sub = Polylines.from_list([lines[i] for i in cand])
    sides = [_texture(sub, fine, resolution_m, band_m, np.full(len(cand), off)) for off in (-5.0, 5.0)]
    out[cand] = np.minimum(*sides)
    return out


def _cut_by_border(segs: Polylines, box: tuple[float, float, float, float] | None) -> np.ndarray:
    """Per seg: whether an end lies within 2 px of the image border (the seg may go on outside)."""
    if box is None:
        return np.zeros(len(segs), bool)
    r0, c0, r1, c1 = box
    out = np.zeros(len(segs), bool)
    for k in (segs.offsets[:-1], segs.offsets[1:] - 1):
        r, c = segs.points[k, 0], segs.points[k, 1]
        out |= (r - r0 < 2) | (c - c0 < 2) | (r1 - 1 - r < 2) | (c1 - 1 - c < 2)
    return out


#: The far-background tests a forest corridor (``SemanticFilterParams.corridor``) is spared.
_CORRIDOR_WAIVES = frozenset({Rejection.TOO_NARROW, Rejection.EDGE, Rejection.INCONSISTENT_CONTRAST,
                              Rejection.REPEATED_STRUCTURE, Rejection.ONE_SIDED_AND_ROUGH, Rejection.ROUGH})


def _verdicts(b: _Batch, p: SemanticFilterParams, cut: np.ndarray,
              resolution_m: float, texture_floor: float = 0.0) -> list[tuple[Rejection, ...]]:
    short_ok = b.length >= p.length.sure_px
    slack = np.where(b.width_m / resolution_m < p.roughness.narrow_px, p.roughness.narrow_factor, 1.0)
    tests = [
        (Rejection.SHORT, (b.length < p.length.min_px) & ~(cut & (b.length >= 3))),
        (Rejection.TOO_WIDE, b.width_m > p.width.max_m),
        (Rejection.TOO_NARROW, b.width_m < p.width.min_m),
        (Rejection.EDGE, ((b.asymmetry > p.edge.max_asymmetry)
                          & ~(b.sidedness >= p.edge.asymmetry_waived_sidedness))
         | ~(b.sidedness >= p.edge.min_sidedness)),
        (Rejection.INCONSISTENT_CONTRAST, (b.contrast <= 0) | (b.consistency < p.contrast.min_consistency)),
        (Rejection.REPEATED_STRUCTURE, b.repetition > p.repetition.max),
        # a light line with water on one side only (a bank; both sides: a bridge), or water itself
        (Rejection.WATER, ((b.polarity > 0) & (b.water[:, 0] < p.water.max_level)
                   & (b.water[:, 1] >= p.water.side_ratio * b.water[:, 0])
                   & (b.water[:, 1] >= p.water.max_level))
         | ((b.polarity < 0) & (b.water[:, 2] < p.water.max_level))),
        (Rejection.ONE_SIDED_AND_ROUGH,
         (b.sidedness < p.one_sided.clear_sidedness) & (b.roughness > p.one_sided.max_roughness * slack)),
        (Rejection.ONE_SIDED_AND_WIDE,
         (b.polarity < 0) & (b.sidedness < p.one_sided.clear_sidedness)
         & (b.width_m >= p.one_sided.max_width_dark_m)),
        (Rejection.ROUGH, b.roughness > slack * np.where(
            b.polarity > 0, np.where(short_ok, p.roughness.max_light_long, p.roughness.max_light),
            np.where(short_ok, p.roughness.max_long, p.roughness.max))),
        (Rejection.NO_CONSISTENT_DIRECTION, ~short_ok & (b.direction < p.shape.min_direction_consistency)),
        (Rejection.NOT_SMOOTH, ~short_ok & (b.arc_rms > p.shape.max_arc_rms_px)),
    ]
    failed = np.stack([t for _, t in tests], axis=1)
    names = [n for n, _ in tests]
    # a one-pixel track across a striped field: strong, smooth at crown scale, rough only in contrast
    # (NaN texture, where it is not measured, never waives)
    track = ((b.polarity < 0) & (b.width_m / resolution_m < p.track.max_width_px)
             & (b.snr >= p.track.min_snr) & (b.roughness <= p.track.max_roughness)
             & (b.texture <= max(p.texture.max, texture_floor)))
    failed[track, names.index(Rejection.ROUGH)] = False
    # a row of tree crowns: dark, long and mottled at crown scale well above the noise; a
    # textured seg is not a candidate the linker may extend a road along (a canopy patch over
    # a road is shorter than texture_min_length_m)
    textured = ((b.polarity < 0) & (b.texture > max(p.texture.max, texture_floor))
                & (b.length * resolution_m >= p.texture.min_length_m))
    failed = np.column_stack([failed, textured])
    names.append(Rejection.TEXTURED)
    # a dark road between lit verges in a forest: darker than its verges, not than the forest
    corridor = ((b.polarity < 0) & (b.corridor[:, 1] >= p.corridor.min_ridges)
                & (b.corridor[:, 2] >= p.corridor.min_far_texture) & (b.water[:, 1] < p.corridor.max_side))
    waived = np.array([n in _CORRIDOR_WAIVES for n in names])
    failed[corridor[:, None] & waived[None, :]] = False
    return [tuple(names[j] for j in np.flatnonzero(row)) for row in failed]


def semantic_filter(paths: list[RPath], image: np.ndarray, lm: LineMask, *, resolution_m: float,
                    params: SemanticFilterParams | None = None,
                    image_box: tuple[float, float, float, float] | None = None,
                    fine: np.ndarray | None = None, fine_noise: float = 0.0) -> list[Seg]:
    """Split RPATHS at salient points and judge every seg.

    Parameters
    ----------
    paths : list of RPath
        From :func:`delineate.core.roads.paths.parse_paths`.
    image : (H, W) ndarray
        The panchromatic image the MASK was made from (any grey scale).
    lm : LineMask
        The MASK with polarity and direction.
    resolution_m : float
        Pixel size in metres (for the width bounds).
    params : SemanticFilterParams, optional
    image_box : (r0, c0, r1, c1), optional
        The whole image's extent in these pixel coordinates: a seg that the
        image border cuts is not rejected for being short.
    fine : (2H, 2W) ndarray, optional
        The same image at twice the resolution, on the same stretch, for the
        texture test (``SemanticFilterParams.max_texture``); without it the
        test does not apply.
    fine_noise : float
        The pixel noise (σ) of `fine`: a seg is only textured above
        ``texture.noise_ratio`` × what that noise alone would score.

    Returns
    -------
    list of Seg
        Every seg with its scores; ``accepted`` tells the road-segs. All segs
        of a call are measured together in whole-array operations.

    Raises
    ------
    InvalidInputError
        `image` and the MASK differ in shape.

    References
    ----------
    SRI report Appendix 1 §4.3 (length, directional consistency, smoothness,
    randomness).
    """
    p = params or SemanticFilterParams()
    if image.shape != lm.mask.shape:
        raise InvalidInputError(f"image {image.shape} and MASK {lm.mask.shape} differ in shape")
    if resolution_m <= 0:
        raise InvalidParameterError(f"resolution_m must be > 0, got {resolution_m}")
    if fine is not None and fine.shape != (2 * image.shape[0], 2 * image.shape[1]):
        raise InvalidInputError(f"the fine image {fine.shape} is not twice the image {image.shape}")
    usable = [q.rc for q in paths if len(q.rc) >= 2]
    if not usable:
        return []
    lines = Polylines.from_list(usable)
    segs = lines.split(_salient_cuts(lines, p.split.turn_deg, p.split.window_px))
    segs = Polylines.from_list([a for a in segs.to_list() if len(a) >= 2])
    if not len(segs):
        return []
    image = np.asarray(image, dtype=np.float32)
    fine = None if fine is None else np.asarray(fine, dtype=np.float32)
    b = _measure(segs, image, lm, resolution_m, p, fine)
    floor = p.texture.noise_ratio * fine_noise * noise_texture(resolution_m, p.texture.band_m) \
        if fine is not None and fine_noise > 0 else 0.0
    reasons = _verdicts(b, p, _cut_by_border(segs, image_box), resolution_m, floor)
    rcs = segs.to_list()
    shifts = _verge_shifts(rcs, image, fine, b, np.array([not r for r in reasons]), resolution_m, p) \
        if p.verge.shift else np.zeros(len(rcs))
    out = []
    for i, rc in enumerate(rcs):
        if shifts[i]:
            t = np.gradient(rc, axis=0)
            t /= np.maximum(np.hypot(t[:, 0], t[:, 1]), 1e-9)[:, None]
            rc = rc + shifts[i] * np.column_stack([t[:, 1], -t[:, 0]])
        scores = SegScores(
            length_px=float(b.length[i]), direction_consistency=float(b.direction[i]),
            arc_rms_px=float(b.arc_rms[i]), width_m=float(b.width_m[i]),
            asymmetry=float(b.asymmetry[i]), contrast=float(b.contrast[i]),
            contrast_consistency=float(b.consistency[i]), uniformity=float(b.uniformity[i]),
            roughness=float(b.roughness[i]), sidedness=float(b.sidedness[i]),
            repetition=float(b.repetition[i]),
            polarity=int(b.polarity[i]), snr=float(b.snr[i]),
            water_side=float(b.water[i, 0]), water_other_side=float(b.water[i, 1]),
            water_centre=float(b.water[i, 2]), texture=float(b.texture[i]), shift_px=float(shifts[i]),
            corridor=float(b.corridor[i, 0]), corridor_ridges=float(b.corridor[i, 1]),
            corridor_far_texture=float(b.corridor[i, 2]))
        out.append(Seg(rc=rc.copy(), scores=scores, accepted=not reasons[i], reasons=reasons[i]))
    if p.pieces.max_px > 0:
        again = [i for i, q in enumerate(out) if not q.accepted and q.scores.length_px >= p.pieces.min_seg_px
                 and set(q.reasons) <= PIECEWISE]
        if again:
            pieces = [RPath(np.zeros(len(piece), np.int64), piece)
                      for i in again for piece in _pieces(out[i].rc, p.pieces.max_px)]
            redone = semantic_filter(pieces, image, lm, resolution_m=resolution_m,
                                     params=replace(p, pieces=replace(p.pieces, max_px=0.0)),
                                     image_box=image_box, fine=fine, fine_noise=fine_noise)
            gone = set(again)
            out = [q for i, q in enumerate(out) if i not in gone] + redone
    return out


def _pieces(rc: np.ndarray, most_px: float) -> list[np.ndarray]:
    """`rc` cut into equal pieces of at most `most_px` of arc (a cut point ends one, starts the next)."""
    arc = arc_lengths(rc)
    n = max(1, math.ceil(arc[-1] / most_px))
    cuts = [0, *(int(np.searchsorted(arc, arc[-1] * k / n)) for k in range(1, n)), len(rc) - 1]
    return [rc[a:b + 1] for a, b in itertools.pairwise(cuts) if b > a]
