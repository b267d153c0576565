"""The FastAPI application factory: OGC API – Processes Part 1 over Delineate's core.

Routers: capabilities (landing page, conformance, health), processes (list,
descriptions, execution), jobs (list, status, results, dismiss), a road
job's display products, editing (``/v1/trace``, ``/v1/follow``, versioned
edits of a road job's graph), uploads, the plain-REST ``/v1/roads``
shortcut, and the viewer page (``/viewer``). Jobs never run here: the API
writes them to the store and worker processes run them (``delineate.app.jobs``).
"""

from __future__ import annotations

from fastapi import FastAPI

from delineate.app.api import capabilities, editing, jobs, processes, products, uploads, v1
from delineate.app.api.deps import problems
from delineate.app.errors import add_exception_handlers
from delineate.app.viewer import add_viewer
from delineate.core import __version__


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
