"""``delineate synth``: generate a deterministic synthetic scene for testing road extraction."""

from __future__ import annotations

from pathlib import Path

import click

from delineate.app.cli.options import StageProgress, echo_json, overwrite_opt

_KINDS = ("rural", "grid", "mountain")


def _check_outdir(ctx: click.Context, param: click.Parameter, value: str) -> Path:
    path = Path(value)
    if path.exists() and not path.is_dir():
        raise click.BadParameter(f"{value} exists and is not a directory", ctx=ctx, param=param)
    return path


@click.command(short_help="Generate a synthetic scene (image, DEM, DSM, reference roads).")
@click.argument("outdir", type=click.Path(file_okay=True, dir_okay=True), callback=_check_outdir)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Random seed: same arguments, byte-identical files.")
@click.option("--kind", type=click.Choice(_KINDS), default="rural", show_default=True,
              help="rural roads, the SRI grid test pattern, or mountain switchbacks.")
@click.option("--size", type=click.IntRange(128, 20000), default=1024, show_default=True,
              help="Image pixels per side.")
@click.option("--resolution", type=click.FloatRange(0.5, 8.0), default=2.0, show_default=True,
              help="Metres per image pixel (the DEM and DSM get twice that).")
@click.option("--rgb", is_flag=True, default=False, help="Three bands instead of one (pan).")
@click.option("--erase", type=click.FloatRange(0.0, 0.6), default=0.0, show_default=True,
              help="Grid only: fraction of the grid length erased from the image.")
@overwrite_opt
@click.option("-q", "--quiet", is_flag=True, default=False,
              help="No progress on stderr (the JSON summary is still printed on stdout).")
def synth(outdir: Path, seed: int, kind: str, size: int, resolution: float, rgb: bool,
          erase: float, overwrite: bool, quiet: bool) -> None:
    """Write a synthetic scene into OUTDIR (created if needed).

    Files: image.tif (uint8, UTM 18N, north-up), dem.tif and dsm.tif (float32 metres on a grid
    of twice the pixel size), reference.geojson (the road graph), dont_evaluate.geojson and
    scene.json (what was drawn; written last). A JSON summary is printed on stdout; -q
    silences the progress lines on stderr.
    """
    from delineate.core.synth import generate_scene  # deferred: numpy, GDAL and OpenCV load here

    if erase > 0 and kind != "grid":
        raise click.BadParameter(f"--erase applies to --kind grid only, not {kind}",
                                 param_hint="'--erase'")
    progress = StageProgress(quiet)
    try:
        files = generate_scene(outdir, seed=seed, kind=kind, size=size, resolution=resolution,
                               rgb=rgb, erase=erase, overwrite=overwrite, progress=progress)
    finally:
        progress.close()
    echo_json(files.summary)
