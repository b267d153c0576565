"""Road width measured on the images: the two edges of the road surface located across the road.

What the report does [1]_: a ribbon (centre line, width) is fitted so that its
two edges lie on high image gradients — first one width per road from 3 to 24 m
in 3 m steps, the one maximising the line integral of the gradient, then
position and width at every point by an optimisation from there. That width is
the distance between the *strongest* pair of parallel edges near the starting
width: where a road has a shoulder, verge or kerb band of its own brightness,
the band's outer edge often has the larger contrast and is taken as the road's
edge, and nothing in the fit says which of two edges bounds the surface.

Here the ribbon fit only places the centre line (:mod:`.ribbon`); the width is
measured, at every centre-line sample and in every chosen image, from the
brightness across the road:

1. *Profiles*: the image brightness is sampled (bilinear, on the image's own
   grid at its own resolution, every quarter pixel) along the normal through
   the fitted centre and averaged along the road over
   :attr:`Refine3DParams.edge_window_m`; samples an image does not see (off
   its footprint, under canopy from the DSM, at junctions) take no part.
2. *Edges*: the road's polarity (lighter or darker than beyond the ribbon,
   decided over about 30 m, the centre's paint left out) gives the sign of a
   step off the surface. On each side the profile's derivative (of Gaussian,
   σ half a pixel) is searched outwards from the centre for the first
   extremum of that sign whose gradient and level change are both at least
   :attr:`Refine3DParams.edge_fraction` of the strongest within 2 m beyond the
   ribbon and at least four times the gradient's noise: the edge nearest the
   surface plateau, so a shoulder's outer edge, a verge or a roof beyond do
   not count. The level change is taken over ±1.5 and ±3 pixels and must hold
   at both: a painted line (a ridge: the same level on both sides) changes it
   at the smaller scale only. No edge is looked for on points the DSM shows
   under canopy (a crown beside the road) or off the image's data.
3. *Sub-pixel position*: the vertex of the parabola through the extremum and
   its two neighbours. The extremum of a blurred step lies on the step (the
   half-level point), that of a linear ramp at its middle. Two edges closer
   than about three blur σ push their extrema apart; that bias is inverted
   (:func:`delineate.core.roads.refine3d.ribbon.deblur_width`) with each
   image's blur σ measured on its own edges (the gradient lobe's width at half
   its peak, on samples of wide roads), not assumed.
4. *Aggregation*: the two edges' midpoint must lie near the centre (one edge
   on a driveway or a car gives no width); a sample's widths in the several
   images are combined by a weighted median (weight: edge contrast over noise,
   times the image's resolution weight); the edge's ``width_m`` is the median
   over its measured samples and ``width_iqr_m`` their interquartile range. A
   sample without an edge above the noise on both sides in any image is not
   measured. :func:`delineate.core.roads.refine3d.refine_3d` measures twice,
   the second time with the profiles centred on the first pass's midpoints
   (a ribbon that paired a centre line's paint with one edge sits on one
   lane), keeps the midpoints as the road's centre, and gives an edge with
   fewer than three measured samples the ribbon's width and the flag
   ``width not measured``.

Where we do better than the report: the edge bounding the surface rather than
the strongest, located on each image at its own resolution to a fraction of a
pixel, the blur measured rather than assumed, painted lines and canopy kept
out, and the width's spread reported. Limits: a shoulder band narrower than
about two blur σ merges with the road's edge into one transition, whose middle
is then measured; a band lighter than a light road (or darker than a dark one)
does not end the surface, so it is measured as road; the brightness is the
panchromatic one, so a road that differs from its verges only in colour shows
no edge.

References
----------
.. [1] SRI road-network report, Appendix 1 §5.1 (after Fua, "Model-based optimization", 1996).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from delineate.core.roads.refine3d.imagery import ImageLayer
from delineate.core.roads.refine3d.monoplot import Centerlines
from delineate.core.roads.refine3d.params import Refine3DParams
from delineate.core.roads.refine3d.ribbon import deblur_width

__all__ = ["MeasuredWidths", "measure_widths"]

#: Height above ground at lateral offsets (N, M) from the centre line, metres.
Canopy = Callable[[np.ndarray], np.ndarray]

#: Profile samples per image pixel.
PROFILE_STEPS_PX = 3.0

#: σ of the derivative-of-Gaussian along a profile, in pixels of the image.
PROFILE_SIGMA_PX = 0.5

#: Least |gradient| of an edge, in units of the gradient's noise σ along the averaged profiles.
EDGE_SNR = 4.0

#: σ of a blurred step per unit of its gradient lobe's width at half peak (Gaussian: 2√(2 ln 2)).
_FWHM_PER_SIGMA = 2.0 * np.sqrt(2.0 * np.log(2.0))

@dataclass(frozen=True, eq=False)
class MeasuredWidths:
    """Widths measured on the images.

    Attributes
    ----------
    width_m : (N,) ndarray of float
        Per sample, the median of the measured widths within ``edge_window_m`` along its edge
        (the ribbon's width where none was measured).
    raw_m : (N,) ndarray of float
        Per sample, the width combined over the images (NaN: not measured).
    centre_m : (N,) ndarray of float
        Per sample, the measured edges' midpoint along the left normal from the ribbon's centre,
        combined over the images like the widths (NaN: not measured).
    measured : (N,) ndarray of bool
    blur_m : (I,) ndarray of float
        Each image's blur σ as its edges show it, metres.
    """

    width_m: np.ndarray
    raw_m: np.ndarray
    centre_m: np.ndarray
    measured: np.ndarray
    blur_m: np.ndarray


def _along_mean(values: np.ndarray, weight: np.ndarray, offsets: np.ndarray, size: int) -> np.ndarray:
    """(N, K) weighted running mean over `size` samples along each edge (weights (N, K))."""
    out = np.zeros_like(values)
    for a, b in itertools.pairwise(offsets):
        if b <= a:
            continue
        w = weight[a:b].astype(float)
        num = ndimage.uniform_filter1d(values[a:b] * w, size, axis=0, mode="nearest")
        den = ndimage.uniform_filter1d(w, size, axis=0, mode="nearest")
        out[a:b] = num / np.maximum(den, 1e-9)
    return out


def _profiles(layer: ImageLayer, cl: Centerlines, offset_m: np.ndarray, reach_m: float,
              rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Brightness across the road at the samples `rows`: ((N, K) values, (N, K) valid, step metres)."""
    step = layer.pixel_m / PROFILE_STEPS_PX
    t = np.arange(-np.ceil(reach_m / step), np.ceil(reach_m / step) + 1) * step
    centre = cl.xy[rows] + (offset_m[rows] / cl.unit_m)[:, None] * cl.normal[rows]
    x = centre[:, :1] + t[None, :] / cl.unit_m * cl.normal[rows, :1]
    y = centre[:, 1:] + t[None, :] / cl.unit_m * cl.normal[rows, 1:]
    v = np.zeros((len(cl.z), len(t)))
    ok = np.zeros((len(cl.z), len(t)), bool)
    v[rows], ok[rows] = layer.sample_pan(x, y)
    return v, ok, step


@dataclass(frozen=True, eq=False)
class _Side:
    """One side's edge per sample: position (m from the centre, signed), found, strength, lobe FWHM."""

    t: np.ndarray
    found: np.ndarray
    strength: np.ndarray
    fwhm: np.ndarray


def _polarity(ps: np.ndarray, t: np.ndarray, guide_m: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(N,) +1 where the road is lighter than beyond the ribbon's edges, −1 darker (over about 30 m)."""
    half = np.maximum(guide_m, 3.0)[:, None] / 2
    at = np.abs(t)[None, :]
    # the surface clear of a centre line's paint, inside the narrowest road
    inner = (at >= 0.5) & (at <= np.maximum(1.5, 0.6 * half))
    outer = (at >= half + 1.0) & (at <= half + 4.0)
    surface = (ps * inner).sum(axis=1) / np.maximum(inner.sum(axis=1), 1)
    beyond = (ps * outer).sum(axis=1) / np.maximum(outer.sum(axis=1), 1)
    lead = _along_mean((surface - beyond)[:, None], np.ones((len(ps), 1)), offsets, 15)[:, 0]
    return np.where(lead >= 0, 1, -1)


def _locate(gs: np.ndarray, j: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sub-sample position of the extremum at index `j` of each row, and its lobe's width at half peak.

    Parameters
    ----------
    gs : (N, K) ndarray
        Outward gradient.
    j : (N,) ndarray of int
        The extremum of each row.
    tau : (K,) ndarray
        Distance from the centre of each column, metres (evenly spaced).

    Returns
    -------
    pos, fwhm : (N,) ndarray
        Metres from the centre; the width at half peak (NaN where the lobe dips: two edges merged).
    """
    n = np.arange(len(gs))
    a = gs * np.sign(gs[n, j])[:, None]  # the edge's gradient lobe, positive
    jc = np.clip(j, 1, len(tau) - 2)
    y0, y1, y2 = a[n, jc - 1], a[n, jc], a[n, jc + 1]
    h = tau[1] - tau[0]
    # the extremum to a fraction of a step: the vertex of the parabola through three samples
    curve = np.where(np.abs(y0 - 2 * y1 + y2) > 1e-12, y0 - 2 * y1 + y2, -1e-12)
    pos = tau[jc] + np.clip(0.5 * (y0 - y2) / curve, -0.5, 0.5) * h
    thr = 0.5 * y1
    above = a >= thr[:, None]
    run = np.cumsum(~above, axis=1)
    lobe = above & (run == run[n, jc][:, None])
    cols = np.arange(len(tau))[None, :]
    lo = np.min(np.where(lobe, cols, len(tau)), axis=1).clip(1, len(tau) - 1)
    hi = np.max(np.where(lobe, cols, -1), axis=1).clip(0, len(tau) - 2)
    f_lo = (a[n, lo] - thr) / np.maximum(a[n, lo] - a[n, lo - 1], 1e-12)
    f_hi = (a[n, hi] - thr) / np.maximum(a[n, hi] - a[n, hi + 1], 1e-12)
    fwhm = (tau[hi] + np.clip(f_hi, 0, 1) * h) - (tau[lo] - np.clip(f_lo, 0, 1) * h)
    dip = np.zeros_like(above)
    dip[:, 1:-1] = (a[:, 1:-1] < a[:, :-2]) & (a[:, 1:-1] < a[:, 2:])
    return pos, np.where((dip & lobe).any(axis=1), np.nan, fwhm)


def _side(g: np.ndarray, ps: np.ndarray, ok: np.ndarray, hidden: np.ndarray, t: np.ndarray, sign: int,
          pol: np.ndarray, reach: np.ndarray, t_min: float, a_steps: int, noise: float, frac: float) -> _Side:
    """The edge nearest the centre on one side (see the module text, steps 2 and 3)."""
    k0 = len(t) // 2
    idx = np.arange(k0, len(t)) if sign > 0 else np.arange(k0, -1, -1)
    tau = np.abs(t[idx])
    gs = g[:, idx] * sign  # along the outward direction
    mag = np.abs(gs)
    level = ps[:, idx]
    steps = []
    k = np.arange(len(idx))
    for a in (a_steps, 2 * a_steps):  # the level change across, outwards, at two scales (inside: not
        outer = np.minimum(k + a, len(idx) - 1)  # past half way to the centre)
        inner = np.maximum(k - a, k // 2)
        steps.append(level[:, outer] - level[:, inner])
    step = np.sign(steps[0]) * np.minimum(np.abs(steps[0]), np.abs(steps[1]))
    # leaving the surface: darker outwards from a light road, lighter from a dark one; a ridge (a painted
    # line, narrower than the larger scale) changes the level at one scale only
    away = ((np.sign(gs) == -pol[:, None]) & (np.sign(steps[0]) == -pol[:, None])
            & (np.sign(steps[1]) == -pol[:, None]) & (np.abs(steps[1]) >= 0.5 * np.abs(steps[0]))
            & ~hidden[:, idx])
    inside = away & (tau[None, :] >= t_min) & (tau[None, :] <= reach[:, None])
    ref_g = np.max(np.where(inside, mag, 0.0), axis=1, keepdims=True)
    ref_d = np.max(np.where(inside, np.abs(step), 0.0), axis=1, keepdims=True)
    peak = np.zeros_like(mag, bool)
    peak[:, 1:-1] = (mag[:, 1:-1] >= mag[:, :-2]) & (mag[:, 1:-1] > mag[:, 2:])
    # on valid pixels as far as the wider step looks
    valid = np.cumprod(ok[:, idx], axis=1).sum(axis=1)
    on_data = np.arange(len(idx))[None, :] + 2 * a_steps < valid[:, None]
    ok = (peak & away & on_data & (tau[None, :] >= t_min)
          & (mag >= frac * ref_g) & (mag >= EDGE_SNR * noise) & (np.abs(step) >= frac * ref_d))
    found = ok.any(axis=1)
    j = np.argmax(ok, axis=1)
    pos, fwhm = _locate(gs, j, tau)
    return _Side(sign * pos, found, mag[np.arange(len(g)), j] / max(noise, 1e-12), fwhm)


def _covered(canopy: Canopy, offset_m: np.ndarray, reach_m: float, p: Refine3DParams) -> np.ndarray:
    """(N, M) lateral points every metre from ``-(M // 2)`` within a metre of covered ground.

    Covered: the DSM above the DEM by more than the occlusion height (canopy, roofs).
    """
    coarse = np.arange(-np.ceil(reach_m), np.ceil(reach_m) + 1.0)
    above = np.nan_to_num(canopy(offset_m[:, None] + coarse[None, :])) > p.occlusion_height_m
    above[:, 1:] |= above[:, :-1].copy()
    above[:, :-1] |= above[:, 1:].copy()
    return above


def _hidden(covered: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N, K) profile points at offsets `t` covered (see :func:`_covered`)."""
    m = covered.shape[1]
    return covered[:, np.clip(np.rint(t + m // 2).astype(int), 0, m - 1)]


def _reach(layer: ImageLayer, p: Refine3DParams) -> float:
    """How far to each side of the centre the profiles of `layer` reach, metres."""
    return p.width_max_m / 2 + 2.0 + max(1.0, 3 * layer.pixel_m)


def _image_edges(layer: ImageLayer, cl: Centerlines, offset_m: np.ndarray, guide_m: np.ndarray,
                 seen: np.ndarray, p: Refine3DParams, covered: np.ndarray | None) -> tuple[np.ndarray, ...]:
    """One image's per-sample edge separation, validity, strength and lobe FWHM (see the module text)."""
    reach = _reach(layer, p)
    v, ok, step = _profiles(layer, cl, offset_m, reach, np.flatnonzero(seen))
    t = (np.arange(v.shape[1]) - v.shape[1] // 2) * step
    k0 = len(t) // 2
    use = seen & ok[:, k0]
    size = max(1, round(p.edge_window_m / p.spacing_m))
    mean = _along_mean(v, use[:, None] & ok, cl.offsets, size)
    sigma = PROFILE_SIGMA_PX * layer.pixel_m / step
    g = ndimage.gaussian_filter1d(mean, sigma, axis=1, order=1, mode="nearest") / step
    ps = ndimage.gaussian_filter1d(mean, sigma, axis=1, mode="nearest")
    noise = 1.4826 * float(np.median(np.abs(g[use] - np.median(g[use])))) if use.any() else 1.0
    search = np.minimum(np.maximum(guide_m, p.width_min_m) / 2 + 2.0, p.width_max_m / 2)
    a_steps = max(1, math.ceil(1.5 * layer.pixel_m / step))  # rejects ridges (painted lines)
    pol = _polarity(ps, t, guide_m, cl.offsets)
    hidden = _hidden(covered, t) if covered is not None else np.zeros_like(ok)
    sides = [_side(g, ps, ok, hidden, t, s, pol, search, p.width_min_m / 2 * 0.5, a_steps, max(noise, 1e-9),
                   p.edge_fraction) for s in (1, -1)]
    left, right = sides
    sep = left.t - right.t
    mid = 0.5 * (left.t + right.t)
    good = use & left.found & right.found & (np.abs(mid) <= 0.25 * sep + layer.pixel_m)
    strength = np.minimum(left.strength, right.strength)
    return sep, mid, good, strength, np.stack([left.fwhm, right.fwhm], axis=1)


def _blur(sep: np.ndarray, good: np.ndarray, fwhm: np.ndarray, default: float) -> float:
    """An image's blur σ from the half-peak width of its edges' gradient lobes, where the road is wide."""
    sigma = fwhm / _FWHM_PER_SIGMA
    wide = good[:, None] & np.isfinite(sigma) & (sep[:, None] >= 5.0 * np.nan_to_num(sigma, nan=np.inf))
    return float(np.median(sigma[wide])) if wide.sum() >= 10 else default


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """(N,) weighted median over axis 0 of (I, N) values (NaN where every weight is 0)."""
    order = np.argsort(np.where(weights > 0, values, np.inf), axis=0)
    v = np.take_along_axis(values, order, axis=0)
    w = np.take_along_axis(weights, order, axis=0)
    cum = np.cumsum(w, axis=0)
    total = cum[-1]
    k = np.argmax(cum >= 0.5 * total[None, :], axis=0)
    out = v[k, np.arange(values.shape[1])]
    return np.where(total > 0, out, np.nan)


def _along_median(raw: np.ndarray, offsets: np.ndarray, size: int, fallback: np.ndarray) -> np.ndarray:
    """Per sample the median of the measured widths within `size` samples along its edge."""
    out = np.asarray(fallback, float).copy()
    half = size // 2
    for a, b in itertools.pairwise(offsets):
        r = raw[a:b]
        if not np.isfinite(r).any():
            continue
        pad = np.pad(r, half, constant_values=np.nan)
        win = np.lib.stride_tricks.sliding_window_view(pad, 2 * half + 1)
        some = np.isfinite(win).any(axis=1)
        med = np.full(len(r), np.nanmedian(r))
        med[some] = np.nanmedian(win[some], axis=1)
        out[a:b] = med
    return out


def measure_widths(cl: Centerlines, layers: Sequence[ImageLayer], *, offset_m: np.ndarray,
                   guide_m: np.ndarray, usable: np.ndarray, chosen: Sequence[Sequence[int]],
                   weights: np.ndarray, params: Refine3DParams, canopy: Canopy | None = None,
                   blur_m: np.ndarray | None = None) -> MeasuredWidths:
    """Measure the road width at every centre-line sample on the chosen images (see the module text).

    Parameters
    ----------
    cl : Centerlines
    layers : sequence of ImageLayer
    offset_m : (N,) ndarray
        The ribbon fit's lateral offsets (the profiles are centred there), metres.
    guide_m : (N,) ndarray
        The ribbon fit's widths: the edges are looked for up to 2 m beyond them.
    usable : (I, N) ndarray of bool
        Samples each image sees clear of canopy, junctions and the data's edge.
    chosen : sequence of sequence of int
        Images kept per edge.
    weights : (I,) ndarray
        Per-image weights (resolution).
    params : Refine3DParams
    canopy : callable, optional
        Height above ground (DSM − DEM, metres; NaN: unknown) at lateral offsets ``(N, M)`` from
        the centre line: no edge is looked for within a metre of points above
        :attr:`Refine3DParams.occlusion_height_m` (a crown beside the road is not its edge).
    blur_m : (I,) ndarray, optional
        Each image's blur σ (metres), as an earlier call measured it; default: measured here.

    Returns
    -------
    MeasuredWidths
    """
    n_img, n = len(layers), len(cl.z)
    pick = np.zeros((n_img, n), bool)
    edge = cl.edge
    for e, imgs in enumerate(chosen):
        for i in imgs:
            pick[i, edge == e] = True
    widths = np.full((n_img, n), np.nan)
    mids = np.zeros((n_img, n))
    wts = np.zeros((n_img, n))
    blur = np.array([layer.pixel_m * np.sqrt(PROFILE_SIGMA_PX**2 + 0.5**2 + 1 / 12) for layer in layers])
    covered = None
    if canopy is not None and n_img:
        covered = _covered(canopy, offset_m, max(_reach(layer, params) for layer in layers), params)
    for i, layer in enumerate(layers):
        seen = usable[i] & pick[i]
        if not seen.any():
            continue
        sep, mid, good, strength, fwhm = _image_edges(layer, cl, offset_m, guide_m, seen, params, covered)
        blur[i] = _blur(sep, good, fwhm, blur[i]) if blur_m is None else blur_m[i]
        w = deblur_width(sep, blur[i])
        good &= (w >= params.width_min_m) & (w <= params.width_max_m)
        widths[i] = np.where(good, w, np.nan)
        mids[i] = np.where(good, mid, 0.0)
        wts[i] = np.where(good, weights[i] * np.minimum(strength, 50.0), 0.0)
    raw = _weighted_median(np.nan_to_num(widths, nan=0.0), wts) if n_img else np.full(n, np.nan)
    measured = np.isfinite(raw)
    centre = _weighted_median(mids, wts) if n_img else np.full(n, np.nan)
    size = max(1, round(params.edge_window_m / params.spacing_m)) * 2 + 1
    width = _along_median(raw, cl.offsets, size, guide_m)
    return MeasuredWidths(width, raw, centre, measured, blur)
