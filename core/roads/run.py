"""The whole road job, as ``delineate roads`` and the service's ``road-extraction`` run it.

:func:`run_road_job` takes a :class:`RoadJob` (what to compute) and a
:class:`RoadFiles` (where to write it) and does extract → 3-D refinement →
evaluation → files, in that order: LD → SF (→ SNL) on the first image
(:func:`delineate.core.roads.job.extract_roads`), the high-resolution analysis
over every image when a DEM or a point cloud is given (SRI report Appendix 1
§5.1, :func:`delineate.core.roads.refine3d.refine_3d`), the scores against a
reference (:func:`delineate.core.evaluation.evaluate`), then every file
asked for, each written atomically. The report has one shape wherever it is
written: the GeoJSON's ``delineate`` member, ``evaluation`` (the evaluation
report, or None) and, after a 3-D refinement, ``hra``.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from delineate.core.errors import InvalidParameterError
from delineate.core.roads.job import RoadParams, RoadsResult, extract_roads, operating_point, road_segments
from delineate.core.roads.pipeline import LDResult
from delineate.core.stages import Stage

if TYPE_CHECKING:
    from delineate.core.evaluation.report import EvaluationReport
    from delineate.core.graph import RoadGraph
    from delineate.core.roads.refine3d.api import Refine3DResult

__all__ = ["DEFAULT_TOLERANCE_M", "Output", "RoadFiles", "RoadJob", "RoadJobResult", "run_road_job"]

#: Buffer half-width, metres, of the scores against a reference (SRI report, Appendix 3).
DEFAULT_TOLERANCE_M = 8.0

Progress = Callable[[str, int, int], None]


class Output(enum.StrEnum):
    """What the road job gives: the linked graph, or the road-segs before linking."""

    GRAPH = "graph"
    SEGMENTS = "segments"


@dataclass(frozen=True)
class RoadJob:
    """What one road job computes.

    Attributes
    ----------
    images : tuple of str
        The orthophoto first; more images of the same ground only for the 3-D refinement.
    params : RoadParams
        Default: the ``balanced`` operating point at 4 m.
    output : Output
        The graph (LD → SF → SNL), or the road-segs (LD → SF).
    assume_crs : CRS-like, optional
        The CRS of an image (or point cloud) that has none.
    dem, dsm, las : str, optional
        Bare-earth DEM, surface model, LAS/LAZ point cloud: the 3-D refinement runs with a DEM or
        a point cloud.
    dem_units : {"m", "ft", "us-ft"}, optional
        Vertical unit of the elevation inputs; default from their CRS.
    reference : str, optional
        Reference road lines (any vector file): the result is scored against them.
    tolerance_m : float
        Buffer half-width of the scores, metres.
    keep_debug : bool
        Keep the RPATHS and every rejected seg (for ``RoadFiles.debug_dir``).
    """

    images: tuple[str, ...]
    params: RoadParams | None = None
    output: Output = Output.GRAPH
    assume_crs: Any = None
    dem: str | None = None
    dsm: str | None = None
    las: str | None = None
    dem_units: str | None = None
    reference: str | None = None
    tolerance_m: float = DEFAULT_TOLERANCE_M
    keep_debug: bool = False

    def __post_init__(self) -> None:
        if not self.images:
            raise InvalidParameterError("a road job needs an image")
        if not self.tolerance_m > 0:
            raise InvalidParameterError(f"the tolerance must be > 0 m, got {self.tolerance_m}")
        if not self.refines:
            for name in ("dsm", "dem_units"):
                if getattr(self, name) is not None:
                    raise InvalidParameterError(f"{name} needs a DEM or a point cloud")
            if len(self.images) > 1:
                raise InvalidParameterError("more than one image needs a DEM or a point cloud "
                                            "(the 3-D refinement)")
        elif self.output != Output.GRAPH:
            raise InvalidParameterError("the 3-D refinement needs the graph, not the road-segs")

    @property
    def refines(self) -> bool:
        """Whether the 3-D refinement runs."""
        return self.dem is not None or self.las is not None

    def check(self) -> None:
        """Refuse an image too small for line detection, and bad elevation inputs, before any work."""
        from delineate.core.roads.job import check_image_size

        check_image_size(self.images[0], self.params or operating_point(), assume_crs=self.assume_crs)
        if self.refines:
            from delineate.core.roads.refine3d import check_inputs

            check_inputs(self.images, dem=self.dem, dsm=self.dsm, las=self.las, dem_units=self.dem_units,
                         assume_crs=self.assume_crs)


@dataclass(frozen=True)
class RoadFiles:
    """Where the road job writes (None: not written); every file is written atomically.

    Attributes
    ----------
    roads : path
        GeoJSON of the graph (or of the road-segs).
    gpkg, ribbons, overlay, report : path, optional
        The graph as a GeoPackage; the ribbon polygons (after a 3-D refinement); a PNG of the
        result on the image; the report (JSON).
    debug_dir : path, optional
        The MASK, RPATHS, road-segs and rejected segs.
    overwrite : bool
        Replace files that exist.
    """

    roads: str | Path
    gpkg: str | Path | None = None
    ribbons: str | Path | None = None
    overlay: str | Path | None = None
    report: str | Path | None = None
    debug_dir: str | Path | None = None
    overwrite: bool = False

    def paths(self) -> list[Path]:
        """Every file asked for (not the debug folder)."""
        return [Path(p) for p in (self.roads, self.gpkg, self.ribbons, self.overlay, self.report) if p]


@dataclass(frozen=True, eq=False)
class RoadJobResult:
    """What a road job made.

    Attributes
    ----------
    ld : LDResult
    roads : RoadsResult or None
        The linked result (None for road-segs only).
    graph : RoadGraph or None
        The final graph: refined in 3-D when it was.
    refined : Refine3DResult or None
    evaluation : EvaluationReport or None
    report : dict
        The report as written.
    """

    ld: LDResult
    roads: RoadsResult | None
    graph: RoadGraph | None
    refined: Refine3DResult | None
    evaluation: EvaluationReport | None
    report: dict[str, Any]

    @property
    def lines(self) -> list[Any]:
        """The result's lines in the LD grid's CRS."""
        if self.graph is not None:
            return self.graph.lines()
        return [s.geometry for s in self.ld.segments]

    def scores(self) -> dict[str, Any] | None:
        """The headline scores (None without a reference)."""
        if self.evaluation is None:
            return None
        ev = self.evaluation
        return {"completeness": ev.completeness, "correctness": ev.correctness, "quality": ev.quality,
                "apls": ev.apls.apls if ev.apls is not None else None,
                "tolerance_m": ev.inputs.tolerance_m}


def _quiet(stage: str, done: int, total: int) -> None:
    return None


def run_road_job(job: RoadJob, files: RoadFiles | None = None, *, workers: int = 1, executor: Any = None,
                 progress: Progress | None = None) -> RoadJobResult:
    """Run `job` and write `files` (None: write nothing).

    Parameters
    ----------
    job : RoadJob
    files : RoadFiles, optional
    workers, executor
        Where the LD tiles run (:func:`delineate.core.roads.pipeline.delineate_segments`).
    progress : callable, optional
        ``progress(stage, done, total)`` with stage a :class:`~delineate.core.stages.Stage`.

    Returns
    -------
    RoadJobResult
    """
    tell = progress or _quiet
    params = job.params or operating_point()
    image = job.images[0]
    roads: RoadsResult | None = None
    graph: RoadGraph | None = None
    refined: Refine3DResult | None = None
    if job.output == Output.SEGMENTS:
        ld = road_segments(image, params, assume_crs=job.assume_crs, workers=workers, executor=executor,
                           keep_debug=job.keep_debug, progress=progress)
    else:
        roads = extract_roads(image, params=params, assume_crs=job.assume_crs, workers=workers,
                              executor=executor, keep_debug=job.keep_debug, progress=progress)
        ld, graph = roads.ld, roads.graph
        if job.refines:
            from delineate.core.roads.refine3d import refine_3d

            tell(Stage.REFINE_3D, 0, 1)
            refined = refine_3d(graph, list(job.images), dem=job.dem, dsm=job.dsm, las=job.las,
                                dem_units=job.dem_units, assume_crs=job.assume_crs)
            graph = refined.graph
            tell(Stage.REFINE_3D, 1, 1)
    evaluation = None
    if job.reference is not None:
        tell(Stage.EVALUATION, 0, 1)
        evaluation = _evaluate(graph.lines() if graph is not None else [s.geometry for s in ld.segments],
                               ld.grid.crs, job.reference, job.tolerance_m)
        tell(Stage.EVALUATION, 1, 1)
    if graph is not None:
        meta = graph.member()
    else:
        from delineate.core.roads.outputs import metadata

        meta = metadata(ld, stage=Output.SEGMENTS.value, source=image)
    report: dict[str, Any] = {**meta, "evaluation": evaluation.to_dict() if evaluation is not None else None}
    if refined is not None:
        report["hra"] = refined.report
    result = RoadJobResult(ld, roads, graph, refined, evaluation, report)
    if files is not None:
        _write(result, job, files, tell)
    return result


def _evaluate(lines: list[Any], crs: Any, reference: str, tolerance_m: float) -> EvaluationReport:
    from delineate.core.evaluation.report import evaluate
    from delineate.core.vector import read_lines, reproject

    ref = read_lines(reference)
    return evaluate(lines, reproject(ref.geometries, ref.crs, crs), tolerance_m=tolerance_m, metric_crs=crs)


def _write(result: RoadJobResult, job: RoadJob, files: RoadFiles, tell: Progress) -> None:
    from delineate.core.fileio import atomic_write_json
    from delineate.core.roads.outputs import write_debug, write_roads_overlay, write_segments

    image, over = job.images[0], files.overwrite
    tell(Stage.WRITING, 0, 1)
    if result.graph is None:
        write_segments(files.roads, result.ld, overwrite=over, source=str(Path(image).resolve()))
    else:
        result.graph.write_geojson(files.roads, overwrite=over)
        if files.gpkg:
            result.graph.write_gpkg(files.gpkg, overwrite=over)
    if files.ribbons and result.refined is not None:
        from delineate.core.roads.refine3d import write_ribbons

        write_ribbons(files.ribbons, result.refined, overwrite=over)
    if files.overlay:
        write_roads_overlay(files.overlay, image, result.lines, result.ld.grid.crs, overwrite=over,
                            assume_crs=job.assume_crs, graph=result.graph)
    if files.debug_dir:
        write_debug(result.ld, files.debug_dir)
    if files.report:
        atomic_write_json(files.report, result.report, overwrite=over)
    tell(Stage.WRITING, 1, 1)
