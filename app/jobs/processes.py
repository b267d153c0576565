"""What each process does in a worker: core's functions on the checked inputs, files out.

A runner gets the job's inputs (hrefs already resolved to paths) and a
:class:`~delineate.app.jobs.worker.JobContext` (the output folder, progress, the tile
executor) and returns ``{output name: file name}``. Core modules are
imported inside the runners, so that the API process never loads them. Each
process is declared once, with its inputs, outputs, stages and runner, in
:data:`delineate.schemas.processes.PROCESSES`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Any

from delineate.app.jobs.documents import GRAPH_FILE

if TYPE_CHECKING:
    from delineate.app.jobs.worker import JobContext

def run_road_extraction(inputs: dict[str, Any], ctx: JobContext) -> dict[str, str]:
    """The road job (:func:`delineate.core.roads.run.run_road_job`), then the viewer's products."""
    from delineate.app.jobs.products import write_road_products
    from delineate.core.roads.job import road_params
    from delineate.core.roads.run import RoadFiles, RoadJob, run_road_job
    from delineate.core.stages import Stage

    image = inputs["image"]
    params = road_params(
        image,
        detector=inputs.get("detector", "auto"),
        point=inputs["operating_point"],
        resolution_m=inputs.get("resolution"),
        augmented=inputs.get("augmented", True),
        second_resolution_m=inputs.get("second_resolution"),
    )
    params = replace(params, ld=replace(params.ld, tile_px=ctx.tile_px),
                     detector_views=inputs.get("views", 1))
    job = RoadJob(
        (image, *inputs.get("images", [])),
        params=params,
        dem=inputs.get("dem"),
        dsm=inputs.get("dsm"),
        dem_units=inputs.get("dem_units"),
        reference=inputs.get("reference"),
    )
    # the outputs are GIS layers (edges, vertices); the topological graph, both in one file, is
    # kept beside them for the graph and editing endpoints (GRAPH_FILE)
    names = {"roads": "roads.geojson", "vertices": "vertices.geojson", "report": "report.json",
             "overlay": "overlay.png"}
    if job.refines:
        names["ribbons"] = "ribbons.geojson"
    out = ctx.outdir
    files = RoadFiles(roads=out / GRAPH_FILE, report=out / names["report"],
                      overlay=out / names["overlay"], ribbons=out / names["ribbons"] if job.refines else None)
    result = run_road_job(job, files, workers=1, executor=ctx.executor, progress=ctx.progress)
    assert result.roads is not None and result.graph is not None
    result.graph.write_layer(out / names["roads"], "edges", overwrite=True)
    result.graph.write_layer(out / names["vertices"], "vertices", overwrite=True)
    # the viewer's display products, still within the stage of writing the outputs
    write_road_products(
        out, image, result.roads, result.graph, reference=inputs.get("reference"),
        evaluation=result.evaluation,
    )
    ctx.progress(Stage.WRITING, 1, 1)
    return names


def run_stereo_matching(inputs: dict[str, Any], ctx: JobContext) -> dict[str, str]:
    """Certified matches (+ dense disparity); matches, disparity, overlay."""
    import numpy as np

    from delineate.core.fileio import atomic_write_json
    from delineate.core.stages import Stage
    from delineate.core.stereo import StereoParams, run_stereo, write_disparity, write_stereo_overlay

    ctx.progress(Stage.MATCHING, 0, 1)
    fundamental = inputs.get("fundamental")
    f = None if fundamental is None else np.asarray(fundamental, float).reshape(3, 3)
    params = StereoParams(n_matches=inputs.get("matches", "auto"))
    result = run_stereo(inputs["left"], inputs["right"], fundamental=f, params=params,
                        dense=inputs.get("dense", True))
    ctx.progress(Stage.MATCHING, 1, 1)
    ctx.progress(Stage.WRITING, 0, 1)
    atomic_write_json(ctx.outdir / "matches.json", result.document())
    files = {"matches": "matches.json"}
    if inputs.get("dense", True):
        write_disparity(ctx.outdir / "disparity.tif", result)
        files["disparity"] = "disparity.tif"
    write_stereo_overlay(ctx.outdir / "overlay.png", result)
    files["overlay"] = "overlay.png"
    ctx.progress(Stage.WRITING, 1, 1)
    return files


def run_evaluation(inputs: dict[str, Any], ctx: JobContext) -> dict[str, str]:
    """Scores of a derived network against a reference; report, overlay."""
    from delineate.core.evaluation.report import evaluate_files
    from delineate.core.fileio import atomic_write_bytes, atomic_write_json
    from delineate.core.stages import Stage

    ctx.progress(Stage.EVALUATION, 0, 1)
    report = evaluate_files(
        inputs["derived"],
        inputs["reference"],
        tolerance_m=inputs["tolerance"],
        dont_evaluate=inputs.get("dont_evaluate"),
        apls_snap_m=inputs["apls_snap"],
    )
    ctx.progress(Stage.EVALUATION, 1, 1)
    ctx.progress(Stage.WRITING, 0, 1)
    atomic_write_json(ctx.outdir / "report.json", report.to_dict())
    files = {"report": "report.json"}
    if report.match is not None:
        from delineate.core.evaluation.overlay import overlay_png, render_overlay
        from delineate.core.vector import write_geojson

        pieces = report.match.pieces()
        assert report.inputs.metric_crs is not None
        write_geojson(ctx.outdir / "pieces.geojson", pieces.features(), crs=report.inputs.metric_crs)
        files["pieces"] = "pieces.geojson"
        png = overlay_png(render_overlay(pieces, crs=report.inputs.metric_crs, report=report))
        atomic_write_bytes(ctx.outdir / "overlay.png", png)
        files["overlay"] = "overlay.png"
    ctx.progress(Stage.WRITING, 1, 1)
    return files
