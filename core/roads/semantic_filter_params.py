"""The bounds of the semantic filter, one frozen dataclass per rule.

:class:`SemanticFilterParams` nests a group for each test the filter applies
(:func:`delineate.core.roads.semantic_filter.semantic_filter`); an operating
point overrides them as nested tables (``[balanced.sf.roughness]``).
Lengths are in LD pixels (``_px``) or metres (``_m``); brightness is on the
0–1 stretch of the LD pipeline. SRI report, Appendix 1 §4.3 for the paper's
four attributes (length, direction, smoothness, randomness); the other
groups are ours.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from delineate.core.errors import InvalidParameterError

__all__ = [
    "ContrastParams", "CorridorParams", "EdgeParams", "LengthParams", "OneSidedParams", "PieceParams",
    "RepetitionParams", "RoughnessParams", "SemanticFilterParams", "ShapeParams", "SplitParams",
    "TextureParams", "TrackParams", "VergeParams", "WaterParams", "WidthParams",
]


def _share(name: str, value: float) -> None:
    if not 0 <= value <= 1:
        raise InvalidParameterError(f"{name} must be in [0, 1], got {value}")


@dataclass(frozen=True)
class SplitParams:
    """Where an RPATH is cut into segs: at its salient points (Appendix 1 §4.3).

    Attributes
    ----------
    turn_deg : float
        A point where the path turns more than this (degrees) is salient; the
        path is cut at the sharpest point of each run of salient points.
    window_px : float
        Arc length on each side over which the turning is measured.
    """

    turn_deg: float = 40.0
    window_px: float = 4.0


@dataclass(frozen=True)
class LengthParams:
    """The length attribute (Appendix 1 §4.3): ``short`` below ``min_px``.

    Attributes
    ----------
    min_px : float
        Shorter segs are rejected as clutter (the paper's "very short"),
        unless the image border cuts them.
    sure_px : float
        Longer segs skip the direction and smoothness tests (the paper's
        "very long segments are typically accepted") and are held to the
        ``_long`` roughness bounds; the other tests still apply.
    """

    min_px: float = 10.0
    sure_px: float = 60.0

    def __post_init__(self) -> None:
        if self.min_px <= 0 or self.sure_px < self.min_px:
            raise InvalidParameterError(
                f"length: need 0 < min_px <= sure_px, got {self.min_px}, {self.sure_px}")


@dataclass(frozen=True)
class ShapeParams:
    """Directional consistency and smoothness (Appendix 1 §4.3), for segs under ``length.sure_px``.

    Attributes
    ----------
    min_direction_consistency : float
        Least share (0–1) of the chain-code steps, by length, in the best three
        adjacent of eight direction bins (``no consistent direction`` below).
    max_arc_rms_px : float
        Largest RMS distance from the best-fitting circular arc or line
        (``not smooth`` above).
    """

    min_direction_consistency: float = 0.75
    max_arc_rms_px: float = 0.9

    def __post_init__(self) -> None:
        _share("shape.min_direction_consistency", self.min_direction_consistency)


@dataclass(frozen=True)
class WidthParams:
    """The width of a road: the full width at half contrast of the cross profile, in metres.

    Attributes
    ----------
    min_m : float
        Narrower segs are ``too narrow``.
    max_m : float
        Wider segs are ``too wide`` (a river, a field margin).
    """

    min_m: float = 2.0
    max_m: float = 18.0

    def __post_init__(self) -> None:
        if not 0 < self.min_m < self.max_m:
            raise InvalidParameterError(f"width: need 0 < min_m < max_m, got {self.min_m}, {self.max_m}")


@dataclass(frozen=True)
class EdgeParams:
    """The ``edge`` test: a line stands out from both near sides, a step edge from one.

    Attributes
    ----------
    min_sidedness : float
        Least sidedness: the contrast to the weaker near side (2.5–4 px out)
        over the mean near contrast (1 for a symmetric line, ≤ 0 for a step).
    max_asymmetry : float
        Largest |left − right far background| / |centre − background| (a loose
        guard; also bounds the profiles that count for contrast consistency).
    asymmetry_waived_sidedness : float
        A seg at least this two-sided is not held to `max_asymmetry`: a frontage
        road beside a brighter main road has that road in one far band. ``inf``
        never waives it.
    """

    min_sidedness: float = 0.5
    max_asymmetry: float = 3.0
    asymmetry_waived_sidedness: float = math.inf


@dataclass(frozen=True)
class OneSidedParams:
    """The one-sided tests: a seg that is not clearly two-sided must be smooth and, if dark, narrow.

    Attributes
    ----------
    clear_sidedness : float
        A seg with a sidedness under this is one-sided (the linker also reads it).
    max_roughness : float
        Roughness above which a one-sided seg is ``one-sided and rough`` (a tree
        row or hedge along a field boundary); ``inf`` turns it off.
    max_width_dark_m : float
        Width (metres) from which a one-sided dark seg is ``one-sided and wide``
        (the dark band along a forest edge, a shadow); ``inf`` turns it off.
    """

    clear_sidedness: float = 0.85
    max_roughness: float = math.inf
    max_width_dark_m: float = math.inf


@dataclass(frozen=True)
class ContrastParams:
    """The ``inconsistent contrast`` test.

    Attributes
    ----------
    min_consistency : float
        Least share (0–1) of the cross profiles where the centre stands out
        from both sides with the seg's polarity.
    """

    min_consistency: float = 0.5

    def __post_init__(self) -> None:
        _share("contrast.min_consistency", self.min_consistency)


@dataclass(frozen=True)
class RepetitionParams:
    """The ``repeated structure`` test: the paper's repeated structure (Appendix 1 §4.3) made concrete.

    Attributes
    ----------
    max : float
        Largest share (0–1) of the seg with parallel MASK lines of its polarity
        on both sides, 2–8 px away (furrows, crop rows, roof ridges).
    """

    max: float = 0.35

    def __post_init__(self) -> None:
        _share("repetition.max", self.max)


@dataclass(frozen=True)
class RoughnessParams:
    """The ``rough`` test, our measure of the paper's randomness (Appendix 1 §4.3).

    Roughness is the robust spread of the band-passed brightness along the
    seg over its contrast: a row of tree crowns is rough, a road surface is
    not. Dark lines are held stricter than light ones (rough line-like
    structures are dark; a light road carries cars and markings).

    Attributes
    ----------
    max, max_long : float
        The bound for dark segs, under and over ``length.sure_px``.
    max_light, max_light_long : float
        The same for light segs.
    band_m : (float, float)
        The band of the variation: Gaussian σ in metres, small and large.
    narrow_px : float
        A seg narrower than this (LD pixels) may be rougher, in this test and
        the one-sided one: its profile averages fewer pixels across.
    narrow_factor : float
        How much rougher such a seg may be.
    """

    max: float = 0.05
    max_long: float = 0.08
    max_light: float = 0.12
    max_light_long: float = 0.18
    band_m: tuple[float, float] = (1.0, 8.0)
    narrow_px: float = 1.75
    narrow_factor: float = 1.6


@dataclass(frozen=True)
class TrackParams:
    """When a narrow dark seg is not ``rough``: a track across a striped or patchy field.

    A 3–6 m track is one LD pixel wide, and the field's stripes crossing it
    make its contrast vary; a tree row as rough is mottled at crown scale and
    fails the texture bound. Applies only where texture is measured.

    Attributes
    ----------
    min_snr : float
        Least mean line SNR; ``inf`` turns the waiver off.
    max_roughness : float
        Most roughness the waiver forgives.
    max_width_px : float
        Only segs narrower than this (LD pixels).
    """

    min_snr: float = math.inf
    max_roughness: float = 0.35
    max_width_px: float = 2.25

    def __post_init__(self) -> None:
        if not (self.min_snr >= 0 and self.max_roughness >= 0 and self.max_width_px >= 0):
            raise InvalidParameterError("track: need min_snr, max_roughness and max_width_px >= 0")


@dataclass(frozen=True)
class WaterParams:
    """The ``water`` test: open water is the darkest thing in a scene (the SNL section expects a river).

    Attributes
    ----------
    max_level : float
        Brightness (0–1 stretch) under which a side band, or a dark seg's
        centre, is water; 0 turns the test off.
    side_ratio : float
        A light seg with water on one side is a bank only when its other side
        is at least this many times brighter (water on both sides: a bridge).
    band_m : (float, float)
        The side bands, in metres from the centre line (at least 2 px out and
        2 px wide).
    """

    max_level: float = 0.06
    side_ratio: float = 2.2
    band_m: tuple[float, float] = (6.0, 24.0)

    def __post_init__(self) -> None:
        if not 0 <= self.band_m[0] < self.band_m[1]:
            raise InvalidParameterError(f"water: need 0 <= band_m[0] < band_m[1], got {self.band_m}")
        if self.max_level < 0 or self.side_ratio < 1:
            raise InvalidParameterError("water: need max_level >= 0 and side_ratio >= 1")


@dataclass(frozen=True)
class TextureParams:
    """The ``textured`` test, on the image at twice the LD resolution (where there is one).

    Texture is the robust spread of the brightness along the centre line,
    band-passed at crown scale, in the LD stretch. A dark seg at least
    `min_length_m` long above both bounds is a row of trees.

    Attributes
    ----------
    max : float
        Texture bound (0–1 stretch); ``inf`` turns the test off (and the
        track waiver and the verge shift with it).
    noise_ratio : float
        A seg is textured only above this many times the texture the fine
        image's own pixel noise gives.
    band_m : (float, float)
        The band: Gaussian σ in metres, small and large.
    min_length_m : float
        Shorter segs (a canopy patch over a road) are not judged.
    """

    max: float = math.inf
    noise_ratio: float = 2.0
    band_m: tuple[float, float] = (1.5, 6.0)
    min_length_m: float = 100.0

    def __post_init__(self) -> None:
        if not (self.max > 0 and self.noise_ratio >= 0 and self.min_length_m >= 0
                and 0 < self.band_m[0] < self.band_m[1]):
            raise InvalidParameterError("texture: need max > 0, noise_ratio >= 0, min_length_m >= 0 and "
                                        "0 < band_m[0] < band_m[1]")


@dataclass(frozen=True)
class CorridorParams:
    """A dark road between lit verges in a forest: spared the far-background tests.

    Such a road is darker than its verges, not than the forest, so it fails
    ``too narrow``, ``edge``, ``inconsistent contrast``, ``repeated
    structure`` and the roughness tests; a dark seg that passes all three
    bounds is spared them. Needs the finer image.

    Attributes
    ----------
    min_ridges : float
        Least height of the verge ridges (1–3 px out) over the far sides
        (4–6 px out); ``inf`` turns the rule off.
    min_far_texture : float
        Least texture of both far sides at twice the resolution (a forest is
        mottled; the strip between two light roads is smooth).
    max_side : float
        The brighter side band must be darker than this (0–1 stretch).
    """

    min_ridges: float = math.inf
    min_far_texture: float = 0.025
    max_side: float = 0.35


@dataclass(frozen=True)
class VergeParams:
    """Moving a lit verge onto the dark road beside it (``SegScores.shift_px``).

    Along a road through a forest the lit grass strip between the asphalt
    and the trees is a cleaner light line than the road is a dark one. Needs
    the finer image and a finite ``texture.max``.

    Attributes
    ----------
    shift : bool
        Whether to move such segs at all.
    max_side : float
        A candidate's brighter side band is darker than this (dark surroundings).
    max_sidedness : float
        A candidate is less two-sided than this.
    dip_m : (float, float)
        How far out (metres) the road's dark centre may lie.
    smooth : float
        Texture under which the dip's side is a road surface.
    forest : float
        Texture over which the other side is a forest.
    """

    shift: bool = True
    max_side: float = 0.25
    max_sidedness: float = 0.9
    dip_m: tuple[float, float] = (4.0, 10.0)
    smooth: float = 0.02
    forest: float = 0.03

    def __post_init__(self) -> None:
        if not (0 < self.dip_m[0] < self.dip_m[1] and self.smooth >= 0 and self.forest >= 0):
            raise InvalidParameterError("verge: need 0 < dip_m[0] < dip_m[1], smooth >= 0 and forest >= 0")


@dataclass(frozen=True)
class PieceParams:
    """Judging a long seg again in pieces: one stretch along a forest can make a whole road an edge.

    A seg rejected only for ``PIECEWISE`` reasons
    (:data:`delineate.core.roads.semantic_filter.PIECEWISE`) is cut into
    equal pieces, each judged on its own.

    Attributes
    ----------
    max_px : float
        Longest piece (LD pixels); 0 turns this off.
    min_seg_px : float
        Only segs at least this long are cut.
    """

    max_px: float = 100.0
    min_seg_px: float = 120.0

    def __post_init__(self) -> None:
        if not (0 <= self.max_px < math.inf and 0 <= self.min_seg_px < math.inf):
            raise InvalidParameterError(
                f"pieces: need max_px and min_seg_px >= 0 and finite, got {self.max_px}, {self.min_seg_px}")


@dataclass(frozen=True)
class SemanticFilterParams:
    """Accept/reject bounds of the semantic filter, one group per test (Appendix 1 §4.3 and ours).

    Attributes
    ----------
    split, length, shape : SplitParams, LengthParams, ShapeParams
        Cutting RPATHS into segs; the paper's length, direction and smoothness.
    width, edge, one_sided, contrast, repetition, roughness, track
        Tests on the cross profiles and along the seg.
    water, texture, corridor, verge
        Water, and what the image at twice the LD resolution shows.
    pieces : PieceParams
        Judging long segs again in pieces.
    profile_half_px : float
        Least half-length of the cross profiles (LD pixels); they reach at
        least 3 px beyond half of ``width.max_m``.
    """

    split: SplitParams = field(default_factory=SplitParams)
    length: LengthParams = field(default_factory=LengthParams)
    shape: ShapeParams = field(default_factory=ShapeParams)
    width: WidthParams = field(default_factory=WidthParams)
    edge: EdgeParams = field(default_factory=EdgeParams)
    one_sided: OneSidedParams = field(default_factory=OneSidedParams)
    contrast: ContrastParams = field(default_factory=ContrastParams)
    repetition: RepetitionParams = field(default_factory=RepetitionParams)
    roughness: RoughnessParams = field(default_factory=RoughnessParams)
    track: TrackParams = field(default_factory=TrackParams)
    water: WaterParams = field(default_factory=WaterParams)
    texture: TextureParams = field(default_factory=TextureParams)
    corridor: CorridorParams = field(default_factory=CorridorParams)
    verge: VergeParams = field(default_factory=VergeParams)
    pieces: PieceParams = field(default_factory=PieceParams)
    profile_half_px: float = 8.0
