"""The OGC API – Processes Part 1 surface (the CITE suite's checks, mirrored), and the CLI client."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import httpx
from conftest import KEYS
from servicekit import submit, wait_job

from delineate.core.roads.job import OPERATING_POINTS
from delineate.core.roads.pipeline import LINE_DETECTOR_RANGE_M, RESOLUTION_RANGE_M
from delineate.core.stereo.params import N_MATCHES_RANGE
from delineate.schemas import processes as edge

OGC = "http://www.opengis.net/spec/ogcapi-processes-1/1.0/conf/"


def test_landing_page_and_conformance(server):
    landing = httpx.get(f"{server.base}/").json()
    rels = {link["rel"] for link in landing["links"]}
    assert {
        "self",
        "service-desc",
        "service-doc",
        "http://www.opengis.net/def/rel/ogc/1.0/conformance",
        "http://www.opengis.net/def/rel/ogc/1.0/processes",
        "http://www.opengis.net/def/rel/ogc/1.0/job-list",
    } <= rels
    conforms = httpx.get(f"{server.base}/conformance").json()["conformsTo"]
    for cls in ("core", "json", "oas30", "job-list", "dismiss", "ogc-process-description"):
        assert OGC + cls in conforms


def test_process_list_and_descriptions(server):
    listing = httpx.get(f"{server.base}/processes").json()
    assert [p["id"] for p in listing["processes"]] == ["road-extraction", "stereo-matching", "evaluation"]
    for p in listing["processes"]:
        assert {"sync-execute", "async-execute", "dismiss"} <= set(p["jobControlOptions"])
        desc = httpx.get(next(link["href"] for link in p["links"] if link["rel"] == "self")).json()
        assert desc["inputs"] and desc["outputs"]
    roads = httpx.get(f"{server.base}/processes/road-extraction").json()
    assert set(roads["inputs"]) >= {
        "image",
        "images",
        "dem",
        "dsm",
        "reference",
        "resolution",
        "operating_point",
    }
    assert set(roads["outputs"]) >= {"roads", "report", "overlay"}
    res = roads["inputs"]["resolution"]
    # no default: 1 m on the learned detector's evidence, 4 m on the line detector's (2–8 m only)
    assert (res["schema"]["minimum"], res["schema"]["maximum"]) == (1.0, 8.0)
    second = roads["inputs"]["second_resolution"]["schema"]  # the line detector's
    assert (second["minimum"], second["maximum"]) == (2.0, 8.0)
    assert "default" not in res["schema"]
    detector = roads["inputs"]["detector"]["schema"]
    assert detector["oneOf"][0]["enum"] == ["auto", "learned", "classic"] and detector["default"] == "auto"
    assert detector["oneOf"][1]["contentMediaType"] == "application/onnx"
    assert roads["inputs"]["image"]["minOccurs"] == 1 and roads["inputs"]["dem"]["minOccurs"] == 0
    assert roads["inputs"]["images"]["maxOccurs"] == 16
    assert roads["inputs"]["image"]["schema"]["contentMediaType"] == edge.GEOTIFF
    assert roads["inputs"]["operating_point"]["schema"]["enum"] == list(OPERATING_POINTS)


def test_edge_bounds_agree_with_core():
    assert edge.RESOLUTION_RANGE_M == RESOLUTION_RANGE_M
    assert edge.LINE_DETECTOR_RANGE_M == LINE_DETECTOR_RANGE_M
    assert edge.OPERATING_POINTS == OPERATING_POINTS
    assert edge.OperatingPoint.__args__ == OPERATING_POINTS
    assert edge.STEREO_MATCHES_RANGE == N_MATCHES_RANGE


def submit_cli(server, *args: str, key: str | None = KEYS[0]) -> subprocess.CompletedProcess[str]:
    """``delineate submit road-extraction --server … [--api-key …] ARGS``."""
    auth = ["--api-key", key] if key else []
    cmd = [sys.executable, "-m", "delineate.app.cli", "submit", "road-extraction", "--server", server.base]
    cmd += [*auth, *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def test_submit_command_waits_and_downloads(server, small, tmp_path):
    out = tmp_path / "results"
    run = submit_cli(
        server,
        "-i",
        f"image={small / 'image.tif'}",
        "-i",
        "resolution=4",
        "-i",
        f"reference={small / 'reference.geojson'}",
        "-o",
        str(out),
        "--upload",
    )
    assert run.returncode == 0, run.stderr
    status = json.loads(run.stdout)
    assert status["status"] == "successful"
    assert re.search(r"^delineate: \d+ s: job 100/100 done$", run.stderr, re.M), run.stderr  # not a terminal
    names = ["overlay.png", "report.json", "roads.geojson", "vertices.geojson"]
    assert sorted(p.name for p in out.iterdir()) == names
    with server.client(KEYS[0]) as c:
        served = c.get(f"/jobs/{status['jobID']}/results").json()["roads"]
    assert json.loads((out / "roads.geojson").read_text())["features"] == served["features"]


def test_submit_command_errors(server, small):
    bad = submit_cli(server, "-i", "image=/etc/hostname")
    assert bad.returncode == 2 and "outside the data roots" in bad.stderr and "Traceback" not in bad.stderr
    nokey = submit_cli(server, "-i", f"image={small / 'image.tif'}", key=None)
    assert nokey.returncode == 2 and "401" in nokey.stderr
    with server.client(KEYS[0]) as c:
        before = c.get("/jobs").json()["jobs"]
    nowhere = submit_cli(server, "-i", f"image={small / 'image.tif'}", "-o", "/proc/delineate-results")
    assert nowhere.returncode == 2 and "cannot write" in nowhere.stderr and "Traceback" not in nowhere.stderr
    with server.client(KEYS[0]) as c:
        assert c.get("/jobs").json()["jobs"] == before  # refused before a job was made


def test_evaluation_process(server, small):
    with server.client(KEYS[0]) as c:
        r = submit(
            c,
            {
                "derived": {"href": str(small / "reference.geojson")},
                "reference": {"href": str(small / "reference.geojson")},
                "dont_evaluate": {"href": str(small / "dont_evaluate.geojson")},
                "tolerance": 5,
            },
            process="evaluation",
        )
        assert r.status_code == 201, r.text
        status = wait_job(c, r.json()["jobID"])
        assert status["status"] == "successful", status
        results = c.get(f"/jobs/{status['jobID']}/results").json()
        assert results["report"]["completeness"] == 1.0
        assert c.get(results["overlay"]["href"]).content[:4] == b"\x89PNG"
        # the TP/FP/FN pieces: their lengths by class are the report's (to the pieces' millimetres)
        pieces = c.get(f"/jobs/{status['jobID']}/results/pieces").json()["features"]
        lengths = results["report"]["lengths_m"]
        by_class = (("tp", "derived", "tp_derived"), ("fp", "derived", "fp"), ("fn", "reference", "fn"))
        for cls, side, key in by_class:
            mine = [f["properties"] for f in pieces if f["properties"]["class"] == cls]
            assert all(p["side"] == side for p in mine)
            assert abs(sum(p["length_m"] for p in mine) - lengths[key]) <= 0.001 * (len(mine) + 1)
        assert lengths["tp_derived"] > 0 and {f["geometry"]["type"] for f in pieces} == {"LineString"}
