"""``delineate roads``: the road graph (LD → SF → SNL) or the road-segs (LD → SF) of an orthophoto.

With ``--dem`` (or ``--las``) the graph is refined by the high-resolution
analysis (:func:`delineate.core.roads.refine3d.refine_3d`) over every image given: 3-D
centre lines with z in metres, fitted widths and road attributes, and
optionally the ribbon polygons (``--ribbons``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from delineate.app.cli.options import StageProgress, input_file, note, overwrite_opt, quiet_opt
from delineate.core.fileio import atomic_write_json, check_folder, check_output
from delineate.core.parallel import default_workers
from delineate.core.raster import inspect_raster
from delineate.core.roads.job import OPERATING_POINTS, extract_roads, operating_point
from delineate.core.roads.outputs import metadata, write_debug, write_roads_overlay, write_segments
from delineate.core.roads.pipeline import RESOLUTION_RANGE_M, delineate_segments

_out = click.Path(dir_okay=False)


@click.command(short_help="Extract the road network from an orthophoto (LD → SF → SNL [→ HRA]).")
@click.argument("images", nargs=-1, required=True, type=input_file)
@click.option("-o", "--output", type=_out, required=True, help="GeoJSON file for the result.")
@click.option("--stage", type=click.Choice(["graph", "segments"]), default="graph", show_default=True,
              help="'graph': the linked road graph; 'segments': stop after the semantic filter.")
@click.option("--resolution", type=click.FloatRange(*RESOLUTION_RANGE_M), default=4.0,
              show_default=True, help="LD ground resolution in metres per pixel (2–8).")
@click.option("--operating-point", "operating_point_name", type=click.Choice(OPERATING_POINTS),
              default="balanced",
              show_default=True, help="Trade completeness for correctness (conservative) or back.")
@click.option("--basic", is_flag=True, default=False,
              help="The basic linker: no focused search along dead ends (augmented SNL is the default).")
@click.option("--second-resolution", type=click.FloatRange(*RESOLUTION_RANGE_M), default=None,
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
def roads(images: tuple[str, ...], output: str, stage: str, resolution: float, **kw: Any) -> None:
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


def _check_hra(images: tuple[str, ...], stage: str, hra: dict[str, Any], ribbons: str | None,
               pixel_crs: str | None) -> bool:
    """Whether the HRA runs; refuse inconsistent options and bad elevation inputs before any work."""
    on = hra["dem"] is not None or hra["las"] is not None
    if not on:
        for name, value in (("--dsm", hra["dsm"]), ("--dem-units", hra["dem_units"]), ("--ribbons", ribbons)):
            if value is not None:
                raise click.BadParameter(f"{name} needs --dem or --las", param_hint=name)
        if len(images) > 1:
            raise click.BadParameter("more than one image needs --dem or --las (the 3-D refinement)",
                                     param_hint="IMAGES")
        return False
    if stage != "graph":
        raise click.BadParameter("--dem/--las need --stage graph", param_hint="--stage")
    from delineate.core.roads.refine3d import check_inputs

    check_inputs(images, assume_crs=pixel_crs, **hra)
    return True


def _run(images: tuple[str, ...], output: str, stage: str, resolution: float, *, operating_point_name: str,
         basic: bool, second_resolution: float | None, pixel_crs: str | None, gpkg: str | None,
         report: str | None, overlay: str | None, reference: str | None, debug_dir: str | None,
         workers: int | None, tile_px: int, overwrite: bool, quiet: bool, dem: str | None, dsm: str | None,
         las: str | None, dem_units: str | None, ribbons: str | None) -> None:
    image = images[0]
    pixel_crs = _crs_arg(pixel_crs)
    outputs = [p for p in (output, gpkg, report, overlay, ribbons) if p]
    if len({Path(p).resolve() for p in outputs}) < len(outputs):
        raise click.BadParameter("two outputs name the same file")
    for path in outputs:
        check_output(path, overwrite=overwrite)
    if debug_dir:
        check_folder(debug_dir)
    if gpkg and stage != "graph":
        raise click.BadParameter("--gpkg needs --stage graph", param_hint="--gpkg")
    info = inspect_raster(image, assume_crs=pixel_crs)
    if info.grid.crs is None:
        raise click.BadParameter(f"{image} has no CRS; give --pixel-crs to assume one", param_hint="IMAGE")
    refine = _check_hra(images, stage, {"dem": dem, "dsm": dsm, "las": las, "dem_units": dem_units},
                        ribbons, pixel_crs)
    from dataclasses import replace

    params = operating_point(operating_point_name, resolution_m=resolution, augmented=not basic,
                             second_resolution_m=second_resolution)
    params = replace(params, ld=replace(params.ld, tile_px=tile_px))
    bars = StageProgress(quiet)
    n_workers = workers or default_workers()
    refined = None
    try:
        if stage == "segments":
            ld = delineate_segments(image, params=params.ld, assume_crs=pixel_crs, workers=n_workers,
                                    keep_debug=debug_dir is not None,
                                    progress=lambda d, t: bars("LD tiles", d, t))
            lines, meta = [s.geometry for s in ld.segments], metadata(ld, stage="segments", source=image)
        else:
            result = extract_roads(image, params=params, assume_crs=pixel_crs, workers=n_workers,
                                   keep_debug=debug_dir is not None, progress=bars)
            ld, graph = result.ld, result.graph
            if refine:
                from delineate.core.roads.refine3d import refine_3d

                bars("HRA", 0, 1)
                refined = refine_3d(graph, list(images), dem=dem, dsm=dsm, las=las, dem_units=dem_units,
                                    assume_crs=pixel_crs)
                bars("HRA", 1, 1)
                graph = refined.graph
            lines, meta = graph.lines(), graph.member()
    finally:
        bars.close()
    if not lines:
        click.echo("delineate: warning: no roads found (a blank or featureless image?)", err=True)
    scores = _evaluate(lines, ld.grid.crs, reference) if reference else None
    if stage == "segments":
        write_segments(output, ld, overwrite=overwrite, source=str(Path(image).resolve()))
    else:
        graph.write_geojson(output, overwrite=overwrite)
        if gpkg:
            graph.write_gpkg(gpkg, overwrite=overwrite)
        if ribbons and refined is not None:
            from delineate.core.roads.refine3d import write_ribbons

            write_ribbons(ribbons, refined, overwrite=overwrite)
    if overlay:
        write_roads_overlay(overlay, image, lines, ld.grid.crs, overwrite=overwrite, assume_crs=pixel_crs,
                            graph=None if stage == "segments" else graph)
    if debug_dir:
        write_debug(ld, debug_dir)
    extra = {"hra": refined.report} if refined is not None else {}
    if report:
        atomic_write_json(report, {**meta, "evaluation": scores, **extra}, overwrite=overwrite)
    summary = {"output": output, "stage": stage, "counts": meta.get("counts"), "evaluation": scores}
    if refined is not None:
        summary["hra"] = {"counts": refined.report["counts"], "width_m": refined.report["width_m"],
                          "z_m": refined.report["z_m"]}
    note(json.dumps(summary), quiet=quiet)


def _evaluate(lines: list[Any], crs: Any, reference: str) -> dict[str, Any]:
    from delineate.core.evaluation.report import evaluate
    from delineate.core.vector import read_lines, reproject

    ref = read_lines(reference)
    rep = evaluate(lines, reproject(ref.geometries, ref.crs, crs), tolerance_m=8.0)
    return {"completeness": rep.completeness, "correctness": rep.correctness, "quality": rep.quality,
            "apls": rep.apls.apls if rep.apls is not None else None, "tolerance_m": 8.0}
