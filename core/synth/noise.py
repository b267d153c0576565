"""Deterministic randomness for the synthetic scenes: seeded streams and noise fields.

Every random number of a scene comes from a :class:`numpy.random.Generator`
on a PCG64 bit generator whose seed sequence is the scene seed followed by
the keys of one purpose (``rng(seed, "river", 0)``); no global state, no
clock. Pixel noise is drawn in fixed blocks of rows, each block from its own
stream, so that a strip of rows is the same whichever strip asks for it:
images rendered strip by strip have no seams and do not depend on the strip
height.
"""

from __future__ import annotations

import math
import zlib
from functools import lru_cache

import cv2
import numpy as np
from numpy.random import PCG64, Generator, SeedSequence

__all__ = ["BLOCK_ROWS", "block_normal", "lattice_noise", "rng", "smooth_noise"]

#: Rows per block of pixel noise (a block is one stream of the generator).
BLOCK_ROWS = 128

#: Added to block indexes so that blocks above the image (negative rows) get
#: non-negative seed words.
_BLOCK_OFFSET = 1 << 20


def _word(key: int | str) -> int:
    if isinstance(key, str):
        return zlib.crc32(key.encode("utf-8"))
    if key < 0:
        raise ValueError(f"seed keys must be non-negative, got {key}")
    return int(key)


def rng(seed: int, *keys: int | str) -> Generator:
    """A generator for one purpose of one scene.

    Parameters
    ----------
    seed : int
        The scene seed (non-negative).
    *keys : int or str
        What the numbers are for; strings are hashed with CRC-32.

    Returns
    -------
    numpy.random.Generator
        PCG64 seeded with ``SeedSequence([seed, *keys])``.
    """
    return Generator(PCG64(SeedSequence([_word(seed), *(_word(k) for k in keys)])))


def block_normal(seed: int, tag: str, row0: int, row1: int, width: int,
                 channels: int = 1) -> np.ndarray:
    """Standard normal pixel noise for rows ``row0 .. row1 - 1`` of a raster.

    Rows outside the raster (negative, or past its height) are valid: they
    serve the margins of filters. The value of a pixel depends only on the
    seed, the tag, the raster width, the channel count and the pixel's row.

    Parameters
    ----------
    seed : int
    tag : str
        Which noise (``"sensor"``, ``"grain"``, ...).
    row0, row1 : int
        Half-open row range, ``row0 < row1``.
    width : int
        Columns.
    channels : int
        Leading axis length.

    Returns
    -------
    (channels, row1 - row0, width) ndarray of float32
    """
    b0, b1 = row0 // BLOCK_ROWS, -(-row1 // BLOCK_ROWS)
    blocks = [rng(seed, tag, width, channels, b + _BLOCK_OFFSET).standard_normal(
        (channels, BLOCK_ROWS, width), dtype=np.float32) for b in range(b0, b1)]
    out = np.concatenate(blocks, axis=1) if len(blocks) > 1 else blocks[0]
    start = row0 - b0 * BLOCK_ROWS
    return out[:, start:start + (row1 - row0)]


@lru_cache(maxsize=64)
def _kernel_gain(sigma: float) -> float:
    """Standard deviation of unit white noise after the 2-D Gaussian blur of `sigma` px."""
    k = cv2.getGaussianKernel(_ksize(sigma), sigma).ravel()
    return float(np.sum(k * k))  # sqrt(ΣK²) of the separable kernel K = k kᵀ


def _ksize(sigma: float) -> int:
    return 2 * math.ceil(3.0 * sigma) + 1


def smooth_noise(seed: int, tag: str, row0: int, row1: int, width: int, sigma_px: float,
                 channels: int = 1) -> np.ndarray:
    """Gaussian-filtered pixel noise with unit standard deviation (texture grain).

    Parameters
    ----------
    seed, tag, row0, row1, width, channels
        As for :func:`block_normal`.
    sigma_px : float
        Correlation length in pixels (0 gives white noise).

    Returns
    -------
    (channels, row1 - row0, width) ndarray of float32
        Seamless across strips: the filter's margin rows are drawn too.
    """
    if sigma_px < 0.3:
        return block_normal(seed, tag, row0, row1, width, channels)
    margin = math.ceil(3.0 * sigma_px) + 1
    raw = block_normal(seed, tag, row0 - margin, row1 + margin, width, channels)
    ks = _ksize(sigma_px)
    gain = 1.0 / _kernel_gain(sigma_px)
    out = np.empty((channels, row1 - row0, width), np.float32)
    for c in range(channels):
        blurred = cv2.GaussianBlur(raw[c], (ks, ks), sigma_px, borderType=cv2.BORDER_REFLECT)
        out[c] = blurred[margin:margin + row1 - row0] * gain
    return out


def _cubic_weights(n: int, wave: float, size: int) -> np.ndarray:
    """(n, size) weights of Keys cubic convolution sampling a coarse axis at ``i / wave + 1.5``."""
    pos = np.arange(n, dtype=np.float64) / wave + 1.5
    base = np.floor(pos).astype(int)
    w = np.zeros((n, size), np.float64)
    for off in (-1, 0, 1, 2):
        x = np.abs(pos - (base + off))
        k = np.where(x <= 1, 1.5 * x**3 - 2.5 * x**2 + 1,
                     np.where(x < 2, -0.5 * x**3 + 2.5 * x**2 - 4 * x + 2, 0.0))
        w[np.arange(n), np.clip(base + off, 0, size - 1)] += k
    return w


def lattice_noise(seed: int, tag: str, shape: tuple[int, int], octaves: tuple[float, ...],
                  weights: tuple[float, ...]) -> np.ndarray:
    """Smooth fractal noise on a lattice, by summing bicubically upsampled random grids.

    The upsampling is an exact separable cubic convolution (matrix products),
    not an image remap, whose fixed-point sub-pixel positions would leave
    steps that show up as stripes in a hillshade.

    Parameters
    ----------
    seed, tag
        Stream of the random grids.
    shape : (int, int)
        Lattice rows and columns.
    octaves : tuple of float
        Wavelength of each octave in lattice cells (> 1).
    weights : tuple of float
        Amplitude of each octave.

    Returns
    -------
    (rows, cols) ndarray of float32
        Zero-mean-ish; each octave's random grid has unit standard deviation.
    """
    rows, cols = shape
    total = np.zeros(shape, np.float64)
    for i, (wave, weight) in enumerate(zip(octaves, weights, strict=True)):
        gr, gc = math.ceil(rows / wave) + 4, math.ceil(cols / wave) + 4
        coarse = rng(seed, tag, i).standard_normal((gr, gc))
        wr, wc = _cubic_weights(rows, wave, gr), _cubic_weights(cols, wave, gc)
        total += weight * (wr @ coarse @ wc.T)
    return total.astype(np.float32)
