"""The stereo matcher's parameters, with the paper's defaults where it gives them."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Literal

from delineate.core.errors import InvalidParameterError

__all__ = ["N_MATCHES_RANGE", "StereoParams"]


@dataclass(frozen=True)
class StereoParams:
    """Every option of :func:`delineate.core.stereo.run_stereo` (pixels unless stated).

    Attributes
    ----------
    n_matches : int or "auto"
        N, the number of initial matches sought in order of increasing
        ambiguity (Appendix 3 §4.3, where "a (nominal) value of 300" is
        fixed). ``"auto"`` seeks one per candidate that passes the
        uniqueness test (§4.2), so N follows the pair's area and its
        texture, up to `auto_per_px` per pixel of the image's longer side.
    auto_per_px : float
        With ``n_matches="auto"``, N is at most this many per pixel of the
        longer side (an epipolar line's length). Each match sought costs a
        search of every matchable point of both images, the band search of
        §4.2 one epipolar band per candidate; at this cap the first costs a
        small multiple of the second, so the time grows with the area times
        the side, not with the area squared.
    s1 : int
        Half-width of the epipolar band: the band holds the ``2·s1 + 1``
        epipolar lines (or rows) around the conjugate line (§4.2 step 3, "3–5").
    s2 : int
        Radius of the neighbourhood of a match excluded from the uniqueness
        and distinctness searches (§4.2 step 3, "3–5").
    subpixel_tolerance : float
        λ of the computed thresholds: t2 = d* + λ·(median distance of the 8
        neighbours of the best match − d*), likewise t1 in the first image.
        The paper's t2 is the maximum distance over the s2-neighbourhood,
        which with sharp wavelet features passes no pixel at all; λ = 0.25 is
        "a correct match may sit a quarter pixel off the grid".
    homogeneity : float
        A pixel whose detail coefficients have an RMS below this many noise σ
        is homogeneous and never matched (§4.2 step 1).
    lattice_spacing : int
        Spacing of the 3 × 3 lattice of 7-vectors that forms a descriptor.
    support_gamma : float
        Colour scale (grey levels) of the adaptive support weights; 0 turns them off.
    candidate_step : int
        Candidates (and the points of the global searches) lie on a lattice
        of this step; 1 uses every pixel (about 9× slower, and no more accurate).
    border : int
        Pixels this close to the image edge are not matched (§4.1 step 5).
    min_separation : int
        An accepted match suppresses candidates within this Chebyshev distance.
    semantic : bool
        Compute the scene sketch and drop matches in sky and water (§4.4);
        the paper skips it for scenes that are not natural outdoor scenes.
    overlay_model : str, optional
        A classifier written by ``delineate stereo train-overlay``; default
        the built-in model.
    fundamental_method : {"lmeds", "ransac"}
        Robust estimator of F when none is given (§4.5).
    epipolar_tolerance : float
        Largest distance of a point to its epipolar line: RANSAC's
        threshold, and the test against a given F.
    occlusion_threshold : float
        The occlusion-boundary filter rejects a match when the paper's
        statistic 16·Σ(p_ij − 1/16)² exceeds this at 50 % ones, i.e. when
        Pearson's χ² over the 16 sub-blocks exceeds ``threshold × 128``
        (0.15 → 19.2, 15 degrees of freedom) (§4.6).
    occlusion_floor : float
        Grey levels below which a (gradient-normalised) difference never
        counts as a one, so that a block that matches everywhere passes.
    occlusion_gradient : float
        Differences are divided by ``1 + |∇I| / occlusion_gradient`` before
        thresholding, so that a correct match on an edge is not rejected for
        the edge's own sampling differences.
    mahalanobis_alpha : float
        Chi-square tail cut of the Mahalanobis filter: pairs whose squared
        distance exceeds the χ²₇ quantile 1 − α are dropped (§4.7, "2 %").
    consensus : bool
        Keep only matches that the dense model confirms (within
        ``consensus_tolerance``) away from its depth discontinuities and
        occlusions (``consensus_radius``): an independent opinion.
    consensus_radius, consensus_tolerance : int, float
        See `consensus`.
    census_radius : int
        Half-size of the census window of the dense costs.
    ad_weight, ad_truncation : float
        Weight of the colour absolute-difference term added to the census
        cost (0: census only), and its truncation in grey levels.
    sgm_p1, sgm_p2 : float
        Semi-global smoothness penalties (disparity steps of 1 px and more)
        in units of the normalised census cost (0–1).
    disparity_margin : int
        Added to both ends of the disparity range seen in the matches.
    max_pixels : int
        Largest image (width × height) accepted.
    """

    n_matches: int | Literal["auto"] = "auto"
    auto_per_px: float = 14.0
    s1: int = 3
    s2: int = 3
    subpixel_tolerance: float = 0.25
    homogeneity: float = 3.0
    lattice_spacing: int = 4
    support_gamma: float = 12.0
    candidate_step: int = 3
    border: int = 8
    min_separation: int = 2
    semantic: bool = True
    overlay_model: str | None = None
    fundamental_method: Literal["lmeds", "ransac"] = "lmeds"
    epipolar_tolerance: float = 1.0
    occlusion_threshold: float = 0.15
    occlusion_floor: float = 8.0
    occlusion_gradient: float = 8.0
    mahalanobis_alpha: float = 0.02
    consensus: bool = True
    consensus_radius: int = 4
    consensus_tolerance: float = 1.0
    census_radius: int = 3
    ad_weight: float = 1.0
    ad_truncation: float = 20.0
    sgm_p1: float = 0.15
    sgm_p2: float = 1.0
    disparity_margin: int = 4
    max_pixels: int = 4_000_000

    def __post_init__(self) -> None:
        _check_ints(self)
        _check_range("auto_per_px", self.auto_per_px, 0.1, 1000.0)
        _check_range("subpixel_tolerance", self.subpixel_tolerance, 0.0, 1.0)
        _check_range("homogeneity", self.homogeneity, 0.0, 100.0)
        _check_range("support_gamma", self.support_gamma, 0.0, 1000.0)
        _check_range("epipolar_tolerance", self.epipolar_tolerance, 0.05, 20.0)
        _check_range("occlusion_threshold", self.occlusion_threshold, 0.0, 15.0)
        _check_range("occlusion_floor", self.occlusion_floor, 0.0, 255.0)
        _check_range("occlusion_gradient", self.occlusion_gradient, 0.1, 1000.0)
        _check_range("consensus_tolerance", self.consensus_tolerance, 0.1, 50.0)
        _check_range("ad_weight", self.ad_weight, 0.0, 10.0)
        _check_range("ad_truncation", self.ad_truncation, 1.0, 255.0)
        _check_range("sgm_p1", self.sgm_p1, 0.0, 10.0)
        _check_range("sgm_p2", self.sgm_p2, 0.0, 10.0)
        if not 0.0 < self.mahalanobis_alpha < 1.0:
            raise InvalidParameterError(f"mahalanobis_alpha must be in (0, 1), got {self.mahalanobis_alpha}")
        if self.sgm_p2 < self.sgm_p1:
            raise InvalidParameterError(f"sgm_p2 ({self.sgm_p2}) must be at least sgm_p1 ({self.sgm_p1})")
        if self.fundamental_method not in ("lmeds", "ransac"):
            raise InvalidParameterError(
                f"fundamental_method must be lmeds or ransac, got {self.fundamental_method!r}")
        if self.border < self.lattice_spacing + 4:
            raise InvalidParameterError(
                f"border ({self.border}) must be at least lattice_spacing + 4 ({self.lattice_spacing + 4})")

    @property
    def chi2_occlusion(self) -> float:
        """The occlusion filter's bound on Pearson's χ² (15 degrees of freedom)."""
        return self.occlusion_threshold * 128.0


#: Integer fields and their inclusive bounds.
_INT_BOUNDS = {
    "s1": (0, 50), "s2": (1, 50), "lattice_spacing": (1, 16),
    "candidate_step": (1, 8), "border": (4, 200), "min_separation": (0, 50),
    "consensus_radius": (0, 50), "census_radius": (1, 3), "disparity_margin": (0, 256),
    "max_pixels": (64, 100_000_000),
}


#: Bounds of a fixed N (``n_matches``).
N_MATCHES_RANGE = (1, 100_000)


def _check_ints(p: StereoParams) -> None:
    n = p.n_matches
    lo, hi = N_MATCHES_RANGE
    if n != "auto" and (isinstance(n, bool) or not isinstance(n, int) or not lo <= n <= hi):
        raise InvalidParameterError(f"n_matches must be \"auto\" or an integer in [{lo}, {hi}], got {n!r}")
    for f in fields(p):
        if f.name not in _INT_BOUNDS:
            continue
        value = getattr(p, f.name)
        lo, hi = _INT_BOUNDS[f.name]
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            raise InvalidParameterError(f"{f.name} must be an integer in [{lo}, {hi}], got {value!r}")
    for name in ("semantic", "consensus"):
        if not isinstance(getattr(p, name), bool):
            raise InvalidParameterError(f"{name} must be True or False, got {getattr(p, name)!r}")


def _check_range(name: str, value: float, lo: float, hi: float) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not lo <= value <= hi:
        raise InvalidParameterError(f"{name} must be a number in [{lo:g}, {hi:g}], got {value!r}")
