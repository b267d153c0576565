"""road-extraction with elevation: the 3-D refinement (HRA) runs in the job, ribbons come out."""

from __future__ import annotations

import pytest
from conftest import KEYS
from servicekit import submit, wait_job

pytest.importorskip("delineate.core.roads.refine3d")


def test_road_job_with_a_dem_adds_the_3d_refinement(server, small):
    with server.client(KEYS[0]) as c:
        r = submit(
            c,
            {
                "image": {"href": str(small / "image.tif")},
                "dem": {"href": str(small / "dem.tif")},
                "dsm": {"href": str(small / "dsm.tif")},
            },
        )
        assert r.status_code == 201, r.text
        status = wait_job(c, r.json()["jobID"], timeout=120)
        assert status["status"] == "successful", status
        assert "3-D refinement" in [s["stage"] for s in status["stages"]]
        results = c.get(f"/jobs/{status['jobID']}/results").json()
    assert set(results) == {"roads", "vertices", "report", "overlay", "ribbons"}
    roads = results["roads"]["features"]
    assert roads and all(len(xyz) == 3 for f in roads for xyz in f["geometry"]["coordinates"])
    assert results["ribbons"]["type"] == "FeatureCollection"
