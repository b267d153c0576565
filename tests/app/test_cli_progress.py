"""Progress off a terminal: a plain line per stage, and one at least every interval within a long one."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from delineate.app.cli.options import PLAIN_INTERVAL_ENV, PLAIN_INTERVAL_S, PlainProgress

LINE = re.compile(r"^delineate: \d+ s: ")


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def _reporter(interval_s: float = 30.0) -> tuple[PlainProgress, Clock, list[str]]:
    clock, lines = Clock(), []
    return PlainProgress(interval_s, clock=clock, write=lines.append, timer=False), clock, lines


def test_a_line_per_stage_done_and_one_per_interval_with_the_share_done():
    report, clock, lines = _reporter()
    report("LD tiles", 0, 64)
    for done in range(1, 30):
        clock.now += 1
        report("LD tiles", done, 64)  # within the interval: nothing
    assert lines == []
    clock.now += 1  # 30 s after the stage's start
    report("LD tiles", 30, 64)
    assert lines == ["delineate: 30 s: LD tiles 30/64 (46 %)"]
    clock.now += 15
    report("LD tiles", 64, 64)
    report("LD tiles", 64, 64)  # said once
    report("linking", 0, 1)
    clock.now += 2
    report("linking", 1, 1)
    assert lines[1:] == ["delineate: 45 s: LD tiles 64/64 done", "delineate: 47 s: linking done"]


def test_a_long_single_step_says_it_still_runs_and_a_stage_failing_at_once_says_nothing():
    report, clock, lines = _reporter(interval_s=30.0)
    report.tick()
    assert lines == []  # nothing due yet
    clock.now += 30
    report.tick()
    assert lines == ["delineate: 30 s: starting"]  # before the first stage
    report("linking", 0, 1)
    clock.now += 29.9
    report.tick()
    clock.now += 0.1
    report.tick()
    assert lines[1:] == ["delineate: 60 s: linking, still running"]
    clock.now += 5
    report("linking", 1, 1)
    assert lines[2:] == ["delineate: 65 s: linking done"]
    clock.now += 100
    report.tick()  # nothing runs
    report("evaluation", 0, 1)  # then it fails on a file it cannot read: its error stays alone
    report.tick()
    assert len(lines) == 3


def test_the_timer_writes_the_lines_due_within_a_step():
    lines: list[str] = []
    report = PlainProgress(0.1, write=lines.append)
    try:
        report("3-D refinement", 0, 1)
        time.sleep(0.45)
    finally:
        report.close()
    assert len(lines) >= 2 and lines == ["delineate: 0 s: 3-D refinement, still running"] * len(lines)
    n = len(lines)
    time.sleep(0.25)
    assert len(lines) == n  # closed: the timer has stopped


def _roads(scene: Path, out: Path, *args: str, env: dict[str, str] | None = None
           ) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "delineate.app.cli", "roads", str(scene / "image.tif"),
                           "-o", str(out), "--detector", "classic", "--tile-px", "128", "--workers", "1",
                           *args], capture_output=True, text=True, timeout=300,
                          env={**os.environ, **(env or {})})


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    from delineate.core.synth import generate_scene

    return generate_scene(tmp_path_factory.mktemp("scene"), seed=3, size=512, resolution=2.0).outdir


def test_piped_stderr_gets_one_line_per_stage_then_the_summary(scene, tmp_path):
    assert PLAIN_INTERVAL_S == 30.0
    r = _roads(scene, tmp_path / "roads.geojson", "--reference", str(scene / "reference.geojson"))
    assert r.returncode == 0, r.stderr
    *progress, summary = r.stderr.strip().splitlines()
    assert all(LINE.match(line) for line in progress), r.stderr
    stages = [LINE.sub("", line) for line in progress]
    # the run is far shorter than the interval: a line as each stage is done
    assert stages == ["LD tiles 4/4 done", "linking done", "evaluation done", "writing outputs done"], \
        r.stderr
    assert json.loads(summary)["output"] == str(tmp_path / "roads.geojson")


def test_a_shorter_interval_from_the_environment_gives_lines_within_the_stages(scene, tmp_path):
    r = _roads(scene, tmp_path / "roads.geojson", env={PLAIN_INTERVAL_ENV: "0.01"})
    assert r.returncode == 0, r.stderr
    progress = r.stderr.strip().splitlines()[:-1]
    assert all(LINE.match(line) for line in progress), r.stderr
    assert any(line.endswith(": starting") for line in progress)  # reading the image's statistics
    assert any(re.search(r"LD tiles [0-3]/4 \(\d+ %\)$", line) for line in progress), r.stderr
    assert any(line.endswith("LD tiles 4/4 done") for line in progress), r.stderr
    quiet = _roads(scene, tmp_path / "quiet.geojson", "-q", env={PLAIN_INTERVAL_ENV: "0.01"})
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr


def test_a_bad_interval_is_one_line_and_exit_2(scene, tmp_path):
    r = _roads(scene, tmp_path / "roads.geojson", env={PLAIN_INTERVAL_ENV: "soon"})
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        f"delineate: error: {PLAIN_INTERVAL_ENV} must be a positive number of seconds, got 'soon'"], r.stderr
    assert not (tmp_path / "roads.geojson").exists()
