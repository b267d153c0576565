"""Requests that used to get a 500 or a wrong answer, on a live server: each its 4xx, nothing left behind."""

from __future__ import annotations

import json
import re
import shlex
import subprocess
from pathlib import Path

import httpx
import numpy as np
import pytest
import rasterio
from conftest import KEYS
from rasterio.transform import from_origin
from servicekit import eventually, files_under, submit, wait_job

ALPHA, _ = KEYS
PROBLEM = "application/problem+json"
README = Path(__file__).resolve().parents[3] / "README.md"


def is_problem(r: httpx.Response, status: int) -> dict:
    assert r.status_code == status, r.text
    assert r.headers["content-type"] == PROBLEM
    body = r.json()
    assert body["status"] == status and body["detail"] and "Traceback" not in r.text
    return body


@pytest.fixture(scope="module")
def coarse(data_root) -> Path:
    """A 64² raster of 300 m pixels with a CRS."""
    path = data_root / "coarse" / "coarse.tif"
    path.parent.mkdir(exist_ok=True)
    with rasterio.open(path, "w", driver="GTiff", width=64, height=64, count=1, dtype="uint8",
                       crs="EPSG:32618", transform=from_origin(500000, 4000000, 300, 300)) as ds:
        ds.write(np.full((1, 64, 64), 100, np.uint8))
    return path


@pytest.mark.parametrize("bad", ["NaN", "Infinity", "-Infinity"])
def test_a_fundamental_matrix_of_nan_or_infinity_is_a_422(server, small, bad):
    before = server.store().list_jobs(limit=1)[1]
    image = json.dumps({"href": str(small / "image.tif")})
    matrix = f"[0, 0, 0, 0, 0, -1, 0, 1, {bad}]"
    body = f'{{"inputs": {{"left": {image}, "right": {image}, "fundamental": {matrix}}}}}'
    with server.client(ALPHA) as c:
        r = c.post("/processes/stereo-matching/execution", content=body,
                   headers={"Content-Type": "application/json", "Prefer": "respond-async"})
    assert "fundamental" in is_problem(r, 422)["detail"]
    assert server.store().list_jobs(limit=1)[1] == before


def test_a_form_body_is_a_415_with_a_hint(server, small):
    with server.client(ALPHA) as c:
        for path in ("/v1/roads", "/processes/road-extraction/execution", "/v1/trace"):
            for ctype in ("application/x-www-form-urlencoded", "text/plain", None):
                r = c.post(path, content=json.dumps({"image": str(small / "image.tif")}),
                           headers={"Content-Type": ctype} if ctype else {})
                assert "Content-Type: application/json" in is_problem(r, 415)["detail"]
        # JSON types (application/json, +json) go through
        for ctype in ("application/json", "application/json; charset=utf-8", "application/geo+json"):
            headers = {"Prefer": "respond-async", "Content-Type": ctype}
            r = c.post("/v1/roads", content=json.dumps({"image": str(small / "image.tif")}), headers=headers)
            assert r.status_code == 201, (ctype, r.text)
            c.delete(f"/jobs/{r.json()['jobID']}")


def test_the_readmes_curl_example_works_as_written(server, small, tmp_path):
    commands = re.findall(r"^curl .*?(?<!\\)$", README.read_text(), re.S | re.M)
    (line,) = [m for m in commands if "/v1/roads" in m]
    words = shlex.split(line.replace("\\\n", " "))
    out = words.index(">")
    assert words[out - 1] == "http://host:8000/v1/roads"
    words = [*words[: out - 1], f"{server.base}/v1/roads", "-sS", "-o", str(tmp_path / "roads.geojson"),
             "-w", "%{http_code}"]
    words = [w.replace("key-one", ALPHA).replace("/data/ortho.tif", str(small / "image.tif")) for w in words]
    done = subprocess.run(words, capture_output=True, text=True, timeout=300, check=True)
    assert done.stdout == "200", (done.stdout, (tmp_path / "roads.geojson").read_text()[:500])
    doc = json.loads((tmp_path / "roads.geojson").read_text())
    assert doc["type"] == "FeatureCollection" and doc["features"]


def _multipart(name: str, data: bytes, boundary: str = "XyZ") -> bytes:
    return (f"--{boundary}\r\nContent-Disposition: form-data; name=\"file\"; filename=\"{name}\"\r\n"
            "Content-Type: application/octet-stream\r\n\r\n").encode() + data


def test_a_multipart_upload_without_its_closing_boundary_is_a_400_and_nothing_is_kept(server):
    before = files_under(server.data_dir)
    headers = {"Content-Type": "multipart/form-data; boundary=XyZ"}
    with server.client(ALPHA) as c:
        r = c.post("/uploads", content=_multipart("cut.tif", b"\0" * 5000), headers=headers)
        assert "closing boundary" in is_problem(r, 400)["detail"]
        assert files_under(server.data_dir) == before
        # with it, the upload is kept
        r = c.post("/uploads", content=_multipart("whole.tif", b"\0" * 5000) + b"\r\n--XyZ--\r\n",
                   headers=headers)
        assert r.status_code == 201 and r.json()["size"] == 5000
        c.delete(f"/uploads/{r.json()['id']}")


def test_an_idempotency_key_of_a_dismissed_job_makes_a_new_job(server, small):
    inputs = {"image": {"href": str(small / "image.tif")}}
    with server.client(ALPHA) as c:
        first = submit(c, inputs, headers={"Idempotency-Key": "dismissed-once"})
        again = submit(c, inputs, headers={"Idempotency-Key": "dismissed-once"})
        assert first.status_code == 201 and again.json()["jobID"] == first.json()["jobID"]
        assert c.delete(f"/jobs/{first.json()['jobID']}").status_code == 200
        fresh = submit(c, inputs, headers={"Idempotency-Key": "dismissed-once"})
        assert fresh.status_code == 201 and fresh.json()["jobID"] != first.json()["jobID"]
        status = c.get(f"/jobs/{fresh.json()['jobID']}").json()["status"]
        assert status in ("accepted", "running", "successful")
        assert submit(c, inputs, headers={"Idempotency-Key": "dismissed-once"}).json()["jobID"] == \
            fresh.json()["jobID"]
        c.delete(f"/jobs/{fresh.json()['jobID']}")


class NothingMade:
    """Checks that what runs inside makes no job and no file: no upload, no job folder; new files
    only of jobs made before (a dismissed job's worker may still be writing its outputs)."""

    def __init__(self, server) -> None:
        self.server = server

    def __enter__(self) -> None:
        # jobs of earlier tests still running would write their files meanwhile
        assert eventually(lambda: self.server.store().list_jobs(status=("accepted", "running"),
                                                                limit=1)[1] == 0, timeout=300)
        jobs, self.count = self.server.store().list_jobs(limit=1000)
        self.ids, self.files = {job.id for job in jobs}, files_under(self.server.data_dir)

    def __exit__(self, *exc) -> None:
        if exc[0] is not None:
            return
        assert self.server.store().list_jobs(limit=1)[1] == self.count
        new = files_under(self.server.data_dir) - self.files
        assert all(f.startswith("jobs/") and f.split("/")[1] in self.ids for f in new), new


def test_a_resolution_too_fine_for_the_raster_is_refused_at_submission(server, coarse):
    with NothingMade(server), server.client(ALPHA) as c:
        for extra in ({"resolution": 8}, {"resolution": 8, "second_resolution": 4}):
            r = submit(c, {"image": {"href": str(coarse)}, **extra})
            detail = is_problem(r, 422)["detail"]
            assert "300 m" in detail and "resolution" in detail


def test_the_classic_detector_under_2_m_is_refused_at_submission(server, small):
    image = {"href": str(small / "image.tif")}  # 2 m: the classic detector's under auto
    with NothingMade(server), server.client(ALPHA) as c:
        r = submit(c, {"image": image, "detector": "classic", "resolution": 1})
        assert "line detector works at 2–8 m" in is_problem(r, 422)["detail"]
        r = submit(c, {"image": image, "resolution": 1})
        detail = is_problem(r, 422)["detail"]
        assert "classic line detector" in detail and "not 1 m" in detail


@pytest.fixture(scope="module")
def thin(data_root) -> dict[str, Path]:
    """Rasters of 1 m pixels with a CRS: 1 × 5000, 5000 × 1 and 1 × 1 px."""
    paths = {}
    for h, w in ((1, 5000), (5000, 1), (1, 1)):
        path = paths[f"{h}x{w}"] = data_root / "thin" / f"thin_{h}x{w}.tif"
        path.parent.mkdir(exist_ok=True)
        with rasterio.open(path, "w", driver="GTiff", width=w, height=h, count=1, dtype="uint8",
                           crs="EPSG:32618", transform=from_origin(500000, 4000000, 1, 1)) as ds:
            ds.write(np.full((1, h, w), 100, np.uint8))
    return paths


def test_an_image_too_small_for_line_detection_is_refused_at_submission(server, thin):
    with NothingMade(server), server.client(ALPHA) as c:
        for name, what in (("1x5000", "too thin"), ("5000x1", "too thin"), ("1x1", "too small")):
            for extra, need in (({}, "at least 16 m (16 px of this image)"),  # auto: learned at 1 m
                                ({"detector": "classic"}, "at least 76 m (76 px of this image)")):
                r = submit(c, {"image": {"href": str(thin[name])}, **extra})
                detail = is_problem(r, 422)["detail"]
                assert what in detail and need in detail and "nodata" not in detail, detail
                assert f"thin_{name}.tif" in detail


def test_errors_name_files_as_the_client_did(server, data_root, coarse):
    # a relative href is found under a data root: the answer names it as sent, not where it is
    with server.client(ALPHA) as c:
        r = submit(c, {"image": {"href": "coarse/coarse.tif"}, "resolution": 8})
        detail = is_problem(r, 422)["detail"]
        assert str(data_root) not in detail and str(data_root.resolve()) not in detail
        bomb = data_root / "coarse" / "wide.tif"
        with rasterio.open(bomb, "w", driver="GTiff", width=100_000, height=100_000, count=1,
                           dtype="uint8", crs="EPSG:32618", transform=from_origin(500000, 4000000, 1, 1),
                           tiled=True, compress="deflate", SPARSE_OK=True):
            pass
        for href in ("coarse/wide.tif", "./coarse/../coarse/wide.tif"):
            detail = is_problem(submit(c, {"image": {"href": href}}), 413)["detail"]
            assert href in detail and str(data_root) not in detail and str(data_root.resolve()) not in detail
        detail = is_problem(c.post("/v1/trace", json={"image": {"href": "coarse/wide.tif"},
                                                     "points": [[-75, 36], [-75, 36.01]]}), 413)["detail"]
        assert str(data_root) not in detail and str(data_root.resolve()) not in detail


def test_v1_roads_takes_second_resolution(server, small):
    with server.client(ALPHA) as c:
        r = c.post("/v1/roads", json={"image": str(small / "image.tif"), "resolution": 4,
                                      "second_resolution": 2}, headers={"Prefer": "respond-async"})
        assert r.status_code == 201, r.text
        job_id = r.json()["jobID"]
        assert server.store().get(job_id).inputs["second_resolution"] == 2
        c.delete(f"/jobs/{job_id}")
        is_problem(c.post("/v1/roads", json={"image": str(small / "image.tif"), "resolution": 4,
                                             "second_resolution": 4}), 422)
        is_problem(c.post("/v1/roads", json={"image": str(small / "image.tif"), "second_resolution": 1}), 422)


def test_a_finished_job_is_still_reached_by_its_key(server, small):
    with server.client(ALPHA) as c:
        r = submit(c, {"image": {"href": str(small / "image.tif")}}, headers={"Idempotency-Key": "kept"})
        status = wait_job(c, r.json()["jobID"])
        again = submit(c, {"image": {"href": str(small / "image.tif")}}, headers={"Idempotency-Key": "kept"})
        assert again.json()["jobID"] == status["jobID"]
