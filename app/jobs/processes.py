"""What each process does in a worker: core's functions on the checked inputs, files out.

A runner gets the job's inputs (hrefs already resolved to paths) and a
:class:`~delineate.app.jobs.worker.JobContext` (the output folder, progress, the tile
executor) and returns ``{output name: file name}``. Core modules are
imported inside the runners: the API process never loads them, and a process
whose core module is not there yet fails its jobs with a clear message.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from delineate.app.jobs.worker import JobContext

Runner = Callable[[dict[str, Any], "JobContext"], dict[str, str]]


def run_road_extraction(inputs: dict[str, Any], ctx: JobContext) -> dict[str, str]:
    """LD → SF → SNL (+ HRA with a DEM); roads, report, overlay (+ ribbons)."""
    from delineate.app.jobs.products import write_road_products
    from delineate.core.fileio import atomic_write_json
    from delineate.core.roads.job import extract_roads, operating_point
    from delineate.core.roads.outputs import write_roads_overlay

    image = inputs["image"]
    params = operating_point(
        inputs["operating_point"],
        resolution_m=inputs["resolution"],
        augmented=inputs.get("augmented", True),
        second_resolution_m=inputs.get("second_resolution"),
    )
    params = replace(params, ld=replace(params.ld, tile_px=ctx.tile_px))
    result = extract_roads(image, params=params, workers=1, executor=ctx.executor, progress=ctx.progress)
    graph, files = result.graph, {}
    if inputs.get("dem"):
        ctx.progress("3-D refinement", 0, 1)
        from delineate.core.roads.refine3d import refine_3d, write_ribbons

        refined = refine_3d(
            graph, [image, *inputs.get("images", [])], dem=inputs["dem"], dsm=inputs.get("dsm")
        )
        graph = refined.graph
        write_ribbons(ctx.outdir / "ribbons.geojson", refined)
        files["ribbons"] = "ribbons.geojson"
        ctx.progress("3-D refinement", 1, 1)
    evaluation = None
    if inputs.get("reference"):
        ctx.progress("evaluation", 0, 1)
        from delineate.core.evaluation.report import evaluate
        from delineate.core.vector import read_lines, reproject

        ref = read_lines(inputs["reference"])
        evaluation = evaluate(
            graph.lines(),
            reproject(ref.geometries, ref.crs, graph.crs),
            tolerance_m=8.0,
            metric_crs=graph.crs,
        )
        ctx.progress("evaluation", 1, 1)
    ctx.progress("writing outputs", 0, 2)
    graph.write_geojson(ctx.outdir / "roads.geojson")
    write_roads_overlay(ctx.outdir / "overlay.png", image, graph.lines(), result.ld.grid.crs, graph=graph)
    report = {**graph.member(), "evaluation": evaluation.to_dict() if evaluation is not None else None}
    atomic_write_json(ctx.outdir / "report.json", report)
    ctx.progress("writing outputs", 1, 2)
    write_road_products(
        ctx.outdir, image, result, graph, reference=inputs.get("reference"), evaluation=evaluation
    )
    ctx.progress("writing outputs", 2, 2)
    return {"roads": "roads.geojson", "report": "report.json", "overlay": "overlay.png", **files}


def run_stereo_matching(inputs: dict[str, Any], ctx: JobContext) -> dict[str, str]:
    """Certified matches (+ dense disparity); matches, disparity, overlay."""
    import importlib

    from delineate.core.errors import CoreError

    try:  # core.stereo is written alongside; until it has its API the process fails its jobs clearly
        stereo: Any = importlib.import_module("delineate.core.stereo")
        run_stereo, write_disparity = stereo.run_stereo, stereo.write_disparity
        write_stereo_overlay = getattr(stereo, "write_stereo_overlay", None)  # the picture is optional
    except (ImportError, AttributeError) as err:
        raise CoreError(f"stereo matching is not available in this version: {err}") from err
    import numpy as np

    from delineate.core.fileio import atomic_write_json

    ctx.progress("matching", 0, 1)
    fundamental = inputs.get("fundamental")
    f = None if fundamental is None else np.asarray(fundamental, float).reshape(3, 3)
    result = run_stereo(inputs["left"], inputs["right"], fundamental=f, dense=inputs.get("dense", True))
    ctx.progress("matching", 1, 1)
    ctx.progress("writing outputs", 0, 1)
    atomic_write_json(ctx.outdir / "matches.json", result.document())
    files = {"matches": "matches.json"}
    if inputs.get("dense", True):
        write_disparity(ctx.outdir / "disparity.tif", result)
        files["disparity"] = "disparity.tif"
    if write_stereo_overlay is not None:
        write_stereo_overlay(ctx.outdir / "overlay.png", result)
        files["overlay"] = "overlay.png"
    ctx.progress("writing outputs", 1, 1)
    return files


def run_evaluation(inputs: dict[str, Any], ctx: JobContext) -> dict[str, str]:
    """Scores of a derived network against a reference; report, overlay."""
    from delineate.core.evaluation.report import evaluate_files
    from delineate.core.fileio import atomic_write_bytes, atomic_write_json

    ctx.progress("evaluation", 0, 1)
    report = evaluate_files(
        inputs["derived"],
        inputs["reference"],
        tolerance_m=inputs["tolerance"],
        dont_evaluate=inputs.get("dont_evaluate"),
        apls_snap_m=inputs["apls_snap"],
    )
    ctx.progress("evaluation", 1, 1)
    ctx.progress("writing outputs", 0, 1)
    atomic_write_json(ctx.outdir / "report.json", report.to_dict())
    files = {"report": "report.json"}
    if report.match is not None:
        from delineate.core.evaluation.overlay import overlay_png, render_overlay

        png = overlay_png(render_overlay(report.match.pieces(), crs=report.inputs.metric_crs, report=report))
        atomic_write_bytes(ctx.outdir / "overlay.png", png)
        files["overlay"] = "overlay.png"
    ctx.progress("writing outputs", 1, 1)
    return files


RUNNERS: dict[str, Runner] = {
    "road-extraction": run_road_extraction,
    "stereo-matching": run_stereo_matching,
    "evaluation": run_evaluation,
}

#: Share of the progress bar each stage fills, per process (in order).
STAGES: dict[str, dict[str, tuple[int, int]]] = {
    "road-extraction": {
        "LD tiles": (2, 60),
        "LD tiles (coarse)": (60, 70),
        "linking": (70, 85),
        "3-D refinement": (85, 92),
        "evaluation": (92, 95),
        "writing outputs": (95, 100),
    },
    "stereo-matching": {"matching": (2, 90), "writing outputs": (90, 100)},
    "evaluation": {"evaluation": (2, 90), "writing outputs": (90, 100)},
}
