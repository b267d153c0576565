"""The linker's bounds: :class:`LinkerParams` and one small group per rule it applies.

Pixels are those of the LD grid; a bound ending in ``_m`` is in metres and is
turned into pixels with :attr:`LinkerParams.resolution_m`. Sections cited are
those of the SRI report, Appendix 2 (the semantic network linker). A rule
marked *ours* is not in the report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from delineate.core.errors import InvalidParameterError

__all__ = [
    "BridgeParams", "ContinuationParams", "DuplicateParams", "EvidenceParams", "FocusedParams",
    "HairpinParams", "HookParams", "JunctionFitParams", "LinkerParams", "ParallelMergeParams",
    "PruningParams", "TailTrimParams", "TangentParams", "TouchParams", "VertexParams", "ZipParams",
]


@dataclass(frozen=True)
class VertexParams:
    """How seg ends that meet are gathered into one vertex (Appendix 2 §3, criterion 1).

    Attributes
    ----------
    diameter_px : float
        Largest vertex diameter, pixels (the report's intersection tolerance,
        5 px or 25 m). Clusters that would be wider are split (complete linkage).
    min_seg_px : float
        A seg shorter than this (pixels) never has both its ends in one vertex.
    """

    diameter_px: float = 5.0
    min_seg_px: float = 5.0

    def __post_init__(self) -> None:
        if self.diameter_px <= 0:
            raise InvalidParameterError(f"vertices.diameter_px must be > 0, got {self.diameter_px}")


@dataclass(frozen=True)
class TouchParams:
    """The touch search: an end near another seg's interior joins it, no test (Appendix 2 §3.1).

    Attributes
    ----------
    distance_m : float
        An end this close (metres) to another seg touches it (the report: 5–10 m).
    """

    distance_m: float = 8.0


@dataclass(frozen=True)
class ContinuationParams:
    """The area search for another seg's end, and what good continuation is (Appendix 2 §3, §3.1).

    Attributes
    ----------
    search_px : float
        Radius of the area search, pixels (the report's 10–30 px is a diameter).
        Dead ends are also extended along rejected segs within this radius.
    max_turn_deg : float
        Good continuation, degrees: the largest turn between an end's direction
        and the link, and between the two joined ends.
    """

    search_px: float = 10.0
    max_turn_deg: float = 35.0

    def __post_init__(self) -> None:
        if self.search_px <= 0:
            raise InvalidParameterError(f"continuation.search_px must be > 0, got {self.search_px}")


@dataclass(frozen=True)
class TangentParams:
    """The tangent search: a dead end's straight extrapolation meeting one seg is a T (Appendix 2 §3.1).

    Attributes
    ----------
    search_px : float
        Length of the straight extrapolation, pixels (the report: 100 m).
    oblique_deg, oblique_pull : float
        An arm meeting the other road at less than `oblique_deg` (degrees) has its
        junction moved this share (0–1) of the way from the tangent's hit back to the
        foot of the perpendicular from its end: the tangent of an oblique arm
        overshoots (ours).
    ambiguity : float
        The first hit is not obvious when another seg is hit within this many times
        its distance plus ``vertices.diameter_px`` (the report asks for exactly one hit).
    evidence_px, min_evidence : float
        A T longer than `evidence_px` (pixels) needs MASK along it: at least
        `min_evidence` (0–1) of its points with a MASK point within 1 px; 0 turns
        this off (ours: the report asks no evidence of a T).
    graze_px, graze_run_px : float
        A tangent that runs within `graze_px` of a seg for `graze_run_px` or more
        (pixels) before its first hit makes no T: the arm runs into the road beside
        it (ours); `graze_px` 0 turns this off.
    """

    search_px: float = 35.0
    oblique_deg: float = 60.0
    oblique_pull: float = 0.6
    ambiguity: float = 1.0
    evidence_px: float = 15.0
    min_evidence: float = 0.0
    graze_px: float = 1.0
    graze_run_px: float = 4.0

    def __post_init__(self) -> None:
        if self.search_px <= 0:
            raise InvalidParameterError(f"tangent.search_px must be > 0, got {self.search_px}")
        if not 0 <= self.oblique_deg <= 90 or not 0 <= self.oblique_pull <= 1:
            raise InvalidParameterError(
                f"need tangent.oblique_deg in [0, 90] and tangent.oblique_pull in [0, 1], got "
                f"{self.oblique_deg}, {self.oblique_pull}")
        if not self.ambiguity >= 0:
            raise InvalidParameterError(f"tangent.ambiguity must be >= 0, got {self.ambiguity}")
        if not (self.evidence_px >= 0 and 0 <= self.min_evidence <= 1):
            raise InvalidParameterError(
                f"need tangent.evidence_px >= 0 and tangent.min_evidence in [0, 1], got "
                f"{self.evidence_px}, {self.min_evidence}")


@dataclass(frozen=True)
class FocusedParams:
    """The focused search of the augmented linker along a dead end's tangent (Appendix 2 §3.1).

    Attributes
    ----------
    search_px, halfwidth_px : float
        Length and half-width of the search strip, pixels (the report: 30–60 px long).
    corridor_px : float
        The MASK path confirming a link may stray this far (pixels) from the straight
        line between the two ends (ours: a path that wanders farther follows another line).
    straight_wiggle_deg : float
        A confirming path that winds more than this (degrees per 100 m, see
        :func:`~delineate.core.roads.linker.wiggle_deg`) zigzags over clutter: the link is
        then the straight line between the two ends (ours).
    """

    search_px: float = 45.0
    halfwidth_px: float = 3.0
    corridor_px: float = 8.0
    straight_wiggle_deg: float = 45.0

    def __post_init__(self) -> None:
        if self.search_px <= 0:
            raise InvalidParameterError(f"focused.search_px must be > 0, got {self.search_px}")
        if not self.straight_wiggle_deg >= 0:
            raise InvalidParameterError(
                f"focused.straight_wiggle_deg must be >= 0, got {self.straight_wiggle_deg}")


@dataclass(frozen=True)
class BridgeParams:
    """The bridge search: a long gap between two dead ends that continue each other (ours).

    The report links such ends without evidence (Appendix 2 §2, step 3); the
    bridge is a smooth curve, and runs only with ``evidence.free``.

    Attributes
    ----------
    search_m : float
        Longest gap closed, metres; 0 turns the search off.
    max_turn_deg : float
        Largest turn of each end towards the other, degrees.
    min_radius_m : float
        Tightest radius of the curve joining the two ends, metres.
    max_width_ratio : float
        Largest ratio of the two roads' widths (as the filter measured them).
    """

    search_m: float = 400.0
    max_turn_deg: float = 20.0
    min_radius_m: float = 200.0
    max_width_ratio: float = 1.5

    def __post_init__(self) -> None:
        if self.search_m < 0 or self.min_radius_m < 0 or self.max_width_ratio < 1:
            raise InvalidParameterError("need bridge.search_m >= 0, bridge.min_radius_m >= 0 and "
                                        "bridge.max_width_ratio >= 1")


@dataclass(frozen=True)
class EvidenceParams:
    """What MASK evidence a link needs (Appendix 2 §3, criterion 2; §2, step 3).

    Attributes
    ----------
    density : float
        A MASK path is acceptably dense when this share (0–1] of it lies within 1 px
        of MASK points.
    free : bool
        Allow links without MASK evidence between two dead ends that continue each
        other well (off at the conservative operating point).
    """

    density: float = 0.6
    free: bool = True

    def __post_init__(self) -> None:
        if not 0 < self.density <= 1:
            raise InvalidParameterError(f"evidence.density must be in (0, 1], got {self.density}")


@dataclass(frozen=True)
class PruningParams:
    """What the network rules delete: short spurs and isolated pieces (Appendix 2 §2, step 3; §6).

    Attributes
    ----------
    min_spur_m : float
        Dead-end edges shorter than this (metres) are not roads (§6: a spur of 300 m or more is).
    min_component_m : float
        Connected pieces with less road than this (metres) that do not reach the image
        border are not roads (§6: a completely isolated road-like object is not a road).
    border_px : float
        Ends this close to the image border (pixels) continue outside it.
    strong_spur_m, strong_component_m : float
        A spur, or an isolated piece, with at least this much (metres) of *strong*
        road-segs is kept (ours: a driveway seen in part, a road cut off by canopy);
        ``inf`` keeps the report's rules strict.
    strong_max_wiggle_deg : float
        A spur strong only in part counts its strong segs' length when it winds no
        more than this (degrees per 100 m): a driveway bends smoothly, a field edge zigzags.
    strong_tail_m, strong_tail_seg_m : float
        A spur of strong segs only, at least `strong_tail_m` long and part of a strong
        seg at least `strong_tail_seg_m` long (metres), is kept: a long road fading
        beyond its last junction; ``inf`` turns this off.
    """

    min_spur_m: float = 300.0
    min_component_m: float = 300.0
    border_px: float = 12.0
    strong_spur_m: float = 60.0
    strong_component_m: float = 120.0
    strong_max_wiggle_deg: float = 90.0
    strong_tail_m: float = 32.0
    strong_tail_seg_m: float = 400.0


@dataclass(frozen=True)
class DuplicateParams:
    """A seg running beside a stronger one is that road seen twice, and is not linked (ours).

    See :func:`~delineate.core.roads.linker.parallel_duplicates`.

    Attributes
    ----------
    within_m : float
        Farthest distance from the stronger seg, metres (nearer than 1 px is the same
        line); 0 turns the rule off.
    cover : float
        Least share (0–1] of the weaker seg's length that must run so, parallel.
    one_sided_m : float
        `within_m` for a seg the filter found not clearly two-sided (a forest edge or
        field boundary lies farther out than a verge).
    """

    within_m: float = 14.0
    cover: float = 0.6
    one_sided_m: float = 20.0

    def __post_init__(self) -> None:
        if self.within_m < 0 or not 0 < self.cover <= 1:
            raise InvalidParameterError(f"need duplicates.within_m >= 0 and duplicates.cover in (0, 1], "
                                        f"got {self.within_m}, {self.cover}")


@dataclass(frozen=True)
class ParallelMergeParams:
    """Two edges between the same two vertices close together are one road traced twice (ours).

    See :func:`~delineate.core.roads.network.merge_parallel_edges`; applied before pruning.

    Attributes
    ----------
    within_px : float
        Largest Hausdorff distance between the two edges, pixels; 0 turns it off.
    """

    within_px: float = 1.5

    def __post_init__(self) -> None:
        if not 0 <= self.within_px < math.inf:
            raise InvalidParameterError(
                f"parallel_merge.within_px must be >= 0 and finite, got {self.within_px}")


@dataclass(frozen=True)
class JunctionFitParams:
    """Each junction moves to where straight lines fitted to its arms meet (ours).

    See :func:`~delineate.core.roads.network.refine_junctions`. In pixels: what
    displaces a vertex is a matter of the detector's scale.

    Attributes
    ----------
    near_px, far_px : float
        The arms are fitted between these arc lengths from the junction (pixels),
        which moves by at most `near_px`; `far_px` 0 turns it off.
    """

    near_px: float = 3.0
    far_px: float = 10.0

    def __post_init__(self) -> None:
        if self.far_px != 0 and not 0 < self.near_px < self.far_px < math.inf:
            raise InvalidParameterError(
                "need 0 < junction_fit.near_px < junction_fit.far_px (finite), or junction_fit.far_px 0 "
                f"(off); got {self.near_px}, {self.far_px}")


@dataclass(frozen=True)
class JunctionMergeParams:
    """Two junctions joined by a short edge are one crossing (ours).

    See :func:`~delineate.core.roads.network.merge_close_junctions`: the centre
    lines of a crossing wider than a pixel or two split it into two three-way
    vertices a road's width apart.

    Attributes
    ----------
    within_m : float
        Longest edge between two junctions (vertices of three or more arms)
        that is merged away, metres; 0 turns it off.
    """

    within_m: float = 0.0

    def __post_init__(self) -> None:
        if not 0 <= self.within_m < math.inf:
            raise InvalidParameterError(f"junction_merge.within_m must be >= 0 (finite), got {self.within_m}")


@dataclass(frozen=True)
class TailTrimParams:
    """A seg's end that runs on beside another seg is cut back to where it departs (ours).

    A side road's trace that turns at the junction and runs on along the main
    road; see :func:`~delineate.core.roads.linker.trim_parallel_tails`.

    Attributes
    ----------
    within_px : float
        Farthest distance from the other seg, pixels; 0 turns it off.
    min_px : float
        Least length of the tail, pixels.
    margin_px : float
        The other seg must run on this far past the departure point, pixels.
    """

    within_px: float = 3.0
    min_px: float = 6.0
    margin_px: float = 3.0


@dataclass(frozen=True)
class ZipParams:
    """Two arms of a junction that leave it along one line: the junction moves to where they part (ours).

    See :func:`~delineate.core.roads.network.zip_shared_arms`; applied before the junction fit.

    Attributes
    ----------
    within_px : float
        The arms stay within this of each other, pixels; 0 turns it off.
    min_run_px, max_run_px : float
        ... for this much arc from the junction, pixels (a longer run is a road
        beside the other, left to the pruning and duplicate rules).
    """

    within_px: float = 1.0
    min_run_px: float = 4.0
    max_run_px: float = 10.0

    def __post_init__(self) -> None:
        if not (0 <= self.within_px < math.inf and 0 <= self.min_run_px <= self.max_run_px):
            raise InvalidParameterError(
                f"need zip.within_px >= 0 (finite) and 0 <= zip.min_run_px <= zip.max_run_px, got "
                f"{self.within_px}, {self.min_run_px}, {self.max_run_px}")


@dataclass(frozen=True)
class HairpinParams:
    """Two seg ends side by side pointing alike make no vertex (ours).

    A road does not turn back on itself in a vertex: what meets so is a road's
    end and a trace along a boundary beside it. The stronger seg's end is then
    searched from; the weaker one joins nothing. See
    :func:`~delineate.core.roads.network.hairpin_pairs`.

    Attributes
    ----------
    max_angle_deg : float
        Ends within ``vertices.diameter_px`` pointing the same way to within this
        (degrees); 0 turns it off.
    """

    max_angle_deg: float = 45.0


@dataclass(frozen=True)
class HookParams:
    """A seg's free end that turns off the road is cut back (ours).

    A trace ending where the road fades turns onto the boundary there. See
    :func:`~delineate.core.roads.linker.trim_hooked_ends`.

    Attributes
    ----------
    length_px : float
        Length of the hook cut, pixels; 0 turns it off.
    base_px : float
        Length of the stretch before the hook its turn is measured from, pixels.
    min_turn_deg : float
        Least turn of the hook from its base, degrees (at most 120°).
    free_px : float
        Only an end with no other seg within this (pixels) is looked at.
    depart_px : float
        A hook turning at most 45° off a straight road is cut back to where it leaves
        the road's line by more than this (pixels); 0: by `length_px` only.
    """

    length_px: float = 4.0
    base_px: float = 12.0
    min_turn_deg: float = 30.0
    free_px: float = 4.0
    depart_px: float = 0.5


@dataclass(frozen=True)
class LinkerParams:
    """Every bound of the linker, one group per rule (Appendix 2 §2–3, §3.1, §6).

    Attributes
    ----------
    resolution_m : float
        Metres per pixel of the LD grid (to turn the metric bounds into pixels).
    rounds : int
        Linker repetitions, each on the previous round's graph (the report: 2–3).
    augmented : bool
        Use the focused and bridge searches from the second round on (the augmented SNL).
    vertices, touch, continuation, tangent, focused, bridge, evidence, pruning
        The rules of the report (see each group).
    duplicates, parallel_merge, junction_merge, junction_fit, tail_trim, zip, hairpin, hook
        Our rules (see each group).
    """

    resolution_m: float = 4.0
    rounds: int = 3
    augmented: bool = True
    vertices: VertexParams = field(default_factory=VertexParams)
    touch: TouchParams = field(default_factory=TouchParams)
    continuation: ContinuationParams = field(default_factory=ContinuationParams)
    tangent: TangentParams = field(default_factory=TangentParams)
    focused: FocusedParams = field(default_factory=FocusedParams)
    bridge: BridgeParams = field(default_factory=BridgeParams)
    evidence: EvidenceParams = field(default_factory=EvidenceParams)
    pruning: PruningParams = field(default_factory=PruningParams)
    duplicates: DuplicateParams = field(default_factory=DuplicateParams)
    parallel_merge: ParallelMergeParams = field(default_factory=ParallelMergeParams)
    junction_merge: JunctionMergeParams = field(default_factory=JunctionMergeParams)
    junction_fit: JunctionFitParams = field(default_factory=JunctionFitParams)
    tail_trim: TailTrimParams = field(default_factory=TailTrimParams)
    zip: ZipParams = field(default_factory=ZipParams)
    hairpin: HairpinParams = field(default_factory=HairpinParams)
    hook: HookParams = field(default_factory=HookParams)

    def __post_init__(self) -> None:
        if self.resolution_m <= 0:
            raise InvalidParameterError(f"resolution_m must be > 0, got {self.resolution_m}")
        if self.rounds < 1:
            raise InvalidParameterError(f"rounds must be >= 1, got {self.rounds}")

    @property
    def touch_px(self) -> float:
        """``touch.distance_m`` in pixels."""
        return self.touch.distance_m / self.resolution_m
