"""The editing API: trace and follow on an image, and versioned edits of a road job's graph.

* ``POST /v1/trace``, ``POST /v1/follow``: a GeoJSON LineString Feature from
  an image (by ``href``, as job inputs are) or a finished road job's image.
* ``/jobs/{id}/graph``: the caller's version of the job's road graph
  (version 0 is the job's output); ``/graph/versions``; ``/graph/edits``
  (add, delete, move, join, split: each a new version, 201); ``/graph/undo``
  (a new version with the state before the last edit); ``/graph/evaluate``.

Versions belong to the API key that made them. Jobs are already the
caller's own (another key's job is 404), so another key never learns that a
job, or any edit of it, exists.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse

from delineate.app.api.deps import OwnerDep, SettingsDep, StoreDep, base_url, problems
from delineate.app.api.jobs import JobId, owned_job
from delineate.app.errors import BadRequestError, ConflictError, NotFoundError
from delineate.app.jobs import editing
from delineate.app.jobs.documents import GRAPH_FILE, iso, job_dir
from delineate.app.jobs.inputs import as_sent, check_raster, check_vector, resolve_href
from delineate.app.jobs.store import Job, JobStore
from delineate.app.settings import Settings
from delineate.schemas.editing import (
    EditResult,
    EvaluateRequest,
    FollowRequest,
    GraphEdit,
    GraphVersions,
    LineFeature,
    TraceRequest,
    UndoRequest,
)
from delineate.schemas.processes import GEOJSON, Href

router = APIRouter(tags=["Editing"])

VERSION_HEADER = "X-Graph-Version"
_VERSION_DOC = {VERSION_HEADER: {"description": "the graph's version", "schema": {"type": "integer"}}}
_FEATURE_200 = {"description": "A GeoJSON Feature (LineString, lon/lat)", "content": {GEOJSON: {
    "schema": LineFeature.model_json_schema()}}}
_TOOL_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: _FEATURE_200, **problems(400, 401, 403, 404, 409, 413, 422)
}
_EDIT_201 = {"description": "The new version and the graph at it", "model": EditResult, "headers": {
    **_VERSION_DOC, "Location": {"description": "this version of the graph", "schema": {"type": "string"}}}}


# ---------------------------------------------------------------------- the job and its image


def road_job(store: JobStore, job_id: str, owner: str) -> Job:
    """The caller's finished road-extraction job.

    Raises
    ------
    NoSuchJobError
        No such job for this key (404).
    ConflictError
        Not a road-extraction job, or not finished successfully (409).
    """
    job = owned_job(store, job_id, owner)
    if job.process != "road-extraction":
        raise ConflictError(f"job {job.id} is a {job.process} job: only road-extraction jobs have a graph")
    if job.status != "successful" or "roads" not in (job.results or {}):
        raise ConflictError(f"job {job.id} is {job.status}: it has no road graph (yet)")
    return job


def job_image(job: Job) -> Path:
    """The input image of a road job (still there?)."""
    image = Path(job.inputs["image"])
    if not image.is_file():
        raise ConflictError(f"the image of job {job.id} is no longer available")
    return image


def tool_image(body: TraceRequest | FollowRequest, settings: Settings, store: JobStore, owner: str) -> Path:
    """The image a trace or follow works on: a checked href, or a finished road job's image."""
    if body.job is not None:
        return job_image(road_job(store, body.job, owner))
    assert body.image is not None
    path = resolve_href(body.image.href, roots=settings.data_roots, owner=owner, store=store)
    with as_sent(path, body.image.href, settings.data_roots):
        check_raster(path, name="image", max_pixels=settings.max_pixels, need_crs=True)
    return path


def _vector(href: Href, name: str, settings: Settings, store: JobStore, owner: str, *, polygons: bool
            ) -> Path:
    path = resolve_href(href.href, roots=settings.data_roots, owner=owner, store=store)
    with as_sent(path, href.href, settings.data_roots):
        check_vector(path, name=name, max_bytes=settings.max_vector_bytes, polygons=polygons)
    return path


# ---------------------------------------------------------------------- versions


def original_graph(job: Job, settings: Settings) -> str:
    """Version 0: the job's road graph GeoJSON (a job of an older version had it as its roads output)."""
    folder = job_dir(settings.data_dir, job.id)
    graph = folder / GRAPH_FILE
    if not graph.is_file():
        graph = folder / job.results["roads"]["file"]  # type: ignore[index]
    return graph.read_text()


def graph_at(store: JobStore, settings: Settings, job: Job, owner: str, version: int | None = None
             ) -> tuple[int, str]:
    """``(version, GeoJSON text)`` of the caller's graph: the current version, or the one asked for."""
    if version == 0:
        return 0, original_graph(job, settings)
    row = store.graph_version(job.id, owner, version)
    if row is None:
        if version is not None:
            raise NotFoundError(f"job {job.id} has no graph version {version}")
        return 0, original_graph(job, settings)
    assert row.graph is not None
    return row.version, row.graph


def edited(version: int, text: str, request: Request, job: Job) -> Response:
    """201 with the new version and its graph."""
    location = f"{base_url(request)}/jobs/{job.id}/graph?version={version}"
    return Response(
        f'{{"version":{version},"graph":{text.strip()}}}',
        status_code=201,
        media_type="application/json",
        headers={VERSION_HEADER: str(version), "Location": location},
    )


def _stale(base_version: int | None, version: int) -> None:
    if base_version is not None and base_version != version:
        raise ConflictError(
            f"the graph is at version {version}, not {base_version}: reload it and edit again"
        )


# ---------------------------------------------------------------------- tools


@router.post(
    "/v1/trace",
    summary="Trace a road through points",
    response_class=Response,
    responses=_TOOL_RESPONSES,
)
async def trace(body: TraceRequest, settings: SettingsDep, store: StoreDep, owner: OwnerDep) -> Response:
    """The least-cost road through two or more `[lon, lat]` points on the image (F*, then onto the ridge)."""
    image = await run_in_threadpool(tool_image, body, settings, store, owner)
    feature = await run_in_threadpool(editing.trace_feature, image, body.points, resolution=body.resolution)
    return JSONResponse(feature, media_type=GEOJSON)


@router.post(
    "/v1/follow",
    summary="Follow a road from a seed",
    response_class=Response,
    responses=_TOOL_RESPONSES,
)
async def follow(body: FollowRequest, settings: SettingsDep, store: StoreDep, owner: OwnerDep) -> Response:
    """Follow the road from `seed` (towards a point, or along an azimuth) until the road is lost."""
    image = await run_in_threadpool(tool_image, body, settings, store, owner)
    feature = await run_in_threadpool(editing.follow_feature, image, body)
    return JSONResponse(feature, media_type=GEOJSON)


# ---------------------------------------------------------------------- the graph


@router.get(
    "/jobs/{jobId}/graph",
    summary="A road job's graph",
    response_class=Response,
    responses={
        200: {
            "description": "The road graph (GeoJSON, or a GeoPackage with `f=gpkg`)",
            "headers": _VERSION_DOC,
            "content": {GEOJSON: {"schema": {"type": "object"}},
                        editing.GPKG: {"schema": {"type": "string", "format": "binary"}}},
        },
        **problems(401, 404, 409, 422),
    },
)
async def get_graph(
    jobId: JobId,
    settings: SettingsDep,
    store: StoreDep,
    owner: OwnerDep,
    version: Annotated[int | None, Query(ge=0, le=1_000_000_000, description="default: current")] = None,
    f: Annotated[Literal["geojson", "gpkg"], Query(description="the format")] = "geojson",
) -> Response:
    """The caller's current version of the graph (or the one asked for); version 0 is the job's output."""
    job = await run_in_threadpool(road_job, store, jobId, owner)
    number, text = await run_in_threadpool(graph_at, store, settings, job, owner, version)
    headers = {VERSION_HEADER: str(number)}
    if f == "gpkg":
        data = await run_in_threadpool(editing.gpkg_bytes, text)
        headers["Content-Disposition"] = f'attachment; filename="roads-{job.id[:8]}-v{number}.gpkg"'
        return Response(data, media_type=editing.GPKG, headers=headers)
    return Response(text, media_type=GEOJSON, headers=headers)


@router.get(
    "/jobs/{jobId}/graph/versions",
    summary="The versions of a road job's graph",
    response_model=GraphVersions,
    responses=problems(401, 404, 409),
)
def graph_versions(jobId: JobId, settings: SettingsDep, store: StoreDep, owner: OwnerDep) -> dict[str, Any]:
    """Every version the caller made (oldest first), version 0 being the job's output."""
    job = road_job(store, jobId, owner)
    rows = store.graph_versions(job.id, owner)
    first = {"version": 0, "action": "original", "created": iso(job.finished),
             "edges": editing.count_edges(original_graph(job, settings)), "detail": {}}
    versions = [first] + [
        {"version": r.version, "action": r.action, "created": iso(r.created), "edges": r.edges,
         "detail": r.detail}
        for r in rows
    ]
    return {"versions": versions, "current": rows[-1].version if rows else 0}


@router.post(
    "/jobs/{jobId}/graph/edits",
    summary="Edit a road job's graph",
    status_code=201,
    response_class=Response,
    responses={201: _EDIT_201, **problems(400, 401, 404, 409, 422)},
)
async def edit_graph(
    jobId: JobId, body: GraphEdit, request: Request, settings: SettingsDep, store: StoreDep, owner: OwnerDep
) -> Response:
    """Add (traced or straight), delete, move, join or split: a new version of the caller's graph."""
    job = await run_in_threadpool(road_job, store, jobId, owner)
    image = Path(job.inputs["image"])
    if getattr(body, "trace", False):
        image = job_image(job)
    for attempt in range(3):
        version, text = await run_in_threadpool(graph_at, store, settings, job, owner)
        _stale(body.base_version, version)
        new_text, detail, edges = await run_in_threadpool(editing.apply_edit, text, body, image=image)
        try:
            row = await run_in_threadpool(
                store.add_graph_version, job.id, owner, based_on=version, previous=version,
                action=body.action, detail=detail, edges=edges, graph=new_text,
            )
        except ConflictError:  # another edit came first: redo this one on it, unless pinned to a version
            if body.base_version is not None or attempt == 2:
                raise
            continue
        return edited(row.version, new_text, request, job)
    raise AssertionError("unreachable")  # pragma: no cover


@router.post(
    "/jobs/{jobId}/graph/undo",
    summary="Undo the last edit",
    status_code=201,
    response_class=Response,
    responses={201: _EDIT_201, **problems(401, 404, 409, 422)},
)
async def undo(
    jobId: JobId, request: Request, settings: SettingsDep, store: StoreDep, owner: OwnerDep,
    body: UndoRequest | None = None,
) -> Response:
    """A new version with the graph as it was before the last edit (409 when there is none to undo)."""
    job = await run_in_threadpool(road_job, store, jobId, owner)
    last = await run_in_threadpool(store.graph_version, job.id, owner)
    _stale(body.base_version if body else None, last.version if last else 0)
    if last is None or last.previous is None:
        raise ConflictError(f"nothing to undo in the graph of job {job.id}")
    restores = last.previous
    before = await run_in_threadpool(store.graph_version, job.id, owner, restores) if restores else None
    text = before.graph if before is not None else original_graph(job, settings)
    assert text is not None and last.graph is not None
    new_text = await run_in_threadpool(editing.carry_ids, text, last.graph)
    row = await run_in_threadpool(
        store.add_graph_version, job.id, owner, based_on=last.version,
        previous=before.previous if before else None, action="undo",
        detail={"undid": last.version, "restores": restores}, edges=editing.count_edges(new_text),
        graph=new_text,
    )
    return edited(row.version, new_text, request, job)


@router.post(
    "/jobs/{jobId}/graph/evaluate",
    summary="Evaluate the edited graph",
    response_model=dict[str, Any],
    responses={200: {"headers": _VERSION_DOC}, **problems(400, 401, 403, 404, 409, 413, 422)},
)
async def evaluate(
    jobId: JobId, settings: SettingsDep, store: StoreDep, owner: OwnerDep, body: EvaluateRequest | None = None
) -> Response:
    """Completeness, correctness, quality, APLS… of the current version (or `version`) against a reference.

    The reference is the job's own `reference` input unless the body names one.
    """
    ask = body or EvaluateRequest()
    job = await run_in_threadpool(road_job, store, jobId, owner)
    if ask.reference is not None:
        reference = await run_in_threadpool(_vector, ask.reference, "reference", settings, store, owner,
                                            polygons=False)
    elif job.inputs.get("reference"):
        reference = Path(job.inputs["reference"])
    else:
        raise BadRequestError(f'job {job.id} had no reference: name one, {{"reference": {{"href": …}}}}')
    regions = None
    if ask.dont_evaluate is not None:
        regions = await run_in_threadpool(_vector, ask.dont_evaluate, "dont_evaluate", settings, store, owner,
                                          polygons=True)
    version, text = await run_in_threadpool(graph_at, store, settings, job, owner, ask.version)
    report = await run_in_threadpool(
        editing.evaluate_graph, text, reference, dont_evaluate=regions, tolerance=ask.tolerance,
        apls_snap=ask.apls_snap,
    )
    report["graph_version"] = version
    return Response(json.dumps(report, allow_nan=False), media_type="application/json",
                    headers={VERSION_HEADER: str(version)})
