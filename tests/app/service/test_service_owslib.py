"""OWSLib, a real OGC API – Processes client, against the live server: list, describe, execute."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import rasterio
from conftest import KEYS
from owslib.ogcapi.processes import Processes
from servicekit import wait_job

ALPHA = KEYS[0]
CONF = "http://www.opengis.net/spec/ogcapi-processes-1/1.0/conf"
GEOTIFF = "image/tiff; application=geotiff"


@pytest.fixture(scope="module")
def inputs(data_root) -> dict[str, dict[str, Any]]:
    """Inputs of every process on the small scene, literals in the spec's qualified form."""
    small = data_root / "small"
    right = data_root / "owslib-right.tif"
    with rasterio.open(small / "image.tif") as src:
        profile, data = src.profile, src.read()
    with rasterio.open(right, "w", **profile) as dst:
        dst.write(np.roll(data, -6, axis=2))  # a constant disparity of 6 px
    return {
        "road-extraction": {"image": {"href": str(small / "image.tif"), "type": GEOTIFF},
                            "resolution": {"value": 4}, "operating_point": "balanced"},
        "stereo-matching": {"left": {"href": str(small / "image.tif")}, "right": {"href": str(right)},
                            "dense": {"value": False}},
        "evaluation": {"derived": {"href": str(small / "reference.geojson")},
                       "reference": {"href": str(small / "reference.geojson")}, "tolerance": {"value": 6}},
    }


def _client(server) -> Processes:
    return Processes(server.base, headers={"X-API-Key": ALPHA}, timeout=300)


def test_owslib_lists_and_describes_every_process(server):
    client = _client(server)
    assert f"{CONF}/core" in client.conformance()["conformsTo"]
    listed = client.processes()
    assert [p["id"] for p in listed] == ["road-extraction", "stereo-matching", "evaluation"]
    for summary in listed:
        described = client.process(summary["id"])
        assert described["id"] == summary["id"] and described["inputs"] and described["outputs"]
        assert {"sync-execute", "async-execute"} <= set(described["jobControlOptions"])
        execute = next(link for link in described["links"] if link["rel"].endswith("/execute"))
        assert execute["href"] == f"{server.base}/processes/{summary['id']}/execution"


@pytest.mark.parametrize("process_id", ["road-extraction", "stereo-matching", "evaluation"])
def test_owslib_executes_every_process_sync_and_async(server, inputs, process_id):
    client = _client(server)
    expected = set(client.process(process_id)["outputs"])
    done = client.execute(process_id, inputs[process_id])  # OWSLib sends Prefer: respond-sync
    assert "Preference-Applied" not in client.response_headers
    produced = set(done)
    assert produced and produced <= expected, done.keys()
    if process_id == "road-extraction":
        assert {f["geometry"]["type"] for f in done["roads"]["features"]} == {"LineString"}
    if process_id == "evaluation":
        assert done["report"]["completeness"] == 1.0

    status = client.execute(process_id, inputs[process_id], async_=True)
    assert client.response_headers["Preference-Applied"] == "respond-async"
    assert status["status"] in ("accepted", "running", "successful") and status["processID"] == process_id
    assert client.response_headers["Location"] == f"{server.base}/jobs/{status['jobID']}"
    with server.client(ALPHA) as c:
        final = wait_job(c, status["jobID"], timeout=300)
    assert final["status"] == "successful", final
    results = client._request(path=f"jobs/{status['jobID']}/results")  # no public call for it in 0.35
    assert set(results) == produced


def test_owslib_sees_a_bad_input_as_an_error(server, inputs):
    client = _client(server)
    bad = {**inputs["evaluation"], "tolerance": {"value": -5}}
    with pytest.raises(RuntimeError, match="tolerance"):
        client.execute("evaluation", bad)
    outside = {**inputs["evaluation"], "derived": {"href": "/nowhere/roads.geojson"}}
    with pytest.raises(RuntimeError, match=r"derived: /nowhere/roads\.geojson is outside the data roots"):
        client.execute("evaluation", outside)
