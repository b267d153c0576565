"""The work run in QGIS's own Python, when the ``delineate`` package is importable there.

The same process declarations and runners as the service's workers
(``delineate.schemas.processes``, ``delineate.app.jobs.processes``), so a local run
checks the same bounds and writes the same files as a server would.
"""

from __future__ import annotations

import importlib
import importlib.util
import tempfile
from pathlib import Path
from typing import Any

from .client import DelineateError


def available() -> bool:
    """Whether the ``delineate`` package (with its service declarations) can be imported here."""
    try:
        return importlib.util.find_spec("delineate.schemas.processes") is not None
    except (ImportError, ValueError):
        return False


class _Context:
    """What a runner needs of a worker's job context: a folder, progress, cancel."""

    def __init__(self, process: str, outdir: Path, feedback: Any) -> None:
        from delineate.schemas.processes import PROCESSES

        self.outdir, self.tile_px, self.executor = outdir, 1024, None
        self.stages = PROCESSES[process].stages
        self.feedback, self.said = feedback, ""

    def progress(self, stage: str, done: int, total: int) -> None:
        if self.feedback is None:
            return
        if self.feedback.isCanceled():
            raise DelineateError("cancelled")
        lo, hi = self.stages.get(stage, (0, 0))
        self.feedback.setProgress(lo + (hi - lo) * (done / total if total else 1.0))
        if stage != self.said:
            self.feedback.pushInfo(str(stage))
            self.said = stage


def _problem(err: Exception) -> str:
    errors = getattr(err, "errors", None)
    if callable(errors):  # pydantic's ValidationError
        return "; ".join(f"{'.'.join(str(p) for p in e.get('loc', []))}: {e.get('msg')}" for e in errors())
    return " ".join(str(err).split()) or type(err).__name__


def run(
    process: str,
    inputs: dict[str, Any],
    files: dict[str, str],
    outputs: tuple[str, ...],
    feedback: Any = None,
) -> dict[str, bytes]:
    """Run `process` here: the outputs' bytes by name, as a server's job would give them."""
    from delineate.schemas.processes import PROCESSES

    spec = PROCESSES[process]
    try:
        checked = spec.inputs.model_validate(
            {**inputs, **{name: {"href": path} for name, path in files.items()}}
        ).model_dump()
    except ValueError as err:
        raise DelineateError(f"{process}: {_problem(err)}") from err
    for name in files:
        checked[name] = str(Path(files[name]).resolve())
    module, _, function = spec.runner.partition(":")
    runner = getattr(importlib.import_module(module), function)
    with tempfile.TemporaryDirectory(prefix="delineate-qgis-") as tmp:
        try:
            written = runner(checked, _Context(process, Path(tmp), feedback))
        except DelineateError:
            raise
        except Exception as err:  # one line, never a traceback: core's errors name the bad value
            raise DelineateError(f"{process} failed: {_problem(err)}") from err
        return {name: (Path(tmp) / written[name]).read_bytes() for name in outputs if name in written}


def trace(image: str, points: list[list[float]], resolution: float | None) -> dict[str, Any]:
    """The traced road through lon/lat `points` as a GeoJSON Feature."""
    from delineate.app.jobs.editing import trace_feature

    try:
        return dict(trace_feature(Path(image), points, resolution=resolution))
    except Exception as err:
        raise DelineateError(f"trace failed: {_problem(err)}") from err


def describe(process: str) -> dict[str, Any]:
    """The process's inputs as a server describes them (names only are used)."""
    from delineate.schemas.processes import PROCESSES

    return {"id": process, "inputs": {name: {} for name in PROCESSES[process].inputs.model_fields}}
