"""Colours and imaging conditions of the synthetic orthophotos.

Tones are 8-bit RGB; a panchromatic image uses their Rec. 601 luma, so a
pan and an RGB scene of the same seed have the same brightness structure.
The ranges keep both road polarities honest: light roads (gravel ≈ 190 DN,
concrete ≈ 210) are brighter than any field (≤ 165 DN), dark asphalt
(≈ 60 DN) darker than any field (≥ 88 DN) — except where the scene makes a
stretch faint on purpose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from delineate.core.synth.noise import rng

__all__ = ["COLOURS", "RenderStyle", "colour", "make_style"]

_LUMA = np.array([0.299, 0.587, 0.114])

#: Chroma kept from the named tones (aerial imagery is muted).
_SATURATION = 0.78

#: Named RGB tones.
COLOURS: dict[str, tuple[float, float, float]] = {
    "crop": (86.0, 118.0, 56.0),
    "ripe": (158.0, 146.0, 94.0),
    "soil": (128.0, 106.0, 82.0),
    "stubble": (150.0, 138.0, 106.0),
    "meadow": (100.0, 124.0, 72.0),
    "plain": (124.0, 128.0, 112.0),
    "forest": (44.0, 66.0, 40.0),
    "crown": (54.0, 78.0, 44.0),
    "water": (42.0, 56.0, 60.0),
    "water_deep": (30.0, 42.0, 52.0),
    "bank": (62.0, 80.0, 50.0),
    "asphalt": (62.0, 62.0, 66.0),
    "asphalt_centre": (52.0, 52.0, 56.0),
    "gravel": (198.0, 190.0, 170.0),
    "gravel_centre": (212.0, 204.0, 184.0),
    "concrete": (208.0, 206.0, 200.0),
    "concrete_centre": (220.0, 218.0, 212.0),
    "shoulder_dark": (138.0, 132.0, 116.0),
    "shoulder_light": (112.0, 120.0, 88.0),
    "deck": (176.0, 174.0, 168.0),
    "roof_light": (200.0, 196.0, 190.0),
    "roof_dark": (64.0, 62.0, 66.0),
    "roof_red": (160.0, 74.0, 58.0),
    "roof_grey": (118.0, 118.0, 124.0),
    "lot_asphalt": (74.0, 74.0, 78.0),
    "lot_concrete": (192.0, 190.0, 184.0),
    "marking": (225.0, 225.0, 220.0),
}


def colour(name: str, channels: int) -> np.ndarray:
    """A named tone as ``(channels,)`` float32: RGB, or its luma for one channel.

    Parameters
    ----------
    name : str
        A key of :data:`COLOURS`.
    channels : {1, 3}

    Returns
    -------
    (channels,) ndarray of float32
    """
    rgb = np.asarray(COLOURS[name], dtype=np.float64)
    luma = float(rgb @ _LUMA)
    if channels == 1:
        return np.array([luma], dtype=np.float32)
    return (luma + _SATURATION * (rgb - luma)).astype(np.float32)


@dataclass(frozen=True)
class RenderStyle:
    """Imaging conditions of a scene.

    Attributes
    ----------
    noise_sigma : float
        Gaussian sensor noise, DN (2–5).
    blur_sigma : float
        Gaussian PSF, pixels (0.5–1).
    sun_azimuth : float
        Degrees clockwise from north.
    sun_elevation : float
        Degrees above the horizon.
    shade_strength : float
        How much the hillshade modulates the image (0..1).
    """

    noise_sigma: float
    blur_sigma: float
    sun_azimuth: float
    sun_elevation: float
    shade_strength: float

    @property
    def shadow_per_m(self) -> np.ndarray:
        """Ground offset of a shadow per metre of height, ``(east, north)``."""
        az, el = np.radians(self.sun_azimuth), np.radians(self.sun_elevation)
        return -np.array([np.sin(az), np.cos(az)]) / np.tan(el)


def make_style(kind: str, seed: int) -> RenderStyle:
    """The imaging conditions drawn for a scene.

    Parameters
    ----------
    kind : str
        Scene kind (the mountain's hillshade is strong, the others' mild).
    seed : int

    Returns
    -------
    RenderStyle
    """
    gen = rng(seed, kind, "style")
    strength = {"mountain": 0.75, "rural": 0.45, "grid": 0.2}.get(kind, 0.4)
    return RenderStyle(noise_sigma=float(gen.uniform(2.0, 5.0)),
                       blur_sigma=float(gen.uniform(0.5, 1.0)),
                       sun_azimuth=float(gen.uniform(120.0, 160.0)),
                       sun_elevation=float(gen.uniform(48.0, 60.0)),
                       shade_strength=strength)
