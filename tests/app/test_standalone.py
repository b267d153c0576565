"""``python -m delineate.app.jobs.standalone``: one process run without a server (QGIS's local runs)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from delineate.core.synth import generate_scene

REPO = Path(__file__).resolve().parents[2]


def standalone(request: dict, outdir: Path, tmp_path: Path) -> tuple[int, list[dict], str]:
    path = tmp_path / "request.json"
    path.write_text(json.dumps(request))
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    done = subprocess.run([sys.executable, "-m", "delineate.app.jobs.standalone", str(path), str(outdir)],
                          capture_output=True, text=True, timeout=300, env=env)
    return done.returncode, [json.loads(line) for line in done.stdout.splitlines()], done.stderr


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("standalone") / "scene"
    generate_scene(root, seed=3, size=256, resolution=2.0)
    return root


def test_a_road_extraction_writes_the_services_files_and_reports_progress(scene, tmp_path):
    code, said, err = standalone({"process": "road-extraction", "inputs": {"resolution": 4},
                                  "files": {"image": str(scene / "image.tif")}}, tmp_path / "out", tmp_path)
    assert code == 0, err
    *progress, result = said
    percents = [p["progress"] for p in progress]
    assert percents == sorted(percents) and percents[0] >= 0 and percents[-1] <= 99
    assert [p["stage"] for p in progress][-1] == "writing outputs"
    outputs = result["outputs"]
    assert {"roads", "vertices", "report"} <= set(outputs)
    roads = json.loads((tmp_path / "out" / outputs["roads"]).read_text())
    assert roads["type"] == "FeatureCollection" and roads["features"]


def test_describe_and_trace(scene, tmp_path):
    code, said, _ = standalone({"describe": "evaluation"}, tmp_path, tmp_path)
    assert code == 0 and {"derived", "reference"} <= set(said[-1]["inputs"])
    reference = json.loads((scene / "reference.geojson").read_text())
    line = max((f["geometry"]["coordinates"] for f in reference["features"]
                if f["geometry"]["type"] == "LineString"), key=len)
    clicks = [line[len(line) * k // 8][:2] for k in (2, 6)]
    code, said, err = standalone({"trace": {"image": str(scene / "image.tif"), "points": clicks}}, tmp_path,
                                 tmp_path)
    assert code == 0, err
    assert said[-1]["feature"]["geometry"]["type"] == "LineString"


@pytest.mark.parametrize(("request_", "message"), [
    ({"process": "nothing"}, "no process 'nothing' (there are "),
    ({"process": "road-extraction", "inputs": {"resolution": 0.01}, "files": {"image": "/nowhere.tif"}},
     "road-extraction: "),
    ({"trace": {"image": 3}}, "trace: needs an image path"),
])
def test_a_bad_request_is_one_line_and_exit_2(request_, message, tmp_path):
    code, said, err = standalone(request_, tmp_path / "out", tmp_path)
    assert code == 2 and len(said) == 1 and said[0]["error"].startswith(message), said
    assert "Traceback" not in err and not (tmp_path / "out").exists()
