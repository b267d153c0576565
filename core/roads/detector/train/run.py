"""One training run from folders of tiles to an ONNX file: what ``delineate train`` does.

Find the pairs (:func:`~delineate.core.roads.detector.datasets.find_pairs`), split them
(:func:`~delineate.core.roads.detector.datasets.split_pairs`), load them at the working
resolution, train (:func:`~delineate.core.roads.detector.train.loop.train`), export to ONNX
with the contract metadata and write a JSON report next to it (``<output>.json``: settings,
tiles of each split, history per epoch, validation figures of the kept epoch).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from delineate.core.errors import InvalidInputError
from delineate.core.roads.detector.datasets import find_pairs, load_tile, split_pairs
from delineate.core.roads.detector.train.export import contract_metadata, export_onnx, verify_onnx
from delineate.core.roads.detector.train.loop import (
    Log,
    Progress,
    TrainConfig,
    TrainResult,
    check_checkpoint,
    train,
)

__all__ = ["RunResult", "default_version", "run_training"]


@dataclass(frozen=True)
class RunResult:
    """The written model and what the run measured."""

    output: Path
    report: Path
    size_bytes: int
    threshold: float
    result: TrainResult
    report_data: dict[str, Any]


def default_version() -> str:
    """The version string of a model trained now: ``roads-YYYY.MM.DD`` (UTC)."""
    return "roads-" + time.strftime("%Y.%m.%d", time.gmtime())


def run_training(paths: Iterable[str | os.PathLike[str]], output: str | os.PathLike[str],
                 config: TrainConfig, *, resolutions: Mapping[str, float] | None = None,
                 default_resolution_m: float | None = None,
                 checkpoint_dir: str | os.PathLike[str] | None = None, resume: bool = False,
                 overwrite: bool = False, version: str | None = None,
                 progress: Progress | None = None, log: Log | None = None,
                 load_progress: Callable[[int, int], None] | None = None) -> RunResult:
    """Train on the tiles under `paths` and write the ONNX model to `output`.

    Parameters
    ----------
    paths : folders
        Searched for the layouts of :func:`find_pairs`.
    output : path
        The ONNX file; ``<output>.json`` gets the report.
    config : TrainConfig
    resolutions : mapping, optional
        Source-name pattern → ground resolution in metres, for tiles without georeferencing.
    default_resolution_m : float, optional
        Ground resolution in metres of any other tile without georeferencing.
    checkpoint_dir, resume, overwrite
        As for :func:`~delineate.core.roads.detector.train.loop.train`; `overwrite` also lets
        `output` and its report be replaced.
    version : str, optional
        ``delineate.version`` of the model (default from the date).

    Raises
    ------
    InvalidInputError
        No pair, an unreadable or mismatched pair, no training tile after the split.
    OutputExistsError
        `output` exists and `overwrite` is False.
    """
    from delineate.core.fileio import atomic_write_text, check_output

    config.check()
    out = check_output(output, overwrite=overwrite)
    report_path = out.with_name(out.name + ".json")
    check_output(report_path, overwrite=overwrite)
    say = log or (lambda _m: None)
    check_checkpoint(checkpoint_dir, config, resume=resume, overwrite=overwrite)
    pairs = find_pairs(list(paths))
    train_pairs, val_pairs = split_pairs(pairs, config.val_fraction)
    if not train_pairs:
        raise InvalidInputError("no training tile left after the validation split")
    loaded = []
    every = train_pairs + val_pairs
    for i, p in enumerate(every):
        loaded.append(load_tile(p, config.resolution_m, resolutions=resolutions,
                                default_resolution_m=default_resolution_m))
        if load_progress is not None:
            load_progress(i + 1, len(every))
    train_tiles, val_tiles = loaded[:len(train_pairs)], loaded[len(train_pairs):]
    if not any(t.valid.any() for t in train_tiles):
        raise InvalidInputError("the training tiles have no valid pixels")
    say(f"{len(pairs)} tiles: {len(train_pairs)} for training, {len(val_pairs)} for validation")

    result = train(train_tiles, val_tiles, config, checkpoint_dir=checkpoint_dir, resume=resume,
                   overwrite=overwrite, progress=progress, log=log)

    sources = sorted({p.source for p in pairs})
    training = (f"RoadUNet {config.base_channels} base channels, {result.parameters} parameters; "
                f"{len(train_pairs)} tiles from {', '.join(sources)} at {config.resolution_m:g} m; "
                f"{result.epochs} epochs, {result.steps} steps of {config.batch}×{config.crop}² crops, "
                f"{result.train_seconds / 60:.1f} min, seed {config.seed}; kept epoch {result.best_epoch}"
                + (f"; clDice weight {config.topology_weight:g}" if config.topology_weight else ""))
    meta = contract_metadata(resolution_m=config.resolution_m, threshold=result.threshold,
                             version=version or default_version(), training=training)
    size = export_onnx(result.model, out, meta, overwrite=overwrite)
    check = verify_onnx(out, result.model, size=0)
    data: dict[str, Any] = {
        "output": str(out), "size_bytes": size, "metadata": meta, "config": asdict(config),
        "resolutions": dict(resolutions or {}), "default_resolution_m": default_resolution_m,
        "tiles": {"train": [p.key for p in train_pairs], "validation": [p.key for p in val_pairs]},
        "parameters": result.parameters, "normalisation": result.normalisation,
        "best_epoch": result.best_epoch, "threshold": result.threshold,
        "epochs": result.epochs, "steps": result.steps, "train_seconds": result.train_seconds,
        "validation": result.validation, "history": result.history,
        "onnx_max_abs_diff": check["max_abs_diff"],
    }
    atomic_write_text(report_path, json.dumps(data, indent=1) + "\n", overwrite=True)
    say(f"wrote {out} ({size / 1e6:.1f} MB), threshold {result.threshold:g}, report {report_path}")
    return RunResult(out, report_path, size, result.threshold, result, data)
