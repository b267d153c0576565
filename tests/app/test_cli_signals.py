"""``delineate roads`` stopped by a signal: its pool ends with it, and it leaves no output behind.

Real processes: the command runs on a scene whose tiles keep a two-worker pool
busy, and is killed while they run. Before the kill every descendant (the
resource tracker, the forkserver, the pool's workers) is read from /proc.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from affine import Affine
from pyproj import CRS

from delineate.core.raster import Grid, write_raster

pytestmark = pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="reads /proc (Linux)")

UTM = CRS.from_epsg(32619)


def _children(pid: int) -> list[int]:
    out: list[int] = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        with contextlib.suppress(OSError):  # a thread that has just ended
            out += [int(c) for c in (task / "children").read_text().split()]
    return out


def descendants(pid: int) -> list[int]:
    """Every process below `pid`, read from /proc (children of children, and so on)."""
    found, todo = [], [pid]
    while todo:
        for child in _children(todo.pop()):
            found.append(child)
            todo.append(child)
    return found


def running(pids: list[int]) -> list[int]:
    """Those of `pids` that still run (not gone, not a zombie)."""
    alive = []
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
        except OSError:
            continue
        if state != "Z":
            alive.append(pid)
    return alive


def _default_signals() -> None:
    """In the child: SIGINT and SIGTERM as a job runner gives them, whatever this process ignores."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


@pytest.fixture(scope="module")
def busy_scene(tmp_path_factory) -> Path:
    """A 1,024² px scene at 4 m: 64 LD tiles of 128 px for two workers (about 5 s of work)."""
    path = tmp_path_factory.mktemp("busy") / "noise.tif"
    img = np.random.default_rng(0).integers(0, 255, (1, 1024, 1024), dtype=np.uint8)
    write_raster(path, img, Grid(UTM, Affine(4, 0, 300000, 0, -4, 4700000), 1024, 1024))
    return path


def _start(image: Path, out: Path, stderr: Path) -> tuple[subprocess.Popen[bytes], list[int]]:
    """Start ``delineate roads`` and wait until its pool's two workers run; its descendants then."""
    with open(stderr, "wb") as err:
        proc = subprocess.Popen(
            [sys.executable, "-m", "delineate.app.cli", "roads", str(image), "-o", str(out),
             "--detector", "classic", "--tile-px", "128", "--workers", "2"],
            stdout=subprocess.DEVNULL, stderr=err, start_new_session=True, preexec_fn=_default_signals)
    deadline = time.monotonic() + 60
    # the resource tracker, the forkserver and two workers
    while len(descendants(proc.pid)) < 4 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    time.sleep(0.5)  # the workers are past their start, in the tiles
    assert proc.poll() is None, stderr.read_text()
    pids = descendants(proc.pid)
    assert len(pids) >= 4, pids
    return proc, pids


def _gone_within(pids: list[int], seconds: float) -> list[int]:
    deadline = time.monotonic() + seconds
    while running(pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = running(pids)
    for pid in left:  # do not leave them to the next test
        os.kill(pid, signal.SIGKILL)
    return left


def test_sigkill_takes_the_forkserver_and_the_workers_with_it(busy_scene, tmp_path):
    out = tmp_path / "out" / "roads.geojson"
    proc, pids = _start(busy_scene, out, tmp_path / "stderr.txt")
    os.kill(proc.pid, signal.SIGKILL)  # a job runner's timeout
    proc.wait(timeout=10)
    assert _gone_within(pids, 5.0) == []
    assert not out.exists()


@pytest.mark.parametrize(("sig", "status", "line"), [(signal.SIGTERM, 143, "delineate: terminated"),
                                                     (signal.SIGINT, 130, "delineate: interrupted")])
def test_sigterm_and_sigint_say_one_line_and_leave_nothing(busy_scene, tmp_path, sig, status, line):
    out = tmp_path / "out" / "roads.geojson"
    stderr = tmp_path / "stderr.txt"
    proc, pids = _start(busy_scene, out, stderr)
    os.kill(proc.pid, sig)  # to the command alone, as a job runner stops it
    assert proc.wait(timeout=30) == status, stderr.read_text()
    err = stderr.read_text()
    assert err.splitlines() == [line], err
    assert "leaked semaphore" not in err and "Traceback" not in err
    assert _gone_within(pids, 5.0) == []
    assert not out.parent.exists() or list(out.parent.iterdir()) == []


def test_a_worker_watch_ends_the_worker_when_its_owner_is_killed():
    """The watch that ends a pool worker off Linux (no parent-death signal), on plain processes.

    A worker's parent is the forkserver, not its owner: here the watcher's
    parent (this process) stays, and only its owner dies, left a zombie.
    """
    owner = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    watch = "import sys; from delineate.core.parallel import _watch; _watch(int(sys.argv[1]), 0.1)"
    watcher = subprocess.Popen([sys.executable, "-c", watch, str(owner.pid)])
    try:
        time.sleep(1.0)
        assert watcher.poll() is None  # it waits while its owner runs
        owner.kill()  # not reaped yet: a zombie, which does not count as running
        assert watcher.wait(timeout=3) == 1
    finally:
        for proc in (owner, watcher):
            proc.kill()
            proc.wait()
