"""The FastAPI application factory.

The service grows towards OGC API – Processes Part 1 (issue 5); what is here
is the part every later route relies on: the landing page, a health probe,
problem+json errors, and an OpenAPI document kept in ``openapi.yaml``.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI, Request

from app.errors import PROBLEM_JSON, add_exception_handlers
from core import __version__

_PROBLEM = {"description": "Error", "content": {PROBLEM_JSON: {"schema": {"type": "object"}}}}


def create_app() -> FastAPI:
    """Build the application (one per process; tests build their own)."""
    app = FastAPI(
        title="Delineate",
        version=__version__,
        description="Road networks from orthophotos and elevation models, and certified stereo "
                    "correspondences, as OGC API – Processes.",
        responses={500: _PROBLEM},
    )
    add_exception_handlers(app)

    @app.get("/", summary="Landing page", tags=["Capabilities"], responses={404: _PROBLEM})
    def landing(request: Request) -> dict[str, Any]:
        base = str(request.base_url).rstrip("/")
        return {
            "title": "Delineate",
            "description": "Road extraction, stereo matching and evaluation services.",
            "links": [
                {"href": f"{base}/", "rel": "self", "type": "application/json", "title": "this document"},
                {"href": f"{base}/openapi.json", "rel": "service-desc",
                 "type": "application/vnd.oai.openapi+json;version=3.0", "title": "the API definition"},
                {"href": f"{base}/docs", "rel": "service-doc", "type": "text/html",
                 "title": "the API documentation"},
            ],
        }

    @app.get("/health", summary="Liveness probe", tags=["Capabilities"])
    def health() -> dict[str, str]:
        return {"status": "ok", "version": __version__}

    return app
