"""The road job: LD → SF → SNL → a RoadGraph with confidences, at an operating point.

:func:`extract_roads` is what ``delineate roads`` and the service's
``road-extraction`` process run. It chains :func:`core.roads.pipeline.
delineate_segments` (tiled, parallel) and :func:`core.roads.linker.
link_segments`, and grades every edge of the result:

* **confidence** in [0, 1] from the edge's evidence: the share of its length
  that the MASK supports, the line strength and contrast consistency of the
  road-segs it was made of, and how it was linked (a link the MASK did not
  confirm counts less);
* **dubious** with the reasons in ``flags`` where a person should look
  (weak MASK support, an unconfirmed link, a long link, a dead end shorter
  than a road spur, a width outside the usual range, low confidence).

Operating points (report Appendix 2 §5: run "at a point of the ROC curve that
produces the highest obtainable correctness", regain completeness by
integration) move the filter's and the linker's bounds together:
``conservative`` asks more evidence for everything, ``complete`` less.

Multi-resolution integration (Appendix 2 §5): with ``second_resolution_m``
the image is also delineated at a second resolution (finer, for narrow
roads; or coarser, for wide ones) at the conservative point, and the
second run's road-segs that the first did not find and that branch off its
network are added before linking — a superposition of conservative models
(see :func:`_superimpose`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import shapely
from shapely import LineString

from core import __version__
from core.errors import InvalidParameterError
from core.graph import RoadGraph
from core.raster import ground_resolution
from core.roads.linker import LinkerParams, link_segments
from core.roads.network import LinkerResult, PixelEdge
from core.roads.pipeline import (
    GAP_FILLING,
    RESCUABLE,
    LDParams,
    LDResult,
    PackedMask,
    RoadSeg,
    delineate_segments,
    fills_gaps,
)
from core.roads.ragged import Polylines
from core.roads.semantic_filter import SemanticFilterParams

__all__ = ["OPERATING_POINTS", "RoadParams", "RoadsResult", "extract_roads", "operating_point"]

OPERATING_POINTS = ("conservative", "balanced", "complete")


@dataclass(frozen=True)
class RoadParams:
    """Everything the road job needs: LD/SF, linker, and how to run.

    ``gap_filling`` names the filter's reasons of rejection that leave a seg
    fit to close a gap between two roads' segs (a subset of
    :data:`core.roads.pipeline.GAP_FILLING`; see ``fillers`` in
    :func:`core.roads.linker.link_segments`).
    """

    ld: LDParams = field(default_factory=LDParams)
    linker: LinkerParams = field(default_factory=LinkerParams)
    operating_point: str = "balanced"
    second_resolution_m: float | None = None
    gap_filling: tuple[str, ...] = tuple(sorted(GAP_FILLING))

    def __post_init__(self) -> None:
        if not set(self.gap_filling) <= GAP_FILLING:
            raise InvalidParameterError(f"gap_filling must be among {', '.join(sorted(GAP_FILLING))}, "
                                        f"got {', '.join(self.gap_filling)}")


def operating_point(name: str = "balanced", *, resolution_m: float = 4.0, augmented: bool = True,
                    second_resolution_m: float | None = None) -> RoadParams:
    """The parameters of an operating point.

    Parameters
    ----------
    name : {"conservative", "balanced", "complete"}
    resolution_m : float
        LD resolution (2–8 m).
    augmented : bool
        The augmented linker (focused search along dead ends).
    second_resolution_m : float, optional
        Also run LD at this resolution (finer, for narrow roads, or coarser,
        for wide ones) at the conservative point and superimpose what joins
        the network (Appendix 2 §5, :func:`_superimpose`). A second run at
        2 m under a 4 m one made the whole job take four times as long on a
        1024² scene at 2 m (0.31 → 1.26 s, medians of three runs).

    Notes
    -----
    The one-sided-and-rough test of the semantic filter (tree rows along field
    boundaries) bounds roughness at 0.05 (``conservative``), 0.08
    (``balanced``) and 0.14 (``complete``). Measured over ten rural scenes at
    4 m (graph, 8 m tolerance; completeness/correctness), balanced went
    0.815/0.831 → 0.814/0.901 and complete 0.874/0.601 → 0.871/0.727; on the
    Massachusetts tiles at 4 m balanced, where suburban roads with cars and
    trees are rough, quality went 0.13/0.23/0.20 → 0.09/0.20/0.12, while at
    2 m complete (the setting for such imagery) it held (0.16/0.39/0.13 →
    0.16/0.41/0.15) and APLS rose on all three tiles.

    ``balanced`` takes the conservative point's smoothness bound (arc RMS
    1.2 px, not 0.9): of the segs that only that test rejected, 0.60 km lay on
    road the graph missed and 0.04 km away from any road (ten rural scenes,
    4 m). Graph 0.860/0.931 → 0.864/0.930 there, 0.850/0.915 → 0.853/0.914 on
    the held-out seeds (APLS 0.505 → 0.516); the Massachusetts tiles at 4 m
    were unchanged. ``complete`` keeps 0.9: at 2 m on Massachusetts APLS went
    0.029/0.063/0.037 → 0.026/0.065/0.037 with 1.2.

    ``conservative`` keeps the paper's deletion rules nearly strict: MASK
    evidence of 0.7, no links without evidence, isolated pieces under 800 m
    deleted, and only spurs of strong segs from 120 m spared (it spared
    none). Ten rural scenes at 4 m: 0.763/0.964 → 0.815/0.959 (quality
    0.748 → 0.793, junction recall 0.549 → 0.670); held-out seeds
    0.734/0.949 → 0.779/0.944; grid 0.963 → 0.982 and mountain 0.260 →
    0.281 completeness at the same correctness; Massachusetts unchanged.
    With ``balanced``'s linker it reached 0.861/0.958 (held-out
    0.826/0.942), but then it was more complete than ``complete`` on rural
    seed 1 (0.914 against 0.892), and the points must stay in order.

    ``conservative`` also narrows the width bound to 16 m (the bank and water
    lines of a 20–40 m river measure up to 18 m), applies the one-sided test
    up to a sidedness of 0.875, and is more lenient on narrow segs' roughness
    (2.2×) and on smoothness (arc RMS 1.2 px); with the filter's repetition
    bound lowered to 0.35 for every point (see below). Road-segs at 4 m,
    8 m tolerance, ten rural scenes: 0.801/0.939 → 0.816/0.958; ten held-out
    scenes (seeds 11–20): 0.777/0.949 → 0.792/0.960.

    The linker's defaults extrapolate 35 px for a T-junction (was 25) and
    spare strong spurs from 60 m (was 100 m); with a repetition bound of 0.35
    in the filter, the rural 4 m graph at ``balanced`` went 0.854/0.893 →
    0.863/0.900 (quality 0.782 → 0.795, APLS 0.459 → 0.483, junction recall
    0.621 → 0.651, and 0.696 with the linker's oblique-T rule; held-out seeds
    0.843/0.898 → 0.851/0.900, junction recall 0.596 → 0.662). A 14 px end
    search gained another 0.01 of completeness there but bridged erased
    pieces of the erased grid with links the MASK barely supports, so only
    ``complete`` uses it. ``complete`` keeps the 25 px extrapolation: in
    suburban clutter (the imagery it is for) the longer one hits clutter
    first, and Massachusetts APLS at 2 m fell from 0.027/0.063/0.037 to
    0.019/0.025/0.036 with it. For the same reason ``complete`` places a
    T-junction at the tangent's hit (no oblique pull): with the pull, APLS on
    tile 10078735 fell from 0.037 to 0.019.

    The linker's bridge search (two dead ends that continue each other across
    a faded stretch of up to 400 m, :func:`core.roads.linker._bridge_links`)
    runs at ``balanced``; rural 4 m graph 0.875/0.939 → 0.897/0.938 (quality
    0.833 → 0.851, APLS 0.512 → 0.580, junction recall 0.732 → 0.749),
    held-out seeds 0.874/0.908 → 0.884/0.904 (APLS 0.526 → 0.552), mountain
    0.493/0.856 → 0.511/0.851, grid unchanged, Massachusetts at 4 m quality
    0.088/0.211/0.118 → 0.122/0.221/0.118. ``conservative`` makes no link
    without evidence, so none; ``complete`` does without it: in suburban
    clutter the dead ends that face each other are often different streets
    (Massachusetts at 2 m, tile 10228660: quality 0.174 → 0.153, APLS
    0.029 → 0.016).

    The linker leaves out segs that duplicate a stronger one 1 px–14 m beside
    it over 60 % of their length (:func:`core.roads.linker.
    parallel_duplicates`; weights: SNR × contrast consistency × length). At
    ``balanced``, rural 4 m graph 0.897/0.938 → 0.901/0.945 (quality 0.851
    → 0.860, APLS 0.580 → 0.589, junction recall 0.749 → 0.761), held-out
    seeds 0.887/0.907 → 0.885/0.916 (quality 0.820 → 0.826, APLS 0.554 →
    0.563); ``conservative`` 0.816/0.963 → 0.816/0.965 (held-out
    0.772/0.948 → 0.769/0.952); Massachusetts at 4 m unchanged (none found).
    ``complete`` keeps every seg: at 2 m on Massachusetts tile 10528795 APLS
    fell 0.062 → 0.035 (suburban streets have parallel lines that are roads).
    A seg the filter found not clearly two-sided (sidedness under
    ``clear_sidedness``) is a duplicate up to 20 m out (``duplicate_one_sided_m``):
    after the verge shift, the lines left 14–20 m beside a road were forest
    edges and field boundaries (0.32 km on ten rural scenes, all off the
    roads; none on the held-out seeds). Graph at ``balanced``: 0.909/0.958 →
    0.909/0.961 (quality 0.878 → 0.880, APLS 0.633 → 0.635); held-out seeds,
    ``conservative``, grid and mountain unchanged; Massachusetts at 4 m
    tile 10528795 0.260/0.697 → 0.251/0.732 (quality 0.221 → 0.216), the
    other tiles unchanged. 20 m for every seg cost completeness (0.9083
    against 0.9088) and 22 m took road segs: the rural scenes' parallel
    roads lie 22–36 m apart.

    Every point applies the filter's texture test (``max_texture`` 0.03,
    :class:`core.roads.semantic_filter.SemanticFilterParams`) where the image
    is at least twice as fine as the LD grid: a dark seg of 100 m or more
    whose centre line, read at twice the LD resolution, is mottled at crown
    scale is a hedgerow, not a road. On ten rural scenes at 4 m (2 m
    images), the hedgerows the filter kept were 10–14 m wide, as wide as a
    main road, and no rougher at 4 m (0.02–0.08 against 0.02–0.07), but at
    2 m their texture was 0.025–0.040 of the stretch against at most 0.026
    for dark road-segs (0.028 for a 61 m canopy patch over a road, which the
    100 m bound spares). Graph at ``balanced``: 0.901/0.945 → 0.901/0.950
    (quality 0.860 → 0.864), held-out seeds 0.886/0.916 → 0.886/0.921
    (quality 0.826 → 0.830, APLS 0.563 → 0.568); ``complete`` 0.902/0.747 →
    0.902/0.764 (held-out 0.903/0.749 → 0.903/0.762); ``conservative``,
    grid, mountain and the Massachusetts tiles (whose roads are light)
    unchanged. ``balanced`` and ``conservative`` now take 0.025: over 50
    rural scenes the dark road-segs of 100 m or more at texture 0.026–0.030
    were all off the roads (0.58 km), and 0.025 kept the mountain scenes
    as they were (0.023 lost them 0.004 of quality). At 4 m ``balanced``:
    the ten bench scenes 0.926/0.965 → 0.928/0.967 (quality 0.897 →
    0.901, APLS 0.695 → 0.703), held-out seeds 0.910/0.939 → 0.910/0.944
    (quality 0.861 → 0.866, APLS 0.657 → 0.663; junctions 86 of 108
    either way), 50 scenes 0.915/0.944 → 0.916/0.946 (quality 0.870 →
    0.872, junctions 458 either way); ``conservative`` quality 0.815 →
    0.816, APLS 0.496 → 0.513 (held-out quality 0.801 → 0.805); grid,
    the 3 m runs (2 m images are not twice as fine) and the Massachusetts
    tiles at 4 m unchanged. ``complete`` keeps 0.03: on Massachusetts at 2 m
    0.027 cost tile 10528795 quality 0.392 → 0.391. The same bound tells
    the verge shift (below) that a side is forest (``verge_forest``); most
    of the gain on the ten is the shift's: with it left at 0.03 they were
    unchanged, the held-out seeds 0.909/0.942 (85 junctions) and the 50
    0.915/0.945 (457). At 0.025 it also moved one light line 630 m from any
    road (seed 3), which is off the roads either way.

    With the same finer image the filter moves lit verges onto their roads
    (``verge_shift``, on at every point): the lines it moved on ten rural
    scenes lay 8–9 m from the road centre before and 0.3–1.6 m after
    (2.1 km; 1.0 km on the held-out seeds, none moved the wrong way). Graph
    at ``balanced``: 0.901/0.950 → 0.909/0.958 (quality 0.864 → 0.878,
    APLS 0.593 → 0.633, junction recall 0.770 → 0.790); held-out seeds
    0.886/0.921 → 0.889/0.927 (quality 0.830 → 0.837, APLS 0.572 → 0.587);
    ``conservative`` 0.820/0.965 → 0.826/0.971; ``complete`` 0.902/0.764 →
    0.908/0.775; grid and mountain unchanged; Massachusetts at 2 m
    ``complete`` quality 0.180/0.409/0.153 → 0.181/0.410/0.153, at 4 m
    unchanged. A verge is a candidate up to sidedness 0.9 (was 0.86,
    ``verge_max_sidedness``): verges of 0.86–0.87 stayed 8–9 m beside their
    dark roads, and the junctions on them just outside the 8 m tolerance
    (rural seed 34). Graph at ``balanced``, 50 rural scenes: 0.914/0.936 →
    0.915/0.939 (quality 0.862 → 0.866, APLS 0.643 → 0.652, junctions 456 →
    457); the ten: quality 0.896 → 0.896, APLS 0.690 → 0.694; held-out seeds
    0.909/0.935 → 0.910/0.936 (quality 0.857 → 0.859); ``complete``
    0.918/0.799 → 0.918/0.803; Massachusetts at 2 m ``complete`` tile
    10528795 quality 0.392 → 0.392 (correctness 0.458 → 0.459), the rest,
    grid and mountain unchanged; ``conservative`` unchanged on the ten, on
    the 50 quality 0.795 → 0.798 (APLS 0.503 → 0.509, junctions 388 → 387).

    Every point waives the filter's far-background asymmetry guard for segs
    at least 0.9 two-sided (``asymmetry_waived_sidedness``): frontage roads
    25 m beside a brighter main road were rejected as edges (asymmetry 5–6,
    sidedness 0.96–0.97). Graph at ``balanced``: 0.912/0.962 → 0.914/0.962
    (quality 0.884 → 0.886, rural seed 10 completeness 0.855 → 0.876);
    held-out seeds 0.889/0.929 → 0.895/0.928 (quality 0.839 → 0.844);
    ``complete`` 0.910/0.787 → 0.914/0.788 (junction recall 0.742 →
    0.754; held-out unchanged); ``conservative`` unchanged on the ten
    scenes, held-out 0.779/0.955 → 0.783/0.955; mountain 0.512/0.854 →
    0.522/0.863 (APLS 0.171 → 0.184); grid and the Massachusetts tiles
    unchanged.

    Every point accepts forest roads between lit verges as corridors
    (``corridor_min_ridges`` 0.1, see
    :class:`core.roads.semantic_filter.SemanticFilterParams`): a main road
    through a forest is as dark as the forest, with a lit verge on each
    side, so its centre failed the far-background tests and its verges the
    edge test, and it was lost whole. Graph at ``balanced``: 0.9144/0.9618 →
    0.9139/0.9627 on the ten rural scenes (junction recall 0.806 → 0.798:
    an arm meeting a newly found road obliquely made a Y 50 m off);
    held-out seeds 0.896/0.929 → 0.904/0.931 (quality 0.844 → 0.853, APLS
    0.603 → 0.613, junction recall 0.738 → 0.759); ``conservative``
    0.827/0.971 → 0.828/0.972, held-out 0.783/0.956 → 0.805/0.957
    (junction recall 0.625 → 0.652); ``complete`` 0.914/0.788 →
    0.913/0.790, held-out 0.909/0.768 → 0.915/0.769; grid, mountain and
    the Massachusetts tiles at 4 m unchanged, at 2 m ``complete`` quality
    0.181/0.410/0.153 → 0.180/0.412/0.153. Without the bound on the far
    sides' brightness, suburban strips between lit roofs and lawns came in
    (Massachusetts at 4 m, tile 10078735: correctness 0.775 → 0.614).

    ``balanced`` and ``conservative`` spare narrow dark tracks that are
    rough only in contrast (``narrow_dark_min_snr`` 3.0, the SNR of a strong
    seg; :class:`core.roads.semantic_filter.SemanticFilterParams`): of the
    missing arms at junctions on 50 rural scenes, most were 3–6 m tracks
    rejected as rough where field stripes crossed them. Graph at 4 m
    ``balanced``, for tracks narrower than ``narrow_px`` (under 7 m): the
    ten bench scenes 0.928/0.967 → 0.935/0.964 (quality 0.901 → 0.904,
    APLS 0.703 → 0.708, junctions 104 → 105 of 121), held-out seeds
    0.910/0.944 → 0.923/0.945 (quality 0.866 → 0.878, APLS 0.663 → 0.673,
    junctions 86 → 88 of 108), 50 scenes 0.916/0.946 → 0.925/0.945
    (quality 0.872 → 0.880, APLS 0.659 → 0.668, junctions 458 → 467 of
    589); ``conservative`` on the 50 0.822/0.967 → 0.826/0.967 (junctions
    388 → 394); mountain quality 0.485 → 0.486; grid, the 3 m runs and the
    Massachusetts tiles and Vegas chip unchanged. Up to 8 m wide
    (``narrow_dark_px`` 2.25), after the strong-spur change below: the ten
    unchanged, held-out 0.923/0.945 → 0.927/0.944 (quality 0.878 → 0.881,
    APLS 0.673 → 0.676), 50 scenes 0.926/0.945 → 0.932/0.945 (quality
    0.881 → 0.886, APLS 0.668 → 0.673, junctions 470 → 473);
    ``conservative`` on the 50 0.827/0.968 → 0.834/0.968 (quality 0.807 →
    0.813, junctions 396 → 403); mountain 0.529/0.855 → 0.546/0.857
    (quality 0.486 → 0.502); grid and the real tiles unchanged. ``complete``
    leaves it off: its roughness bounds already take in most of these, and
    at SNR 5 the 50 scenes lost a junction and 0.001 of APLS, at SNR 3 the
    Massachusetts tile 10528795 at 2 m 0.392 → 0.389 of quality.

    ``balanced`` and ``conservative`` ask a T link longer than 15 px to run
    over MASK (``tangent_min_evidence`` 0.5; see
    :func:`core.roads.linker._tangent_links`). At 4 m ``balanced``: the
    ten bench scenes 0.936/0.964 → 0.937/0.965 (quality 0.906 → 0.907,
    APLS 0.708 → 0.716, junctions 105 either way), held-out seeds
    0.927/0.944 → 0.927/0.948 (quality 0.881 → 0.884, APLS 0.676 → 0.688,
    junctions 88 either way), 50 scenes 0.932/0.945 → 0.932/0.949
    (quality 0.886 → 0.889, APLS 0.673 → 0.679, junctions 473 → 472);
    ``conservative`` on the 50 0.834/0.968 → 0.830/0.972 (quality 0.813
    → 0.812, APLS 0.527 → 0.520, junctions 403 → 402); the 3 m runs
    0.901/0.873 → 0.900/0.880 (quality 0.799 → 0.804); grid quality 0.9942
    → 0.9941, mountain 0.5022 → 0.5016; Massachusetts at 4 m tile
    10528795 0.253 → 0.250 (APLS 0.0705 → 0.0702), the other tiles and
    the Vegas chip unchanged. ``complete`` leaves it off: there it gained
    the 50 scenes 0.747 → 0.750 of quality but cost Massachusetts tile
    10228660 at 2 m 0.180 → 0.174.

    Segs the filter rejected as too wide or as one-sided (rough or wide) may
    close a gap between two roads' segs (``RoadParams.gap_filling``; the
    linker's ``fillers``): a side road beside a field as bright as itself
    measures 19–30 m wide, and near a junction its profile takes in the road
    it meets (rural seed 4: two junctions 15 and 51 m off). Graph at
    ``balanced``, ten rural scenes: 0.923/0.963 → 0.926/0.964 (quality
    0.892 → 0.896, APLS 0.688 → 0.690, junction recall 0.835 → 0.843, 102 →
    103 of 121); held-out seeds 0.904/0.935 → 0.909/0.935 (quality 0.852 →
    0.857, APLS 0.645 → 0.654, junctions 85 → 86); 50 scenes quality 0.860
    → 0.862, junctions 454 → 456 of 589; ``conservative`` on the 50 scenes
    0.817/0.962 → 0.819/0.962 (385 → 388); grid unchanged; mountain
    0.530/0.858 → 0.528/0.856. Added to the rescuable candidates instead
    (free to leave a new dead end), the too-wide segs gained the same rural
    junction but lost one on the held-out seeds and correctness 0.935 →
    0.930: a dead end extended along a tree line's edge found a road 100 m
    off by the T search. ``complete`` closes gaps with too-wide segs only: the
    one-sided ones cost Massachusetts at 2 m quality 0.180/0.392/0.154 →
    0.173/0.385/0.149 (suburban edges); rural ``complete`` 0.916/0.800 →
    0.918/0.799.

    Raises
    ------
    InvalidParameterError
        An unknown name or a second resolution not coarser than the first.
    """
    if name not in OPERATING_POINTS:
        raise InvalidParameterError(f"operating point must be one of {', '.join(OPERATING_POINTS)}, "
                                    f"got {name!r}")
    if second_resolution_m is not None and second_resolution_m == resolution_m:
        raise InvalidParameterError("the second resolution must differ from the first")
    ld = LDParams(resolution_m=resolution_m)
    sf, lk = ld.sf, LinkerParams(resolution_m=resolution_m, augmented=augmented)
    if name == "conservative":
        sf = replace(sf, min_length_px=12.0, max_roughness=0.04, max_roughness_long=0.065,
                     max_roughness_light=0.08, max_roughness_light_long=0.12,
                     min_contrast_consistency=0.6, min_sidedness=0.6, max_asymmetry=2.0,
                     max_roughness_one_sided=0.05, clear_sidedness=0.875, max_width_m=16.0,
                     max_arc_rms_px=1.2, narrow_roughness_factor=2.2, max_width_one_sided_dark_m=14.0,
                     max_texture=0.025, verge_forest=0.025, asymmetry_waived_sidedness=0.9,
                     corridor_min_ridges=0.1, narrow_dark_min_snr=3.0)
        lk = replace(lk, evidence_density=0.7, evidence_free=False, min_component_m=800.0,
                     strong_spur_m=120.0, strong_component_m=800.0, tangent_min_evidence=0.5)
    elif name == "balanced":
        sf = replace(sf, max_roughness_one_sided=0.08, max_arc_rms_px=1.2, max_width_one_sided_dark_m=14.0,
                     max_texture=0.025, verge_forest=0.025, asymmetry_waived_sidedness=0.9,
                     corridor_min_ridges=0.1, narrow_dark_min_snr=3.0)
        lk = replace(lk, tangent_min_evidence=0.5)
    elif name == "complete":
        sf = replace(sf, min_length_px=8.0, max_roughness=0.07, max_roughness_long=0.11,
                     max_roughness_light=0.18, max_roughness_light_long=0.26,
                     min_contrast_consistency=0.4, min_sidedness=0.4, max_asymmetry=4.0,
                     max_roughness_one_sided=0.14, max_width_m=20.0, max_texture=0.03, verge_forest=0.03,
                     asymmetry_waived_sidedness=0.9, corridor_min_ridges=0.1)
        lk = replace(lk, evidence_density=0.5, min_component_m=300.0, focused_search_px=60.0,
                     end_search_px=14.0, tangent_search_px=25.0, oblique_t_deg=0.0, tangent_ambiguity=3.0,
                     bridge_search_m=0.0, duplicate_m=0.0, hairpin_deg=0.0,
                     hook_px=0.0)
    return RoadParams(ld=replace(ld, sf=sf), linker=lk, operating_point=name,
                      second_resolution_m=second_resolution_m,
                      gap_filling=("too wide",) if name == "complete" else RoadParams.gap_filling)


@dataclass(frozen=True, eq=False)
class RoadsResult:
    """The road graph and what it was made from."""

    graph: RoadGraph
    ld: LDResult
    linked: LinkerResult
    timings: dict[str, float]


def _superimpose(fine: LDResult, coarse: LDResult, tol_m: float, *, min_length_m: float = 40.0,
                 min_snr: float = 7.0, join_m: float = 2.0) -> list[np.ndarray]:
    """The first run's road-segs plus what the second run adds (in the first run's pixels).

    A piece of a second-run seg lying outside `tol_m` of every first-run seg
    is added when it is at least `min_length_m` long, its seg's SNR is at
    least `min_snr`, and one of its ends lies on the edge of that cover
    (within `join_m`): an arm the first run missed, branching off its
    network. The paper superimposes the conservative models whole; on ten
    rural scenes at 4 m with a second run at 2 m that gave 0.925/0.844
    (junction recall 0.835) against 0.909/0.961 without, because the 2 m
    run's clutter came too. With these bounds: 0.914/0.962, quality 0.880 →
    0.886, APLS 0.635 → 0.644, junction recall 0.790 → 0.811; held-out seeds
    0.889/0.929 → 0.901/0.929 (quality 0.839 → 0.849, APLS 0.587 → 0.605,
    junction recall 0.720 → 0.714). With a second run at 8 m: 0.909/0.954
    whole, 0.909/0.961 with these bounds (about as without a second run).
    """
    segs = [s.rc for s in fine.segments]
    if not coarse.segments or not fine.segments:
        return segs  # with no first-run network, nothing branches off it
    network = shapely.union_all([s.geometry for s in fine.segments])
    cover = network.buffer(tol_m)
    shortest = max(min_length_m, 4 * fine.params.resolution_m)
    for s in coarse.segments:
        if s.scores.snr < min_snr:
            continue
        extra = s.geometry.difference(cover)
        for part in shapely.get_parts(extra):
            if part.geom_type != "LineString" or part.length < shortest:
                continue
            ends = shapely.points([part.coords[0], part.coords[-1]])
            if float(shapely.distance(ends, network).min()) > tol_m + join_m:
                continue  # not joined to the network: not an arm the first run missed
            xy = np.asarray(part.coords)
            r, c = fine.grid.rowcol(xy[:, 0], xy[:, 1])
            segs.append(np.column_stack([r, c]))
    return segs


def extract_roads(
    image: str | Path,
    *,
    params: RoadParams | None = None,
    assume_crs: Any = None,
    workers: int = 1,
    executor: Any = None,
    keep_debug: bool = False,
    progress: Callable[[str, int, int], None] | None = None,
) -> RoadsResult:
    """Run the road job on an orthophoto.

    Parameters
    ----------
    image : path-like
        The orthophoto.
    params : RoadParams, optional
        Default: :func:`operating_point` ``("balanced")``.
    assume_crs : CRS-like, optional
        CRS for an image that has none.
    workers, executor
        Where the LD tiles run (see :func:`core.roads.pipeline.delineate_segments`).
    keep_debug : bool
        Keep the RPATHS and rejected segs in ``result.ld``.
    progress : callable, optional
        ``progress(stage, done, total)``.

    Returns
    -------
    RoadsResult
    """
    p = params or operating_point()
    t0 = time.perf_counter()

    def tile_progress(stage: str) -> Callable[[int, int], None]:
        return lambda done, total: progress(stage, done, total) if progress else None

    # LD hands on only the gap-filling segs this linker could take
    ld_params = replace(p.ld, filler_touch_m=p.linker.touch_m, filler_end_px=p.linker.end_search_px)
    ld = delineate_segments(image, params=ld_params, assume_crs=assume_crs, workers=workers,
                            executor=executor, keep_debug=keep_debug, progress=tile_progress("LD tiles"))
    seg_rcs = [s.rc for s in ld.segments]
    if p.second_resolution_m is not None:
        coarse_params = replace(operating_point("conservative", resolution_m=p.second_resolution_m).ld,
                                tile_px=p.ld.tile_px, halo_px=p.ld.halo_px)
        coarse = delineate_segments(image, params=coarse_params, assume_crs=assume_crs, workers=workers,
                                    executor=executor, progress=tile_progress("LD tiles (coarse)"))
        seg_rcs = _superimpose(ld, coarse, 2 * max(p.second_resolution_m, p.ld.resolution_m))
    t1 = time.perf_counter()
    if progress:
        progress("linking", 0, 1)
    strong = [_is_strong(s, p.ld.sf, p.ld.resolution_m) for s in ld.segments] \
        + [False] * (len(seg_rcs) - len(ld.segments))
    rescuable = [s.rc for s in ld.rejected if set(s.reasons) <= RESCUABLE]
    fillers = [s.rc for s in ld.rejected if fills_gaps(s.reasons, set(p.gap_filling))]
    looks = [(s.scores.polarity, s.scores.width_m) for s in ld.segments]
    weights = [s.scores.snr * min(1.0, s.scores.contrast_consistency) * s.scores.length_px
               for s in ld.segments] + [0.0] * (len(seg_rcs) - len(ld.segments))
    one_sided = [s.scores.sidedness < p.ld.sf.clear_sidedness for s in ld.segments]
    linked = link_segments(seg_rcs, ld.mask, ld.grid.shape, params=p.linker, strong=strong,
                           candidates=rescuable, looks=looks, weights=weights, one_sided=one_sided,
                           fillers=fillers)
    if progress:
        progress("linking", 1, 1)
    t2 = time.perf_counter()
    graph = _to_graph(linked, ld, p, source=str(image))
    timings = {"ld_s": t1 - t0, "linking_s": t2 - t1, "graph_s": time.perf_counter() - t2,
               "total_s": time.perf_counter() - t0}
    graph.metadata["timings_s"] = {**{k: round(v, 4) for k, v in ld.timings.items()},
                                   **{k: round(v, 4) for k, v in timings.items()}}
    return RoadsResult(graph, ld, linked, timings)


# ---------------------------------------------------------------------------- grading the edges


def _is_strong(s: RoadSeg, sf: SemanticFilterParams | None = None, resolution_m: float = 4.0) -> bool:
    """A road-seg whose own evidence is strong: a clear, consistent, smooth line.

    The linker spares spurs and isolated pieces made of strong segs (see
    ``LinkerParams.strong_spur_m``). SNR 3.0 (below), contrast consistency 0.7, 15 px
    and roughness 0.10 (was 4, 0.85, 20 px and 0.07): of the spurs the
    linker deleted on ten rural scenes at 4 m, 2.68 km lay on road and
    2.31 km off it, and most of the road ones failed the old bounds narrowly
    (roughness 0.072–0.085, consistency 0.67–0.80). Graph at ``balanced``:
    0.864/0.930 → 0.872/0.928 (quality 0.817 → 0.823, junction recall
    0.696 → 0.720); held-out seeds 11–20 0.853/0.914 → 0.874/0.905 (quality
    0.798 → 0.809, junction recall 0.662 → 0.701); Massachusetts at 2 m
    complete and 4 m balanced within ±0.001 quality but tile 10528795 at
    4 m (0.170 → 0.177).

    SNR 3.0 since (was 3.5): a driveway of 104 m at SNR 3.2 lost its
    junction with the spur rule (rural seed 6), and of the spurs deleted on
    50 rural scenes none off road had an SNR in 3.0–3.5 and length enough
    to be spared. Rural bench scenes at 4 m ``balanced`` 0.915/0.962 →
    0.916/0.962, junction recall 0.820 → 0.827 (100 → 101 of 121), APLS
    0.641 → 0.642; held-out seeds 11–20 unchanged; 50 rural scenes 441 →
    443 of 589 junctions, quality 0.855, APLS 0.613 → 0.614;
    ``conservative`` junction recall 0.712 → 0.718, ``complete`` 0.767 →
    0.773; grid unchanged; mountain quality 0.481 → 0.485 (correctness
    0.865 → 0.856); Massachusetts unchanged.

    A dark seg narrower than the filter's ``narrow_px`` may be rougher by
    its ``narrow_roughness_factor`` (0.16 at 1.6), as in the filter's own
    roughness tests: the narrow dark tracks it keeps since
    ``narrow_dark_min_snr`` measured 0.100–0.128 as spurs, and were lost
    with their junctions. 50 rural scenes at 4 m ``balanced`` 0.925/0.945 →
    0.926/0.945 (quality 0.880 → 0.881, APLS 0.668 → 0.668, junctions 467
    → 470 of 589); ``conservative`` junctions 394 → 396, ``complete`` 443
    → 445 (quality 0.7465 → 0.7471); the ten bench scenes' junctions, grid,
    mountain and the real tiles unchanged. Light ones too cost the
    Massachusetts tile 10228660 at 2 m ``complete`` 0.180 → 0.179 of
    quality.

    A seg measured 16 m wide or more is not strong: of the isolated pieces
    under 300 m away from the image border that the sparing kept on 50
    rural scenes at 4 m ``balanced``, the five that wide (1.16 km, river
    banks and field margins) lay 1.02 km off the roads. Graph: the 50
    scenes 0.936/0.953 → 0.936/0.956 (quality 0.8962 → 0.8985, APLS 0.692 →
    0.693, junctions 472 either way), held-out seeds 0.934/0.952 →
    0.934/0.955 (quality 0.893 → 0.896, junctions 87 either way); the 3 m
    runs 0.904/0.884 → 0.904/0.887; ``complete`` on the 50 quality 0.757 →
    0.760 (junctions 441 → 440); the ten bench scenes, ``conservative``
    (its segs are at most 16 m wide), grid, mountain and the real tiles
    unchanged. From 14 m the 50 scenes reached 0.959 correct but lost 4
    junctions.
    """
    sc = s.scores
    sf = sf or SemanticFilterParams()
    narrow_dark = sc.polarity < 0 and sc.width_m / resolution_m < sf.narrow_px
    bound = 0.10 * (sf.narrow_roughness_factor if narrow_dark else 1.0)
    return sc.snr >= 3.0 and sc.contrast_consistency >= 0.7 and sc.length_px >= 15 and not (
        sc.roughness > bound) and sc.width_m < 16.0


def _dilated(mask: PackedMask, strip: int = 1024) -> np.ndarray:
    """The MASK grown by one pixel (3×3), packed, with a one-pixel frame: row/col -1 is index 0."""
    h, w = mask.shape
    parts = []
    for a in range(-1, h + 1, strip):
        b = min(a + strip, h + 1)
        win = mask.window(a - 1, b + 1, -2, w + 2).view(np.uint8)
        grown = cv2.dilate(win, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=0)
        parts.append(np.packbits(np.asarray(grown[1:-1, 1:-1], dtype=np.uint8), axis=1))
    return np.vstack(parts)


def _mask_supports(rcs: list[np.ndarray], mask: PackedMask) -> np.ndarray:
    """Per edge, the share of its length (sampled every pixel) within one pixel of a MASK point.

    All edges are sampled at once against the MASK grown once (it was a
    window and a dilation per edge: 12 s of a 16,384² scene's 57k edges).
    """
    if not rcs:
        return np.zeros(0)
    grown = _dilated(mask)
    h, w = mask.shape
    # one np.interp along the edges' global arc samples them all (GEOS interpolation walks
    # the line for every point: quadratic on long edges)
    lines = Polylines.from_list(rcs)
    xy = lines.points
    arc, start = lines.global_arc()
    lengths = arc[lines.offsets[1:] - 1] - start
    n = np.maximum(2, lengths.astype(int) + 1)
    owner = np.repeat(np.arange(len(rcs)), n)
    first = np.r_[0, np.cumsum(n)[:-1]]
    at = start[owner] + lengths[owner] * (np.arange(len(owner)) - first[owner]) / (n[owner] - 1)
    rr = np.clip(np.round(np.interp(at, arc, xy[:, 0])).astype(int), -1, h) + 1
    cc = np.clip(np.round(np.interp(at, arc, xy[:, 1])).astype(int), -1, w) + 1
    hit = (grown[rr, cc >> 3] >> (7 - (cc & 7))) & 1
    return np.bincount(owner, weights=hit, minlength=len(rcs)) / n


def _grade(e: PixelEdge, segs: tuple[RoadSeg, ...], support: float, res_m: float,
           dead_end: bool, p: RoadParams) -> dict[str, Any]:
    """Width, confidence, dubious flags and evidence of one edge (`support`: its MASK support)."""
    members = [segs[i] for i in e.seg_indices if 0 <= i < len(segs)]
    weights = np.array([s.scores.length_px for s in members]) if members else np.zeros(0)
    width = float(np.average([s.scores.width_m for s in members], weights=weights)) if members else None
    snr = float(np.average([s.scores.snr for s in members], weights=weights)) if members else 0.0
    consistency = float(np.average([s.scores.contrast_consistency for s in members],
                                   weights=weights)) if members else 0.0
    linked = [s for s in e.sources if s != "seg"]
    unverified = any(s.endswith("-unverified") for s in e.sources)
    link_factor = 0.8 if unverified else (0.92 if linked else 1.0)
    confidence = link_factor * (0.15 + 0.5 * support + 0.2 * min(1.0, snr / 6.0) + 0.15 * consistency)
    length_m = e.length_px * res_m
    flags = []
    if support < 0.5:
        flags.append("weak MASK support")
    if unverified:
        flags.append("link not confirmed in the MASK")
    if dead_end and length_m < p.linker.min_spur_m:
        flags.append("short dead end")
    if width is not None and not 3.0 <= width <= 16.0:
        flags.append("unusual width")
    confidence = float(np.clip(confidence, 0.0, 1.0))
    if confidence < 0.5:
        flags.append("low confidence")
    return {"width_m": round(width, 2) if width is not None else None,
            "confidence": round(confidence, 3), "dubious": bool(flags), "flags": flags,
            "mask_support": round(support, 3), "snr": round(snr, 2),
            "link": sorted(set(linked)), "segs": list(e.seg_indices)}


def _to_graph(linked: LinkerResult, ld: LDResult, p: RoadParams, *, source: str) -> RoadGraph:
    grid = ld.grid
    assert grid.crs is not None
    res = ground_resolution(grid) or p.ld.resolution_m
    deg = np.zeros(len(linked.nodes), int)
    for e in linked.edges:
        deg[e.u] += 1
        deg[e.v] += 1
    g = RoadGraph(crs=grid.crs, metadata={
        "stage": "graph", "source": source, "resolution_m": p.ld.resolution_m,
        "operating_point": p.operating_point, "parameters": asdict(p),
        "counts": {**ld.counts, **{f"snl_{k}": v for k, v in linked.counts.items()}},
    })
    used = sorted({e.u for e in linked.edges} | {e.v for e in linked.edges})
    ids = {}
    for n in used:
        x, y = grid.xy(np.array([linked.nodes[n][0]]), np.array([linked.nodes[n][1]]))
        ids[n] = g.add_vertex((float(x[0]), float(y[0])))
    supports = _mask_supports([e.rc for e in linked.edges], ld.mask)
    for i, e in enumerate(linked.edges):
        x, y = grid.xy(e.rc[:, 0], e.rc[:, 1])
        attrs = _grade(e, ld.segments, float(supports[i]), res, bool(deg[e.u] == 1 or deg[e.v] == 1), p)
        g.add_edge(ids[e.u], ids[e.v], LineString(np.column_stack([x, y])), edge_id=i, **attrs)
    g.metadata["version"] = __version__
    return g
