"""The work run on this machine, without a server: a Python with the ``delineate`` package.

The plugin never imports ``delineate`` into QGIS: QGIS's process holds its own builds of GDAL,
GEOS, PROJ and NumPy, which clash with those of delineate's wheels. Each run is a child process,
``PYTHON -m delineate.app.jobs.standalone REQUEST.json OUTDIR``, that checks the inputs against the
same declarations as a server and runs the same runners (see that module for the protocol).

``PYTHON`` is the environment variable ``DELINEATE_PYTHON``, else the QGIS setting
``delineate/python``, else ``python3`` on the ``PATH``; it is used when it can import delineate.
"""

from __future__ import annotations

import json
import os
import queue
import shutil
import signal
import subprocess
import tempfile
import threading
from pathlib import Path
from typing import Any

from .client import DelineateError

SETTINGS_PYTHON = "delineate/python"
MODULE = "delineate.app.jobs.standalone"
#: interpreter path → whether it imports delineate (asked once per path)
_CHECKED: dict[str, bool] = {}


def python() -> str:
    """The interpreter of local runs (it may lack delineate: :func:`available`)."""
    chosen = os.environ.get("DELINEATE_PYTHON", "").strip()
    if not chosen:
        try:
            from qgis.core import QgsSettings

            chosen = str(QgsSettings().value(SETTINGS_PYTHON, "") or "").strip()
        except ImportError:  # outside QGIS
            chosen = ""
    return chosen or shutil.which("python3") or "python3"


def _environment() -> dict[str, str]:
    """QGIS's environment without its own Python paths, which must not reach another Python."""
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}


def available() -> bool:
    """Whether :func:`python` can import delineate's standalone runner."""
    path = python()
    if path not in _CHECKED:
        try:
            done = subprocess.run([path, "-c", f"import {MODULE}"], capture_output=True, timeout=120,
                                  env=_environment(), stdin=subprocess.DEVNULL)
            _CHECKED[path] = done.returncode == 0
        except (OSError, subprocess.SubprocessError):
            _CHECKED[path] = False
    return _CHECKED[path]


def _reader(stream: Any, lines: queue.Queue[str | None]) -> None:
    for line in stream:
        lines.put(line)
    lines.put(None)


def _call(request: dict[str, Any], outdir: Path, feedback: Any) -> dict[str, Any]:
    """Run `request` in a child process: its result message.

    Progress goes into `feedback`; a cancel there stops the child (SIGTERM).
    """
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False, prefix="delineate-request-") as fh:
        json.dump(request, fh)
    try:
        child = subprocess.Popen(
            [python(), "-m", MODULE, fh.name, str(outdir)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            stdin=subprocess.DEVNULL, text=True, env=_environment(),
        )
    except OSError as err:
        os.unlink(fh.name)
        raise DelineateError(f"cannot start {python()}: {err.strerror or err}") from err
    lines: queue.Queue[str | None] = queue.Queue()
    errors: list[str] = []
    threading.Thread(target=_reader, args=(child.stdout, lines), daemon=True).start()
    threading.Thread(target=lambda: errors.extend(child.stderr or []), daemon=True).start()
    result: dict[str, Any] = {}
    stage = ""
    try:
        while True:
            if feedback is not None and feedback.isCanceled():
                child.send_signal(signal.SIGTERM)
                child.wait(timeout=30)
                raise DelineateError("cancelled")
            try:
                line = lines.get(timeout=0.2)
            except queue.Empty:
                continue
            if line is None:
                break
            try:
                message = json.loads(line)
            except ValueError:
                continue
            if "progress" in message:
                if feedback is not None:
                    feedback.setProgress(float(message["progress"]))
                    if message.get("stage") != stage:
                        stage = str(message.get("stage"))
                        feedback.pushInfo(stage)
            else:
                result = dict(message)
        child.wait()
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        for stream in (child.stdout, child.stderr):
            if stream is not None:
                stream.close()
        os.unlink(fh.name)
    if child.returncode != 0 or "error" in result:
        if errors and feedback is not None:
            feedback.pushDebugInfo("".join(errors))
        raise DelineateError(str(result.get("error") or f"{python()} -m {MODULE} exited {child.returncode}"))
    return result


def run(
    process: str,
    inputs: dict[str, Any],
    files: dict[str, str],
    outputs: tuple[str, ...],
    feedback: Any = None,
) -> dict[str, bytes]:
    """Run `process` here: the outputs' bytes by name, as a server's job would give them."""
    with tempfile.TemporaryDirectory(prefix="delineate-qgis-") as tmp:
        request = {"process": process, "inputs": inputs,
                   "files": {name: os.path.abspath(path) for name, path in files.items()}}
        written = _call(request, Path(tmp), feedback)["outputs"]
        return {name: (Path(tmp) / written[name]).read_bytes() for name in outputs if name in written}


def trace(image: str, points: list[list[float]], resolution: float | None) -> dict[str, Any]:
    """The traced road through lon/lat `points` as a GeoJSON Feature."""
    with tempfile.TemporaryDirectory(prefix="delineate-qgis-") as tmp:
        request = {"trace": {"image": os.path.abspath(image), "points": points, "resolution": resolution}}
        return dict(_call(request, Path(tmp), None)["feature"])


def describe(process: str) -> dict[str, Any]:
    """The process's inputs as a server describes them (names only are used)."""
    with tempfile.TemporaryDirectory(prefix="delineate-qgis-") as tmp:
        names = _call({"describe": process}, Path(tmp), None)["inputs"]
    return {"id": process, "inputs": {name: {} for name in names}}
