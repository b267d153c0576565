"""One process run in this Python, without a server: what the QGIS plugin runs for a local run.

::

    python -m delineate.app.jobs.standalone REQUEST.json OUTDIR

``REQUEST.json`` is one of

* ``{"process": ID, "inputs": {...}, "files": {NAME: PATH}}`` — a process of
  :data:`~delineate.schemas.processes.PROCESSES`, its inputs checked against the same
  declaration as a server's and run by the same runner, writing its outputs into ``OUTDIR``;
* ``{"trace": {"image": PATH, "points": [[lon, lat], ...], "resolution": M or null}}`` — the
  least-cost road through the points (the service's ``/v1/trace``);
* ``{"describe": ID}`` — the names of the process's inputs.

It prints one JSON object per line on standard output: ``{"progress": PERCENT, "stage": NAME}``
while the work runs (the process's progress bands, as a server's job reports them), then one
result, ``{"outputs": {NAME: FILE}}`` (files in ``OUTDIR``), ``{"feature": GEOJSON}`` or
``{"inputs": [NAME, ...]}``, and exits 0. A bad request or input prints ``{"error": ONE LINE}``
and exits 2; a failure of the work prints ``{"error": ONE LINE}``, its traceback on standard
error, and exits 1. SIGTERM stops the work (exit 143) and leaves ``OUTDIR`` to the caller.

Running the work in a process of its own keeps delineate's libraries (NumPy, GDAL, GEOS and PROJ
of its wheels) out of the QGIS process, whose own builds of those libraries would clash with them.
"""

from __future__ import annotations

import importlib
import json
import sys
import traceback
from pathlib import Path
from typing import Any

from delineate.core.errors import CoreError, InvalidInputError


def _say(**message: Any) -> None:
    sys.stdout.write(json.dumps(message) + "\n")
    sys.stdout.flush()


def _one_line(err: BaseException) -> str:
    errors = getattr(err, "errors", None)
    if callable(errors):  # pydantic's ValidationError
        return "; ".join(f"{'.'.join(str(p) for p in e.get('loc', []))}: {e.get('msg')}" for e in errors())
    return " ".join(str(err).split()) or type(err).__name__


class _Context:
    """A runner's job context: the output folder, progress as JSON lines, no tile executor."""

    def __init__(self, process: str, outdir: Path) -> None:
        from delineate.schemas.processes import PROCESSES

        self.outdir, self.tile_px, self.executor = outdir, 1024, None
        self.bands = PROCESSES[process].stages
        self.percent = 0

    def progress(self, stage: str, done: int, total: int) -> None:
        lo, hi = self.bands.get(stage, (self.percent, self.percent))
        self.percent = max(self.percent, int(lo + (hi - lo) * (done / total if total else 1.0)))
        _say(progress=min(self.percent, 99), stage=str(stage))


def _process(request: dict[str, Any], outdir: Path) -> dict[str, Any]:
    from delineate.schemas.processes import PROCESSES

    process = str(request.get("process"))
    if process not in PROCESSES:
        raise InvalidInputError(f"no process {process!r} (there are {', '.join(sorted(PROCESSES))})")
    spec = PROCESSES[process]
    files = {str(k): str(v) for k, v in dict(request.get("files") or {}).items()}
    try:
        checked = spec.inputs.model_validate(
            {**dict(request.get("inputs") or {}), **{name: {"href": path} for name, path in files.items()}}
        ).model_dump()
    except ValueError as err:
        raise InvalidInputError(f"{process}: {_one_line(err)}") from err
    for name, path in files.items():
        checked[name] = str(Path(path).resolve())
    module, _, function = spec.runner.partition(":")
    runner = getattr(importlib.import_module(module), function)
    outdir.mkdir(parents=True, exist_ok=True)
    return {"outputs": dict(runner(checked, _Context(process, outdir)))}


def _trace(request: dict[str, Any]) -> dict[str, Any]:
    from delineate.app.jobs.editing import trace_feature

    image, points = request.get("image"), request.get("points")
    if not isinstance(image, str) or not isinstance(points, list):
        raise InvalidInputError("trace: needs an image path and a list of [lon, lat] points")
    resolution = request.get("resolution")
    return {"feature": trace_feature(Path(image), points, resolution=resolution)}


def _describe(process: str) -> dict[str, Any]:
    from delineate.schemas.processes import PROCESSES

    if process not in PROCESSES:
        raise InvalidInputError(f"no process {process!r}")
    return {"inputs": list(PROCESSES[process].inputs.model_fields)}


def main(argv: list[str] | None = None) -> int:
    """Run the request of ``argv[0]`` (a JSON file) with outputs in ``argv[1]``; the exit status."""
    import signal

    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        _say(error="usage: python -m delineate.app.jobs.standalone REQUEST.json OUTDIR")
        return 2
    try:
        request = json.loads(Path(args[0]).read_text())
        if not isinstance(request, dict):
            raise InvalidInputError("the request is not a JSON object")
        if "trace" in request:
            result = _trace(dict(request["trace"]))
        elif "describe" in request:
            result = _describe(str(request["describe"]))
        else:
            result = _process(request, Path(args[1]))
    except (InvalidInputError, OSError, json.JSONDecodeError) as err:
        _say(error=_one_line(err))
        return 2
    except CoreError as err:  # core names the bad value: the user's to fix
        _say(error=_one_line(err))
        return 2
    except Exception as err:
        traceback.print_exc()
        _say(error=_one_line(err))
        return 1
    _say(**result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
