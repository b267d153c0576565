"""``delineate synth``: the command line over core.synth.generate_scene."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from delineate.app.cli.main import cli
from delineate.core.synth import SCENE_FILES


def _run(*args: str):
    return CliRunner().invoke(cli, ["synth", *args])


def test_writes_a_scene_and_prints_json(tmp_path) -> None:
    out = tmp_path / "scene"
    res = _run(str(out), "--kind", "grid", "--size", "128", "--resolution", "4", "--seed", "3")
    assert res.exit_code == 0, res.stderr
    summary = json.loads(res.stdout)
    assert summary["kind"] == "grid" and summary["seed"] == 3 and summary["size"] == 128
    assert summary["road_length_km"] > 0 and summary["junctions_by_degree"]["4"] >= 1
    assert set(summary["files"]) == set(SCENE_FILES)
    assert sorted(p.name for p in out.iterdir()) == sorted(SCENE_FILES)
    assert "image.tif" in res.stderr  # progress


def test_quiet_keeps_the_json(tmp_path) -> None:
    res = _run(str(tmp_path / "q"), "--kind", "rural", "--size", "128", "--resolution", "8",
               "--rgb", "-q")
    assert res.exit_code == 0
    assert res.stderr == ""
    assert json.loads(res.stdout)["kind"] == "rural"


def test_erase_grid(tmp_path) -> None:
    res = _run(str(tmp_path / "g"), "--kind", "grid", "--size", "256", "--erase", "0.3", "-q")
    assert res.exit_code == 0
    assert json.loads(res.stdout)["erased_pieces"] > 0


@pytest.mark.parametrize("args", [
    ["--resolution", "0.1"],
    ["--resolution", "9"],
    ["--size", "10"],
    ["--size", "20001"],
    ["--kind", "urban"],
    ["--erase", "0.7", "--kind", "grid"],
    ["--erase", "0.2"],  # rural
    ["--seed", "-1"],
    ["--size", "abc"],
])
def test_bad_arguments(tmp_path, args) -> None:
    out = tmp_path / "never"
    res = _run(str(out), *args)
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("delineate: error:"), res.stderr
    assert "Traceback" not in res.stderr and res.stdout == ""
    assert not out.exists()


def test_outdir_is_a_file(tmp_path) -> None:
    f = tmp_path / "file.txt"
    f.write_text("x")
    res = _run(str(f), "--size", "128")
    assert res.exit_code == 2
    assert len(res.stderr.strip().splitlines()) == 1 and "not a directory" in res.stderr
    assert f.read_text() == "x"


@pytest.mark.parametrize("where", ["under a file", "unwritable folder"])
def test_an_outdir_that_cannot_be_written_is_refused(tmp_path, where) -> None:
    (tmp_path / "f").write_text("x")
    out = str(tmp_path / "f" / "scene") if where == "under a file" else "/proc/delineate-scene"
    res = _run(out, "--kind", "grid", "--size", "128", "-q")
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot write" in lines[0] and "Traceback" not in res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


def test_existing_scene_needs_overwrite(tmp_path) -> None:
    out = tmp_path / "s"
    assert _run(str(out), "--kind", "grid", "--size", "128", "-q").exit_code == 0
    before = {n: (out / n).read_bytes() for n in SCENE_FILES}
    res = _run(str(out), "--kind", "grid", "--size", "128", "--seed", "1", "-q")
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "--overwrite" in lines[0]
    assert {n: (out / n).read_bytes() for n in SCENE_FILES} == before
    assert sorted(p.name for p in out.iterdir()) == sorted(SCENE_FILES)  # no partial files
    res = _run(str(out), "--kind", "grid", "--size", "128", "--seed", "1", "-q", "--overwrite")
    assert res.exit_code == 0
    assert (out / "scene.json").read_bytes() != before["scene.json"]


def test_installed_entry_point(tmp_path) -> None:
    exe = Path(sys.executable).with_name("delineate")
    if not exe.exists():
        pytest.skip(f"no installed entry point beside {sys.executable}")
    proc = subprocess.run([str(exe), "synth", str(tmp_path / "e"), "--size", "5"],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert not (tmp_path / "e").exists()
