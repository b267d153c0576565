"""The road extraction: LD → SF → SNL → a RoadGraph whose edges carry confidences, at an operating point.

:func:`extract_roads` chains :func:`delineate.core.roads.pipeline.delineate_segments`
(tiled, parallel) and :func:`delineate.core.roads.linker.link_segments`, handing
the filter's segs to the linker as a :class:`~delineate.core.roads.segments.SegmentSet`,
and grades every edge of the graph (:class:`GradeParams`):

* **confidence** in [0, 1] from the edge's evidence: the share of its length
  that the MASK supports, the line strength and contrast consistency of the
  road-segs it was made of, and how it was linked;
* **dubious** with the reasons in ``flags`` where a person should look.

Operating points (SRI report Appendix 2 §5: run "at a point of the ROC curve
that produces the highest obtainable correctness", regain completeness by
integration) move the filter's and the linker's bounds together; they are one
table, ``operating_points.toml``. With ``second_resolution_m`` the image is
also delineated at a second resolution at the conservative point and the arms
it adds to the network are superimposed (Appendix 2 §5; :func:`_superimpose`).
The whole job with 3-D refinement, evaluation and files is
:func:`delineate.core.roads.run.run_road_job`.
"""

from __future__ import annotations

import math
import time
import tomllib
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import asdict, dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import shapely
from shapely import LineString

from delineate.core import __version__
from delineate.core.errors import InvalidInputError, InvalidParameterError
from delineate.core.fileio import owned_temp_dir
from delineate.core.graph import RoadGraph
from delineate.core.params import with_overrides
from delineate.core.raster import ground_resolution, inspect_raster, target_grid
from delineate.core.roads.edge_probability import probability_percentiles
from delineate.core.roads.linker import LinkerParams, link_segments
from delineate.core.roads.network import LinkerResult, PixelEdge
from delineate.core.roads.pipeline import (
    GAP_FILLING,
    LDParams,
    LDResult,
    PackedMask,
    RoadSeg,
    check_line_detector_resolution,
    delineate_segments,
    min_side_px,
)
from delineate.core.roads.ragged import Polylines
from delineate.core.roads.segments import StrongSegParams, segment_set
from delineate.core.stages import Stage

__all__ = ["DETECTORS", "OPERATING_POINTS", "OPERATING_POINT_TABLE", "RoadParams", "RoadsResult",
           "check_image_size", "detector_info", "extract_roads", "min_image_side_m", "operating_point",
           "resolve_detector", "road_params", "road_segments"]



def _load_operating_points() -> dict[str, dict[str, Any]]:
    with resources.files(__package__).joinpath("operating_points.toml").open("rb") as f:
        return tomllib.load(f)


#: point name → {"sf": overrides, "linker": overrides, "job": overrides}, from operating_points.toml;
#: ``learned`` → the overrides applied on top of a point on learned evidence
OPERATING_POINT_TABLE: dict[str, dict[str, Any]] = _load_operating_points()
OPERATING_POINTS = ("conservative", "balanced", "complete")
assert set(OPERATING_POINT_TABLE) == {*OPERATING_POINTS, "learned"}, "operating_points.toml: other points"


#: The dubious flags the road job can give an edge.
FLAGS = ("weak MASK support", "link not confirmed in the MASK", "short dead end", "unusual width",
         "low confidence")


@dataclass(frozen=True)
class GradeParams:
    """How an edge's confidence and dubious flags are computed from its evidence.

    confidence = link factor × (base + w_support × MASK support + w_snr × min(1, SNR / snr_full)
    + w_consistency × contrast consistency), clipped to [0, 1]; on learned evidence
    confidence = link factor × support × the road probability the edge stays above along all
    but `low_percentile` % of its length (its weakest stretch: a mean hides a stretch where
    the detector saw no road).

    Attributes
    ----------
    base, w_support, w_snr, w_consistency : float
        The terms' weights (they add up to 1).
    snr_full : float
        The SNR that counts fully.
    linked_factor, unverified_factor : float
        Factor for an edge that contains a link, and for one whose link the MASK did not confirm.
    min_support : float
        Below this share of its length on MASK (within one pixel) an edge is flagged.
    width_m : (float, float)
        Widths outside this range, metres, are flagged as unusual.
    min_confidence : float
        Below this confidence an edge is flagged.
    flags : tuple of str
        The flags given (of ``FLAGS``); an edge with any of them is dubious.
    low_percentile : float
        On learned evidence: the percentile (0–100) of the probability along an edge that
        its confidence takes.
    lateral_m : float
        The probability at a point of an edge is the largest within this many metres across it.
    tip_m : float
        The last metres of a dead end left out of that percentile.
    """

    base: float = 0.15
    w_support: float = 0.5
    w_snr: float = 0.2
    w_consistency: float = 0.15
    snr_full: float = 6.0
    linked_factor: float = 0.92
    unverified_factor: float = 0.8
    min_support: float = 0.5
    width_m: tuple[float, float] = (3.0, 16.0)
    min_confidence: float = 0.5
    flags: tuple[str, ...] = FLAGS
    low_percentile: float = 10.0
    lateral_m: float = 2.0
    tip_m: float = 5.0

    def __post_init__(self) -> None:
        if not self.snr_full > 0 or self.width_m[0] > self.width_m[1]:
            raise InvalidParameterError("need snr_full > 0 and width_m as (low, high)")
        if not set(self.flags) <= set(FLAGS):
            raise InvalidParameterError(f"grading flags must be among {', '.join(FLAGS)}, got "
                                        f"{', '.join(self.flags)}")
        if not (0 <= self.low_percentile <= 100 and 0 <= self.lateral_m < 50 and 0 <= self.tip_m < 1000):
            raise InvalidParameterError("need 0 <= low_percentile <= 100, 0 <= lateral_m < 50 and 0 <= tip_m "
                                        f"< 1000, got {self.low_percentile}, {self.lateral_m}, {self.tip_m}")


@dataclass(frozen=True)
class RoadParams:
    """Everything the road extraction needs: LD and SF, the linker, and the edges' grading.

    Attributes
    ----------
    ld : LDParams
        LD → SF, at ``ld.resolution_m`` metres per pixel.
    linker : LinkerParams
        The semantic network linker.
    operating_point : str
        The name of the point these came from (recorded in the outputs).
    second_resolution_m : float, optional
        Also delineate at this resolution (metres per pixel) and superimpose.
    gap_filling : tuple of str
        Rejection reasons that leave a seg fit to close a gap between two roads' segs
        (a subset of :data:`~delineate.core.roads.pipeline.GAP_FILLING`).
    strong : StrongSegParams
        When a road-seg's own evidence spares it the spur and small-piece rules.
    grading : GradeParams
        The edges' confidence and flags.
    detector : str
        The evidence: ``"classic"`` (the line detector, report §4.1.3),
        ``"learned"`` (the shipped road model) or the path of an ONNX road
        model (:mod:`delineate.core.roads.detector`).
    detector_views : int
        On a learned detector: the flips and quarter turns of each tile its
        probability is averaged over, 1, 2, 4 or 8
        (:meth:`~delineate.core.roads.detector.model.RoadModel.predict`).
    """

    ld: LDParams = field(default_factory=LDParams)
    linker: LinkerParams = field(default_factory=LinkerParams)
    operating_point: str = "balanced"
    second_resolution_m: float | None = None
    gap_filling: tuple[str, ...] = tuple(sorted(GAP_FILLING))
    strong: StrongSegParams = field(default_factory=StrongSegParams)
    grading: GradeParams = field(default_factory=GradeParams)
    detector: str = "classic"
    detector_views: int = 1

    def __post_init__(self) -> None:
        if self.detector_views not in (1, 2, 4, 8):
            raise InvalidParameterError(f"detector_views must be one of 1, 2, 4, 8, "
                                        f"got {self.detector_views!r}")
        if self.detector != "classic" and self.second_resolution_m is not None:
            raise InvalidParameterError("a second resolution applies to the classic detector only")
        if not set(self.gap_filling) <= GAP_FILLING:
            raise InvalidParameterError(f"gap_filling must be among {', '.join(sorted(GAP_FILLING))}, "
                                        f"got {', '.join(self.gap_filling)}")


def operating_point(name: str = "balanced", *, resolution_m: float = 4.0, augmented: bool = True,
                    second_resolution_m: float | None = None) -> RoadParams:
    """The parameters of an operating point: the defaults with the point's overrides.

    The overrides are one table, ``operating_points.toml`` beside this module
    (:data:`OPERATING_POINT_TABLE`).

    Parameters
    ----------
    name : {"conservative", "balanced", "complete"}
    resolution_m : float
        LD resolution in metres per pixel (1–8; the line detector's 2–8 is checked by
        :func:`road_params`).
    augmented : bool
        The augmented linker (focused search along dead ends, Appendix 2 §3.1).
    second_resolution_m : float, optional
        Also run LD at this resolution (metres per pixel) at the conservative
        point and superimpose what joins the network (Appendix 2 §5).

    Raises
    ------
    InvalidParameterError
        An unknown name, or a second resolution equal to the first.
    """
    if name not in OPERATING_POINTS:
        raise InvalidParameterError(f"operating point must be one of {', '.join(OPERATING_POINTS)}, "
                                    f"got {name!r}")
    if second_resolution_m is not None and second_resolution_m == resolution_m:
        raise InvalidParameterError("the second resolution must differ from the first")
    point = OPERATING_POINT_TABLE[name]
    ld = LDParams(resolution_m=resolution_m)
    ld = replace(ld, sf=with_overrides(ld.sf, point.get("sf", {}), where="sf"))
    linker = with_overrides(LinkerParams(resolution_m=resolution_m, augmented=augmented),
                            point.get("linker", {}), where="linker")
    base = RoadParams(ld=ld, linker=linker, operating_point=name, second_resolution_m=second_resolution_m)
    return with_overrides(base, point.get("job", {}), where="job")


#: Detector choices besides a model file's path.
DETECTORS = ("auto", "learned", "classic")
#: ``auto`` takes the learned detector for images this fine or finer (metres per pixel).
LEARNED_FINEST_IMAGE_M = 1.5
#: Default LD resolution (metres per pixel) on learned evidence (the shipped model's own grid)
#: and on the line detector's.
LEARNED_LD_RESOLUTION_M = 1.0
CLASSIC_LD_RESOLUTION_M = 4.0


def resolve_detector(image: str | Path, detector: str = "auto", *, assume_crs: Any = None) -> str:
    """The evidence a road job on `image` uses: ``"classic"``, ``"learned"`` or a model file's path.

    ``auto`` picks the learned detector (when the shipped model is installed)
    for an image of ground resolution :data:`LEARNED_FINEST_IMAGE_M` or finer,
    the line detector for coarser ones. A path must name a loadable model.

    Raises
    ------
    InvalidInputError
        A model file that does not load, or ``learned`` without a shipped model.
    InvalidParameterError
        Neither a choice of :data:`DETECTORS` nor a ``.onnx`` path.
    """
    from delineate.core.raster import inspect_raster
    from delineate.core.roads.detector import default_model_path, load_model

    if detector == "classic":
        return detector
    if detector == "learned":
        load_model(default_model_path())
        return detector
    if detector == "auto":
        info = inspect_raster(image, assume_crs=assume_crs)
        res = info.ground_resolution_m
        try:
            default_model_path()
        except InvalidInputError:
            return "classic"
        return "learned" if res is not None and res <= LEARNED_FINEST_IMAGE_M else "classic"
    if not str(detector).lower().endswith(".onnx"):
        raise InvalidParameterError(f"detector must be one of {', '.join(DETECTORS)} or a .onnx model file, "
                                    f"got {detector!r}")
    load_model(detector)
    return str(detector)


def road_params(image: str | Path, *, detector: str = "auto", point: str = "balanced",
                resolution_m: float | None = None, augmented: bool = True,
                second_resolution_m: float | None = None, assume_crs: Any = None) -> RoadParams:
    """The parameters of a road job on `image`: the detector resolved, the LD resolution defaulted.

    Parameters
    ----------
    detector : str
        ``auto``, ``learned``, ``classic`` or a model path (:func:`resolve_detector`).
    point : str
        The operating point.
    resolution_m : float, optional
        LD resolution, metres per pixel (1–8 on learned evidence, 2–8 for the
        line detector); default :data:`LEARNED_LD_RESOLUTION_M` on learned
        evidence, :data:`CLASSIC_LD_RESOLUTION_M` otherwise.
    augmented, second_resolution_m
        As :func:`operating_point`; a second resolution makes ``auto`` the classic detector.

    Raises
    ------
    InvalidParameterError
        A resolution under 2 m for the line detector (or as in :func:`operating_point`).

    On learned evidence the ``learned`` table of ``operating_points.toml`` is
    applied on top of the point (the network rules' and strong segs' bounds).
    """
    if detector == "auto" and second_resolution_m is not None:
        detector = "classic"  # the multi-resolution integration is the line detector's
    chosen = resolve_detector(image, detector, assume_crs=assume_crs)
    if resolution_m is None:
        resolution_m = CLASSIC_LD_RESOLUTION_M if chosen == "classic" else LEARNED_LD_RESOLUTION_M
    if chosen == "classic":
        for res in (resolution_m, second_resolution_m):
            if res is not None:
                check_line_detector_resolution(res)
    base = operating_point(point, resolution_m=resolution_m, augmented=augmented,
                           second_resolution_m=second_resolution_m)
    if chosen != "classic":
        learned = OPERATING_POINT_TABLE["learned"]
        linker = with_overrides(base.linker, learned.get("linker", {}), where="learned.linker")
        base = replace(base, linker=linker)
        base = with_overrides(base, learned.get("job", {}), where="learned.job")
    return replace(base, detector=chosen)


def min_image_side_m(params: RoadParams) -> float:
    """The shortest side, metres on the ground, of an image the road job can look for lines in.

    The LD footprint (:func:`~delineate.core.roads.pipeline.min_side_px`) at
    the LD resolution (and at the second one, when given); with a learned
    detector also one block of the model's ``multiple`` at its working
    resolution, the smallest image it works on (16 m for the shipped model).
    """
    learned = params.detector != "classic"
    side = min_side_px(params.ld, learned=learned) * params.ld.resolution_m
    if params.second_resolution_m is not None:
        side = max(side, min_side_px(params.ld) * params.second_resolution_m)
    if learned:
        from delineate.core.roads.detector import load_model

        model = load_model(None if params.detector == "learned" else params.detector)
        side = max(side, model.multiple * model.resolution_m)
    return side


def check_image_size(image: str | Path, params: RoadParams, *, assume_crs: Any = None) -> None:
    """Refuse an image too small, or too thin, for line detection at ``params``' resolution (header only).

    Raises
    ------
    InvalidInputError
        A side of the image is shorter than :func:`min_image_side_m`; the
        message gives the minimum in metres and in pixels of the image.
    """
    info = inspect_raster(image, assume_crs=assume_crs)
    pixel_m = info.ground_resolution_m
    if pixel_m is None:
        return  # no CRS: refused elsewhere
    need_m = min_image_side_m(params)
    h, w = info.grid.shape
    short = [n * pixel_m < need_m * (1 - 1e-6) for n in (h, w)]
    if not any(short):
        return
    what = "small" if all(short) else "thin"
    detector = "the classic line detector" if params.detector == "classic" else "the learned detector"
    need_px = math.ceil(need_m / pixel_m * (1 - 1e-6))
    raise InvalidInputError(
        f"{image}: the image is too {what} for line detection: {h} × {w} px ({h * pixel_m:.4g} × "
        f"{w * pixel_m:.4g} m); with {detector} at {params.ld.resolution_m:g} m each side must be at "
        f"least {need_m:g} m ({need_px} px of this image)")


@dataclass(frozen=True, eq=False)
class RoadsResult:
    """The road graph and what it was made from."""

    graph: RoadGraph
    ld: LDResult
    linked: LinkerResult
    timings: dict[str, float]


def _superimpose(fine: LDResult, coarse: LDResult, tol_m: float, *, min_length_m: float = 40.0,
                 min_snr: float = 7.0, join_m: float = 2.0) -> list[np.ndarray]:
    """The first run's road-segs plus what the second run adds (paths in the first run's pixels).

    A piece of a second-run seg lying outside `tol_m` (metres) of every
    first-run seg is added when it is at least `min_length_m` long, its seg's
    SNR is at least `min_snr`, and one of its ends lies within `join_m` of
    the edge of that cover: an arm the first run missed, branching off its
    network. The paper (Appendix 2 §5) superimposes the conservative models
    whole; we add only such arms, since whole models bring the finer run's
    clutter too.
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
        Default: :func:`road_params` ``(image)``, the command line's defaults
        (the ``auto`` detector, the balanced operating point).
    assume_crs : CRS-like, optional
        CRS for an image that has none.
    workers, executor
        Where the LD tiles run (see :func:`delineate.core.roads.pipeline.delineate_segments`).
    keep_debug : bool
        Keep the RPATHS and rejected segs in ``result.ld``.
    progress : callable, optional
        ``progress(stage, done, total)``.

    Returns
    -------
    RoadsResult
    """
    p = params or road_params(image, assume_crs=assume_crs)
    t0 = time.perf_counter()
    # LD hands on only the gap-filling segs this linker could take
    ld_params = replace(p.ld, filler_touch_m=p.linker.touch.distance_m,
                        filler_end_px=p.linker.continuation.search_px)
    with ExitStack() as stack:  # the learned probability lives until the edges are graded
        ld, evidence = _road_segments(image, replace(p, ld=ld_params), stack, assume_crs=assume_crs,
                                      workers=workers, executor=executor, keep_debug=keep_debug,
                                      progress=progress)
        return _link_and_grade(image, p, ld, evidence, t0, assume_crs=assume_crs, workers=workers,
                               executor=executor, progress=progress)


def _link_and_grade(image: str | Path, p: RoadParams, ld: LDResult, evidence: Path | None, t0: float, *,
                    assume_crs: Any, workers: int, executor: Any,
                    progress: Callable[[str, int, int], None] | None) -> RoadsResult:
    """The second resolution, SNL and the graded graph of :func:`extract_roads`."""

    def tile_progress(stage: str) -> Callable[[int, int], None]:
        return lambda done, total: progress(stage, done, total) if progress else None

    seg_rcs = [s.rc for s in ld.segments]
    if p.second_resolution_m is not None:
        coarse_params = replace(operating_point("conservative", resolution_m=p.second_resolution_m).ld,
                                tile_px=p.ld.tile_px, halo_px=p.ld.halo_px)
        coarse = delineate_segments(image, params=coarse_params, assume_crs=assume_crs, workers=workers,
                                    executor=executor, progress=tile_progress(Stage.LD_TILES_SECOND))
        seg_rcs = _superimpose(ld, coarse, 2 * max(p.second_resolution_m, p.ld.resolution_m))
    t1 = time.perf_counter()
    if progress:
        progress(Stage.LINKING, 0, 1)
    segs = segment_set(ld, strong=p.strong, gap_filling=set(p.gap_filling), extra=seg_rcs[len(ld.segments):])
    linked = link_segments(segs, ld.mask, ld.grid.shape, params=p.linker)
    if progress:
        progress(Stage.LINKING, 1, 1)
    t2 = time.perf_counter()
    graph = _to_graph(linked, ld, p, source=str(image), evidence=evidence)
    timings = {"ld_s": t1 - t0, "linking_s": t2 - t1, "graph_s": time.perf_counter() - t2,
               "total_s": time.perf_counter() - t0}
    if p.detector != "classic":
        graph.metadata["detector"] = detector_info(p.detector, views=p.detector_views)
    graph.metadata["timings_s"] = {**{k: round(v, 4) for k, v in ld.timings.items()},
                                   **{k: round(v, 4) for k, v in timings.items()}}
    return RoadsResult(graph, ld, linked, timings)


def road_segments(image: str | Path, params: RoadParams, *, assume_crs: Any = None, workers: int = 1,
                  executor: Any = None, keep_debug: bool = False,
                  progress: Callable[[str, int, int], None] | None = None) -> LDResult:
    """LD → SF on the evidence of ``params.detector``: the road-segs before linking.

    With a learned detector the image's road probability is computed first
    (tiled, into a temporary file removed afterwards) and LD's MASK and SF
    work on it; else the line detector runs on the image. An image too small
    for line detection is refused first (:func:`check_image_size`).
    """
    with ExitStack() as stack:
        return _road_segments(image, params, stack, assume_crs=assume_crs, workers=workers,
                              executor=executor, keep_debug=keep_debug, progress=progress)[0]


def _road_segments(image: str | Path, params: RoadParams, stack: ExitStack, *, assume_crs: Any, workers: int,
                   executor: Any, keep_debug: bool,
                   progress: Callable[[str, int, int], None] | None) -> tuple[LDResult, Path | None]:
    """:func:`road_segments`, and the probability raster it used (removed when `stack` closes)."""
    check_image_size(image, params, assume_crs=assume_crs)

    def tile_progress(stage: str) -> Callable[[int, int], None]:
        return lambda done, total: progress(stage, done, total) if progress else None

    learned: dict[str, Any] = {}
    if params.detector != "classic":
        learned = _probability(image, params.detector, stack, views=params.detector_views,
                               assume_crs=assume_crs, workers=workers,
                               executor=executor, progress=tile_progress(Stage.DETECTION))
    ld = delineate_segments(image, params=params.ld, assume_crs=assume_crs, workers=workers,
                            executor=executor, keep_debug=keep_debug,
                            progress=tile_progress(Stage.LD_TILES), **learned)
    return ld, learned.get("evidence")


def _probability(image: str | Path, detector: str, stack: ExitStack, *, views: int, assume_crs: Any,
                 workers: int, executor: Any, progress: Callable[[int, int], None]) -> dict[str, Any]:
    """The image's road probability in a temporary GeoTIFF: `delineate_segments`' evidence arguments."""
    from delineate.core.roads.detector import load_model, pool_workers, write_road_probability

    model = load_model(None if detector == "learned" else detector)
    grid = target_grid(inspect_raster(image, assume_crs=assume_crs), model.resolution_m)
    folder = Path(stack.enter_context(owned_temp_dir("delineate-prob-")))
    out = folder / "probability.tif"
    write_road_probability(image, out, model=model, dtype="uint8", assume_crs=assume_crs,
                           workers=pool_workers(grid, workers, executor), executor=executor,
                           progress=progress, views=views)
    return {"evidence": out, "threshold": model.threshold}


def detector_info(detector: str, *, views: int = 1) -> dict[str, Any]:
    """What the graph's metadata says of its evidence: the model's file name, version, threshold and views."""
    if detector == "classic":
        return {"kind": "classic"}
    from delineate.core.roads.detector import load_model

    info = load_model(None if detector == "learned" else detector).info
    return {"kind": "learned", **info.to_dict(), "path": Path(info.path).name, "views": views}


# ---------------------------------------------------------------------------- grading the edges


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

    All edges are sampled at once against the MASK grown once.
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
           dead_end: bool, p: RoadParams, low: float | None = None) -> dict[str, Any]:
    """Width, confidence, dubious flags and evidence of one edge.

    `support` is its MASK support; `low`, on learned evidence, the road probability its
    length stays above but for ``grading.low_percentile`` % (:mod:`~delineate.core.roads.edge_probability`).
    """
    members = [segs[i] for i in e.seg_indices if 0 <= i < len(segs)]
    weights = np.array([s.scores.length_px for s in members]) if members else np.zeros(0)
    width = float(np.average([s.scores.width_m for s in members], weights=weights)) if members else None
    snr = float(np.average([s.scores.snr for s in members], weights=weights)) if members else 0.0
    consistency = float(np.average([s.scores.contrast_consistency for s in members],
                                   weights=weights)) if members else 0.0
    g = p.grading
    linked = [s for s in e.sources if s != "seg"]
    unverified = any(s.endswith("-unverified") for s in e.sources)
    link_factor = g.unverified_factor if unverified else (g.linked_factor if linked else 1.0)
    probability = (float(np.average([s.scores.probability for s in members], weights=weights))
                   if members else 0.0)
    if p.detector != "classic":
        confidence = link_factor * support * (probability if low is None else low)
    else:
        confidence = link_factor * (g.base + g.w_support * support + g.w_snr * min(1.0, snr / g.snr_full)
                                    + g.w_consistency * consistency)
    length_m = e.length_px * res_m
    flags = []
    if support < g.min_support:
        flags.append("weak MASK support")
    if unverified:
        flags.append("link not confirmed in the MASK")
    if dead_end and length_m < p.linker.pruning.min_spur_m:
        flags.append("short dead end")
    if width is not None and not g.width_m[0] <= width <= g.width_m[1]:
        flags.append("unusual width")
    confidence = float(np.clip(confidence, 0.0, 1.0))
    if confidence < g.min_confidence:
        flags.append("low confidence")
    flags = [f for f in flags if f in g.flags]
    return {"width_m": round(width, 2) if width is not None else None,
            "confidence": round(confidence, 3), "dubious": bool(flags), "flags": flags,
            "mask_support": round(support, 3), "snr": round(snr, 2) if math.isfinite(snr) else None,
            **({"probability": round(probability, 3)} if p.detector != "classic" else {}),
            **({"probability_low": round(low, 3)} if low is not None else {}),
            "link": sorted(set(linked)), "segs": list(e.seg_indices)}


def _to_graph(linked: LinkerResult, ld: LDResult, p: RoadParams, *, source: str,
              evidence: Path | None = None) -> RoadGraph:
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
    lines = [np.column_stack(grid.xy(e.rc[:, 0], e.rc[:, 1])) for e in linked.edges]
    lows: list[float | None] = [None] * len(lines)
    if evidence is not None and lines:
        gp = p.grading
        tips = []
        for e in linked.edges:  # which ends are dead ends, in the order of the edge's points
            start_at_u = np.hypot(*(e.rc[0] - linked.nodes[e.u])) <= np.hypot(*(e.rc[0] - linked.nodes[e.v]))
            a, b = bool(deg[e.u] == 1), bool(deg[e.v] == 1)
            tips.append((a, b) if start_at_u else (b, a))
        lows = list(probability_percentiles(evidence, lines, grid.crs, percentile=gp.low_percentile,
                                            lateral_m=gp.lateral_m, tips=tips, tip_m=gp.tip_m))
    for i, e in enumerate(linked.edges):
        attrs = _grade(e, ld.segments, float(supports[i]), res, bool(deg[e.u] == 1 or deg[e.v] == 1), p,
                       low=lows[i])
        g.add_edge(ids[e.u], ids[e.v], LineString(lines[i]), edge_id=i, **attrs)
    g.metadata["version"] = __version__
    return g
