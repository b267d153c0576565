"""MASK: the binary overlay of line-like structure, light and dark lines alike.

The SRI system (report §4.1.3 step 1; Appendix 1 §4.2) starts by reducing a
panchromatic image to a binary overlay that "retains the perceptual saliency
of the linear structures", produced by the Fischler–Wolf line detector
(Fischler & Wolf 1983). On their example 489,984 pixels became 55,480 mask
points (11 %).

What we do instead, and why
---------------------------
We use the modern equivalent the issue names: a multi-scale Hessian line
detector with Steger's sub-pixel centre-line criterion and hysteresis
(Steger 1998), because it

* answers light lines (ridges) and dark lines (valleys) with one operator,
  the sign of the across-line second derivative telling which;
* is scale-selective: with σ²-normalised responses a bar of width W answers
  most strongly at σ ≈ W/2, so scales 1–2.2 px cover the 2–5 px roads of the
  LD resolution and give a width estimate for free;
* gives a one-pixel-thick centre line with a sub-pixel position per point
  (the Taylor step ``t = -(n·∇L) / (nᵀ H n)`` lands within the pixel), which
  the later geometry (RMS centre-line offset, ribbon fit) benefits from;
* can refuse the two-sided answer that a step edge (a field boundary, a
  river bank) gives: at a true line's centre the gradient vanishes, at an
  edge's second-derivative extremum σ|∇L| equals σ²|λ| (``max_edge_ratio``);
* runs as separable OpenCV filters, well above 2 Mpx/s on one core.

The MASK is therefore sparser than the paper's (about 2–6 % of the pixels
instead of 11 %): it holds centre lines rather than line-like blobs, which
the bounded MST (:mod:`delineate.core.roads.mst`) links just as well and more cheaply.

Thresholds are in units of the detector's own noise: for every scale the
robust spread (1.4826 × MAD) of the across-line curvature over the valid
pixels. Tiled runs pass the noise measured once for the whole image
(:func:`estimate_noise`) so that every tile thresholds alike.

References
----------
.. [1] M. A. Fischler, H. C. Wolf, "Linear delineation", Proc. IEEE CVPR 1983.
.. [2] C. Steger, "An unbiased detector of curvilinear structures",
       IEEE PAMI 20(2), 1998.
.. [3] SRI report, Appendix 1 §4.2 "Detection, Binarization, and Generic Path
       Formation"; §4.1.3 step 1.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
from scipy import ndimage

from delineate.core.errors import InvalidInputError, InvalidParameterError

__all__ = ["LineMask", "LineMaskParams", "LineResponse", "estimate_noise", "line_mask", "line_response"]


@dataclass(frozen=True)
class LineMaskParams:
    """Parameters of the line detector.

    Attributes
    ----------
    sigmas_px : tuple of float
        Gaussian scales in pixels; a bar W px wide answers best at σ ≈ W/2,
        so (1.0, 1.5, 2.2) covers the 2–5 px roads of the LD resolution.
    high_snr, low_snr : float
        Hysteresis thresholds on the σ²-normalised across-line curvature,
        in units of its robust noise: a line needs one point above
        `high_snr` and is followed down to `low_snr`.
    max_edge_ratio : float
        Largest σ|∇L| / σ²|λ| accepted at a centre point (0 for an ideal
        line, 1 at a step edge's curvature extremum).
    min_component_px : int
        Connected mask pieces with fewer points are dropped.
    polarity : {"both", "light", "dark"}
        Which lines to keep: brighter than their surround, darker, or both.
    """

    sigmas_px: tuple[float, ...] = (1.0, 1.5, 2.2)
    high_snr: float = 2.5
    low_snr: float = 1.2
    max_edge_ratio: float = 1.0
    min_component_px: int = 5
    polarity: Literal["both", "light", "dark"] = "both"

    def __post_init__(self) -> None:
        if not self.sigmas_px or any(not (0.5 <= s <= 20) for s in self.sigmas_px):
            raise InvalidParameterError(f"sigmas_px must be in [0.5, 20] px, got {self.sigmas_px}")
        if not 0 < self.low_snr <= self.high_snr:
            raise InvalidParameterError(
                f"need 0 < low_snr <= high_snr, got {self.low_snr}, {self.high_snr}")
        if self.max_edge_ratio <= 0:
            raise InvalidParameterError(f"max_edge_ratio must be > 0, got {self.max_edge_ratio}")
        if self.polarity not in ("both", "light", "dark"):
            raise InvalidParameterError(f"polarity must be both, light or dark, got {self.polarity!r}")

    @property
    def halo_px(self) -> int:
        """Pixels of context a tile needs on each side for exact filter responses."""
        return int(np.ceil(4 * max(self.sigmas_px))) + 2


@dataclass(frozen=True, eq=False)
class LineMask:
    """The MASK and what the detector knows about each of its points.

    Attributes
    ----------
    mask : (H, W) ndarray of bool
        Centre-line points.
    snr : (H, W) ndarray of float32
        Line strength in noise units at the best scale (0 off the lines).
    polarity : (H, W) ndarray of int8
        +1 light line, -1 dark line, 0 elsewhere.
    tangent : (H, W) ndarray of float32
        Line direction in radians in [0, π), measured from the +column axis
        towards +row (image axes).
    offset : (2, H, W) ndarray of float32
        Sub-pixel (row, col) offset of the centre line from the pixel centre.
    width_px : (H, W) ndarray of float32
        Width estimate 2σ of the best scale.
    noise : tuple of float
        The noise per scale the thresholds were relative to.
    """

    mask: np.ndarray
    snr: np.ndarray
    polarity: np.ndarray
    tangent: np.ndarray
    offset: np.ndarray
    width_px: np.ndarray
    noise: tuple[float, ...]

    @property
    def count(self) -> int:
        """Number of mask points."""
        return int(self.mask.sum())


def _kernels(sigma: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sampled Gaussian and its first and second derivatives, moment-normalised."""
    r = int(np.ceil(4 * sigma))
    x = np.arange(-r, r + 1, dtype=np.float64)
    g = np.exp(-0.5 * (x / sigma) ** 2)
    g /= g.sum()
    # OpenCV filters correlate: out[i] = Σ k[j]·in[i+j], so the derivative kernel
    # is +x·g (not the convolution kernel −x·g) and a unit ramp gives 1.
    g1 = x / sigma**2 * g
    g1 /= (x * g1).sum()
    g2 = (x**2 / sigma**4 - 1 / sigma**2) * g
    g2 -= g * g2.sum()  # zero response to a constant
    g2 /= (0.5 * x**2 * g2).sum()  # a unit parabola x²/2 has second derivative 1
    return (g.astype(np.float32), g1.astype(np.float32), g2.astype(np.float32))


def _derivatives(img: np.ndarray, sigma: float) -> tuple[np.ndarray, ...]:
    """Gaussian derivatives (Lr, Lc, Lrr, Lcc, Lrc) at one scale; rows are axis 0."""
    g, g1, g2 = _kernels(sigma)
    border = cv2.BORDER_REFLECT

    def sep(kc: np.ndarray, kr: np.ndarray) -> np.ndarray:
        return cv2.sepFilter2D(img, cv2.CV_32F, kc, kr, borderType=border)

    return (sep(g, g1), sep(g1, g), sep(g, g2), sep(g2, g), sep(g1, g1))


def _fill_invalid(img: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Replace invalid pixels by a smooth local mean, so nodata makes no edges."""
    if valid.all():
        return img
    v = valid.astype(np.float32)
    num = cv2.GaussianBlur(np.where(valid, img, 0).astype(np.float32), (0, 0), 6.0)
    den = cv2.GaussianBlur(v, (0, 0), 6.0)
    mean = float(img[valid].mean()) if valid.any() else 0.0
    fill = np.where(den > 1e-3, num / np.maximum(den, 1e-3), mean)
    return np.where(valid, img, fill).astype(np.float32)


def _prepare(image: np.ndarray, valid: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    if image.ndim != 2:
        raise InvalidInputError(f"line_mask needs one band (H, W), got shape {image.shape}")
    if image.shape[0] < 3 or image.shape[1] < 3:
        raise InvalidInputError(f"image of {image.shape} pixels is too small for line detection")
    ok = np.ones(image.shape, bool) if valid is None else np.asarray(valid, bool)
    if ok.shape != image.shape:
        raise InvalidInputError(f"valid mask {ok.shape} does not match image {image.shape}")
    img = np.asarray(image, dtype=np.float32)
    ok = ok & np.isfinite(img)
    return _fill_invalid(np.where(ok, img, 0), ok), ok


def _curvature(lrr: np.ndarray, lcc: np.ndarray, lrc: np.ndarray) -> np.ndarray:
    """The Hessian eigenvalue of larger magnitude (the across-line curvature)."""
    half = cv2.addWeighted(lrr, 0.5, lcc, 0.5, 0.0)
    root = cv2.magnitude(cv2.addWeighted(lrr, 0.5, lcc, -0.5, 0.0), lrc)
    return half + np.copysign(root, half)


def _robust_sigma(values: np.ndarray) -> float:
    med = float(np.median(values))
    mad = float(np.median(np.abs(values - med)))
    return max(1.4826 * mad, 1e-6)


def _sample_windows(shape: tuple[int, int], max_pixels: int, size: int = 512) -> list[tuple[slice, slice]]:
    """Windows spread over the image holding about `max_pixels` pixels (the whole image if small)."""
    h, w = shape
    if h * w <= max_pixels:
        return [(slice(0, h), slice(0, w))]
    n = max(1, int(np.sqrt(max_pixels / (size * size))))
    rows = np.linspace(0, max(h - size, 0), n).astype(int)
    cols = np.linspace(0, max(w - size, 0), n).astype(int)
    return [(slice(r, r + size), slice(c, c + size)) for r in rows for c in cols]


def estimate_noise(image: np.ndarray, valid: np.ndarray | None = None, *,
                   params: LineMaskParams | None = None,
                   max_pixels: int = 4_000_000) -> tuple[float, ...]:
    """Robust spread of the σ²-normalised across-line curvature, per scale.

    Parameters
    ----------
    image : (H, W) ndarray
        Panchromatic image, any scale of grey values.
    valid : (H, W) ndarray of bool, optional
        Pixels to measure on.
    params : LineMaskParams, optional
    max_pixels : int
        Larger images are measured on windows spread over them.

    Returns
    -------
    tuple of float
        One value per ``params.sigmas_px`` (1e-6 when nothing is valid).
    """
    p = params or LineMaskParams()
    img, ok = _prepare(image, valid)
    samples: list[list[np.ndarray]] = [[] for _ in p.sigmas_px]
    for win in _sample_windows(img.shape, max_pixels):
        sub, sub_ok = img[win], _interior(ok[win], p)
        if not sub_ok.any():
            continue
        for k, sigma in enumerate(p.sigmas_px):
            _, _, lrr, lcc, lrc = _derivatives(sub, sigma)
            samples[k].append(sigma**2 * _curvature(lrr, lcc, lrc)[sub_ok])
    return tuple(_robust_sigma(np.concatenate(s)) if s else 1e-6 for s in samples)


@dataclass(frozen=True, eq=False)
class _Best:
    """The detector's answer at its best scale: dense strength, sparse derivatives.

    ``snr`` and ``trace`` (Lrr + Lcc, whose sign is a line's polarity) are
    dense; the Gaussian derivatives and scale are kept only at ``idx``, the
    flat indexes of pixels with an SNR of at least the threshold asked for.
    """

    snr: np.ndarray
    trace: np.ndarray
    idx: np.ndarray
    deriv: dict[str, np.ndarray]


_DERIVS = ("lr", "lc", "lrr", "lcc", "lrc")


def _best_scale(img: np.ndarray, p: LineMaskParams, noise: tuple[float, ...], *,
                min_snr: float, strip: int = 128) -> _Best:
    """Per pixel, the scale of largest SNR, its SNR, and the derivatives where SNR ≥ `min_snr`.

    Works in strips of `strip` rows (plus the filters' halo) so that the
    intermediate arrays stay in the CPU cache, and keeps only the strength and
    trace dense: the best scale's derivatives are copied per strip with cv2's
    masked copies (ten times numpy's boolean-mask assignment) and read out at
    the candidate pixels alone (about 38 % of a rural tile). On a 1216² tile
    this pass went from 0.15 s to 0.10 s; the MASK stage of a 4096² image,
    summed over its tiles, from 5.0 s to 3.5 s.
    """
    h, w = img.shape
    halo = p.halo_px
    snr_out = np.zeros(img.shape, np.float32)
    trace_out = np.zeros(img.shape, np.float32)
    parts_idx: list[np.ndarray] = []
    parts: dict[str, list[np.ndarray]] = {k: [] for k in (*_DERIVS, "sigma")}
    for r0 in range(0, h, strip):
        r1 = min(h, r0 + strip)
        a, b = max(0, r0 - halo), min(h, r1 + halo)
        sub = img[a:b]
        inner = slice(r0 - a, r0 - a + (r1 - r0))
        best, trace = snr_out[r0:r1], trace_out[r0:r1]
        # the best scale's derivatives, strip-sized
        chosen = [np.zeros(best.shape, np.float32) for _ in (*_DERIVS, "sigma")]
        for sigma, spread in zip(p.sigmas_px, noise, strict=True):
            d = [x[inner] for x in _derivatives(sub, sigma)]
            lrr, lcc, lrc = d[2], d[3], d[4]
            half = cv2.addWeighted(lrr, 0.5, lcc, 0.5, 0.0)
            root = cv2.magnitude(cv2.addWeighted(lrr, 0.5, lcc, -0.5, 0.0), lrc)
            snr: np.ndarray = np.abs(half)
            snr += root  # |λ| of larger magnitude
            snr *= np.float32(sigma**2 / spread)
            better = cv2.compare(snr, best, cv2.CMP_GT)
            cv2.copyTo(snr, better, best)
            cv2.copyTo(half, better, trace)
            for src, dst in zip(d, chosen, strict=False):
                cv2.copyTo(src, better, dst)
            cv2.copyTo(np.full(best.shape, sigma, np.float32), better, chosen[-1])
        flat = np.flatnonzero(best >= min_snr)
        parts_idx.append(flat + r0 * w)
        for key, arr in zip((*_DERIVS, "sigma"), chosen, strict=True):
            parts[key].append(arr.ravel()[flat])
    return _Best(snr=snr_out, trace=trace_out, idx=np.concatenate(parts_idx),
                 deriv={k: np.concatenate(v) for k, v in parts.items()})


def _centre_points(deriv: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Steger's quantities at candidate pixels: normal, step, edge ratio."""
    lr, lc, lrr, lcc, lrc = (deriv[k] for k in _DERIVS)
    sigma = deriv["sigma"]
    half, root = 0.5 * (lrr + lcc), np.hypot(0.5 * (lrr - lcc), lrc)
    lam = half + np.copysign(root, half)
    # eigenvector of λ: (lrc, λ − lrr) or (λ − lcc, lrc), whichever is better conditioned
    use_a = (lam - lcc) ** 2 + lrc**2 >= lrc**2 + (lam - lrr) ** 2
    nr = np.where(use_a, lam - lcc, lrc)
    nc = np.where(use_a, lrc, lam - lrr)
    norm = np.hypot(nr, nc)
    norm[norm < 1e-12] = 1.0
    nr, nc = nr / norm, nc / norm
    curv = lrr * nr**2 + 2 * lrc * nr * nc + lcc * nc**2
    t = -(lr * nr + lc * nc) / np.where(np.abs(curv) > 1e-12, curv, 1e-12)  # Steger eq. (10)
    edge = np.hypot(lr, lc) / np.maximum(sigma * np.abs(lam), 1e-12)
    return {"nr": nr, "nc": nc, "off_r": t * nr, "off_c": t * nc, "edge": edge, "lam": lam,
            "sigma": sigma}


def line_mask(image: np.ndarray, valid: np.ndarray | None = None, *,
              params: LineMaskParams | None = None,
              noise: tuple[float, ...] | None = None) -> LineMask:
    """Detect light and dark line centres and binarise them into the MASK.

    Parameters
    ----------
    image : (H, W) ndarray
        Panchromatic image (any dtype; grey values of any range).
    valid : (H, W) ndarray of bool, optional
        False where there is no data; no mask point is placed within the
        filters' reach of such pixels.
    params : LineMaskParams, optional
        Detector parameters (defaults in the class).
    noise : tuple of float, optional
        Noise per scale from :func:`estimate_noise` (measured on `image`
        when not given; pass the whole image's for tiles).

    Returns
    -------
    LineMask
        The MASK with strength, polarity, direction, sub-pixel offset and
        width per point. The inputs are not modified.

    Raises
    ------
    InvalidInputError
        Not a single band, too small, or a mask of another shape.

    References
    ----------
    Steger (1998) eqs. (10)–(12) for the sub-pixel step; SRI report
    Appendix 1 §4.2 for the role of the MASK.
    """
    p = params or LineMaskParams()
    img, ok = _prepare(image, valid)
    if noise is None:
        noise = estimate_noise(img, ok, params=p)
    if len(noise) != len(p.sigmas_px):
        raise InvalidParameterError(f"noise has {len(noise)} values for {len(p.sigmas_px)} scales")
    best = _best_scale(img, p, noise, min_snr=p.low_snr)
    shape = img.shape
    if ok.all():
        idx, c = best.idx, _centre_points(best.deriv)
    else:
        inside = _interior(ok, p).ravel()[best.idx]
        idx = best.idx[inside]
        c = _centre_points({k: v[inside] for k, v in best.deriv.items()})
    keep = (np.abs(c["off_r"]) <= 0.5) & (np.abs(c["off_c"]) <= 0.5) & (c["edge"] <= p.max_edge_ratio)
    if p.polarity == "light":
        keep &= c["lam"] < 0
    elif p.polarity == "dark":
        keep &= c["lam"] > 0
    idx, c = idx[keep], {k: v[keep] for k, v in c.items()}
    low = np.zeros(shape, bool)
    low.ravel()[idx] = True
    high = np.zeros(shape, bool)
    high.ravel()[idx[best.snr.ravel()[idx] >= p.high_snr]] = True
    mask = _hysteresis(low, high, p.min_component_px)
    kept = mask.ravel()[idx]
    idx, c = idx[kept], {k: v[kept] for k, v in c.items()}

    def scatter(values: np.ndarray, dtype: type) -> np.ndarray:
        out: np.ndarray = np.zeros(shape, dtype)
        out.ravel()[idx] = values
        return out

    tangent = np.mod(np.arctan2(c["nr"], c["nc"]) + np.pi / 2, np.pi)
    return LineMask(
        mask=mask,
        snr=scatter(best.snr.ravel()[idx], np.float32),
        polarity=scatter(np.where(c["lam"] < 0, 1, -1), np.int8),  # ridge (λ < 0) = light line
        tangent=scatter(tangent, np.float32),
        offset=np.stack([scatter(c["off_r"], np.float32), scatter(c["off_c"], np.float32)]),
        width_px=scatter(2 * c["sigma"], np.float32),
        noise=tuple(float(n) for n in noise),
    )


@dataclass(frozen=True, eq=False)
class LineResponse:
    """The detector's dense answer at every pixel (before binarisation).

    Attributes
    ----------
    snr : (H, W) ndarray of float32
        Line strength in noise units at the best scale.
    polarity : (H, W) ndarray of int8
        +1 where the best answer is a light line, -1 a dark one.
    """

    snr: np.ndarray
    polarity: np.ndarray


def line_response(image: np.ndarray, valid: np.ndarray | None = None, *,
                  params: LineMaskParams | None = None,
                  noise: tuple[float, ...] | None = None) -> LineResponse:
    """The dense line strength and polarity of every pixel (the MASK before thresholds).

    Used as the "roadness" of a cost raster by the tracing tools. Inputs are
    not modified; invalid pixels get strength 0.
    """
    p = params or LineMaskParams()
    img, ok = _prepare(image, valid)
    if noise is None:
        noise = estimate_noise(img, ok, params=p)
    best = _best_scale(img, p, noise, min_snr=np.inf)
    snr = np.where(ok, best.snr, 0).astype(np.float32)
    # the trace's sign is the larger eigenvalue's at a line
    return LineResponse(snr=snr, polarity=np.where(best.trace < 0, 1, -1).astype(np.int8))


def _interior(valid: np.ndarray, p: LineMaskParams) -> np.ndarray:
    """Valid pixels farther than ~2σ_max from any invalid one (filters see real data)."""
    if valid.all():
        return valid
    reach = max(2, int(np.ceil(2 * max(p.sigmas_px))))
    return ndimage.binary_erosion(valid, structure=np.ones((3, 3), bool), iterations=reach,
                                  border_value=1)


def _hysteresis(low: np.ndarray, high: np.ndarray, min_size: int) -> np.ndarray:
    """Pieces of `low` holding a `high` point and at least `min_size` points.

    Pieces are 8-connected after a one-pixel dilation, so a centre line that
    Steger's criterion leaves with one-pixel breaks still counts as one line.
    """
    grown = cv2.dilate(low.view(np.uint8), np.ones((3, 3), np.uint8))  # cv2: 10x ndimage here
    n, found = cv2.connectedComponents(grown, connectivity=8, ltype=cv2.CV_32S)
    labels = np.asarray(found, dtype=np.int32)  # OpenCV 4.14 types it Mat | ndarray (int or float)
    n -= 1  # cv2 counts the background as label 0
    labels[~low] = 0
    if n == 0:
        return np.zeros(low.shape, bool)
    has_high = np.zeros(n + 1, bool)
    has_high[labels[high]] = True
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    keep = has_high & (sizes >= min_size)
    keep[0] = False
    return keep[labels]
