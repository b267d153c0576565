"""Landing page, conformance declaration, the problem types and the health probe."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Request

from delineate.app.api.deps import base_url, problems
from delineate.app.errors import PROBLEM_TYPES, NotFoundError
from delineate.core import __version__
from delineate.schemas.jobs import Conformance, LandingPage, ProblemType

router = APIRouter(tags=["Capabilities"])

REL = "http://www.opengis.net/def/rel/ogc/1.0/"
CONFORMANCE = [
    "http://www.opengis.net/spec/ogcapi-processes-1/1.0/conf/core",
    "http://www.opengis.net/spec/ogcapi-processes-1/1.0/conf/json",
    "http://www.opengis.net/spec/ogcapi-processes-1/1.0/conf/oas30",
    "http://www.opengis.net/spec/ogcapi-processes-1/1.0/conf/job-list",
    "http://www.opengis.net/spec/ogcapi-processes-1/1.0/conf/dismiss",
    "http://www.opengis.net/spec/ogcapi-processes-1/1.0/conf/callback",
    "http://www.opengis.net/spec/ogcapi-processes-1/1.0/conf/ogc-process-description",
]


@router.get("/", summary="Landing page", response_model=LandingPage, responses=problems(404))
def landing(request: Request) -> LandingPage:
    """The entry point: links to the API definition, conformance, processes and jobs."""
    base = base_url(request)
    return LandingPage.model_validate(
        {
            "title": "Delineate",
            "description": "Road extraction, stereo matching and evaluation services.",
            "links": [
                {"href": f"{base}/", "rel": "self", "type": "application/json", "title": "this document"},
                {
                    "href": f"{base}/openapi.json",
                    "rel": "service-desc",
                    "type": "application/vnd.oai.openapi+json;version=3.0",
                    "title": "the API definition",
                },
                {
                    "href": f"{base}/docs",
                    "rel": "service-doc",
                    "type": "text/html",
                    "title": "the API documentation",
                },
                {
                    "href": f"{base}/conformance",
                    "rel": f"{REL}conformance",
                    "type": "application/json",
                    "title": "conformance classes",
                },
                {
                    "href": f"{base}/processes",
                    "rel": f"{REL}processes",
                    "type": "application/json",
                    "title": "the processes",
                },
                {
                    "href": f"{base}/jobs",
                    "rel": f"{REL}job-list",
                    "type": "application/json",
                    "title": "the jobs",
                },
            ],
        }
    )


@router.get("/conformance", summary="Conformance classes", response_model=Conformance)
def conformance() -> Conformance:
    """The OGC API – Processes conformance classes this service implements."""
    return Conformance(conformsTo=CONFORMANCE)


@router.get(
    "/problems/{name}",
    summary="A problem type",
    response_model=ProblemType,
    responses=problems(404),
)
def problem_type(name: Annotated[str, Path(max_length=64)], request: Request) -> ProblemType:
    """What a problem ``type`` of this service (``…/problems/NAME``) means, and its usual status."""
    if name not in PROBLEM_TYPES:
        raise NotFoundError(f"no problem type {name!r}; there are {', '.join(PROBLEM_TYPES)}")
    status, title, meaning = PROBLEM_TYPES[name]
    return ProblemType(type=f"{base_url(request)}/problems/{name}", title=title, status=status,
                       description=meaning)


@router.get("/health", summary="Liveness probe")
def health() -> dict[str, str]:
    """Up, and which version."""
    return {"status": "ok", "version": __version__}
