"""Executing a process: check the inputs, queue the job, answer sync or async.

Every input file is resolved and checked *before* the job is created, so a
bad input is answered with its 4xx and leaves neither a job nor a file. The
job runs in a worker process, never here. ``Prefer: respond-async`` is
answered 201 at once with the job's Location and ``Preference-Applied:
respond-async``; without it the execution is synchronous, as OGC API –
Processes asks of a process that offers both modes
(/req/core/job-creation-default-execution-mode): the request waits for the
job (polling the store) and answers with its results, or, for a job still
running after ``sync_timeout_s``, 201 with its Location.
"""

from __future__ import annotations

import asyncio
import hashlib
import json
import re
import time
from typing import Any

from fastapi import Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import FileResponse, JSONResponse

from delineate.app.api.deps import base_url, own_ports
from delineate.app.errors import BadRequestError, NoSuchJobError, ResultNotReadyError, problem
from delineate.app.jobs.documents import job_dir, results_document, status_info
from delineate.app.jobs.inputs import check_inputs, forget_inline
from delineate.app.jobs.store import ACTIVE, Job, JobStore
from delineate.app.jobs.urlguard import CallbackRefused, check_callback_url
from delineate.app.settings import Settings
from delineate.schemas.processes import PROCESSES, Execute

_ASYNC = re.compile(r"(^|[,;\s])respond-async($|[,;\s])")


def wants_async(prefer: str | None) -> bool:
    """Whether a ``Prefer`` header asks for asynchronous execution."""
    return bool(prefer and _ASYNC.search(prefer))


def accepted(job: Job, base: str, *, applied: bool) -> JSONResponse:
    """201 Created with the job's status and Location."""
    headers = {"Location": f"{base}/jobs/{job.id}"}
    if applied:
        headers["Preference-Applied"] = "respond-async"
    return JSONResponse(status_info(job, base), status_code=201, headers=headers)


def finished_response(job: Job, base: str, settings: Settings) -> Response:
    """The results of a finished job (document or raw), or its failure as problem+json."""
    if job.status in ACTIVE:
        raise ResultNotReadyError(f"job {job.id} is {job.status}; its results are not ready")
    if job.status == "dismissed":
        raise NoSuchJobError(f"no job {job.id}")
    if job.status == "failed":
        return problem(job.error_status or 500, job.message, type_="job-failed", base=base, jobID=job.id)
    if job.options.get("response") == "raw":
        name = next(iter(job.options.get("outputs") or {}), None)
        entry = (job.results or {}).get(name or "")
        if entry is not None:
            return FileResponse(
                job_dir(settings.data_dir, job.id) / entry["file"], media_type=entry["mediaType"]
            )
    return JSONResponse(results_document(job, base, settings.data_dir))


def _check_outputs(process_id: str, body: Execute[Any]) -> None:
    known = PROCESSES[process_id].outputs
    unknown = sorted(set(body.outputs or {}) - set(known))
    if unknown:
        raise BadRequestError(f"unknown output(s) {', '.join(unknown)}; {process_id} has {', '.join(known)}")
    if body.response == "raw" and len(body.outputs or {}) != 1:
        raise BadRequestError("response 'raw' needs exactly one output in 'outputs'")
    for name, spec in (body.outputs or {}).items():
        asked = spec.format.mediaType if spec.format is not None else None
        media_type = known[name]["mediaType"]
        if asked is not None and not _same_media_type(asked, media_type):
            raise BadRequestError(f"output {name} is only available as {media_type}, not {asked}")


def _same_media_type(asked: str, offered: str) -> bool:
    """Whether a requested media type names the offered one (the bare type, or it with its parameters)."""
    def words(text: str) -> list[str]:
        return [part.strip().lower().replace(" ", "") for part in text.split(";")]

    asked_words, offered_words = words(asked), words(offered)
    return asked_words[0] == offered_words[0] and set(asked_words[1:]) <= set(offered_words[1:])


def check_subscriber(body: Execute[Any], settings: Settings, ports: set[int]) -> None:
    """Refuse callback URIs the service may not POST to (SSRF), naming the field and the reason."""
    if body.subscriber is None:
        return
    for name in ("successUri", "inProgressUri", "failedUri"):
        url = getattr(body.subscriber, name)
        if url is None:
            continue
        try:
            check_callback_url(str(url), allow_hosts=settings.callback_allow_hosts, own_ports=ports)
        except CallbackRefused as err:
            raise CallbackRefused(f"subscriber.{name}: {err}") from err


async def execute(
    process_id: str,
    body: Execute[Any],
    request: Request,
    *,
    settings: Settings,
    store: JobStore,
    owner: str,
    prefer: str | None,
    idempotency_key: str | None,
) -> Response:
    """Queue a job for `body` and answer as the module text says."""
    _check_outputs(process_id, body)
    await run_in_threadpool(check_subscriber, body, settings, own_ports(request, settings))
    checked = await run_in_threadpool(check_inputs, body.inputs, settings=settings, owner=owner, store=store)
    base = base_url(request)
    doc = body.model_dump(mode="json", exclude_none=True)
    options = {
        "outputs": doc.get("outputs"),
        "response": body.response,
        "subscriber": doc.get("subscriber"),
        "base_url": base,
    }
    digest = hashlib.sha256(json.dumps([process_id, doc], sort_keys=True).encode()).hexdigest()
    try:
        job, created = await run_in_threadpool(
            store.create,
            process=process_id,
            owner=owner,
            inputs=checked.values,
            options=options,
            max_attempts=settings.max_attempts,
            timeout_s=settings.job_timeout_s,
            max_queue=settings.max_queue,
            idempotency_key=idempotency_key,
            request_hash=digest,
        )
    except BaseException:
        await run_in_threadpool(forget_inline, checked, store)
        raise
    if not created:  # a replayed request: its job has the files of the first one
        await run_in_threadpool(forget_inline, checked, store)
    if wants_async(prefer):
        return accepted(job, base, applied=True)
    deadline = time.monotonic() + settings.sync_timeout_s
    delay = 0.02
    while job.status in ACTIVE and time.monotonic() < deadline:
        await asyncio.sleep(delay)
        delay = min(delay * 1.5, 0.25)
        latest: Job | None = await run_in_threadpool(store.get, job.id)
        job = latest or job
    if job.status in ACTIVE:
        return accepted(job, base, applied=False)
    return finished_response(job, base, settings)
