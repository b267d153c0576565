"""The FastAPI application factory: OGC API – Processes Part 1 over Delineate's core.

Routers: capabilities (landing page, conformance, health), processes (list,
descriptions, execution), jobs (list, status, results, dismiss), a road
job's display products, editing (``/v1/trace``, ``/v1/follow``, versioned
edits of a road job's graph), uploads, the plain-REST ``/v1/roads``
shortcut, and the viewer page (``/viewer``). Jobs never run here: the API
writes them to the store and worker processes run them (``delineate.app.jobs``).
"""

from __future__ import annotations

import re
from collections.abc import Awaitable, Callable
from typing import Any

from fastapi import FastAPI, Request, Response
from fastapi.middleware.cors import CORSMiddleware

from delineate.app.api import capabilities, editing, jobs, processes, products, uploads, v1
from delineate.app.api.deps import API_KEY_HEADER, problems, request_base, settings_of
from delineate.app.api.oas30 import OPENAPI_VERSION, as_openapi_30
from delineate.app.errors import add_exception_handlers, problem
from delineate.app.settings import get_settings
from delineate.app.viewer import add_viewer
from delineate.core import __version__

_JSON = re.compile(r"application/(?:[\w.+-]+\+)?json", re.IGNORECASE)
#: paths whose POST body is not JSON
_NOT_JSON = ("/uploads",)


def _not_json(request: Request) -> str | None:
    """The Content-Type of a request body that a JSON endpoint cannot take (None when fine).

    A body without a Content-Type is refused too (FastAPI would not read it); an empty one
    is no body.
    """
    if request.method not in ("POST", "PUT", "PATCH") or request.url.path.startswith(_NOT_JSON):
        return None
    ctype = request.headers.get("content-type", "").split(";", 1)[0].strip()
    has_body = request.headers.get("content-length", "0") != "0" or "transfer-encoding" in request.headers
    if not has_body or _JSON.fullmatch(ctype):
        return None
    return ctype or "none"


def create_app() -> FastAPI:
    """Build the application (one per process; tests build their own)."""
    app = FastAPI(
        title="Delineate",
        version=__version__,
        description="Road networks from orthophotos and elevation models, and certified stereo "
        "correspondences, as OGC API – Processes.",
        responses={**problems(500)},
    )
    add_exception_handlers(app)
    openapi_31 = app.openapi

    def openapi_30() -> dict[str, Any]:
        # the conformance class oas30: the definition is OpenAPI 3.0 (FastAPI writes 3.1)
        if app.openapi_schema is None or app.openapi_schema.get("openapi") != OPENAPI_VERSION:
            app.openapi_schema = as_openapi_30(openapi_31())
        return app.openapi_schema

    app.openapi = openapi_30  # type: ignore[method-assign]

    @app.middleware("http")
    async def _checked_host(request: Request, call_next: Callable[[Request], Awaitable[Response]]
                            ) -> Response:
        # links and Location are built on this base: a forged Host must not become one
        base = request_base(request, settings_of(request))
        if base is None:
            return problem(
                400,
                f"the Host {request.url.hostname!r} is not one of this service's names "
                "(an operator sets DELINEATE_PUBLIC_URL or DELINEATE_ALLOWED_HOSTS)",
            )
        request.state.base_url = base
        ctype = _not_json(request)
        if ctype is not None:
            return problem(
                415,
                f"the body must be JSON with Content-Type: application/json, not {ctype} "
                "(curl -d sends a form: add -H 'Content-Type: application/json', or use curl --json)",
                base=base,
            )
        return await call_next(request)

    # outermost: preflights are answered here, and every answer (a problem too) carries the headers
    origins = get_settings().cors_origins
    if origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=origins,
            allow_methods=["GET", "POST", "PUT", "DELETE", "OPTIONS"],
            allow_headers=["Content-Type", API_KEY_HEADER, "Prefer", "Idempotency-Key"],
            expose_headers=["Location", "Preference-Applied", "Content-Disposition", "X-Graph-Version"],
            max_age=600,
        )

    routers = (
        capabilities.router,
        processes.router,
        jobs.router,
        products.router,
        editing.router,
        uploads.router,
        v1.router,
    )
    for router in routers:
        app.include_router(router)
    add_viewer(app)
    return app
