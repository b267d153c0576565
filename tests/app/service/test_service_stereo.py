"""stereo-matching through the service (skipped until core.stereo exists)."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio
from conftest import KEYS
from servicekit import submit, wait_job

if not hasattr(pytest.importorskip("delineate.core.stereo"), "run_stereo"):
    pytest.skip("delineate.core.stereo has no run_stereo yet", allow_module_level=True)


@pytest.fixture(scope="module")
def pair(data_root):
    """The small scene's image and a copy shifted 6 px to the left (a constant disparity)."""
    left = data_root / "small" / "image.tif"
    right = data_root / "small-right.tif"
    with rasterio.open(left) as src:
        profile, data = src.profile, src.read()
    with rasterio.open(right, "w", **profile) as dst:
        dst.write(np.roll(data, -6, axis=2))
    return left, right


def test_stereo_job_writes_matches_disparity_and_overlay(server, pair):
    left, right = pair
    with server.client(KEYS[0]) as c:
        r = submit(c, {"left": {"href": str(left)}, "right": {"href": str(right)}}, process="stereo-matching")
        assert r.status_code == 201, r.text
        status = wait_job(c, r.json()["jobID"], timeout=180)
        assert status["status"] == "successful", status
        results = c.get(f"/jobs/{status['jobID']}/results").json()
        assert {"matches", "disparity"} <= set(results) <= {"matches", "disparity", "overlay"}
        assert isinstance(results["matches"], dict)
        assert c.get(results["disparity"]["href"]).content[:2] in (b"II", b"MM")


def test_matches_input_is_auto_by_default_or_a_fixed_n(server, pair):
    left, right = pair
    files = {"left": {"href": str(left)}, "right": {"href": str(right)}, "dense": False}
    with server.client(KEYS[0]) as c:
        desc = c.get("/processes/stereo-matching").json()["inputs"]["matches"]
        assert desc["minOccurs"] == 0 and desc["schema"]["default"] == "auto"
        assert {"enum": ["auto"], "type": "string"} in desc["schema"]["anyOf"]
        counts = {}
        for n in ("auto", {"value": 50}):
            r = submit(c, {**files, "matches": n}, process="stereo-matching")
            assert r.status_code == 201, r.text
            status = wait_job(c, r.json()["jobID"], timeout=180)
            assert status["status"] == "successful", status
            doc = c.get(f"/jobs/{status['jobID']}/results").json()["matches"]
            counts[str(n)] = doc["counts"]
        auto = counts["auto"]
        assert auto["sought"] == auto["unambiguous"] > 50
        assert counts["{'value': 50}"]["sought"] == 50
        for bad in (0, 100_001, "many", 2.5, True):
            r = submit(c, {**files, "matches": bad}, process="stereo-matching")
            assert r.status_code in (400, 422), (bad, r.text)
            assert r.headers["content-type"].startswith("application/problem+json")
