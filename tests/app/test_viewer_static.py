"""The viewer's files: served by the app, all local (no CDN), and packaged into the wheel."""

from __future__ import annotations

import re
import tomllib
from fnmatch import fnmatch
from pathlib import Path

import httpx

from delineate.app.viewer import STATIC

REPO = Path(__file__).resolve().parents[2]


def test_the_page_and_every_file_it_names_are_served(live_server):
    page = httpx.get(f"{live_server}/viewer")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    names = re.findall(r'(?:src|href)="([^"]+)"', page.text)
    local = [n for n in names if not n.startswith("data:")]
    assert "viewer/static/vendor/leaflet/leaflet.js" in local and "viewer/static/viewer.js" in local
    for name in local:
        assert "://" not in name and not name.startswith("//"), name  # nothing from elsewhere
        r = httpx.get(f"{live_server}/{name}")
        assert r.status_code == 200 and r.content, name
    assert httpx.get(f"{live_server}/viewer/static/no-such.js").status_code == 404
    assert "/viewer" not in httpx.get(f"{live_server}/openapi.json").json()["paths"]


def test_every_static_file_is_package_data():
    config = tomllib.loads((REPO / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["delineate.app.viewer"]
    files = [p.relative_to(STATIC.parent).as_posix() for p in STATIC.rglob("*") if p.is_file()]
    assert len(files) >= 10
    # setuptools globs: '*' does not cross a folder
    def packaged(f: str) -> bool:
        return any(fnmatch(f, pat) and f.count("/") == pat.count("/") for pat in patterns)

    missing = [f for f in files if not packaged(f)]
    assert missing == []
    assert (STATIC / "vendor" / "leaflet" / "LICENSE").read_text().startswith("BSD 2-Clause License")
