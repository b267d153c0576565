"""``delineate detect``: the probability GeoTIFF, and the one-line exit 2 for a bad model, image or output."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from affine import Affine
from pyproj import CRS

from delineate.core.raster import Grid, read_raster, write_raster
from delineate.core.roads.detector import testing

UTM = CRS.from_epsg(32619)


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "delineate.app.cli", "detect", *args], capture_output=True,
                          text=True, timeout=300)


def _one_line_exit_2(r: subprocess.CompletedProcess[str], mentions: str) -> None:
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("delineate: error:"), r.stderr
    assert mentions in r.stderr and "Traceback" not in r.stderr


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("detect")
    img = np.full((3, 300, 400), 170, np.uint8)
    img[:, 148:151, :] = 40
    write_raster(folder / "ortho.tif", img, Grid(UTM, Affine(0.5, 0, 300000.0, 0, -0.5, 4700000.0), 400, 300),
                 colorinterp=["red", "green", "blue"])
    write_raster(folder / "nocrs.tif", img, Grid(None, Affine.identity(), 400, 300))
    testing.line_model(folder / "line.onnx")
    (folder / "corrupt.onnx").write_bytes(b"\x00garbage" * 64)
    testing.line_model(folder / "four.onnx", in_channels=4)
    testing.line_model(folder / "nometa.onnx", metadata={})
    return folder


def test_writes_the_probability_geotiff_on_the_models_grid(files, tmp_path):
    out = tmp_path / "prob.tif"
    r = run(str(files / "ortho.tif"), "-o", str(out), "--model", str(files / "line.onnx"))
    assert r.returncode == 0, r.stderr
    progress, summary_line = r.stderr.strip().splitlines()  # not a terminal: a line as the stage is done
    assert progress.endswith(": road detector tiles done"), r.stderr
    summary = json.loads(summary_line)
    assert summary["counts"]["tiles"] == 1 and summary["model"]["resolution_m"] == 1.0
    prob = read_raster(out)
    assert prob.data.dtype == np.uint8
    assert prob.grid == Grid(UTM, Affine(1, 0, 300000, 0, -1, 4700000), 200, 150)
    assert prob.data[0, 74, 10:190].min() > 200 and prob.data[0, 20, 10:190].max() < 40
    assert prob.valid.all()


def test_float32_on_a_coarser_grid_and_quiet(files, tmp_path):
    out = tmp_path / "prob4.tif"
    r = run(str(files / "ortho.tif"), "-o", str(out), "--model", str(files / "line.onnx"),
            "--dtype", "float32", "--resolution", "4", "-q")
    assert r.returncode == 0 and r.stderr == "", r.stderr
    prob = read_raster(out)
    assert prob.data.dtype == np.float32 and prob.grid.resolution == (4.0, 4.0)
    assert prob.grid.shape == (38, 50) and prob.data.min() >= 0.0 and prob.data.max() <= 1.0


@pytest.mark.parametrize(("model", "mentions"), [("corrupt.onnx", "not a readable ONNX model"),
                                                 ("four.onnx", "4 channels"),
                                                 ("nometa.onnx", "delineate.kind is missing"),
                                                 ("absent.onnx", "does not exist")])
def test_a_bad_model_is_one_line_and_exit_2_and_writes_nothing(files, tmp_path, model, mentions):
    out = tmp_path / "prob.tif"
    r = run(str(files / "ortho.tif"), "-o", str(out), "--model", str(files / model))
    _one_line_exit_2(r, mentions)
    assert list(tmp_path.iterdir()) == []


def test_bad_images_and_outputs_are_one_line_and_exit_2(files, tmp_path):
    model = str(files / "line.onnx")
    _one_line_exit_2(run(str(files / "nocrs.tif"), "-o", str(tmp_path / "p.tif"), "--model", model),
                     "--pixel-crs")
    (tmp_path / "text.tif").write_text("not a raster")
    _one_line_exit_2(run(str(tmp_path / "text.tif"), "-o", str(tmp_path / "p.tif"), "--model", model),
                     "text.tif")
    existing = tmp_path / "exists.tif"
    existing.write_bytes(b"keep")
    _one_line_exit_2(run(str(files / "ortho.tif"), "-o", str(existing), "--model", model), "--overwrite")
    assert existing.read_bytes() == b"keep"
    _one_line_exit_2(run(str(files / "ortho.tif"), "-o", str(tmp_path / "p.tif"), "--model", model,
                         "--workers", "0"), "--workers")
    assert not (tmp_path / "p.tif").exists()


def test_views_choose_how_many_flips_and_turns_are_averaged(files, tmp_path):
    from delineate.core.roads.detector import road_probability

    model = testing.unet_model(tmp_path / "unet.onnx", base=4, depth=2, seed=5)  # not symmetric
    probs = {}
    for views in ("1", "8"):
        out = tmp_path / f"p{views}.tif"
        args = ["--views", views] if views != "1" else []  # 1 is the default
        r = run(str(files / "ortho.tif"), "-o", str(out), "--model", str(model), "--dtype", "float32", "-q",
                *args)
        assert r.returncode == 0, r.stderr
        probs[views] = read_raster(out).data[0]
        expected = road_probability(files / "ortho.tif", model=model, views=int(views)).data[0]
        np.testing.assert_allclose(probs[views], expected, atol=1e-6)
    assert np.abs(probs["8"] - probs["1"]).max() > 1e-4
    _one_line_exit_2(run(str(files / "ortho.tif"), "-o", str(tmp_path / "p3.tif"), "--model", str(model),
                         "--views", "3"), "--views")
    assert not (tmp_path / "p3.tif").exists()


def _default_sigint() -> None:
    """In the child: Ctrl-C as a terminal gives it, whatever this process ignores."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_leaves_no_partial_output(tmp_path):
    rng = np.random.default_rng(0)
    img = rng.integers(0, 255, (3, 4096, 4096), dtype=np.uint8)
    write_raster(tmp_path / "big.tif", img, Grid(UTM, Affine(1, 0, 300000, 0, -1, 4700000), 4096, 4096),
                 colorinterp=["red", "green", "blue"])
    model = testing.unet_model(tmp_path / "unet.onnx", base=8)
    out = tmp_path / "out" / "prob.tif"
    out.parent.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "delineate.app.cli", "detect", str(tmp_path / "big.tif"),
                             "-o", str(out), "--model", str(model), "--tile-px", "256", "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_default_sigint)
    deadline = time.monotonic() + 60
    while not any(out.parent.iterdir()) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)  # wait for the partial file: the tiles are running
    assert proc.poll() is None, proc.communicate()
    time.sleep(1.0)  # the pool's workers are past their start
    assert proc.poll() is None, proc.communicate()
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole process group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode in (1, 130), err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0] in ("delineate: aborted", "delineate: interrupted"), err
    assert list(out.parent.iterdir()) == []
