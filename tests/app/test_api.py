from __future__ import annotations

import httpx

from delineate.app.openapi import OPENAPI_YAML, openapi_yaml
from delineate.core import __version__


def test_landing_page_links(live_server):
    r = httpx.get(f"{live_server}/")
    assert r.status_code == 200
    rels = {link["rel"]: link["href"] for link in r.json()["links"]}
    assert rels["self"] == f"{live_server}/"
    assert httpx.get(rels["service-desc"]).json()["info"]["title"] == "Delineate"


def test_health_reports_version(live_server):
    assert httpx.get(f"{live_server}/health").json() == {"status": "ok", "version": __version__}


def test_unknown_route_is_problem_json(live_server):
    r = httpx.get(f"{live_server}/no/such/route")
    assert r.status_code == 404
    assert r.headers["content-type"] == "application/problem+json"
    body = r.json()
    assert body["status"] == 404 and body["title"] == "Not Found"


def test_openapi_yaml_is_in_sync_with_the_app():
    assert OPENAPI_YAML.read_text() == openapi_yaml(), "openapi.yaml drifted: run `make openapi`"
