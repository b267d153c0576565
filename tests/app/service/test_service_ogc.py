"""OGC API – Processes 1.0 (Core, JSON, job-list) requirements on the live server, one test each."""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import Any

from conftest import KEYS
from servicekit import files_under, wait_job

ALPHA = KEYS[0]


def _evaluation(scene: Path, **extra: Any) -> dict[str, Any]:
    return {"derived": {"href": str(scene / "reference.geojson")},
            "reference": {"href": str(scene / "reference.geojson")}, **extra}


def _walk(doc: Any) -> list[Any]:
    """Every object and list inside a JSON document."""
    out = [doc]
    if isinstance(doc, dict):
        for value in doc.values():
            out.extend(_walk(value))
    elif isinstance(doc, list):
        for value in doc:
            out.extend(_walk(value))
    return out


def test_without_prefer_the_execution_is_synchronous(server, small):
    """/req/core/job-creation-default-execution-mode: a process offering both modes runs synchronously."""
    with server.client(ALPHA) as c:
        r = c.post("/processes/evaluation/execution", json={"inputs": _evaluation(small)})
        assert r.status_code == 200, r.text
        assert "Preference-Applied" not in r.headers
        assert r.json()["report"]["completeness"] == 1.0
        # asked for, the asynchronous mode is applied and said so
        r = c.post("/processes/evaluation/execution", json={"inputs": _evaluation(small)},
                   headers={"Prefer": "respond-async"})
        assert r.status_code == 201 and r.headers["Preference-Applied"] == "respond-async"
        assert wait_job(c, r.json()["jobID"])["status"] == "successful"


def test_inputs_as_qualified_values_are_taken(server, small):
    """Inputs in the spec's qualified form, {"value": ...}, mean the same as the bare value."""
    with server.client(ALPHA) as c:
        def run(tolerance: Any) -> Any:
            return c.post("/processes/evaluation/execution",
                          json={"inputs": _evaluation(small, tolerance=tolerance)})

        bare, qualified = run(3), run({"value": 3, "mediaType": "text/plain"})
        assert bare.status_code == qualified.status_code == 200, qualified.text
        assert bare.json()["report"]["inputs"]["tolerance_m"] == 3
        assert qualified.json()["report"]["inputs"]["tolerance_m"] == 3
        # a qualified value is checked as the value is
        bad = run({"value": -1})
        assert bad.status_code == 422 and bad.headers["content-type"] == "application/problem+json"


def test_outputs_with_a_format_and_inline_pictures(server, small):
    """outputs.NAME.format names the media type; transmissionMode value puts a picture inline (base64)."""
    outputs = {"report": {"format": {"mediaType": "application/json"}},
               "overlay": {"transmissionMode": "value", "format": {"mediaType": "image/png"}}}
    with server.client(ALPHA) as c:
        r = c.post("/processes/evaluation/execution", json={"inputs": _evaluation(small), "outputs": outputs})
        assert r.status_code == 200, r.text
        doc = r.json()
        assert set(doc) == {"report", "overlay"} and doc["report"]["completeness"] == 1.0
        overlay = doc["overlay"]
        assert overlay["mediaType"] == "image/png" and overlay["encoding"] == "base64"
        assert base64.b64decode(overlay["value"])[:4] == b"\x89PNG"
        # by reference, the default for a picture: a link
        r = c.post("/processes/evaluation/execution",
                   json={"inputs": _evaluation(small), "outputs": {"overlay": {}}})
        assert r.json()["overlay"]["href"].endswith("/results/overlay")
        csv = {"report": {"format": {"mediaType": "text/csv"}}}
        wrong = c.post("/processes/evaluation/execution", json={"inputs": _evaluation(small), "outputs": csv})
        assert wrong.status_code == 400 and "only available as application/json" in wrong.json()["detail"]


def test_process_descriptions_give_the_values_schema(server):
    """A file input's schema is that of its value, with contentMediaType; no "default": null."""
    with server.client(ALPHA) as c:
        for summary in c.get("/processes").json()["processes"]:
            described = c.get(f"/processes/{summary['id']}").json()
            for name, entry in described["inputs"].items():
                schema = entry["schema"]
                assert "required" not in schema and "properties" not in schema, (summary["id"], name)
                assert schema.get("default", 0) is not None, (summary["id"], name)
            for entry in described["outputs"].values():
                assert "contentMediaType" in entry["schema"]
        roads = c.get("/processes/road-extraction").json()["inputs"]
    assert roads["image"]["schema"] == {"type": "string", "contentEncoding": "binary",
                                        "contentMediaType": "image/tiff; application=geotiff"}
    assert roads["reference"]["schema"] == {"type": "object", "contentMediaType": "application/geo+json"}
    assert "default" not in roads["second_resolution"]["schema"]


def test_links_have_no_null_members_and_jobs_link_their_status(server, small):
    with server.client(ALPHA) as c:
        r = c.post("/processes/evaluation/execution", json={"inputs": _evaluation(small)},
                   headers={"Prefer": "respond-async"})
        job = r.json()
        wait_job(c, job["jobID"])
        docs = [c.get(path).json() for path in ("/", "/conformance", "/processes", "/processes/evaluation",
                                                 "/jobs", f"/jobs/{job['jobID']}")]
    for doc in [*docs, job]:
        for link in (x for x in _walk(doc) if isinstance(x, dict) and "href" in x and "rel" in x):
            assert None not in link.values(), link
    rels = {link["rel"]: link["href"] for link in job["links"]}
    assert rels["status"] == rels["monitor"] == rels["self"] == r.headers["Location"]


def test_cors_preflight_and_exposed_headers(server, small):
    origin = {"Origin": "https://gis.example.org"}
    with server.client(ALPHA) as c:
        pre = c.options("/processes/evaluation/execution", headers={
            **origin, "Access-Control-Request-Method": "POST",
            "Access-Control-Request-Headers": "content-type, x-api-key, prefer"})
        assert pre.status_code == 200, pre.text
        assert pre.headers["access-control-allow-origin"] in ("*", origin["Origin"])
        assert "POST" in pre.headers["access-control-allow-methods"]
        assert "x-api-key" in pre.headers["access-control-allow-headers"].lower()
        r = c.post("/processes/evaluation/execution", json={"inputs": _evaluation(small)},
                   headers={**origin, "Prefer": "respond-async"})
        assert r.status_code == 201
        exposed = r.headers["access-control-expose-headers"].lower()
        assert "location" in exposed and "preference-applied" in exposed
        # an error carries them too, so that a page can read it
        missing = c.get("/jobs/0123456789abcdef0123456789abcdef", headers=origin)
        assert missing.status_code == 404 and "access-control-allow-origin" in missing.headers


#: The members an OpenAPI 3.0 Schema Object may have (besides x- extensions).
SCHEMA_30 = frozenset({
    "title", "multipleOf", "maximum", "exclusiveMaximum", "minimum", "exclusiveMinimum", "maxLength",
    "minLength", "pattern", "maxItems", "minItems", "uniqueItems", "maxProperties", "minProperties",
    "required", "enum", "type", "not", "allOf", "oneOf", "anyOf", "items", "properties",
    "additionalProperties", "description", "format", "default", "nullable", "discriminator", "readOnly",
    "writeOnly", "example", "externalDocs", "deprecated", "xml", "$ref"})
TYPES_30 = {"array", "boolean", "integer", "number", "object", "string"}


def _schemas(node: Any, inside: bool = False) -> list[dict[str, Any]]:
    """Every Schema Object of an OpenAPI document."""
    if isinstance(node, list):
        return [s for v in node for s in _schemas(v, inside)]
    if not isinstance(node, dict):
        return []
    found = [node] if inside else []
    for key, value in node.items():
        if inside and key in ("properties",):
            found += [s for v in value.values() for s in _schemas(v, True)]
        elif inside and key in ("items", "not", "additionalProperties"):
            found += _schemas(value, True)
        elif inside and key in ("allOf", "anyOf", "oneOf"):
            found += [s for v in value for s in _schemas(v, True)]
        elif key == "schemas" and not inside:
            found += [s for v in value.values() for s in _schemas(v, True)]
        elif key == "schema" and not inside:
            found += _schemas(value, True)
        elif not inside:
            found += _schemas(value, False)
    return found


def test_the_api_definition_is_openapi_3_0_as_conformance_says(server):
    with server.client(ALPHA) as c:
        doc = c.get("/openapi.json").json()
        classes = c.get("/conformance").json()["conformsTo"]
        landing = c.get("/").json()
    assert "http://www.opengis.net/spec/ogcapi-processes-1/1.0/conf/oas30" in classes
    assert doc["openapi"] == "3.0.3"
    described = next(link for link in landing["links"] if link["rel"] == "service-desc")
    assert described["type"] == "application/vnd.oai.openapi+json;version=3.0"
    schemas = _schemas(doc)
    assert len(schemas) > 100
    for schema in schemas:
        extra = {k for k in schema if not k.startswith("x-")} - SCHEMA_30
        assert not extra, (extra, schema)
        assert schema.get("type", "object") in TYPES_30, schema
        for bound in ("exclusiveMinimum", "exclusiveMaximum"):
            assert isinstance(schema.get(bound, False), bool), schema
        if "$ref" in schema:
            assert set(schema) == {"$ref"}, schema  # 3.0 ignores a reference's siblings


def test_the_job_list_filters_by_type_creation_time_and_duration(server, small):
    """/req/job-list/type-definition, datetime-definition, duration-definition."""
    import datetime as dt
    import time

    before = dt.datetime.now(dt.UTC) - dt.timedelta(seconds=1)
    with server.client(ALPHA) as c:
        r = c.post("/processes/evaluation/execution", json={"inputs": _evaluation(small)},
                   headers={"Prefer": "respond-async"})
        job_id = r.json()["jobID"]
        wait_job(c, job_id)
        time.sleep(0.01)

        def ids(**query: Any) -> list[str]:
            r = c.get("/jobs", params={"limit": 1000, **query})
            assert r.status_code == 200, r.text
            return [j["jobID"] for j in r.json()["jobs"]]

        since = before.isoformat().replace("+00:00", "Z")
        assert job_id in ids(datetime=f"{since}/..")
        assert job_id in ids(datetime=f"{since}/{dt.datetime.now(dt.UTC).isoformat()}")
        assert job_id in ids(datetime=before.date().isoformat()) or before.date() != dt.date.today()
        assert job_id not in ids(datetime=f"../{(before - dt.timedelta(hours=1)).isoformat()}")
        assert job_id in ids(minDuration=0, maxDuration=3600)
        assert job_id not in ids(minDuration=3600)
        assert job_id in ids(type="process")
        assert ids(type="workflow") == []
        # the filters travel with the page links
        page = c.get("/jobs", params={"limit": 1, "type": "process", "minDuration": 0}).json()
        nxt = next((link["href"] for link in page["links"] if link["rel"] == "next"), None)
        assert nxt is None or ("type=process" in nxt and "minDuration=0" in nxt)
        for bad in ("yesterday", "2026-01-01T00:00:00", "../..", "2026-02-01/2026-01-01"):
            r = c.get("/jobs", params={"datetime": bad})
            assert r.status_code == 400 and r.headers["content-type"] == "application/problem+json", bad


def test_file_inputs_given_inline_as_qualified_values(server, small):
    """A file input's value inline: a JSON object, or base64 text with its mediaType."""
    reference = json.loads((small / "reference.geojson").read_text())
    geojson = "application/geo+json"
    with server.client(ALPHA) as c:
        as_object = {"derived": {"value": reference, "mediaType": geojson},
                     "reference": {"href": str(small / "reference.geojson")}}
        r = c.post("/processes/evaluation/execution", json={"inputs": as_object})
        assert r.status_code == 200, r.text
        assert r.json()["report"]["completeness"] == 1.0
        image = base64.b64encode((small / "image.tif").read_bytes()).decode()
        as_base64 = {"image": {"value": image, "mediaType": "image/tiff; application=geotiff",
                               "encoding": "base64"}, "resolution": {"value": 4}}
        r = c.post("/processes/road-extraction/execution",
                   json={"inputs": as_base64, "outputs": {"roads": {}}})
        assert r.status_code == 200, r.text
        assert {f["geometry"]["type"] for f in r.json()["roads"]["features"]} == {"LineString"}
        # refused inline files leave nothing behind
        before = files_under(server.data_dir)
        for bad, status, words in (
            ({"value": "not base64!", "mediaType": geojson}, 400, "not base64"),
            ({"value": {"type": "FeatureCollection", "features": []}, "mediaType": geojson}, 422, "derived"),
            ({"value": reference}, 422, "mediaType"),
        ):
            r = c.post("/processes/evaluation/execution", json={"inputs": {**as_object, "derived": bad}})
            assert r.status_code == status and words in r.json()["detail"], (bad, r.text)
            assert "data:" not in r.json()["detail"]
        assert files_under(server.data_dir) == before


def test_problems_have_types_that_say_what_they_mean(server, small):
    """Every problem+json names a type: OGC's exception URIs where it has one, else the service's."""
    import httpx

    with server.client(ALPHA) as c:
        invalid = c.post("/processes/evaluation/execution", json={"inputs": _evaluation(small, tolerance=-1)})
        assert invalid.status_code == 422
        assert invalid.json()["type"] == f"{server.base}/problems/invalid-input"
        described = c.get(invalid.json()["type"])
        assert described.status_code == 200
        assert described.json()["status"] == 422 and described.json()["title"] == invalid.json()["title"]
        unsupported = c.post("/processes/evaluation/execution", content=b"inputs=x",
                             headers={"Content-Type": "application/x-www-form-urlencoded"})
        assert unsupported.json()["type"] == f"{server.base}/problems/unsupported-media-type"
        missing = c.get("/jobs/0123456789abcdef0123456789abcdef")
        assert missing.json()["type"] == "http://www.opengis.net/def/exceptions/ogcapi-processes-1/1.0/no-such-job"
        nowhere = c.get("/problems/no-such-thing")
        assert nowhere.status_code == 404 and nowhere.json()["type"] == f"{server.base}/problems/not-found"
    anonymous = httpx.get(f"{server.base}/jobs")
    assert anonymous.status_code == 401 and anonymous.json()["type"] == f"{server.base}/problems/unauthorized"
    for name in ("bad-request", "forbidden", "conflict", "payload-too-large", "queue-full", "job-failed",
                 "callback-refused", "internal-error"):
        assert httpx.get(f"{server.base}/problems/{name}").json()["type"].endswith(f"/problems/{name}")


def test_a_synchronous_execution_still_running_after_the_timeout_answers_201(make_server, large):
    srv = make_server(workers=1, env={"DELINEATE_SYNC_TIMEOUT_S": "0.5"}).start()
    with srv.client() as c:
        r = c.post("/processes/road-extraction/execution",
                   json={"inputs": {"image": {"href": str(large / "image.tif")}, "resolution": 2}})
        assert r.status_code == 201, r.text
        assert "Preference-Applied" not in r.headers  # no preference was applied: the job outran the wait
        assert r.headers["Location"] == f"{srv.base}/jobs/{r.json()['jobID']}"
        assert c.delete(f"/jobs/{r.json()['jobID']}").status_code == 200
