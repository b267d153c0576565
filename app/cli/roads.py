"""``delineate roads``: road-segs (LD → SF) from an orthophoto."""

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
from core.roads.outputs import metadata, write_debug, write_segments
from core.roads.pipeline import RESOLUTION_RANGE_M, LDParams, delineate_segments


@click.command(short_help="Extract roads from an orthophoto (LD → SF road-segs).")
@click.argument("image", type=input_file)
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True,
              help="GeoJSON file for the result.")
@click.option("--stage", type=click.Choice(["segments"]), default="segments", show_default=True,
              help="How far to go: 'segments' stops after the semantic filter (road-segs).")
@click.option("--resolution", type=click.FloatRange(*RESOLUTION_RANGE_M), default=4.0,
              show_default=True, help="LD ground resolution in metres per pixel (2–8).")
@click.option("--pixel-crs", default=None, metavar="CRS",
              help="CRS to assume for an image that has none (e.g. EPSG:32619); refused without it.")
@click.option("--debug-dir", type=click.Path(file_okay=False), default=None,
              help="Write the MASK, RPATHS, road-segs and rejected segs here.")
@click.option("--report", type=click.Path(dir_okay=False), default=None,
              help="JSON file for the per-stage counts and timings.")
@click.option("--workers", type=click.IntRange(1, 64), default=None,
              help="Worker processes for the tiles [default: the CPUs].")
@click.option("--tile-px", type=click.IntRange(128, 8192), default=1024, show_default=True,
              help="Tile size at the LD resolution.")
@overwrite_opt
@quiet_opt
def roads(image: str, output: str, stage: str, resolution: float, pixel_crs: str | None,
          debug_dir: str | None, report: str | None, workers: int | None, tile_px: int,
          overwrite: bool, quiet: bool) -> None:
    """Extract road segments from IMAGE (GeoTIFF/COG, 1–4 bands, 8/16-bit or float).

    The image is read at the LD resolution, turned into a MASK of light and
    dark line centres, linked by a bounded minimum spanning forest, parsed
    into RPATHS and filtered into road-segs (SRI report Appendix 1 §4).
    """
    check_output(output, overwrite=overwrite)
    if report:
        check_output(report, overwrite=overwrite)
    info = inspect_raster(image, assume_crs=pixel_crs)
    if info.grid.crs is None:
        raise click.BadParameter(f"{image} has no CRS; give --pixel-crs to assume one", param_hint="IMAGE")
    params = LDParams(resolution_m=resolution, tile_px=tile_px)
    bar: Any = None
    if not quiet and sys.stderr.isatty():
        bar = click.progressbar(length=1, label="LD tiles", file=sys.stderr)

    def progress(done: int, total: int) -> None:
        if bar is not None:
            bar.length = total
            bar.update(1)

    result = delineate_segments(image, params=params, assume_crs=pixel_crs,
                                workers=workers or default_workers(), keep_debug=debug_dir is not None,
                                progress=progress)
    if bar is not None:
        bar.render_finish()
    if not result.segments:
        click.echo("delineate: warning: no road segments found (a blank or featureless image?)", err=True)
    write_segments(output, result, overwrite=overwrite, source=str(Path(image).resolve()))
    if debug_dir:
        write_debug(result, debug_dir)
    if report:
        atomic_write_json(report, metadata(result, stage=stage, source=image), overwrite=overwrite)
    note(json.dumps({"output": output, "counts": result.counts,
                     "wall_s": round(result.timings["wall"], 2)}), quiet=quiet)
