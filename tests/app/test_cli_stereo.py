"""``delineate stereo``: matches, disparity, picture, train-overlay, consistency; user errors."""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import cv2
import numpy as np
import pytest
import rasterio
from cliassert import assert_user_error
from click.testing import CliRunner
from rasterio.errors import NotGeoreferencedWarning

from delineate.app.cli.main import cli
from delineate.core.stereo.overlay import LABEL_COLOURS, load_model
from delineate.core.stereo.scenes import synthetic_scene


def _load_pairs() -> ModuleType:
    """The core tests' synthetic pairs, loaded by path (via sys.path their test names would clash)."""
    path = Path(__file__).resolve().parents[1] / "core" / "stereo" / "pairs.py"
    spec = importlib.util.spec_from_file_location("stereo_test_pairs", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_pairs = _load_pairs()
layered_pair, shift, texture, write_png = _pairs.layered_pair, _pairs.shift, _pairs.texture, _pairs.write_png


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    folder = tmp_path_factory.mktemp("pair")
    left, right, truth = layered_pair(folder)
    return folder, left, right, truth


def _run(*args):
    return CliRunner().invoke(cli, ["stereo", *map(str, args)])




def test_matches_disparity_and_overlay(tmp_path, pair):
    _, left, right, truth = pair
    out, disp, pic = tmp_path / "m.json", tmp_path / "d.tif", tmp_path / "o.png"
    result = _run(left, right, "-o", out, "--disparity", disp, "--overlay", pic, "--no-semantic")
    assert result.exit_code == 0, result.stderr
    assert "certified matches" in result.stderr
    doc = json.loads(out.read_text())
    assert set(doc) == {"matches", "fundamental_matrix", "counts", "timings"}
    pts = np.array([[m["left"], m["right"]] for m in doc["matches"]])
    x, y = pts[:, 0, 0].astype(int), pts[:, 0, 1].astype(int)
    assert len(pts) >= 100 and np.abs(pts[:, 0, 0] - pts[:, 1, 0] - truth[y, x]).max() <= 2
    with pytest.warns(NotGeoreferencedWarning), rasterio.open(disp) as src:  # PNG views: pixel space
        d = src.read(1)
    assert (np.abs(d - truth) <= 2)[np.isfinite(d)].mean() > 0.97
    assert cv2.imread(str(pic)).shape[1] >= 1280


def test_png_disparity_fundamental_file_and_options(tmp_path, pair):
    _, left, right, truth = pair
    f = tmp_path / "F.txt"
    f.write_text("0 0 0\n0 0 -1\n0 1 0\n")
    out, disp = tmp_path / "m.json", tmp_path / "d.png"
    result = _run(left, right, "-o", out, "--fundamental", f, "--disparity", disp, "--matches", "80", "-q")
    assert result.exit_code == 0, result.stderr
    assert result.stderr == ""
    doc = json.loads(out.read_text())
    assert doc["counts"]["initial"] == 80 and np.allclose(doc["fundamental_matrix"], [[0, 0, 0], [0, 0, -1],
                                                                                       [0, 1, 0]])
    stored = cv2.imread(str(disp), cv2.IMREAD_UNCHANGED) / 16.0
    assert (np.abs(stored - truth) <= 2).mean() > 0.95
    # --no-dense writes the matches only, and refuses --disparity
    result = _run(left, right, "-o", tmp_path / "n.json", "--no-dense", "--fundamental-method", "ransac")
    assert result.exit_code == 0 and "dense" not in result.stderr
    assert np.asarray(json.loads((tmp_path / "n.json").read_text())["fundamental_matrix"]).shape == (3, 3)
    assert_user_error(_run(left, right, "-o", tmp_path / "x.json", "--no-dense", "--disparity", disp,
                            "--overwrite"), mentions="--no-dense")


def test_matches_auto_is_the_default_and_n_is_fixed(tmp_path, pair):
    _, left, right, _ = pair
    counts = {}
    for args in ((), ("--matches", "auto"), ("--matches", "AUTO"), ("--matches", "60")):
        out = tmp_path / f"m{len(counts)}.json"
        result = _run(left, right, "-o", out, "--no-dense", "--no-semantic", *args)
        assert result.exit_code == 0, result.stderr
        counts[args[1:] or ("default",)] = json.loads(out.read_text())["counts"]
    auto = counts[("default",)]
    assert auto["sought"] == auto["unambiguous"] > 60 and auto["initial"] <= auto["sought"]
    assert counts[("auto",)]["sought"] == counts[("AUTO",)]["sought"] == auto["sought"]
    assert counts[("60",)]["sought"] == counts[("60",)]["initial"] == 60
    assert f"(N = {auto['sought']})" in _run(left, right, "-o", tmp_path / "n.json", "--no-dense").stderr
    for bad, says in (("0", "range"), ("100001", "range"), ("many", "neither auto"), ("2.5", "neither auto")):
        assert_user_error(_run(left, right, "-o", tmp_path / "x.json", "--matches", bad), mentions=says)
        assert_user_error(_run("consistency", left, right, left, "--matches", bad), mentions=says)
    assert not (tmp_path / "x.json").exists()
    usage = _run("match", "--help").stdout
    assert "--matches auto|N" in usage and "[default: auto]" in usage


def _bad_inputs(folder: Path) -> dict[str, Path]:
    out = {"small": write_png(folder / "small.png", texture((100, 160), 4)),
           "blank": write_png(folder / "blank.png", np.full((120, 160, 3), 90, np.uint8)),
           "junk": folder / "junk.png", "missing": folder / "missing.png"}
    out["junk"].write_bytes(b"not an image at all")
    return out


@pytest.mark.parametrize(("case", "mentions"), [
    ("small", "differ in size"), ("blank", "blank"), ("junk", "not a readable"),
    ("missing", "does not exist")])
@pytest.mark.parametrize("side", ["left", "right"])
def test_bad_inputs_give_one_line_and_exit_2(tmp_path, pair, case, mentions, side):
    _, left, right, _ = pair
    bad = _bad_inputs(tmp_path)[case]
    args = (bad, right) if side == "left" else (left, bad)
    outs = tmp_path / "m.json", tmp_path / "d.tif", tmp_path / "o.png"
    assert_user_error(_run(*args, "-o", outs[0], "--disparity", outs[1], "--overlay", outs[2]),
                       mentions=mentions)
    assert not any(p.exists() for p in outs)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]       # no temporary left


def test_bad_fundamental_files(tmp_path, pair):
    _, left, right, _ = pair
    (tmp_path / "F.txt").write_text("1 2\n3 4\n")
    assert_user_error(_run(left, right, "-o", tmp_path / "m.json", "--fundamental", tmp_path / "F.txt"),
                       mentions="3×3")
    (tmp_path / "G.txt").write_text("0 0 -1\n0 0 0\n1 0 0\n")                   # vertical epipolar lines
    assert_user_error(_run(left, right, "-o", tmp_path / "m.json", "--fundamental", tmp_path / "G.txt"),
                       mentions="45°")
    assert not (tmp_path / "m.json").exists()


def test_existing_outputs_need_overwrite(tmp_path, pair):
    _, left, right, _ = pair
    for flag, name in (("-o", "m.json"), ("--disparity", "d.tif"), ("--overlay", "o.png")):
        target = tmp_path / name
        target.write_text("keep me")
        args = ["-o", tmp_path / "other.json"] if flag != "-o" else []
        assert_user_error(_run(left, right, flag, target, *args), mentions="--overwrite")
        assert target.read_text() == "keep me"
        target.unlink()
    assert not (tmp_path / "other.json").exists()
    (tmp_path / "m.json").write_text("old")
    assert _run(left, right, "-o", tmp_path / "m.json", "--overwrite", "--no-dense").exit_code == 0
    assert json.loads((tmp_path / "m.json").read_text())["matches"]
    assert_user_error(_run(left, right, "-o", left, "--overwrite"), mentions="input")
    assert_user_error(_run(left, right, "-o", tmp_path / "a.json", "--overlay", tmp_path / "a.json"),
                       mentions="same file")


def test_train_overlay_from_labelled_images_and_use_it(tmp_path, pair):
    _, left, right, _ = pair
    paths = []
    for seed in (1, 2, 3):
        img, lab = synthetic_scene(seed, shape=(96, 128))
        colours = np.zeros((*lab.shape, 3), np.uint8)
        for code, rgb in LABEL_COLOURS.items():
            colours[lab == code] = rgb
        paths += [write_png(tmp_path / f"s{seed}.png", img), write_png(tmp_path / f"l{seed}.png", colours)]
    model = tmp_path / "model.yml.gz"
    result = _run("train-overlay", paths[0], paths[2], paths[4], "--labels", paths[1], "--labels", paths[3],
                  "--labels", paths[5], "-o", model)
    assert result.exit_code == 0, result.stderr
    assert load_model(model).channels == 3
    out = tmp_path / "m.json"
    assert _run(left, right, "-o", out, "--overlay-model", model, "--no-dense").exit_code == 0
    assert json.loads(out.read_text())["matches"]
    assert_user_error(_run("train-overlay", paths[0], "-o", tmp_path / "x.yml"), mentions="label")
    assert_user_error(_run("train-overlay", paths[0], "--labels", paths[1], "-o", model),
                       mentions="--overwrite")
    assert_user_error(_run(left, right, "-o", tmp_path / "y.json", "--overlay-model", paths[0]),
                       mentions="decision-tree")
    assert not (tmp_path / "y.json").exists()


def test_train_overlay_on_synthetic_scenes(tmp_path):
    model = tmp_path / "grey.yml"
    result = _run("train-overlay", "--synthetic", "4", "--grey", "-o", model)
    assert result.exit_code == 0, result.stderr
    assert load_model(model).channels == 1


def test_consistency_over_three_views(tmp_path):
    base = texture((100, 150), 41)
    views = [write_png(tmp_path / f"v{k}.png", shift(base, 3.0 * k)) for k in range(3)]
    out = tmp_path / "sct.json"
    result = _run("consistency", *views, "--no-semantic", "--matches", "100", "-o", out)
    assert result.exit_code == 0, result.stderr
    report = json.loads(out.read_text())
    assert report["chains"] > 30 and report["within_1px"] > 0.95
    assert_user_error(_run("consistency", *views[:2]), mentions="three")


def test_the_installed_command_end_to_end(tmp_path, pair):
    _, left, right, _ = pair
    exe = shutil.which("delineate") or str(Path(sys.executable).with_name("delineate"))
    ok = subprocess.run([exe, "stereo", str(left), str(right), "-o", str(tmp_path / "m.json"), "--no-dense"],
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert json.loads((tmp_path / "m.json").read_text())["matches"]
    blank = write_png(tmp_path / "blank.png", np.zeros((120, 160, 3), np.uint8))
    bad = subprocess.run([exe, "stereo", str(left), str(blank), "-o", str(tmp_path / "b.json")],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "Traceback" not in bad.stderr and not (tmp_path / "b.json").exists()


def test_the_groups_help_lists_its_commands_one_a_line():
    result = CliRunner().invoke(cli, ["stereo", "--help"])
    assert result.exit_code == 0
    assert "\\b" not in result.output
    lines = [line.strip() for line in result.output.splitlines()]
    assert "delineate stereo consistency IMG1 IMG2 IMG3 [...]" in lines
