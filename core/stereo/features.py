"""Wavelet features per pixel, homogeneous regions, and the descriptors the matcher compares.

Every pixel gets the seven coefficients of an undecimated two-level
Daubechies-4 (the 4-tap filter, PyWavelets' ``db2``) transform: LL2, LH2,
HL2, HH2 of the second level and LH1, HL1, HH1 of the first (report
Appendix 3 §4.1, steps 1–7). We compute the same numbers as
``pywt.swt2(image, "db2", level=2)`` — each band is the separable
convolution of the image with the cascaded 1-D kernels (level 2 uses the
filters upsampled by two, "without down-sampling") — but as one
:func:`cv2.filter2D` per band, with mirrored borders instead of periodic ones
and with each kernel anchored at its energy centroid, so that the
coefficient stored at a pixel describes the neighbourhood *centred* on that
pixel (the paper's step 5 shifts the matrices by 4 pixels for the same
purpose; the exact shift depends on the band, within ±½ px here).
:func:`pywt_offsets` gives the per-band roll that maps PyWavelets' output
onto ours, and the tests check the equality.

Homogeneous regions (§4.2 step 1) are the pixels whose high-frequency
energy — the RMS of the six detail coefficients — is below ``homogeneity``
times the noise level, estimated from the finest diagonal band by the
median absolute deviation (Donoho & Johnstone).

Matching compares *descriptors*, not single 7-vectors (a departure from the
paper): one 7-vector per pixel is not distinctive — in a band of a few
hundred pixels some far pixel is closer than the correct conjugate
displaced by one pixel, so the uniqueness test of §4.2 passes nothing and
the best match in the band is often wrong. The descriptor of a pixel is
therefore the 7-vectors of a 3 × 3 lattice of pixels around it (spacing 4 px, 63 numbers), each band divided
by its standard deviation over both images so that LL2 (about 4× the grey
level) does not drown the detail bands. Optional support weights
(Yoon & Kweon's adaptive support, from the colour difference to the centre)
down-weight lattice samples that lie on another surface, which reduces the
mismatches at occluding contours.

References
----------
.. [1] SRI report, Appendix 3 (J. Z. Wang, M. A. Fischler, "Visual
       similarity, judgmental certainty and stereo correspondence") §4.1–4.2.
.. [2] D. L. Donoho, I. M. Johnstone, "Ideal spatial adaptation by wavelet
       shrinkage", Biometrika 81(3), 1994 (noise from the MAD of the finest band).
.. [3] K.-J. Yoon, I. S. Kweon, "Adaptive support-weight approach for
       correspondence search", IEEE PAMI 28(4), 2006.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
import pywt

__all__ = [
    "BAND_NAMES",
    "FeatureImage",
    "descriptor_at",
    "descriptor_rows",
    "feature_image",
    "homogeneous",
    "lattice_offsets",
    "noise_sigma",
    "pywt_offsets",
    "query_weights",
    "wavelet_features",
]

#: The seven bands in feature order, with PyWavelets' names (cA2, cH2, cV2, cD2, cH1, cV1, cD1).
BAND_NAMES = ("LL2", "LH2", "HL2", "HH2", "LH1", "HL1", "HH1")

#: (kernel along x, kernel along y) per band; "lo2"/"hi2" are the level-2 cascades.
_BANDS = (("lo2", "lo2"), ("lo2", "hi2"), ("hi2", "lo2"), ("hi2", "hi2"),
          ("lo1", "hi1"), ("hi1", "lo1"), ("hi1", "hi1"))

#: PyWavelets' swt output at level j is the full convolution rolled by this much.
_PYWT_SHIFT = {"lo1": 2, "hi1": 2, "lo2": 6, "hi2": 6}


def _upsample(kernel: np.ndarray) -> np.ndarray:
    out = np.zeros(2 * len(kernel) - 1)
    out[::2] = kernel
    return out


@lru_cache(maxsize=1)
def _kernels() -> dict[str, np.ndarray]:
    """The four 1-D convolution kernels: level-1 low/high, level-2 cascades (§4.1 steps 1–4)."""
    w = pywt.Wavelet("db2")  # Daubechies' 4-tap filter
    lo, hi = np.asarray(w.dec_lo), np.asarray(w.dec_hi)
    return {"lo1": lo, "hi1": hi, "lo2": np.convolve(lo, _upsample(lo)),
            "hi2": np.convolve(lo, _upsample(hi))}


def _centre(kernel: np.ndarray) -> int:
    """Index of the kernel's energy centroid, rounded: where its response is centred."""
    e = kernel ** 2
    return round(float((np.arange(len(kernel)) * e).sum() / e.sum()))


def wavelet_features(grey: np.ndarray) -> np.ndarray:
    """The seven undecimated Daubechies-4 coefficients of every pixel, aligned to the pixel.

    Parameters
    ----------
    grey : (H, W) ndarray
        Brightness (any scale; grey levels 0–255 keep the thresholds meaningful).

    Returns
    -------
    (H, W, 7) ndarray of float32
        Bands in :data:`BAND_NAMES` order.

    References
    ----------
    Appendix 3 §4.1 steps 1–7.
    """
    img = np.ascontiguousarray(grey, dtype=np.float32)
    out = np.empty((*img.shape, 7), np.float32)
    k = _kernels()
    for i, (kx, ky) in enumerate(_BANDS):
        a, b = k[kx], k[ky]
        # filter2D correlates: a reversed kernel convolves, and this anchor
        # centres the response on the pixel (§4.1 step 5).
        anchor = (len(a) - 1 - _centre(a), len(b) - 1 - _centre(b))
        kernel = np.outer(b[::-1], a[::-1]).astype(np.float32)
        out[..., i] = cv2.filter2D(img, cv2.CV_32F, kernel, anchor=anchor,
                                   borderType=cv2.BORDER_REFLECT_101)
    return out


def pywt_offsets() -> tuple[tuple[int, int], ...]:
    """Per band, the ``(rows, cols)`` roll that maps ``pywt.swt2(img, "db2", 2)`` onto our features.

    ``np.roll(pywt_band, offset, axis=(0, 1))`` equals our band away from
    the borders (PyWavelets extends periodically, we mirror).
    """
    k = _kernels()
    return tuple((_PYWT_SHIFT[ky] - _centre(k[ky]), _PYWT_SHIFT[kx] - _centre(k[kx])) for kx, ky in _BANDS)


def noise_sigma(features: np.ndarray, valid: np.ndarray | None = None) -> float:
    """Noise standard deviation from the MAD of the finest diagonal band (HH1).

    The orthonormal db2 filters keep white noise's σ in every band, so the
    value is in the image's grey levels.
    """
    hh1 = np.abs(features[..., 6])
    values = hh1[valid] if valid is not None else hh1.ravel()
    return float(np.median(values) / 0.6745) if values.size else 0.0


def homogeneous(features: np.ndarray, *, snr: float, valid: np.ndarray | None = None) -> np.ndarray:
    """Pixels whose detail coefficients are too small to match (§4.2 step 1).

    Parameters
    ----------
    features : (H, W, 7) ndarray
        From :func:`wavelet_features`.
    snr : float
        A pixel is homogeneous when the RMS of its six detail coefficients
        is below ``snr`` times the noise σ (and below one grey level).
    valid : (H, W) ndarray of bool, optional
        Pixels that hold data; the others are reported homogeneous.

    Returns
    -------
    (H, W) ndarray of bool
    """
    rms = np.sqrt(np.mean(features[..., 1:] ** 2, axis=-1))
    floor = max(snr * noise_sigma(features, valid), 1.0)
    out = rms < floor
    if valid is not None:
        out |= ~valid
    return np.asarray(out)


def lattice_offsets(spacing: int) -> np.ndarray:
    """(9, 2) ``(dy, dx)`` offsets of the 3 × 3 descriptor lattice, centre first."""
    offs = [(0, 0)] + [(dy, dx) for dy in (-spacing, 0, spacing) for dx in (-spacing, 0, spacing)
                       if dy or dx]
    return np.asarray(offs, dtype=np.int64)


@dataclass(frozen=True, eq=False)
class FeatureImage:
    """One image's features, ready for descriptor look-ups.

    Attributes
    ----------
    features : (H, W, 7) ndarray of float32
        Raw wavelet coefficients (grey levels).
    scaled : (H + 2r, W + 2r, 7) ndarray of float32
        Coefficients divided by the pair's per-band σ, mirrored by the lattice radius r.
    matchable : (H, W) ndarray of bool
        Not homogeneous, holding data, and at least ``border`` px from the edge.
    weights : (H, W, 9) ndarray of float32
        Support weight of each lattice sample (all ones when disabled), summing to 9.
    offsets : (9, 2) ndarray of int
        The lattice.
    """

    features: np.ndarray
    scaled: np.ndarray
    matchable: np.ndarray
    weights: np.ndarray
    offsets: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``."""
        return (int(self.features.shape[0]), int(self.features.shape[1]))

    @property
    def radius(self) -> int:
        """Lattice radius (the padding of `scaled`)."""
        return int(np.abs(self.offsets).max())

    @property
    def dim(self) -> int:
        """Descriptor length (63)."""
        return 7 * len(self.offsets)


def _support_weights(colour: np.ndarray, offsets: np.ndarray, gamma: float) -> np.ndarray:
    """(H, W, 9) adaptive support weights from the colour distance to the centre (ref. [3])."""
    h, w = colour.shape[:2]
    if gamma <= 0:
        return np.ones((h, w, len(offsets)), np.float32)
    r = int(np.abs(offsets).max())
    smooth = cv2.GaussianBlur(colour.astype(np.float32), (0, 0), 1.0)
    smooth = smooth.reshape(h, w, -1)
    pad = np.pad(smooth, ((r, r), (r, r), (0, 0)), mode="reflect")
    out = np.empty((h, w, len(offsets)), np.float32)
    for k, (dy, dx) in enumerate(offsets):
        diff = pad[r + dy:r + dy + h, r + dx:r + dx + w] - smooth
        out[..., k] = np.exp(-np.sqrt((diff ** 2).sum(-1)) / gamma)
    out *= len(offsets) / out.sum(-1, keepdims=True)
    return out


def feature_image(features: np.ndarray, colour: np.ndarray, scale: np.ndarray, *, snr: float,
                  spacing: int, gamma: float, border: int, valid: np.ndarray | None = None) -> FeatureImage:
    """Bundle an image's features for matching.

    Parameters
    ----------
    features : (H, W, 7) ndarray
        From :func:`wavelet_features`.
    colour : (H, W) or (H, W, 3) ndarray
        The image, for the support weights.
    scale : (7,) ndarray
        Per-band σ over both images of the pair.
    snr, spacing, gamma, border
        Homogeneity threshold, lattice spacing, support-weight colour scale
        (0: no weights) and excluded border, as in :class:`~delineate.core.stereo.params.StereoParams`.
    valid : (H, W) ndarray of bool, optional
        Pixels that hold data.

    Returns
    -------
    FeatureImage
    """
    offsets = lattice_offsets(spacing)
    r = spacing
    scaled = np.pad(features / scale.astype(np.float32), ((r, r), (r, r), (0, 0)), mode="reflect")
    matchable = ~homogeneous(features, snr=snr, valid=valid)
    matchable[:border] = matchable[-border:] = False
    matchable[:, :border] = matchable[:, -border:] = False
    weights = _support_weights(colour, offsets, gamma)
    return FeatureImage(features, np.ascontiguousarray(scaled, np.float32), matchable, weights, offsets)


def descriptor_at(img: FeatureImage, ys: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """(n, 63) descriptors of the pixels ``(ys, xs)`` (integer arrays of one shape, flattened)."""
    r = img.radius
    yy = np.asarray(ys, np.int64).ravel()[:, None] + img.offsets[None, :, 0] + r
    xx = np.asarray(xs, np.int64).ravel()[:, None] + img.offsets[None, :, 1] + r
    return img.scaled[yy, xx].reshape(len(yy), -1)


def descriptor_rows(img: FeatureImage, y0: int, y1: int) -> np.ndarray:
    """(y1 - y0, W, 63) descriptors of every pixel of rows ``y0 .. y1 - 1``."""
    w = img.shape[1]
    r = img.radius
    parts = [img.scaled[r + dy + y0:r + dy + y1, r + dx:r + dx + w] for dy, dx in img.offsets]
    return np.concatenate(parts, axis=-1)


def query_weights(img: FeatureImage, ys: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """(n, 63) support weights of pixels, repeated over the seven bands of each lattice sample."""
    w = img.weights[np.asarray(ys).ravel(), np.asarray(xs).ravel()]
    return np.repeat(w, 7, axis=-1)
