"""``/jobs``: the caller's jobs, a job's status and results, and dismissing a job."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Path, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import FileResponse

from delineate.app.api.deps import OwnerDep, SettingsDep, StoreDep, base_url, problems
from delineate.app.api.execution import finished_response
from delineate.app.errors import NoSuchJobError, ResultNotReadyError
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


@router.get("/jobs", summary="The caller's jobs", response_model=JobList, responses=problems(401))
def list_jobs(
    request: Request,
    store: StoreDep,
    owner: OwnerDep,
    status: Annotated[list[JobStatus], Query(description="only jobs in these states")] = [],  # noqa: B006
    processID: Annotated[list[str], Query(description="only jobs of these processes")] = [],  # noqa: B006
    limit: Annotated[int, Query(ge=1, le=1000)] = 50,
    offset: Annotated[int, Query(ge=0, le=1_000_000_000)] = 0,
) -> dict[str, Any]:
    """A page of the caller's jobs, newest first, with next/prev links."""
    # dismissed jobs are gone, unless asked for
    shown: list[str] = list(status) or [s for s in JOB_STATUSES if s != "dismissed"]
    jobs, total = store.list_jobs(owner=owner, status=shown, process=processID, limit=limit, offset=offset)
    base = base_url(request)

    def page(at: int) -> str:
        query = [
            f"limit={limit}",
            f"offset={at}",
            *(f"status={s}" for s in status),
            *(f"processID={p}" for p in processID),
        ]
        return f"{base}/jobs?{'&'.join(query)}"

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
