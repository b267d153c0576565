"""``delineate train`` end to end on a few small tiles: the ONNX it writes, resuming, bad input."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import torch
from click.testing import CliRunner

from delineate.app.cli.main import cli
from delineate.app.cli.options import StageProgress

from .tilekit import deepglobe, images_masks, massachusetts, write_png

REPO = Path(__file__).resolve().parents[4]

#: a tiny network (8 base channels) and crops, so that one epoch on four tiles takes a second
TINY = ["--crop", "32", "--batch", "2", "--base-channels", "8", "--threads", "1",
        "--tile-resolution", "1"]


def _train(*args):
    return CliRunner().invoke(cli, ["train", *map(str, args)])


def _user_error(result, mentions):
    assert result.exit_code == 2, (result.exit_code, result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("delineate: error:"), result.stderr
    assert "Traceback" not in result.stderr
    assert mentions in lines[0], lines[0]


def _report(path):
    return json.loads(Path(f"{path}.json").read_text())


def test_one_epoch_on_four_tiles_writes_a_contract_model(tmp_path):
    tiles = images_masks(tmp_path / "tiles", n=4, size=64)
    out = tmp_path / "model.onnx"
    result = _train(tiles, "-o", out, "--epochs", 1, *TINY, "--val-fraction", 0.25)
    assert result.exit_code == 0, result.stderr
    assert "model.onnx" in result.stdout and "validation pixel F1" in result.stdout
    # progress lines on stderr (not a terminal: no bars)
    assert "4 tiles: 3 for training, 1 for validation" in result.stderr
    assert "epoch 1/1:" in result.stderr and "validation pixel F1" in result.stderr
    proto = onnx.load(out)
    meta = {p.key: p.value for p in proto.metadata_props}
    assert meta["delineate.kind"] == "road-probability"
    assert meta["delineate.resolution_m"] == "1.0" and meta["delineate.multiple"] == "16"
    assert meta["delineate.channels"] == "rgb" and 0 < float(meta["delineate.threshold"]) < 1
    assert meta["delineate.version"].startswith("roads-") and "3 tiles" in meta["delineate.training"]
    assert "8 base channels" in meta["delineate.training"]
    sess = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    assert sess.get_modelmeta().custom_metadata_map == meta
    assert [i.name for i in sess.get_inputs()] == ["image"]
    assert [o.name for o in sess.get_outputs()] == ["road"]
    x = np.random.default_rng(0).random((2, 3, 48, 80), dtype=np.float32)
    prob = sess.run(["road"], {"image": x})[0]
    assert prob.shape == (2, 1, 48, 80) and prob.dtype == np.float32
    assert (prob >= 0).all() and (prob <= 1).all()
    report = _report(out)
    assert len(report["tiles"]["train"]) == 3 and len(report["tiles"]["validation"]) == 1
    assert report["epochs"] == 1 and report["onnx_max_abs_diff"] < 1e-4
    assert report["config"]["base_channels"] == 8 and report["metadata"] == meta
    # the output exists now: refused without --overwrite, and left as it was
    before = out.read_bytes()
    _user_error(_train(tiles, "-o", out, "--epochs", 1, *TINY), "model.onnx")
    assert out.read_bytes() == before
    again = _train(tiles, "-o", out, "--epochs", 1, *TINY, "--seed", 1, "--overwrite")
    assert again.exit_code == 0, again.stderr
    assert out.read_bytes() != before and _report(out)["config"]["seed"] == 1


class _CtrlCInEpoch2(StageProgress):
    """The command's progress, with Ctrl-C pressed as the second epoch starts."""

    def __call__(self, stage: str, done: int, total: int) -> None:
        if stage.startswith("epoch 2"):
            raise KeyboardInterrupt
        super().__call__(stage, done, total)


def test_resume_continues_the_checkpoint_as_an_uninterrupted_run(tmp_path, monkeypatch):
    tiles = images_masks(tmp_path / "tiles", n=4, size=64)
    ckpt = tmp_path / "ckpt"
    with monkeypatch.context() as m:
        m.setattr("delineate.app.cli.train.StageProgress", _CtrlCInEpoch2)
        first = _train(tiles, "-o", tmp_path / "a.onnx", "--epochs", 2, *TINY, "--checkpoint-dir", ckpt)
    assert first.exit_code in (1, 130) and "no model written; continue" in first.stderr
    assert not (tmp_path / "a.onnx").exists() and sorted(os.listdir(ckpt)) == ["last.pt"]
    # a checkpoint is never overwritten by accident
    _user_error(_train(tiles, "-o", tmp_path / "b.onnx", "--epochs", 2, *TINY, "--checkpoint-dir", ckpt),
                "--resume")
    # nor resumed with other shaping settings
    for other in (["--seed", 3], ["--crop", 48], ["--resolution", 2], ["--topology-weight", 0.3]):
        _user_error(_train(tiles, "-o", tmp_path / "b.onnx", "--epochs", 2, *TINY, *other,
                           "--checkpoint-dir", ckpt, "--resume"), "other settings")
    resumed = _train(tiles, "-o", tmp_path / "b.onnx", "--epochs", 2, *TINY, "--checkpoint-dir", ckpt,
                     "--resume")
    assert resumed.exit_code == 0, resumed.stderr
    assert "resumed" in resumed.stderr and "after epoch 1" in resumed.stderr
    assert "epoch 1/2:" not in resumed.stderr and "epoch 2/2:" in resumed.stderr
    straight = _train(tiles, "-o", tmp_path / "c.onnx", "--epochs", 2, *TINY)
    assert straight.exit_code == 0, straight.stderr
    b, c = _report(tmp_path / "b.onnx"), _report(tmp_path / "c.onnx")
    assert b["epochs"] == 2 and [h["epoch"] for h in b["history"]] == [1, 2] and b["steps"] == c["steps"]

    # the same crops and weights as two epochs in one go
    def figures(r):
        return [(h["loss"], h["validation"]) for h in r["history"]]

    assert figures(b) == figures(c) and b["threshold"] == c["threshold"]
    assert (tmp_path / "b.onnx").read_bytes() == (tmp_path / "c.onnx").read_bytes()


def test_the_topology_term_costs_a_break_in_a_road_and_trains(tmp_path):
    from delineate.core.roads.detector.train.loop import _cldice, _loss, _soft_skeleton

    road = torch.zeros(1, 1, 64, 64)
    road[0, 0, 28:37, :] = 1.0  # a road 9 px wide
    centre = _soft_skeleton(road)[0, 0]
    assert torch.nonzero(centre[:, 32] > 0.5).flatten().tolist() == [32] and float(centre.sum()) == 64.0
    broken = road.clone()
    broken[0, 0, :, 30:34] = 0.0  # four columns missing: a break
    wider = road.clone()
    wider[0, 0, 26:28, 30:34] = 1.0  # as many pixels added beside it
    assert float(_cldice(road, road)) == 0.0
    assert float(_cldice(broken, road)) > 0.02 > float(_cldice(wider, road))
    logits = torch.randn(2, 1, 32, 32, requires_grad=True)
    y = (torch.rand(2, 1, 32, 32) > 0.8).float()
    valid = torch.ones_like(y)
    loss = _loss(logits, y, valid, 0.3)
    loss.backward()
    assert torch.isfinite(loss) and float(loss.detach()) != float(_loss(logits, y, valid).detach())
    assert logits.grad is not None and torch.isfinite(logits.grad).all()

    tiles = images_masks(tmp_path / "tiles", n=4, size=64)
    out = tmp_path / "model.onnx"
    result = _train(tiles, "-o", out, "--epochs", 1, *TINY, "--topology-weight", 0.3)
    assert result.exit_code == 0, result.stderr
    assert _report(out)["config"]["topology_weight"] == 0.3
    meta = {p.key: p.value for p in onnx.load(out).metadata_props}
    assert "clDice weight 0.3" in meta["delineate.training"]
    _user_error(_train(tiles, "-o", tmp_path / "m.onnx", "--epochs", 1, *TINY, "--topology-weight", 1),
                "--topology-weight")


def test_a_time_budget_stops_training(tmp_path):
    tiles = images_masks(tmp_path / "tiles", n=4, size=64)
    out = tmp_path / "m.onnx"
    result = _train(tiles, "-o", out, "--minutes", 0.01, *TINY, "-q")
    assert result.exit_code == 0, result.stderr
    report = _report(out)
    assert report["train_seconds"] >= 0.6 and report["epochs"] >= 1
    assert sum(h["train_seconds"] for h in report["history"]) < 30


def test_every_layout_trains(tmp_path):
    deepglobe(tmp_path / "all" / "deepglobe", n=2)
    massachusetts(tmp_path / "all" / "mass", n=2)
    images_masks(tmp_path / "all" / "cil", n=2)
    out = tmp_path / "m.onnx"
    result = _train(tmp_path / "all", "-o", out, "--epochs", 1, *TINY, "-q")
    assert result.exit_code == 0, result.stderr
    report = _report(out)
    keys = report["tiles"]["train"] + report["tiles"]["validation"]
    assert {k.rsplit("/", 1)[0] for k in keys} == {"deepglobe", "mass/tiff/train", "cil"}
    assert len(keys) == 6 and result.stdout == "" and result.stderr == ""


def test_synthetic_scenes_join_the_tiles_as_their_own_source(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where the scenes are rendered
    tiles = images_masks(tmp_path / "tiles", n=3, size=64)
    out = tmp_path / "m.onnx"
    result = _train(tiles, "-o", out, "--epochs", 1, *TINY, "--synthetic", 2, "-q")
    assert result.exit_code == 0, result.stderr
    report = _report(out)
    keys = report["tiles"]["train"] + report["tiles"]["validation"]
    assert sorted(k for k in keys if k.startswith("synthetic/")) == ["synthetic/synth_00",
                                                                      "synthetic/synth_01"]
    assert len(keys) == 5 and "synthetic" in report["metadata"]["delineate.training"]
    assert not list(tmp_path.glob("delineate-train-*"))  # the rendered scenes are removed


def test_synthetic_tiles_mark_the_drawn_roads(tmp_path):
    import rasterio

    from delineate.core.roads.detector.train.synthetic import scene_recipe, write_synthetic_tiles

    write_synthetic_tiles(tmp_path, 2)
    for i, (resolution, side) in enumerate(((0.5, 1024), (1.0, 512))):
        assert scene_recipe(i)["resolution"] == resolution
        with rasterio.open(tmp_path / "synthetic" / "images" / f"synth_{i:02d}.tif") as ds:
            image = ds.read().mean(axis=0)
            assert ds.res == (resolution, resolution) and ds.crs is not None
        with rasterio.open(tmp_path / "synthetic" / "masks" / f"synth_{i:02d}.tif") as ds:
            mask = ds.read(1)
        assert image.shape == mask.shape == (side, side) and set(np.unique(mask)) == {0, 255}
        assert 0.01 < (mask > 0).mean() < 0.15
        if scene_recipe(i)["kind"] == "grid":  # dark streets: the mask is on the dark pixels
            assert image[mask > 0].mean() < image[mask == 0].mean() - 20


def test_bad_input_is_one_line_and_exit_2(tmp_path):
    (tmp_path / "empty").mkdir()
    _user_error(_train(tmp_path / "empty", "-o", tmp_path / "m.onnx", "--epochs", 1, *TINY),
                "no image/mask pairs")
    _user_error(_train(tmp_path / "missing", "-o", tmp_path / "m.onnx", *TINY), "missing")

    wrong = images_masks(tmp_path / "wrong", n=2)
    write_png(wrong / "masks" / "tile_1.png", np.zeros((50, 64), np.uint8))
    _user_error(_train(wrong, "-o", tmp_path / "m.onnx", "--epochs", 1, *TINY), "mask is 64×50")

    broken = images_masks(tmp_path / "broken", n=2)
    (broken / "images" / "tile_0.png").write_bytes(b"\x89PNG but not really")
    _user_error(_train(broken, "-o", tmp_path / "m.onnx", "--epochs", 1, *TINY), "not a readable image")

    plain = images_masks(tmp_path / "plain", n=2)
    _user_error(_train(plain, "-o", tmp_path / "m.onnx", "--epochs", 1, "--crop", 32),
                "--source-resolution 'plain=METRES'")
    (tmp_path / "no-ckpt").mkdir()
    for opts, mentions in ((["--epochs", 0], "--epochs"), (["--minutes", -1], "--minutes"),
                           (["--crop", 30, "--epochs", 1], "crop 30"),
                           (["--resolution", 0, "--epochs", 1], "resolution 0"),
                           (["--tile-resolution", 0, "--epochs", 1], "--tile-resolution"),
                           (["--val-fraction", 1, "--epochs", 1], "validation fraction"),
                           (["--source-resolution", "plain", "--epochs", 1], "NAME=METRES"),
                           (["--resume", "--epochs", 1], "--checkpoint-dir"),
                           (["--resume", "--checkpoint-dir", tmp_path / "no-ckpt", "--epochs", 1],
                            "no last.pt in")):
        _user_error(_train(plain, "-o", tmp_path / "m.onnx", "--tile-resolution", 1, *opts), mentions)
    # a checkpoint that is not one
    (tmp_path / "bad-ckpt").mkdir()
    (tmp_path / "bad-ckpt" / "last.pt").write_bytes(b"not a checkpoint")
    _user_error(_train(plain, "-o", tmp_path / "m.onnx", "--epochs", 1, *TINY, "--checkpoint-dir",
                       tmp_path / "bad-ckpt", "--resume"), "not a training checkpoint")
    assert not (tmp_path / "m.onnx").exists() and not (tmp_path / "m.onnx.json").exists()


def test_without_the_train_extra_one_line_says_how_to_install_it(tmp_path, monkeypatch):
    tiles = images_masks(tmp_path / "tiles", n=2)
    for missing in ("torch", "onnx"):
        with monkeypatch.context() as m:
            m.setitem(sys.modules, missing, None)  # what find_spec reports for a module not installed
            _user_error(_train(tiles, "-o", tmp_path / "m.onnx", "--epochs", 1),
                        f"training needs {missing}, not installed here: pip install 'delineate[train]'")
            helped = _train("--help")
            assert helped.exit_code == 0 and "--checkpoint-dir" in helped.stdout


def test_ctrl_c_leaves_no_model_and_a_checkpoint_to_resume(tmp_path):
    tiles = images_masks(tmp_path / "tiles", n=4, size=64)
    ckpt, out = tmp_path / "ckpt", tmp_path / "m.onnx"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "delineate.app.cli", "train", str(tiles), "-o", str(out),
         "--epochs", "100000", *TINY, "--checkpoint-dir", str(ckpt)],
        cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # Ctrl-C as a terminal gives it
    try:
        deadline = time.monotonic() + 120
        while not (ckpt / "last.pt").exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    # click reports Ctrl-C as an abort (exit 1); either way one last line, no traceback
    assert proc.returncode in (1, 130), stderr
    assert "Traceback" not in stderr
    assert stderr.strip().splitlines()[-1] in ("delineate: aborted", "delineate: interrupted")
    assert f"no model written; continue from the last finished epoch with --resume --checkpoint-dir {ckpt}" \
        in stderr
    assert stdout == ""
    assert sorted(os.listdir(tmp_path)) == ["ckpt", "tiles"] and sorted(os.listdir(ckpt)) == ["last.pt"]
    done = torch.load(ckpt / "last.pt", map_location="cpu", weights_only=False)["epoch"]
    assert done >= 1
    resumed = _train(tiles, "-o", out, "--epochs", done + 1, *TINY, "--checkpoint-dir", ckpt, "--resume")
    assert resumed.exit_code == 0, resumed.stderr
    assert f"after epoch {done}" in resumed.stderr and _report(out)["epochs"] == done + 1
