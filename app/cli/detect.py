"""``delineate detect``: the road probability of an orthophoto from a learned model, as a GeoTIFF.

The work is :func:`delineate.core.roads.detector.write_road_probability`;
this module checks the options, the output and the model before any tile.
"""

from __future__ import annotations

import json
from pathlib import Path

import click

from delineate.app.cli.options import StageProgress, input_file, note, overwrite_opt, quiet_opt
from delineate.core.stages import Stage

_out = click.Path(dir_okay=False)


@click.command(short_help="Road probability of an orthophoto from a learned model (ONNX), as a GeoTIFF.")
@click.argument("image", type=input_file)
@click.option("-o", "--output", type=_out, required=True, help="GeoTIFF file for the probability.")
@click.option("--model", "model_path", type=input_file, default=None, metavar="PATH.onnx",
              help="A road model (ONNX, the detector contract) [default: the shipped model].")
@click.option("--dtype", type=click.Choice(["uint8", "float32"]), default="uint8", show_default=True,
              help="uint8: probability × 255 (0–255); float32: the probability in [0, 1].")
@click.option("--resolution", type=click.FloatRange(0.05, 100.0), default=None,
              help="Metres per output pixel (e.g. LD's 4) [default: the model's working resolution]; "
                   "the model still runs at its own.")
@click.option("--pixel-crs", default=None, metavar="CRS",
              help="CRS to assume for an image that has none (e.g. EPSG:32619, or a file holding WKT).")
@click.option("--workers", type=click.IntRange(1, 64), default=1, show_default=True,
              help="Worker processes for the tiles (the CPUs are shared among them).")
@click.option("--tile-px", type=click.IntRange(128, 8192), default=1024, show_default=True,
              help="Tile size at the model's resolution, pixels.")
@click.option("--views", type=click.Choice(["1", "2", "4", "8"]), default="1", show_default=True,
              help="Flips and quarter turns of each tile the model is averaged over: 8 is the better "
                   "evidence, about seven times slower than 1.")
@overwrite_opt
@quiet_opt
def detect(image: str, output: str, model_path: str | None, dtype: str, resolution: float | None,
           pixel_crs: str | None, workers: int, tile_px: int, views: str, overwrite: bool,
           quiet: bool) -> None:
    """Write the road probability of IMAGE (GeoTIFF/COG, 1 or 3–4 bands, any depth) to a GeoTIFF.

    Usage: ``delineate detect IMAGE -o prob.tif [--model PATH.onnx]``

    The image is read at the model's working resolution (resampled on read),
    cut into tiles with context and blended seams, and each tile's road
    probability computed by the model with ONNX Runtime, averaged over its
    flips and quarter turns (``--views``). The output has one
    band on a north-up metric grid (the image's own CRS when projected, else
    its UTM zone), with an internal mask of the image's valid pixels; it
    appears only when complete.
    """
    from delineate.core.fileio import check_output
    from delineate.core.raster import inspect_raster, target_grid
    from delineate.core.roads.detector import load_model, write_road_probability

    if pixel_crs is not None and Path(pixel_crs).is_file():
        pixel_crs = Path(pixel_crs).read_text(encoding="utf-8")
    if Path(output).resolve() == Path(image).resolve():
        raise click.BadParameter("the output would replace the image", param_hint="-o")
    check_output(output, overwrite=overwrite)
    info = inspect_raster(image, assume_crs=pixel_crs)
    if info.grid.crs is None:
        raise click.BadParameter(f"{image} has no CRS; give --pixel-crs to assume one", param_hint="IMAGE")
    model = load_model(model_path, threads=max(1, _cpus() // workers))
    grid = target_grid(info, resolution) if resolution is not None else None
    bars = StageProgress(quiet)
    try:
        report = write_road_probability(image, output, model=model, grid=grid, dtype=dtype,
                                        overwrite=overwrite, tile_px=tile_px, assume_crs=pixel_crs,
                                        workers=workers, views=int(views),
                                        progress=lambda d, t: bars(Stage.DETECTION, d, t))
    finally:
        bars.close()
    summary = {"output": output, "model": report.model.to_dict(), "counts": report.counts,
               "timings_s": report.to_dict()["timings_s"]}
    note(json.dumps(summary), quiet=quiet)


def _cpus() -> int:
    from delineate.core.parallel import default_workers

    return default_workers()
