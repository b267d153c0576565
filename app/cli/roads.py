"""``delineate roads``: the road graph (LD → SF → SNL) or the road-segs (LD → SF) of an orthophoto."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import click

from app.cli.options import input_file, note, overwrite_opt, quiet_opt
from core.fileio import atomic_write_json, check_output
from core.parallel import default_workers
from core.raster import inspect_raster
from core.roads.job import OPERATING_POINTS, extract_roads, operating_point
from core.roads.outputs import metadata, write_debug, write_roads_overlay, write_segments
from core.roads.pipeline import RESOLUTION_RANGE_M, delineate_segments

_out = click.Path(dir_okay=False)


class _Bars:
    """A progress bar per stage on stderr (only on a terminal, never with -q)."""

    def __init__(self, quiet: bool) -> None:
        self.on = not quiet and sys.stderr.isatty()
        self.bar: Any = None
        self.stage = ""

    def __call__(self, stage: str, done: int, total: int) -> None:
        if not self.on:
            return
        if stage != self.stage:
            self.close()
            self.stage = stage
            self.bar = click.progressbar(length=max(total, 1), label=stage, file=sys.stderr)
            self.bar.__enter__()
        if done:
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.__exit__(None, None, None)
            self.bar = None


@click.command(short_help="Extract the road network from an orthophoto (LD → SF → SNL).")
@click.argument("image", type=input_file)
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
              help="Also delineate at this coarser resolution and superimpose (multi-resolution).")
@click.option("--pixel-crs", default=None, metavar="CRS",
              help="CRS to assume for an image that has none (e.g. EPSG:32619); refused without it.")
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
def roads(image: str, output: str, stage: str, resolution: float, **kw: Any) -> None:
    """Extract the roads of IMAGE (GeoTIFF/COG, 1–4 bands, 8/16-bit or float).

    The image is read at the LD resolution and turned into a MASK of light
    and dark line centres, linked by a bounded minimum spanning forest,
    parsed into RPATHS and filtered into road-segs (SRI report Appendix 1
    §4); the semantic network linker turns those into a topological road
    graph (Appendix 2). Every edge has a confidence and, where a person
    should look, dubious flags.
    """
    _run(image, output, stage, resolution, **kw)


def _run(image: str, output: str, stage: str, resolution: float, *, operating_point_name: str,
         basic: bool, second_resolution: float | None, pixel_crs: str | None, gpkg: str | None,
         report: str | None, overlay: str | None, reference: str | None, debug_dir: str | None,
         workers: int | None, tile_px: int, overwrite: bool, quiet: bool) -> None:
    outputs = [p for p in (output, gpkg, report, overlay) if p]
    if len({Path(p).resolve() for p in outputs}) < len(outputs):
        raise click.BadParameter("two outputs name the same file")
    for path in outputs:
        check_output(path, overwrite=overwrite)
    if gpkg and stage != "graph":
        raise click.BadParameter("--gpkg needs --stage graph", param_hint="--gpkg")
    info = inspect_raster(image, assume_crs=pixel_crs)
    if info.grid.crs is None:
        raise click.BadParameter(f"{image} has no CRS; give --pixel-crs to assume one", param_hint="IMAGE")
    from dataclasses import replace

    params = operating_point(operating_point_name, resolution_m=resolution, augmented=not basic,
                             second_resolution_m=second_resolution)
    params = replace(params, ld=replace(params.ld, tile_px=tile_px))
    bars = _Bars(quiet)
    n_workers = workers or default_workers()
    try:
        if stage == "segments":
            ld = delineate_segments(image, params=params.ld, assume_crs=pixel_crs, workers=n_workers,
                                    keep_debug=debug_dir is not None,
                                    progress=lambda d, t: bars("LD tiles", d, t))
            lines, meta = [s.geometry for s in ld.segments], metadata(ld, stage="segments", source=image)
        else:
            result = extract_roads(image, params=params, assume_crs=pixel_crs, workers=n_workers,
                                   keep_debug=debug_dir is not None, progress=bars)
            ld = result.ld
            lines, meta = result.graph.lines(), result.graph.member()
    finally:
        bars.close()
    if not lines:
        click.echo("delineate: warning: no roads found (a blank or featureless image?)", err=True)
    scores = _evaluate(lines, ld.grid.crs, reference) if reference else None
    if stage == "segments":
        write_segments(output, ld, overwrite=overwrite, source=str(Path(image).resolve()))
    else:
        result.graph.write_geojson(output, overwrite=overwrite)
        if gpkg:
            result.graph.write_gpkg(gpkg, overwrite=overwrite)
    if overlay:
        write_roads_overlay(overlay, image, lines, ld.grid.crs, overwrite=overwrite,
                            graph=None if stage == "segments" else result.graph)
    if debug_dir:
        write_debug(ld, debug_dir)
    if report:
        atomic_write_json(report, {**meta, "evaluation": scores}, overwrite=overwrite)
    summary = {"output": output, "stage": stage, "counts": meta.get("counts"), "evaluation": scores}
    note(json.dumps(summary), quiet=quiet)


def _evaluate(lines: list[Any], crs: Any, reference: str) -> dict[str, Any]:
    from core.evaluation.report import evaluate
    from core.vector import read_lines, reproject

    ref = read_lines(reference)
    rep = evaluate(lines, reproject(ref.geometries, ref.crs, crs), tolerance_m=8.0)
    return {"completeness": rep.completeness, "correctness": rep.correctness, "quality": rep.quality,
            "apls": rep.apls.apls if rep.apls is not None else None, "tolerance_m": 8.0}
