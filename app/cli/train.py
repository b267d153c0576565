"""``delineate train``: train a road detector on labelled tiles and write it as ONNX.

Needs the ``train`` extra (PyTorch and onnx): ``pip install 'delineate[train]'``.
"""

from __future__ import annotations

import importlib.util
import os
import tempfile
from pathlib import Path

import click

from delineate.app.cli.options import StageProgress, note, overwrite_opt, quiet_opt

_folder = click.Path(exists=True, file_okay=False, readable=True)

#: the modules of the ``train`` extra
_EXTRA = ("torch", "onnx")


def _check_extra() -> None:
    """Refuse to start without the ``train`` extra, in one line."""
    missing = [m for m in _EXTRA if importlib.util.find_spec(m) is None]
    if missing:
        raise click.ClickException(f"training needs {' and '.join(missing)}, not installed here: "
                                   "pip install 'delineate[train]'")


def _check(epochs: int | None, minutes: float | None, tile_resolution_m: float | None,
           checkpoint_dir: str | None, resume: bool) -> None:
    if epochs is not None and epochs < 1:
        raise click.BadParameter(f"must be at least 1, got {epochs}", param_hint="--epochs")
    if minutes is not None and not minutes > 0:
        raise click.BadParameter(f"must be a positive number of minutes, got {minutes:g}",
                                 param_hint="--minutes")
    if tile_resolution_m is not None and not tile_resolution_m > 0:
        raise click.BadParameter(f"must be a positive number of metres, got {tile_resolution_m:g}",
                                 param_hint="--tile-resolution")
    if resume:
        if checkpoint_dir is None:
            raise click.BadParameter("needs --checkpoint-dir", param_hint="--resume")
        from delineate.core.roads.detector.train.loop import CHECKPOINT

        if not (Path(checkpoint_dir) / CHECKPOINT).is_file():
            raise click.BadParameter(f"no {CHECKPOINT} in {checkpoint_dir} to resume "
                                     "(leave out --resume to start a new run there)",
                                     param_hint="--resume")


@click.command("train")
@click.argument("tiles", nargs=-1, required=True, type=_folder)
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False, writable=True),
              help="The ONNX model to write; its report goes to OUTPUT.json.")
@click.option("--resolution", "resolution_m", type=float, default=1.0, show_default=True,
              help="Working resolution of the model, in metres per pixel.")
@click.option("--tile-resolution", "tile_resolution_m", type=float, default=None,
              help="Ground resolution (m/px) of tiles without georeferencing.")
@click.option("--source-resolution", multiple=True, metavar="NAME=METRES",
              help="Ground resolution (m/px) of one source's tiles without georeferencing "
                   "(NAME is a folder name or a pattern: 'cil*=0.45'); repeatable.")
@click.option("--synthetic", type=click.IntRange(0, 1000), default=0, show_default=True, metavar="N",
              help="Add N rendered scenes of `delineate synth` with their road masks to the tiles "
                   "(source 'synthetic'); the shipped model used none.")
@click.option("--epochs", type=int, default=None, help="Stop after this many epochs.")
@click.option("--minutes", type=float, default=None,
              help="Stop after this much training time (default 60 when --epochs is not given).")
@click.option("--batch", type=int, default=8, show_default=True, help="Crops per step.")
@click.option("--crop", type=int, default=256, show_default=True,
              help="Side of a training crop in pixels (a multiple of 16).")
@click.option("--base-channels", type=int, default=16, show_default=True,
              help="Channels of the U-Net's top level.")
@click.option("--lr", type=float, default=1e-3, show_default=True, help="Peak learning rate.")
@click.option("--topology-weight", type=click.FloatRange(0.0, 1.0, max_open=True), default=0.0,
              show_default=True,
              help="Weight of the soft clDice term (road connectivity) in the loss; 0 leaves it out.")
@click.option("--val-fraction", type=float, default=0.12, show_default=True,
              help="Share of each source's tiles held out for validation.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of weights and crops.")
@click.option("--threads", type=int, default=2, show_default=True, help="PyTorch threads.")
@click.option("--checkpoint-dir", type=click.Path(file_okay=False), default=None,
              help="Write last.pt here after every epoch.")
@click.option("--resume", is_flag=True, default=False,
              help="Continue the run saved in --checkpoint-dir (with the same settings).")
@click.option("--model-version", default=None,
              help="delineate.version written in the model (default roads-YYYY.MM.DD).")
@overwrite_opt
@quiet_opt
def train(tiles: tuple[str, ...], output: str, resolution_m: float, tile_resolution_m: float | None,
          source_resolution: tuple[str, ...], synthetic: int, epochs: int | None,
          minutes: float | None, batch: int, crop: int, base_channels: int, lr: float,
          topology_weight: float, val_fraction: float, seed: int, threads: int,
          checkpoint_dir: str | None, resume: bool, model_version: str | None, overwrite: bool,
          quiet: bool) -> None:
    """Train a road detector on the labelled tiles under TILES (folders) and write it to OUTPUT.

    Layouts found at any depth: images/ + masks/ with the same file names, DeepGlobe
    *_sat.jpg + *_mask.png, Massachusetts Roads train/ + train_labels/ (under tiff/ or png/).
    --synthetic N renders N scenes of Delineate's generator into a temporary folder and adds
    them (the same N, the same tiles).
    A fixed share of each source is held out for validation; the epoch with the best
    validation pixel F1 is kept and the threshold with the best F1 written in the model.
    Every input is checked before training starts; a line per epoch goes to stderr (and a
    progress bar on a terminal). OUTPUT is written only at the end, whole: an interrupted
    run leaves no model, and with --checkpoint-dir it continues with --resume.
    """
    _check_extra()
    _check(epochs, minutes, tile_resolution_m, checkpoint_dir, resume)
    from delineate.core.roads.detector.datasets import parse_source_resolutions
    from delineate.core.roads.detector.train.loop import CHECKPOINT, TrainConfig
    from delineate.core.roads.detector.train.run import run_training

    resolutions = parse_source_resolutions(source_resolution)
    config = TrainConfig(resolution_m=resolution_m, epochs=epochs,
                         minutes=minutes if minutes is not None or epochs is not None else 60.0,
                         batch=batch, crop=crop, val_fraction=val_fraction, seed=seed,
                         base_channels=base_channels, lr=lr, threads=threads,
                         topology_weight=topology_weight)
    config.check()
    bars = StageProgress(quiet)

    def log(message: str) -> None:
        bars.close_bar()
        note(message, quiet=quiet)

    scratch = tempfile.TemporaryDirectory(prefix="delineate-train-") if synthetic else None
    try:
        if scratch is not None:
            from delineate.core.roads.detector.train.synthetic import write_synthetic_tiles

            write_synthetic_tiles(scratch.name, synthetic,
                                  progress=lambda done, total: bars("rendering synthetic scenes",
                                                                     done, total))
            tiles = (*tiles, scratch.name)
        run = run_training(
            tiles, output, config, resolutions=resolutions, default_resolution_m=tile_resolution_m,
            checkpoint_dir=checkpoint_dir, resume=resume, overwrite=overwrite, version=model_version,
            progress=bars, log=log,
            load_progress=lambda done, total: bars("reading tiles", done, total))
    except KeyboardInterrupt:
        bars.close()
        hint = ""
        if checkpoint_dir is not None and (Path(checkpoint_dir) / CHECKPOINT).is_file():
            hint = f"; continue from the last finished epoch with --resume --checkpoint-dir {checkpoint_dir}"
        note(f"no model written{hint}", quiet=quiet)
        raise
    finally:
        bars.close()
        if scratch is not None:
            scratch.cleanup()
    if not quiet:
        val = run.result.validation.get("all", {})
        th = f"{run.threshold:.2f}"
        pix = val.get("pixel", {}).get(th, {}).get("f1")
        cl = val.get("centerline", {}).get(th, {}).get("f1")
        figures = (f"validation pixel F1 {pix:.3f}, centre-line F1 {cl:.3f} at threshold {th}"
                   if pix is not None and cl is not None else "no validation tiles")
        click.echo(f"{os.fspath(run.output)}: {run.size_bytes / 1e6:.1f} MB, epoch "
                   f"{run.result.best_epoch} of {run.result.epochs}, {figures}")
