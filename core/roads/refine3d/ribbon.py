"""The ribbon fit: road position (and a first width) from the line integral of image gradients.

The ribbon's width is the distance between the strongest pair of parallel
edges, which on a road with a shoulder or verge of its own brightness is the
band's outer edge; the HRA's ``width_m`` is measured instead where the road
surface ends (:mod:`delineate.core.roads.refine3d.edges`), with the ribbon as
its guide and starting centre.

A ribbon is the centre line with a lateral offset ``d`` and a width ``w`` at
every sample; its two edges lie at ``d − w/2`` and ``d + w/2`` along the left
normal. Its evidence in one image is the gradient across the road at the two
edges, signed so that both edges add up: ``g(d − w/2) − g(d + w/2)`` is
positive for a road brighter than its sides (times the polarity −1 for a
darker one). The report's two phases [1]_:

1. *Width search* (:func:`width_search`): every edge's overall width is tried
   from 3 to 24 m in 3 m steps; the width that maximises the line integral
   along both edges, summed over the chosen images, is kept. The same
   integrals, per image, are the visibility table's contrast measure and give
   each image's polarity.
2. *Per-point optimisation* (:func:`fit_edges`): offset and width at every
   sample. Each iteration takes, per sample, the best ``(d, w)`` of the summed
   evidence on a fine grid inside a trust region around the current ribbon
   (:attr:`Refine3DParams.offset_window_m`, :attr:`Refine3DParams.width_window_m`),
   then makes the ribbon smooth by a weighted smoothing spline — second
   differences for the position (no sharp bends), first differences for the
   width (slowly varying) — with the junctions held at offset 0. Samples that
   no chosen image sees (canopy, off the footprint) get weight 0: they are
   kept out of the fit and bridged by the spline; weak evidence counts little.
   At most :attr:`Refine3DParams.max_iterations` iterations ("to a maximum of
   five"), fewer when nothing moves by more than :attr:`Refine3DParams.converge_m`.

Departures from the report, where current tools allow better:

* the evidence is the gradient *across* the road in units of each image's
  noise (not the gradient magnitude in grey levels), so images of different
  sensors add as evidence and edges along the normal count for nothing; it is
  sampled from a cubic B-spline of the gradient, so edges are located to a
  fraction of a pixel;
* in phase 1 each sample may slide sideways to its best offset (the report
  keeps the centre line as it is, which makes an LD line a pixel or two off
  the road prefer wrong widths), and phase 2 starts from those offsets;
* the optimisation is an exhaustive search per sample plus an exact quadratic
  smoothing step, not gradient descent on the ribbon's parameters;
* the polarity (light or dark road) is decided locally, over about 30 m, so an
  edge that runs from a concrete road onto an asphalt one is fitted on both;
* the fitted edge separation is corrected for the blur of the images
  (:func:`deblur_width`): gradient extrema of a road narrower than about three
  blur σ lie further apart than its edges;
* the surface normal is not a free parameter: the across-road slope is read
  from the DEM (see :mod:`delineate.core.roads.refine3d.attributes`).

References
----------
.. [1] SRI road-network report, Appendix 1 §5.1 (after Fua, "Model-based optimization", 1996).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from delineate.core.roads.refine3d.imagery import ImageLayer
from delineate.core.roads.refine3d.monoplot import Centerlines, smooth_1d, stiffness
from delineate.core.roads.refine3d.params import Refine3DParams

__all__ = ["Fit", "Profiles", "deblur_width", "fit_edges", "profiles", "width_search"]


def _separation_table() -> tuple[np.ndarray, np.ndarray]:
    """Gradient-extremum separation ``m/σ`` of a Gaussian-blurred bar of width ``r = w/σ``."""
    r = np.linspace(0.05, 40.0, 400)
    x = np.linspace(0.0, 25.0, 2001)
    d = np.exp(-0.5 * (x[None, :] + r[:, None] / 2) ** 2) - np.exp(-0.5 * (x[None, :] - r[:, None] / 2) ** 2)
    return 2.0 * x[d.argmin(axis=1)], r


_SEP_M, _SEP_R = _separation_table()


def deblur_width(separation_m: np.ndarray, blur_m: float | np.ndarray) -> np.ndarray:
    """The width of a bar whose blurred edges' gradient extrema lie `separation_m` apart.

    A road narrower than about three blur σ shows its gradient extrema further
    apart than its edges (they cannot come closer than 2σ); this inverts that
    bias for a Gaussian blur of σ = `blur_m` (see :attr:`ImageLayer.blur_m`).

    Parameters
    ----------
    separation_m : ndarray
        Fitted edge separations, metres.
    blur_m : float or ndarray
        Blur σ, metres (broadcast against `separation_m`).

    Returns
    -------
    ndarray
        Widths, metres (0 below the resolvable separation of 2σ).
    """
    blur = np.maximum(np.asarray(blur_m, float), 1e-6)
    m = np.asarray(separation_m, float) / blur
    # past the table the extrema no longer interact: the separation is the width
    return np.where(m > _SEP_M[-1], m, np.interp(m, _SEP_M, _SEP_R, left=0.0)) * blur


@dataclass(frozen=True, eq=False)
class Profiles:
    """Gradient profiles across the road, per image and sample.

    Attributes
    ----------
    t_m : (K,) ndarray of float
        Lateral offsets of the profile points (metres along the left normal).
    g : (I, N, K) ndarray of float32
        Gradient along the normal, noise units (0 where invalid).
    centre : (I, N) ndarray of bool
        The sample's centre is on valid pixels.
    section : (I, N) ndarray of bool
        The whole profile is on valid pixels.
    """

    t_m: np.ndarray
    g: np.ndarray
    centre: np.ndarray
    section: np.ndarray

    def index(self, t: np.ndarray) -> np.ndarray:
        """Nearest profile index of lateral offsets `t` (metres)."""
        step = self.t_m[1] - self.t_m[0]
        return np.clip(np.rint((np.asarray(t) - self.t_m[0]) / step).astype(np.int64), 0, len(self.t_m) - 1)


def profiles(cl: Centerlines, layers: Sequence[ImageLayer], params: Refine3DParams, *,
             reach_m: np.ndarray | None = None) -> Profiles:
    """Sample every image's gradient across the road at every centre-line sample.

    Parameters
    ----------
    cl : Centerlines
    layers : sequence of ImageLayer
    params : Refine3DParams
        The profiles reach ``width_max_m / 2 + max_offset_m + 1`` on each side.
    reach_m : (N,) ndarray, optional
        Per sample, how far to each side the pixels must be valid for the whole
        section to count as seen (default: the whole profile).

    Returns
    -------
    Profiles
    """
    reach = params.width_max_m / 2 + params.max_offset_m + 1.0
    k = int(np.ceil(reach / params.profile_step_m))
    t = np.arange(-k, k + 1) * params.profile_step_m
    n = len(cl.z)
    g = np.zeros((len(layers), n, len(t)), np.float32)
    centre = np.zeros((len(layers), n), bool)
    section = np.zeros((len(layers), n), bool)
    nx, ny = cl.normal[:, :1], cl.normal[:, 1:]
    x = cl.xy[:, :1] + t[None, :] / cl.unit_m * nx
    y = cl.xy[:, 1:] + t[None, :] / cl.unit_m * ny
    need = np.abs(t)[None, :] <= (reach_m[:, None] if reach_m is not None else np.inf)
    for i, layer in enumerate(layers):
        gi, ok = layer.sample_gradient(x, y, nx, ny)
        g[i] = np.where(ok, gi, 0.0)
        centre[i], section[i] = ok[:, k], (ok | ~need).all(axis=1)
    return Profiles(t, g, centre, section)


def _edge_means(values: np.ndarray, weight: np.ndarray, edge: np.ndarray, n_edges: int) -> np.ndarray:
    """Weighted mean over each edge's samples: (N, W) values → (E, W)."""
    out = np.zeros((n_edges, values.shape[1]))
    np.add.at(out, edge, values * weight[:, None])
    count = np.bincount(edge, weights=weight, minlength=n_edges)
    return out / np.maximum(count, 1.0)[:, None]


def width_search(prof: Profiles, cl: Centerlines, visible: np.ndarray,
                 params: Refine3DParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Phase 1 per edge and image: the ribbon evidence of every candidate width.

    The report tries each width on the centre line as it is; here every sample
    may also slide sideways by up to :attr:`Refine3DParams.max_offset_m`
    (the best offset of each sample is taken), so that an LD centre line a
    pixel or two off the road does not make the narrow widths look bad.

    Parameters
    ----------
    prof : Profiles
    cl : Centerlines
    visible : (I, N) ndarray of bool
        Samples each image sees (footprint, data, not occluded).
    params : Refine3DParams

    Returns
    -------
    evidence : (E, I, W) ndarray of float
        Mean over the visible samples of the best ``σ (g(d − w/2) − g(d + w/2))``, with the
        polarity σ of `polarity`.
    contrast : (E, I) ndarray of float
        The largest evidence over the widths.
    polarity : (E, I) ndarray of int
        +1 light road, −1 dark road (0: unseen).
    """
    widths = np.asarray(params.width_candidates)
    d = np.arange(-params.max_offset_m, params.max_offset_m + 1e-9, 2 * params.profile_step_m)
    ia = prof.index(d[:, None] - widths[None, :] / 2)
    ib = prof.index(d[:, None] + widths[None, :] / 2)
    edge, n_edges = cl.edge, len(cl.keys)
    pos = np.zeros((n_edges, len(prof.g), len(widths)))
    neg = np.zeros_like(pos)
    for i in range(len(prof.g)):
        s = prof.g[i][:, ia] - prof.g[i][:, ib]  # (N, D, W)
        weight = visible[i].astype(float)
        pos[:, i] = _edge_means(s.max(axis=1), weight, edge, n_edges)
        neg[:, i] = _edge_means((-s).max(axis=1), weight, edge, n_edges)
    light = pos.max(axis=2) >= neg.max(axis=2)
    evidence = np.where(light[..., None], pos, neg)
    seen = np.stack([np.bincount(edge, weights=v, minlength=n_edges) for v in visible], axis=1) > 0
    polarity = np.where(seen, np.where(light, 1, -1), 0)
    return evidence, np.where(seen, evidence.max(axis=2), 0.0), polarity


def best_width(evidence: np.ndarray, weights: np.ndarray, chosen: Sequence[Sequence[int]],
               params: Refine3DParams, fallback: np.ndarray) -> np.ndarray:
    """Phase 1's result: per edge the candidate width maximising the evidence summed over its images.

    Parameters
    ----------
    evidence : (E, I, W) ndarray
        From :func:`width_search`.
    weights : (I,) ndarray
        Per-image weights.
    chosen : sequence of sequence of int
        Image indexes kept per edge.
    params : Refine3DParams
    fallback : (E,) ndarray
        Width of edges without images.

    Returns
    -------
    (E,) ndarray of float
    """
    widths = np.asarray(params.width_candidates)
    out = np.asarray(fallback, float).copy()
    for e, imgs in enumerate(chosen):
        if imgs:
            total = sum(weights[i] * evidence[e, i] for i in imgs)
            out[e] = widths[int(np.argmax(total))]
    return out


@dataclass(frozen=True, eq=False)
class Fit:
    """The per-point optimisation's result.

    Attributes
    ----------
    offset_m, width_m : (N,) ndarray of float
        Lateral offset along the left normal and width (corrected for blur) at every sample.
    separation_m : (N,) ndarray of float
        Fitted distance between the gradient extrema of the two edges.
    data : (N,) ndarray of bool
        The sample had image evidence (it took part in the fit).
    evidence : (N,) ndarray of float
        Summed evidence at the fitted ribbon, noise units.
    iterations : (E,) ndarray of int
    """

    offset_m: np.ndarray
    width_m: np.ndarray
    separation_m: np.ndarray
    data: np.ndarray
    evidence: np.ndarray
    iterations: np.ndarray


def _evidence_cube(g: np.ndarray, prof: Profiles, d: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(n, D, W) evidence ``G(d − w/2) − G(d + w/2)`` of a summed profile (n, K)."""
    ia = prof.index(d[:, None] - w[None, :] / 2)
    ib = prof.index(d[:, None] + w[None, :] / 2)
    return g[:, ia] - g[:, ib]


def _fit_one(g: np.ndarray, data: np.ndarray, fixed: np.ndarray, w0: float, prof: Profiles,
             p: Refine3DParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Offsets, widths and evidence of one edge's samples (see the module text, phase 2)."""
    n = len(g)
    d_grid = np.arange(-p.max_offset_m, p.max_offset_m + 1e-9, p.profile_step_m)
    w_grid = np.arange(p.width_min_m, p.width_max_m + 1e-9, 2 * p.profile_step_m)
    cube = _evidence_cube(g, prof, d_grid, w_grid)
    # An edge may run along roads of both polarities (a light road continued by a dark one):
    # the sign is decided locally, over about 15 samples.
    flat = cube.reshape(n, -1)
    lead = ndimage.uniform_filter1d(flat.max(axis=1) + flat.min(axis=1), size=15, mode="nearest")
    sign = np.where(lead >= 0, 1.0, -1.0)
    cube *= sign[:, None, None]
    peak = cube.reshape(n, -1).max(axis=1)
    scale = max(float(np.median(peak[data])) if data.any() else 1.0, 1e-6)
    cube = cube / scale
    lam_d = stiffness(p.position_smoothing_m, p.spacing_m, 2)
    lam_w = stiffness(p.width_smoothing_m, p.spacing_m, 1)
    lam_d0 = stiffness(max(p.position_smoothing_m, 4 * p.spacing_m), p.spacing_m, 2)
    start = cube[:, :, int(np.argmin(np.abs(w_grid - w0)))]  # each sample's best offset at width w0
    d = np.clip(smooth_1d(np.where(fixed, 0.0, d_grid[start.argmax(axis=1)]),
                          np.where(data, np.clip(start.max(axis=1), 0.0, 1.0), 0.0), lam_d0, order=2,
                          fixed=fixed), -p.max_offset_m, p.max_offset_m)
    w = np.full(n, w0)
    it = 0
    for it in range(1, p.max_iterations + 1):  # noqa: B007 - the count is reported
        out_d = np.abs(d_grid[None, :] - d[:, None]) > p.offset_window_m
        out_w = np.abs(w_grid[None, :] - w[:, None]) > p.width_window_m
        score = np.where(out_d[:, :, None] | out_w[:, None, :], -np.inf, cube)
        flat = score.reshape(n, -1).argmax(axis=1)
        di, wi = np.unravel_index(flat, (len(d_grid), len(w_grid)))
        # weak evidence (shadows, a verge mistaken for an edge) counts little: (value / typical)²
        weight = np.where(data, np.clip(cube[np.arange(n), di, wi], 0.0, 1.0) ** 2, 0.0)
        target_d = np.where(fixed, 0.0, d_grid[di])
        new_d = np.clip(smooth_1d(target_d, weight, lam_d, order=2, fixed=fixed), -p.max_offset_m,
                        p.max_offset_m)
        new_w = np.clip(smooth_1d(w_grid[wi], weight, lam_w, order=1), p.width_min_m, p.width_max_m)
        change = max(float(np.abs(new_d - d).max()), float(np.abs(new_w - w).max()))
        d, w = new_d, new_w
        if change < p.converge_m:
            break
    ev = sign * (g[np.arange(n), prof.index(d - w / 2)] - g[np.arange(n), prof.index(d + w / 2)])
    return d, w, ev, it


Chain = Sequence[tuple[int, bool]]


def _summed(prof: Profiles, cl: Centerlines, e: int, imgs: Sequence[int], visible: np.ndarray,
            polarity: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Edge `e`'s profiles summed over its images (signed by polarity), and which samples have data."""
    sl = cl.part(e)
    g = np.zeros((sl.stop - sl.start, len(prof.t_m)))
    seen = np.zeros(sl.stop - sl.start, bool)
    for i in imgs:
        g += weights[i] * polarity[e, i] * prof.g[i, sl] * visible[i, sl][:, None]
        seen |= visible[i, sl]
    return g, seen


def fit_edges(prof: Profiles, cl: Centerlines, *, visible: np.ndarray, polarity: np.ndarray,
              weights: np.ndarray, chosen: Sequence[Sequence[int]], width0: np.ndarray,
              fixed_ends: np.ndarray, blur_m: np.ndarray, params: Refine3DParams,
              chains: Sequence[Chain] | None = None) -> Fit:
    """Phase 2: per-sample offset and width of every edge over its chosen images.

    Parameters
    ----------
    prof : Profiles
    cl : Centerlines
    visible : (I, N) ndarray of bool
    polarity : (E, I) ndarray of int
    weights : (I,) ndarray of float
    chosen : sequence of sequence of int
    width0 : (E,) ndarray of float
        Phase 1's widths (the start).
    fixed_ends : (E, 2) ndarray of bool
        Whether the first / last sample of each edge is held (junctions).
    blur_m : (E,) ndarray of float
        Blur σ of each edge's images (see :func:`deblur_width`).
    params : Refine3DParams
    chains : sequence of sequence of (int, bool), optional
        Edges fitted as one ribbon, in order, each with whether it runs backwards (a road cut
        into pieces at vertices of degree 2); default every edge alone.

    Returns
    -------
    Fit
    """
    n = len(cl.z)
    offset, width = np.zeros(n), np.repeat(np.asarray(width0, float), np.diff(cl.offsets))
    data, evidence = np.zeros(n, bool), np.zeros(n)
    iterations = np.zeros(len(cl.keys), int)
    for chain in chains if chains is not None else [[(e, False)] for e in range(len(cl.keys))]:
        parts = [(e, rev, *_summed(prof, cl, e, chosen[e], visible, polarity, weights)) for e, rev in chain]
        # a backward edge: its normal flips, so its profile is mirrored and negated
        g = np.vstack([-gi[::-1, ::-1] if rev else gi for _, rev, gi, _ in parts])
        seen = np.concatenate([si[::-1] if rev else si for _, rev, _, si in parts])
        if not seen.any() or len(seen) < 3:
            continue
        fixed = np.zeros(len(seen), bool)
        (e0, r0), (e1, r1) = chain[0], chain[-1]
        fixed[0], fixed[-1] = fixed_ends[e0][1 if r0 else 0], fixed_ends[e1][0 if r1 else 1]
        lengths = np.array([len(si) for *_, si in parts])
        w0 = float(np.average([width0[e] for e, _ in chain], weights=lengths))
        d, w, ev, it = _fit_one(g, seen, fixed, w0, prof, params)
        start = 0
        for (e, rev), m in zip(chain, lengths, strict=True):
            sl, piece = cl.part(e), slice(start, start + m)
            step = -1 if rev else 1
            offset[sl] = -d[piece][::-1] if rev else d[piece]
            width[sl], evidence[sl], data[sl] = w[piece][::step], ev[piece][::step], seen[piece][::step]
            iterations[e] = it
            start += m
    sep = width
    width = np.clip(deblur_width(sep, np.repeat(blur_m, np.diff(cl.offsets))), params.width_min_m,
                    params.width_max_m)
    return Fit(offset, width, sep, data, evidence, iterations)
