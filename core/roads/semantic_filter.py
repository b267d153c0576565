"""SF: split RPATHS at salient points and keep the segs that could be roads.

The semantic filter (report Appendix 1 §4.3) "first partitions the path at
its salient points" and then evaluates each *seg* "on an accept or reject
basis" by four attributes: length/coherence, directional consistency (a
histogram of the chain-code directions), smoothness (deviation from a
best-fitting circular arc) and randomness (a weak measure of repeated
structure). On their example 146 RPATHS with 9,517 pixels gave 65 segs with
4,427 pixels.

We compute those four, as the paper defines them, and add what the paper
left to later stages but a road extractor at 2–8 m needs at once, measured on
the image across the seg:

* **width** — the full width at half contrast of the cross profile; a river
  (20–40 m) is a wide line, not a road (``max_width_m``);
* **edge asymmetry** — a line has the same background on both sides; the
  second-derivative answer beside a step edge (field boundary, river bank,
  forest edge) has very different ones (``max_asymmetry``);
* **contrast consistency** — the share of the seg where the centre really
  stands out from both sides with the detected polarity;
* **repetition** — the paper's repeated structure, made concrete: the share
  of the seg that has parallel MASK lines of the same polarity on *both*
  sides within a few pixels, which is what field furrows and roof ridges
  look like and a road (even beside another road) does not.

Salient points are local maxima of the turning angle measured over
``split_window_px`` of arc on each side (a robust stand-in for the
Fischler–Wolf 1994 partitioning the paper cites).

References
----------
.. [1] SRI report, Appendix 1 §4.3 "The Semantic Filter (SF)".
.. [2] M. A. Fischler, H. C. Wolf, "Locating perceptually salient points on
       planar curves", IEEE PAMI 16(2), 1994.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from core.errors import InvalidInputError, InvalidParameterError
from core.roads.line_mask import LineMask
from core.roads.paths import RPath

__all__ = ["Seg", "SegScores", "SemanticFilterParams", "semantic_filter", "split_at_salient_points"]


@dataclass(frozen=True)
class SemanticFilterParams:
    """Accept/reject bounds of the semantic filter (lengths in LD pixels unless ``_m``).

    Attributes
    ----------
    split_turn_deg : float
        A point where the path turns more than this over ``split_window_px``
        on each side is salient and the path is split there.
    split_window_px : float
        Arc length on each side over which turning is measured.
    min_length_px : float
        Shorter segs are rejected as clutter (the paper's "very short").
    sure_length_px : float
        Longer segs skip the direction and smoothness tests (the paper's
        "very long segments are typically accepted"); width, edge and
        repetition tests still apply.
    min_direction_consistency : float
        Least share of chain-code steps in the best three adjacent of eight
        direction bins.
    max_arc_rms_px : float
        Largest RMS deviation from the best-fitting circular arc (or line).
    min_width_m, max_width_m : float
        Width range of a road, in metres.
    max_asymmetry : float
        Largest |left − right background| / |centre − background|.
    min_contrast_consistency : float
        Least share of cross profiles where the centre stands out from both
        sides with the seg's polarity.
    max_repetition : float
        Largest share of the seg with parallel lines on both sides.
    profile_half_px : float
        Half-length of the cross profiles.
    """

    split_turn_deg: float = 40.0
    split_window_px: float = 4.0
    min_length_px: float = 10.0
    sure_length_px: float = 60.0
    min_direction_consistency: float = 0.75
    max_arc_rms_px: float = 0.9
    min_width_m: float = 2.0
    max_width_m: float = 18.0
    max_asymmetry: float = 1.0
    min_contrast_consistency: float = 0.5
    max_repetition: float = 0.5
    profile_half_px: float = 8.0

    def __post_init__(self) -> None:
        if self.min_length_px <= 0 or self.sure_length_px < self.min_length_px:
            raise InvalidParameterError("need 0 < min_length_px <= sure_length_px")
        if not 0 < self.min_width_m < self.max_width_m:
            raise InvalidParameterError("need 0 < min_width_m < max_width_m")
        for name in ("min_direction_consistency", "min_contrast_consistency", "max_repetition"):
            if not 0 <= getattr(self, name) <= 1:
                raise InvalidParameterError(f"{name} must be in [0, 1]")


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
    repetition: float
    polarity: int
    snr: float


@dataclass(frozen=True, eq=False)
class Seg:
    """A coherent sub-path of an RPATH with the filter's verdict.

    Attributes
    ----------
    rc : (n, 2) ndarray of float
        Sub-pixel (row, col) along the seg.
    scores : SegScores
    accepted : bool
    reasons : tuple of str
        Why it was rejected (empty when accepted).
    """

    rc: np.ndarray
    scores: SegScores
    accepted: bool
    reasons: tuple[str, ...] = field(default=())


def _arc_positions(rc: np.ndarray) -> np.ndarray:
    return np.r_[0.0, np.cumsum(np.hypot(*np.diff(rc, axis=0).T))]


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
    n = len(rc)
    if n < 5:
        return [rc]
    s = _arc_positions(rc)
    back = np.searchsorted(s, s - window_px, side="right") - 1
    ahead = np.searchsorted(s, s + window_px, side="left")
    back = np.clip(back, 0, n - 1)
    ahead = np.clip(ahead, 0, n - 1)
    v1 = rc - rc[back]
    v2 = rc[ahead] - rc
    norm = np.hypot(*v1.T) * np.hypot(*v2.T)
    cos = np.where(norm > 0, (v1 * v2).sum(axis=1) / np.where(norm > 0, norm, 1), 1.0)
    turn = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    turn[(s < window_px) | (s > s[-1] - window_px)] = 0.0  # ends have no turn of their own
    cuts = []
    i = 1
    while i < n - 1:
        if turn[i] > turn_deg:
            j = i
            while j + 1 < n - 1 and turn[j + 1] > turn_deg:
                j += 1
            cuts.append(i + int(np.argmax(turn[i:j + 1])))
            i = j + 1
        else:
            i += 1
    if not cuts:
        return [rc]
    bounds = [0, *cuts, n - 1]
    return [rc[a:b + 1] for a, b in itertools.pairwise(bounds) if b > a]


def _direction_consistency(rc: np.ndarray) -> float:
    """Share of chain-code steps (length-weighted) in the best 3 adjacent of 8 direction bins."""
    d = np.diff(rc, axis=0)
    length = np.hypot(*d.T)
    if length.sum() == 0:
        return 0.0
    bins = np.mod(np.round(np.arctan2(d[:, 0], d[:, 1]) / (np.pi / 4)).astype(int), 8)
    hist = np.bincount(bins, weights=length, minlength=8)
    window = hist + np.roll(hist, 1) + np.roll(hist, -1)
    return float(window.max() / hist.sum())


def _arc_rms(rc: np.ndarray) -> float:
    """RMS distance of the points from their best-fitting circle or line, whichever is closer."""
    if len(rc) < 3:
        return 0.0
    centred = rc - rc.mean(axis=0)
    _, sv, _vt = np.linalg.svd(centred, full_matrices=False)
    line_rms = float(sv[-1] / math.sqrt(len(rc)))
    # Kåsa's algebraic circle fit: x² + y² + D x + E y + F = 0
    x, y = centred[:, 1], centred[:, 0]
    a = np.column_stack([x, y, np.ones_like(x)])
    b = -(x**2 + y**2)
    try:
        (dd, ee, ff), *_ = np.linalg.lstsq(a, b, rcond=None)
    except np.linalg.LinAlgError:
        return line_rms
    cx, cy = -dd / 2, -ee / 2
    r2 = cx**2 + cy**2 - ff
    if r2 <= 0:
        return line_rms
    circle_rms = float(np.sqrt(np.mean((np.hypot(x - cx, y - cy) - math.sqrt(r2)) ** 2)))
    return min(line_rms, circle_rms)


def _samples(rc: np.ndarray, step_px: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every `step_px` along a seg and the unit normals there."""
    s = _arc_positions(rc)
    at = np.arange(0.0, s[-1] + 1e-9, step_px) if s[-1] > 0 else np.zeros(1)
    pts = np.column_stack([np.interp(at, s, rc[:, 0]), np.interp(at, s, rc[:, 1])])
    ahead = np.column_stack([np.interp(np.minimum(at + 2, s[-1]), s, rc[:, 0]),
                             np.interp(np.minimum(at + 2, s[-1]), s, rc[:, 1])])
    behind = np.column_stack([np.interp(np.maximum(at - 2, 0), s, rc[:, 0]),
                              np.interp(np.maximum(at - 2, 0), s, rc[:, 1])])
    t = ahead - behind
    t /= np.maximum(np.hypot(*t.T), 1e-9)[:, None]
    normal = np.column_stack([t[:, 1], -t[:, 0]])  # (row, col) rotated by 90°
    return pts, normal


@dataclass(frozen=True)
class _Profiles:
    offsets: np.ndarray  # (K,) px along the normal
    values: np.ndarray  # (M, K) image values


def _profiles(image: np.ndarray, pts: np.ndarray, normal: np.ndarray, half: float) -> _Profiles:
    offsets = np.arange(-half, half + 1e-9, 0.5, dtype=np.float32)
    rows = (pts[:, :1] + normal[:, :1] * offsets[None, :]).astype(np.float32)
    cols = (pts[:, 1:] + normal[:, 1:] * offsets[None, :]).astype(np.float32)
    vals = cv2.remap(image, cols, rows, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    return _Profiles(offsets, vals)


def _cross_section(prof: _Profiles, polarity: int) -> dict[str, np.ndarray]:
    """Per profile: contrast, side asymmetry and full width at half contrast (px)."""
    off, v = prof.offsets, prof.values.astype(np.float64)
    centre = v[:, np.abs(off) <= 0.5].mean(axis=1)
    half = off.max()
    left = np.median(v[:, off <= -(half - 2.5)], axis=1)
    right = np.median(v[:, off >= half - 2.5], axis=1)
    background = 0.5 * (left + right)
    contrast = polarity * (centre - background)
    asym = np.abs(left - right) / np.maximum(np.abs(contrast), 1e-6)
    above = polarity * (v - background[:, None]) >= 0.5 * np.maximum(contrast, 1e-6)[:, None]
    mid = len(off) // 2
    # width: contiguous run of `above` around the centre
    left_run = np.argmin(above[:, :mid + 1][:, ::-1], axis=1)
    left_run = np.where(above[:, :mid + 1].all(axis=1), mid + 1, left_run)
    right_run = np.argmin(above[:, mid:], axis=1)
    right_run = np.where(above[:, mid:].all(axis=1), len(off) - mid, right_run)
    width = 0.5 * (left_run + right_run - 1).clip(min=0) + 0.5
    return {"contrast": contrast, "asym": asym, "width": width, "background": background}


def _repetition(lm: LineMask, pts: np.ndarray, normal: np.ndarray, polarity: int) -> float:
    """Share of samples with parallel same-polarity MASK lines on both sides (2–8 px away)."""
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
    return float(np.mean(sides[0] & sides[1])) if len(pts) else 0.0


def _score(rc: np.ndarray, image: np.ndarray, lm: LineMask, resolution_m: float,
           p: SemanticFilterParams) -> SegScores:
    h, w = lm.mask.shape
    ri = np.clip(np.round(rc[:, 0]).astype(int), 0, h - 1)
    ci = np.clip(np.round(rc[:, 1]).astype(int), 0, w - 1)
    pol_votes = lm.polarity[ri, ci]
    polarity = 1 if pol_votes.sum() >= 0 else -1
    snr = float(np.mean(lm.snr[ri, ci]))
    pts, normal = _samples(rc, 2.0)
    half = max(p.profile_half_px, p.max_width_m / resolution_m / 2 + 3)
    xs = _cross_section(_profiles(image, pts, normal, half), polarity)
    noise_floor = 1e-6
    stands_out = xs["contrast"] > np.maximum(noise_floor, 0.25 * np.abs(np.median(xs["contrast"])))
    return SegScores(
        length_px=float(_arc_positions(rc)[-1]),
        direction_consistency=_direction_consistency(rc),
        arc_rms_px=_arc_rms(rc),
        width_m=float(np.median(xs["width"]) * resolution_m),
        asymmetry=float(np.median(xs["asym"])),
        contrast=float(np.median(xs["contrast"])),
        contrast_consistency=float(np.mean(stands_out & (xs["asym"] <= 2 * p.max_asymmetry))),
        repetition=_repetition(lm, pts, normal, polarity),
        polarity=polarity,
        snr=snr,
    )


def _verdict(s: SegScores, p: SemanticFilterParams) -> tuple[str, ...]:
    reasons = []
    if s.length_px < p.min_length_px:
        reasons.append("short")
    if s.width_m > p.max_width_m:
        reasons.append("too wide")
    if s.width_m < p.min_width_m:
        reasons.append("too narrow")
    if s.asymmetry > p.max_asymmetry:
        reasons.append("edge")
    if s.contrast <= 0 or s.contrast_consistency < p.min_contrast_consistency:
        reasons.append("inconsistent contrast")
    if s.repetition > p.max_repetition:
        reasons.append("repeated structure")
    if s.length_px < p.sure_length_px:
        if s.direction_consistency < p.min_direction_consistency:
            reasons.append("no consistent direction")
        if s.arc_rms_px > p.max_arc_rms_px:
            reasons.append("not smooth")
    return tuple(reasons)


def semantic_filter(paths: list[RPath], image: np.ndarray, lm: LineMask, *, resolution_m: float,
                    params: SemanticFilterParams | None = None) -> list[Seg]:
    """Split RPATHS at salient points and judge every seg.

    Parameters
    ----------
    paths : list of RPath
        From :func:`core.roads.paths.parse_paths`.
    image : (H, W) ndarray
        The panchromatic image the MASK was made from (any grey scale).
    lm : LineMask
        The MASK with polarity and direction.
    resolution_m : float
        Pixel size in metres (for the width bounds).
    params : SemanticFilterParams, optional

    Returns
    -------
    list of Seg
        Every seg with its scores; ``accepted`` tells the road-segs.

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
    img = np.asarray(image, dtype=np.float32)
    out: list[Seg] = []
    for path in paths:
        for piece in split_at_salient_points(path.rc, turn_deg=p.split_turn_deg,
                                             window_px=p.split_window_px):
            if len(piece) < 2:
                continue
            scores = _score(piece, img, lm, resolution_m, p)
            reasons = _verdict(scores, p)
            out.append(Seg(rc=piece, scores=scores, accepted=not reasons, reasons=reasons))
    return out
