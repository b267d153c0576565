"""Scheduled submission (docs/scheduled-submission.md): a rerun of scripts/submit-folder.sh adds no job."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import rasterio
from conftest import KEYS

from delineate.app.cli.submit import derived_key
from delineate.core.synth import generate_scene

REPO = Path(__file__).resolve().parents[3]
SCRIPT = REPO / "scripts" / "submit-folder.sh"
DESCRIPTION = {"id": "road-extraction", "inputs": {"image": {"schema": {"contentMediaType": "image/tiff"}},
                                                   "resolution": {"schema": {"type": "number"}}}}


def test_derived_key_follows_the_content_not_the_name(tmp_path):
    a, b = tmp_path / "a.tif", tmp_path / "b.tif"
    a.write_bytes(b"one orthophoto")
    b.write_bytes(b"one orthophoto")
    key = derived_key("road-extraction", (f"image={a}", "resolution=4"), DESCRIPTION)
    assert key.startswith("delineate-") and len(key) == 10 + 64
    assert derived_key("road-extraction", ("resolution=4", f"image={b}"), DESCRIPTION) == key
    assert derived_key("road-extraction", (f"image={a}", "resolution=2"), DESCRIPTION) != key
    assert derived_key("evaluation", (f"image={a}", "resolution=4"), DESCRIPTION) != key
    b.write_bytes(b"another orthophoto")
    assert derived_key("road-extraction", (f"image={b}", "resolution=4"), DESCRIPTION) != key


def run_folder(server, incoming: Path, results: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "DELINEATE": f"{sys.executable} -m delineate.app.cli",
           "DELINEATE_SERVER": server.base, "DELINEATE_API_KEY": KEYS[1]}
    return subprocess.run(["bash", str(SCRIPT), str(incoming), str(results), "-i", "resolution=4"],
                          capture_output=True, text=True, env=env, timeout=300)


def job_ids(results: Path) -> dict[str, str]:
    return {p.parent.name: json.loads(p.read_text())["jobID"] for p in results.glob("*/job.json")}


def test_submit_folder_rerun_submits_nothing_twice(server, data_root, tmp_path):
    incoming = data_root / "incoming"  # under the server's data roots
    for seed in (7, 8):
        scene = generate_scene(tmp_path / f"scene{seed}", seed=seed, size=256, resolution=2.0)
        incoming.mkdir(exist_ok=True)
        os.replace(scene.image, incoming / f"ortho{seed}.tif")
    results = tmp_path / "roads"

    def count() -> int:
        with server.client(KEYS[1]) as c:
            page = c.get("/jobs", params={"processID": "road-extraction", "limit": 1}).json()
            return int(page["numberMatched"])

    before = count()
    first = run_folder(server, incoming, results)
    assert first.returncode == 0, first.stderr
    ids = job_ids(results)
    assert sorted(ids) == ["ortho7", "ortho8"] and len(set(ids.values())) == 2
    assert all((results / name / "roads.geojson").is_file() for name in ids)
    assert count() == before + 2

    again = run_folder(server, incoming, results)
    assert again.returncode == 0, again.stderr
    assert job_ids(results) == ids and count() == before + 2  # the same jobs, none new

    with rasterio.open(incoming / "ortho8.tif", "r+") as ds:  # new content, same name
        band = ds.read(1)
        band[0, 0] = band.max() if band[0, 0] != band.max() else band.min()
        ds.write(band, 1)
    third = run_folder(server, incoming, results)
    assert third.returncode == 0, third.stderr
    now = job_ids(results)
    assert now["ortho7"] == ids["ortho7"] and now["ortho8"] != ids["ortho8"] and count() == before + 3
