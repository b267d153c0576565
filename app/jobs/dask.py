"""Jobs on a Dask distributed cluster (``DELINEATE_EXECUTOR=tcp://scheduler:8786``).

The supervisor's :class:`DaskDispatcher` claims jobs from the store, as a
local worker would, and submits each as one Dask task (:func:`run_on_dask`)
that runs :func:`delineate.app.jobs.worker.run_claimed` on a Dask worker: the heartbeat,
progress and results go to the store from there. Inside that task the road
job's LD tiles fan out as Dask tasks of their own, through the worker's
client (``worker_client().get_executor()``, a ``concurrent.futures``
executor that :func:`delineate.core.parallel.run_tasks` accepts).

The store stays the source of truth: a task whose Dask worker dies stops
renewing its lease, and the reaper re-queues or fails the job; a task that
Dask re-runs after such a death finds the job already started
(:meth:`JobStore.mark_started`) and returns at once. The data folder and the
input files must be at the same paths on every Dask worker (a shared volume).
"""

from __future__ import annotations

import contextlib
import socket
import uuid
from typing import Any

# Imported here, so on a Dask worker whoever unpickles the first task imports them (on the
# worker's event loop, one task after another): otherwise a road job's thread importing
# rasterio (through core.roads.job) can race the event loop unpickling another job's LD tile
# (core.roads.pipeline imports rasterio too), and one of them sees rasterio half-initialised
# ("cannot import name guard_transform").
import delineate.core.roads.job  # noqa: F401
from delineate.app.jobs.backends import open_store
from delineate.app.jobs.store import JobStore
from delineate.app.settings import Settings

_STORES: dict[str, JobStore] = {}


def run_on_dask(job_id: str, worker: str, settings_doc: dict[str, Any]) -> str:
    """The Dask task of one job (runs on a Dask worker)."""
    from distributed import worker_client

    from delineate.app.jobs.worker import run_claimed

    settings = Settings.model_validate(settings_doc)
    key = settings.database_url or str(settings.data_dir)
    store = _STORES.get(key) or _STORES.setdefault(key, open_store(settings))
    job = store.get(job_id)
    if job is None or job.status != "running" or job.lease_owner != worker:
        return "lost"
    with worker_client() as client:
        executor = client.get_executor(pure=False)
        return run_claimed(store, job, worker, settings, executor=executor, hard_exit=False)


class DaskDispatcher:
    """Keeps up to `slots` jobs running on the cluster."""

    def __init__(self, settings: Settings, store: JobStore, *, slots: int | None = None) -> None:
        from distributed import Client

        self.settings, self.store = settings, store
        self.client = Client(settings.executor, timeout=30, set_as_default=False)
        self.slots = slots or max(1, sum(self.client.nthreads().values()))
        self.running: dict[Any, tuple[str, str]] = {}
        self.name = f"dask:{socket.gethostname()}:{uuid.uuid4().hex[:8]}"

    def step(self) -> None:
        """Collect finished tasks, keep unstarted jobs' leases, fill free slots."""
        for future in [f for f in self.running if f.done()]:
            job_id, worker = self.running.pop(future)
            if future.status != "finished":
                reason = f"its Dask task ended with {future.status}"
                with contextlib.suppress(Exception):  # a cancelled future has no exception
                    reason += f": {future.exception()!r}"
                self.store.release_worker(worker, reason)
        for job_id, worker in self.running.values():
            self.store.heartbeat_unstarted(job_id, worker, lease_s=self.settings.lease_s)
        while len(self.running) < self.slots:
            worker = f"{self.name}:{uuid.uuid4().hex[:8]}"
            job = self.store.claim(worker, lease_s=self.settings.lease_s)
            if job is None:
                break
            future = self.client.submit(
                run_on_dask,
                job.id,
                worker,
                self.settings.model_dump(mode="json"),
                key=f"delineate-job-{job.id}-{job.attempts}",
                pure=False,
                retries=0,
            )
            self.running[future] = (job.id, worker)

    def close(self) -> None:
        """Leave the cluster (running tasks go on and finish their jobs)."""
        self.client.close()
