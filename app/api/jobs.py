"""``/jobs``: the caller's jobs, a job's status and results, and dismissing a job."""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Any
from urllib.parse import quote

from fastapi import APIRouter, Path, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import FileResponse

from delineate.app.api.deps import OwnerDep, SettingsDep, StoreDep, base_url, problems
from delineate.app.api.execution import finished_response
from delineate.app.errors import BadRequestError, NoSuchJobError, ResultNotReadyError
from delineate.app.jobs.documents import job_dir, remove_job_files, status_info
from delineate.app.jobs.store import Job, JobStore
from delineate.schemas.jobs import JOB_STATUSES, JobList, JobStatus, StatusInfo
from delineate.schemas.processes import GEOJSON, GEOTIFF, PNG

router = APIRouter(tags=["Jobs"])

JobId = Annotated[str, Path(max_length=64, description="the job's id")]


def owned_job(store: JobStore, job_id: str, owner: str) -> Job:
    """The caller's job (another key's job is as unknown as a missing one)."""
    job = store.get(job_id)
    if job is None or job.owner != owner or job.status == "dismissed":
        raise NoSuchJobError(f"no job {job_id}")
    return job


def _instant(text: str, *, end: bool) -> float | None:
    """Epoch seconds of an RFC 3339 date-time (a date alone: its first or, for an end, last second)."""
    if text in ("", ".."):
        return None
    try:
        if len(text) == 10:  # a date
            day = dt.datetime.fromisoformat(text).replace(tzinfo=dt.UTC)
            return (day + dt.timedelta(days=1)).timestamp() - 1e-6 if end else day.timestamp()
        moment = dt.datetime.fromisoformat(text.replace("z", "Z"))
    except ValueError:
        raise BadRequestError(f"datetime: {text!r} is not an RFC 3339 date-time, a date or '..'") from None
    if moment.tzinfo is None:
        raise BadRequestError(f"datetime: {text!r} has no time zone (add Z or an offset)")
    return moment.timestamp()


def _interval(text: str) -> tuple[float | None, float | None]:
    """The bounds (epoch seconds) of a ``datetime`` filter: an instant, or ``start/end``."""
    if "/" not in text:
        at = _instant(text, end=False)
        if at is None:
            raise BadRequestError("datetime: '..' needs a '/' and another end")
        return (at, _instant(text, end=True)) if len(text) == 10 else (at, at)
    start_text, _, end_text = text.partition("/")
    start, end = _instant(start_text, end=False), _instant(end_text, end=True)
    if start is None and end is None:
        raise BadRequestError("datetime: an interval needs at least one end that is not '..'")
    if start is not None and end is not None and start > end:
        raise BadRequestError(f"datetime: the interval {text!r} ends before it starts")
    return start, end


@router.get("/jobs", summary="The caller's jobs", response_model=JobList, responses=problems(400, 401, 422))
def list_jobs(
    request: Request,
    store: StoreDep,
    owner: OwnerDep,
    status: Annotated[list[JobStatus], Query(description="only jobs in these states")] = [],  # noqa: B006
    processID: Annotated[list[str], Query(description="only jobs of these processes")] = [],  # noqa: B006
    type: Annotated[list[str], Query(description="only jobs of these types (all are `process`)")] = [],  # noqa: B006
    datetime: Annotated[str | None, Query(
        max_length=100, description="only jobs created at this RFC 3339 instant or in this interval "
        "(`start/end`, `..` for an open end)")] = None,
    minDuration: Annotated[int | None, Query(ge=0, le=10**9, description="only jobs that ran at least this "
                                             "many seconds")] = None,
    maxDuration: Annotated[int | None, Query(ge=0, le=10**9, description="only jobs that ran at most this "
                                             "many seconds")] = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 50,
    offset: Annotated[int, Query(ge=0, le=1_000_000_000)] = 0,
) -> dict[str, Any]:
    """A page of the caller's jobs, newest first, with next/prev links (OGC job-list filters)."""
    # dismissed jobs are gone, unless asked for
    shown: list[str] = list(status) or [s for s in JOB_STATUSES if s != "dismissed"]
    created = _interval(datetime) if datetime is not None else (None, None)
    jobs: list[Job] = []
    total = 0
    if not type or "process" in type:  # every job here is of type "process": another type has none
        jobs, total = store.list_jobs(owner=owner, status=shown, process=processID, created=created,
                                      duration_s=(minDuration, maxDuration), limit=limit, offset=offset)
    base = base_url(request)
    filters = [*(f"status={s}" for s in status), *(f"processID={quote(p)}" for p in processID),
               *(f"type={quote(t)}" for t in type), *([f"datetime={quote(datetime)}"] if datetime else []),
               *([f"minDuration={minDuration}"] if minDuration is not None else []),
               *([f"maxDuration={maxDuration}"] if maxDuration is not None else [])]

    def page(at: int) -> str:
        return f"{base}/jobs?{'&'.join([f'limit={limit}', f'offset={at}', *filters])}"

    links = [{"href": page(offset), "rel": "self", "type": "application/json"}]
    if offset + limit < total:
        links.append({"href": page(offset + limit), "rel": "next", "type": "application/json"})
    if offset > 0:
        links.append({"href": page(max(0, offset - limit)), "rel": "prev", "type": "application/json"})
    return {"jobs": [status_info(j, base) for j in jobs], "numberMatched": total, "links": links}


@router.get(
    "/jobs/{jobId}", summary="A job's status", response_model=StatusInfo, responses=problems(401, 404)
)
def get_job(jobId: JobId, request: Request, store: StoreDep, owner: OwnerDep) -> dict[str, Any]:
    """Status, progress (%) and a message per stage."""
    return status_info(owned_job(store, jobId, owner), base_url(request))


@router.get(
    "/jobs/{jobId}/results",
    summary="A job's results",
    response_class=Response,
    responses={
        200: {
            "description": "The results document (or the raw output)",
            "content": {"application/json": {"schema": {"type": "object"}}},
        },
        **problems(401, 404, 422, 500),
    },
)
async def get_results(
    jobId: JobId, request: Request, settings: SettingsDep, store: StoreDep, owner: OwnerDep
) -> Response:
    """JSON outputs inline, pictures as links (as the execute request asked)."""
    job = await run_in_threadpool(owned_job, store, jobId, owner)
    return finished_response(job, base_url(request), settings)


@router.get(
    "/jobs/{jobId}/results/{output}",
    summary="One output file",
    response_class=FileResponse,
    responses={
        200: {
            "description": "The file",
            "content": {"application/json": {}, GEOJSON: {}, PNG: {}, GEOTIFF: {}},
        },
        **problems(401, 404),
    },
)
def get_output(
    jobId: JobId,
    output: Annotated[str, Path(max_length=64)],
    settings: SettingsDep,
    store: StoreDep,
    owner: OwnerDep,
) -> FileResponse:
    """An output of a successful job as a file."""
    job = owned_job(store, jobId, owner)
    if job.status != "successful":
        raise ResultNotReadyError(f"job {job.id} is {job.status}: it has no results")
    entry = (job.results or {}).get(output)
    if entry is None:
        raise NoSuchJobError(f"job {job.id} has no output {output!r}; it has {', '.join(job.results or {})}")
    return FileResponse(
        job_dir(settings.data_dir, job.id) / entry["file"],
        media_type=entry["mediaType"],
        filename=entry["file"],
    )


@router.delete(
    "/jobs/{jobId}", summary="Dismiss a job", response_model=StatusInfo, responses=problems(401, 404)
)
def dismiss_job(
    jobId: JobId, request: Request, settings: SettingsDep, store: StoreDep, owner: OwnerDep
) -> dict[str, Any]:
    """Stop a queued or running job (its worker stops at its next heartbeat); delete its files and edits."""
    owned_job(store, jobId, owner)
    job = store.dismiss(jobId)
    if job is None:
        raise NoSuchJobError(f"no job {jobId}")
    remove_job_files(settings.data_dir, job.id)
    store.delete_graph_versions(job.id)
    return status_info(job, base_url(request))
