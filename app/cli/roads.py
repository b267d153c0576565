"""``delineate roads``: the road graph (LD → SF → SNL) or the road-segs (LD → SF) of an orthophoto.

The job itself is :func:`delineate.core.roads.run.run_road_job`, which the
service's ``road-extraction`` process runs too; this module turns options into
a :class:`~delineate.core.roads.run.RoadJob` and checks them before any work.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import click

from delineate.app.cli.options import StageProgress, input_file, note, overwrite_opt, quiet_opt
from delineate.core.fileio import check_folder, check_output
from delineate.core.parallel import default_workers
from delineate.core.raster import inspect_raster
from delineate.core.roads.job import DETECTORS, OPERATING_POINTS, road_params
from delineate.core.roads.pipeline import LINE_DETECTOR_RANGE_M, RESOLUTION_RANGE_M
from delineate.core.roads.run import Output, RoadFiles, RoadJob, run_road_job

_out = click.Path(dir_okay=False)


@click.command(short_help="Extract the road network from an orthophoto (LD → SF → SNL [→ HRA]).")
@click.argument("images", nargs=-1, required=True, type=input_file)
@click.option("-o", "--output", type=_out, required=True, help="GeoJSON file for the result.")
@click.option("--stage", type=click.Choice([o.value for o in Output]), default=Output.GRAPH.value,
              show_default=True,
              help="'graph': the linked road graph; 'segments': stop after the semantic filter.")
@click.option("--resolution", type=click.FloatRange(*RESOLUTION_RANGE_M), default=None,
              help="LD ground resolution in metres per pixel (1–8 with the learned detector, 2–8 with "
                   "the classic one); default 1 with the learned detector, 4 with the classic one.")
@click.option("--detector", default="auto", show_default=True, metavar="auto|learned|classic|PATH.onnx",
              help="Road evidence: the learned model (for images of 1.5 m or finer under auto), the "
                   "classic line detector, or a road model file.")
@click.option("--views", type=click.Choice(["1", "2", "4", "8"]), default="1", show_default=True,
              help="Learned detector: flips and quarter turns of each tile its probability is averaged "
                   "over: 8 is the better evidence, about seven times slower than 1.")
@click.option("--operating-point", "operating_point_name", type=click.Choice(OPERATING_POINTS),
              default="balanced",
              show_default=True, help="Trade completeness for correctness (conservative) or back.")
@click.option("--basic", is_flag=True, default=False,
              help="The basic linker: no focused search along dead ends (augmented SNL is the default).")
@click.option("--second-resolution", type=click.FloatRange(*LINE_DETECTOR_RANGE_M), default=None,
              help="Also delineate at this resolution (finer for narrow roads, coarser for wide ones) "
                   "and add the roads it finds branching off the network (multi-resolution).")
@click.option("--pixel-crs", default=None, metavar="CRS",
              help="CRS to assume for an image (or a LAS file) that has none (e.g. EPSG:32619, or a file "
                   "holding WKT); refused without it.")
@click.option("--dem", type=input_file, default=None,
              help="Bare-earth DEM (any CRS and resolution): refine the graph in 3-D (HRA) over all IMAGES.")
@click.option("--dsm", type=input_file, default=None,
              help="Surface model (tree tops, roofs): roads under canopy or roofs are flagged, not fitted.")
@click.option("--las", type=input_file, default=None,
              help="LAS/LAZ point cloud gridded to the DEM (ground points) and the DSM (all points) "
                   "that --dem/--dsm do not give.")
@click.option("--dem-units", type=click.Choice(["m", "ft", "us-ft"]), default=None,
              help="Vertical unit of the DEM, DSM and point cloud [default: from their CRS].")
@click.option("--ribbons", type=_out, default=None,
              help="GeoJSON file for the road ribbon polygons (needs --dem or --las).")
@click.option("--gpkg", type=_out, default=None, help="Also write the graph as a GeoPackage.")
@click.option("--report", type=_out, default=None, help="JSON file for the counts and timings.")
@click.option("--overlay", type=_out, default=None, help="PNG picture of the result on the image.")
@click.option("--reference", type=input_file, default=None,
              help="Reference road lines: evaluate the result and add the scores to --report.")
@click.option("--debug-dir", type=click.Path(file_okay=False), default=None,
              help="Write the MASK, RPATHS, road-segs and rejected segs here.")
@click.option("--workers", type=click.IntRange(1, 64), default=None,
              help="Worker processes for the tiles [default: the CPUs].")
@click.option("--tile-px", type=click.IntRange(128, 8192), default=1024, show_default=True,
              help="Tile size at the LD resolution (a multiple of 8).")
@overwrite_opt
@quiet_opt
def roads(images: tuple[str, ...], output: str, stage: str, resolution: float | None, **kw: Any) -> None:
    """Extract the roads of IMAGE (GeoTIFF/COG, 1–4 bands, 8/16-bit or float) [and refine them in 3-D].

    Usage: ``delineate roads IMAGE [MORE_IMAGES...] -o roads.geojson [--dem DEM] ...``

    The image is read at the LD resolution and turned into a MASK of light
    and dark line centres, linked by a bounded minimum spanning forest,
    parsed into RPATHS and filtered into road-segs (SRI report Appendix 1
    §4); the semantic network linker turns those into a topological road
    graph (Appendix 2). Every edge has a confidence and, where a person
    should look, dubious flags.

    With --dem or --las, the high-resolution analysis (Appendix 1 §5.1)
    monoplots the graph on the DEM, finds which of the IMAGES see each road
    (footprint, nodata, canopy from --dsm, contrast, resolution), fits the
    road ribbon's position and width over the best few, and adds z (metres)
    and attributes: width, 3-D length, gradients, surface, visibility.
    """
    _run(images, output, stage, resolution, **kw)


def _crs_arg(value: str | None) -> str | None:
    """A CRS option: as given, or the WKT text of the file it names."""
    if value is not None and Path(value).is_file():
        return Path(value).read_text(encoding="utf-8")
    return value


def _run(images: tuple[str, ...], output: str, stage: str, resolution: float | None, *, detector: str,
         views: str, operating_point_name: str,
         basic: bool, second_resolution: float | None, pixel_crs: str | None, gpkg: str | None,
         report: str | None, overlay: str | None, reference: str | None, debug_dir: str | None,
         workers: int | None, tile_px: int, overwrite: bool, quiet: bool, dem: str | None, dsm: str | None,
         las: str | None, dem_units: str | None, ribbons: str | None) -> None:
    pixel_crs = _crs_arg(pixel_crs)
    files = RoadFiles(roads=output, gpkg=gpkg, ribbons=ribbons, overlay=overlay, report=report,
                      debug_dir=debug_dir, overwrite=overwrite)
    outputs = files.paths()
    if len({p.resolve() for p in outputs}) < len(outputs):
        raise click.BadParameter("two outputs name the same file")
    for path in outputs:
        check_output(path, overwrite=overwrite)
    if debug_dir:
        check_folder(debug_dir)
    if gpkg and stage != Output.GRAPH:
        raise click.BadParameter("--gpkg needs --stage graph", param_hint="--gpkg")
    info = inspect_raster(images[0], assume_crs=pixel_crs)
    if info.grid.crs is None:
        raise click.BadParameter(f"{images[0]} has no CRS; give --pixel-crs to assume one",
                                 param_hint="IMAGE")
    _check_hra(images, stage, {"--dem": dem, "--las": las, "--dsm": dsm, "--dem-units": dem_units,
                               "--ribbons": ribbons})
    if detector not in DETECTORS and not Path(detector).is_file():
        raise click.BadParameter(f"{detector!r} is neither one of {', '.join(DETECTORS)} nor a model file",
                                 param_hint="--detector")
    params = road_params(images[0], detector=detector, point=operating_point_name, resolution_m=resolution,
                         augmented=not basic, second_resolution_m=second_resolution, assume_crs=pixel_crs)
    params = replace(params, ld=replace(params.ld, tile_px=tile_px), detector_views=int(views))
    job = RoadJob(tuple(images), params=params, output=Output(stage), assume_crs=pixel_crs, dem=dem, dsm=dsm,
                  las=las, dem_units=dem_units, reference=reference, keep_debug=debug_dir is not None)
    job.check()
    bars = StageProgress(quiet)
    try:
        result = run_road_job(job, files, workers=workers or default_workers(), progress=bars)
    finally:
        bars.close()
    if not result.lines:
        click.echo("delineate: warning: no roads found (a blank or featureless image?)", err=True)
    summary: dict[str, Any] = {"output": output, "stage": stage, "counts": result.report.get("counts"),
                               "evaluation": result.scores()}
    if result.refined is not None:
        hra = result.refined.report
        summary["hra"] = {"counts": hra["counts"], "width_m": hra["width_m"], "z_m": hra["z_m"]}
    note(json.dumps(summary), quiet=quiet)


def _check_hra(images: tuple[str, ...], stage: str, hra: dict[str, str | None]) -> None:
    """Refuse inconsistent 3-D options before any work, naming the option."""
    if hra["--dem"] is None and hra["--las"] is None:
        for name in ("--dsm", "--dem-units", "--ribbons"):
            if hra[name] is not None:
                raise click.BadParameter(f"{name} needs --dem or --las", param_hint=name)
        if len(images) > 1:
            raise click.BadParameter("more than one image needs --dem or --las (the 3-D refinement)",
                                     param_hint="IMAGES")
    elif stage != Output.GRAPH:
        raise click.BadParameter("--dem/--las need --stage graph", param_hint="--stage")
