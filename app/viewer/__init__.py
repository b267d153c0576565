"""The viewer: a map page at ``/viewer``, static files under ``/viewer/static``.

The page (``static/index.html``, ``viewer.js``, ``viewer.css``) lists the
caller's jobs with live progress, draws a finished road job over its
orthophoto with Leaflet (vendored from npm in ``static/vendor``: no CDN, it
works offline), shows the report, offers the downloads and submits new jobs
by upload. It talks to the same API as every other client, with the API key
in the ``X-API-Key`` header; it is not part of the OpenAPI document.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

STATIC = Path(__file__).resolve().parent / "static"

router = APIRouter(include_in_schema=False)


@router.get("/viewer")
def viewer_page() -> FileResponse:
    """The viewer's page."""
    return FileResponse(STATIC / "index.html", media_type="text/html; charset=utf-8")


def add_viewer(app: FastAPI) -> None:
    """Serve the viewer page and its static files from `app`."""
    app.include_router(router)
    app.mount("/viewer/static", StaticFiles(directory=STATIC), name="viewer-static")
