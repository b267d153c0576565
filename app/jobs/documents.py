"""A job's documents: its status (OGC ``statusInfo``) and its results, for the API and callbacks."""

from __future__ import annotations

import base64
import json
import shutil
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from delineate.app.jobs.store import Job, Upload
from delineate.schemas.processes import INLINE_BY_DEFAULT, PROCESSES

REL_RESULTS = "http://www.opengis.net/def/rel/ogc/1.0/results"

#: The road job's topological graph (edges and vertices in one GeoJSON), beside its outputs.
GRAPH_FILE = "graph.geojson"


def iso(t: float | None) -> str | None:
    """An epoch time as RFC 3339 UTC text."""
    return None if t is None else datetime.fromtimestamp(t, UTC).isoformat(timespec="milliseconds")


def job_dir(data_dir: str | Path, job_id: str) -> Path:
    """Where a job's files are."""
    return Path(data_dir) / "jobs" / job_id


def remove_job_files(data_dir: str | Path, job_id: str) -> None:
    """Delete a job's folder (no error when it is not there)."""
    shutil.rmtree(job_dir(data_dir, job_id), ignore_errors=True)


def remove_upload_files(upload: Upload) -> None:
    """Delete an upload's folder (no error when it is not there)."""
    shutil.rmtree(Path(upload.path).parent, ignore_errors=True)


def status_info(job: Job, base_url: str) -> dict[str, Any]:
    """The job's ``statusInfo`` document with its links."""
    href = f"{base_url}/jobs/{job.id}"
    links = [{"href": href, "rel": rel, "type": "application/json", "title": "the job's status"}
             for rel in ("self", "status", "monitor")]  # status: RFC 8631; monitor: RFC 5989
    if job.status == "successful":
        links.append(
            {
                "href": f"{href}/results",
                "rel": REL_RESULTS,
                "type": "application/json",
                "title": "the results",
            }
        )
    return {
        "jobID": job.id,
        "processID": job.process,
        "type": "process",
        "status": job.status,
        "message": job.message,
        "created": iso(job.created),
        "started": iso(job.started),
        "finished": iso(job.finished),
        "updated": iso(job.updated),
        "progress": job.progress,
        "attempts": job.attempts,
        "stages": job.stages,
        "links": links,
    }


def _mode(job: Job, name: str, media_type: str) -> str:
    spec = (job.options.get("outputs") or {}).get(name) or {}
    return spec.get("transmissionMode") or ("value" if media_type in INLINE_BY_DEFAULT else "reference")


def wanted_outputs(job: Job) -> list[str]:
    """The outputs the request asked for (all of them by default) that the job produced."""
    produced = job.results or {}
    asked = job.options.get("outputs")
    return [n for n in produced if not asked or n in asked]


def results_document(
    job: Job, base_url: str, data_dir: str | Path, *, links_only: bool = False
) -> dict[str, Any]:
    """The results: JSON outputs inline (unless asked by reference), the others as links.

    A picture asked with ``transmissionMode: value`` is inline too, as an OGC qualified value:
    ``{"value": base64 text, "encoding": "base64", "mediaType": ...}``.
    """
    doc: dict[str, Any] = {}
    for name in wanted_outputs(job):
        entry = (job.results or {})[name]
        media_type = entry["mediaType"]
        inline = not links_only and _mode(job, name, media_type) == "value"
        path = job_dir(data_dir, job.id) / entry["file"]
        if inline and media_type in INLINE_BY_DEFAULT:
            doc[name] = json.loads(path.read_text())
        elif inline:
            doc[name] = {"value": base64.b64encode(path.read_bytes()).decode("ascii"), "encoding": "base64",
                         "mediaType": media_type}
        else:
            doc[name] = {
                "href": f"{base_url}/jobs/{job.id}/results/{name}",
                "type": media_type,
                "title": PROCESSES[job.process].outputs[name]["title"],
            }
    return doc


def callbacks_for(job: Job, event: str, data_dir: str | Path) -> list[tuple[str, dict[str, Any]]]:
    """The callbacks a job's subscriber asked for on `event` (success, failed, inProgress)."""
    subscriber = job.options.get("subscriber") or {}
    url = subscriber.get(f"{event}Uri")
    if not url:
        return []
    base = job.options.get("base_url", "")
    if event == "success":
        payload = {
            "jobID": job.id,
            "processID": job.process,
            "status": "successful",
            "results": results_document(job, base, data_dir, links_only=True),
        }
    else:
        payload = status_info(job, base)
    return [(str(url), payload)]
