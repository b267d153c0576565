"""A job worker: claims jobs from the store and runs them, one at a time, in its own process.

``delineate serve`` starts these as separate OS processes
(``python -m delineate.app.jobs.worker --id ID``); the Dask executor runs the same
:func:`run_claimed` inside a Dask task. While a job runs, a heartbeat thread
renews its lease and writes its progress; when the store says the job is no
longer this worker's (dismissed, timed out, or given up as dead), the job is
stopped at its next progress call, and a worker process that does not get
there within the grace time exits (the supervisor starts a new one).
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from importlib import import_module
from pathlib import Path
from typing import Any

from delineate.app.errors import status_for
from delineate.app.jobs.backends import open_store
from delineate.app.jobs.documents import callbacks_for, job_dir, remove_job_files
from delineate.app.jobs.store import Job, JobStore
from delineate.app.settings import Settings
from delineate.core.errors import CancelledError, CoreError
from delineate.schemas.processes import PROCESSES


@dataclass
class JobContext:
    """What a runner gets: where to write, how to report progress, where tiles run."""

    job: Job
    outdir: Path
    tile_px: int = 1024
    executor: Any = None
    stages: list[dict[str, Any]] = field(default_factory=list)
    percent: int = 0
    message: str = "started"
    stop_reason: str | None = None
    dirty: bool = True

    def progress(self, stage: str, done: int, total: int) -> None:
        """``progress(stage, done, total)`` as core calls it; raises CancelledError once stopped."""
        if self.stop_reason is not None:
            raise CancelledError(self.stop_reason)
        lo, hi = PROCESSES[self.job.process].stages.get(stage, (self.percent, self.percent))
        pct = int(lo + (hi - lo) * (done / total if total else 1.0))
        stage_pct = int(100 * done / total) if total else 100
        text = f"{stage}: {done} of {total}" if total > 1 else stage
        if self.stages and self.stages[-1]["stage"] == stage:
            self.stages[-1].update(progress=stage_pct, message=text)
        else:
            if self.stages:
                self.stages[-1]["progress"] = 100
            self.stages.append({"stage": stage, "progress": stage_pct, "message": text})
        self.percent, self.message, self.dirty = max(self.percent, min(pct, 99)), text, True

    def stop(self, reason: str) -> None:
        """Ask the job to stop at its next progress call."""
        self.stop_reason = self.stop_reason or reason


class Heartbeat(threading.Thread):
    """Renews a running job's lease, writes its progress, enforces its run-time limit."""

    def __init__(
        self,
        store: JobStore,
        ctx: JobContext,
        worker: str,
        *,
        data_dir: Path,
        lease_s: float,
        grace_s: float,
        hard_exit: bool,
    ) -> None:
        super().__init__(daemon=True, name=f"heartbeat-{ctx.job.id}")
        self.store, self.ctx, self.worker, self.data_dir = store, ctx, worker, data_dir
        self.lease_s, self.grace_s, self.hard_exit = lease_s, grace_s, hard_exit
        self.done = threading.Event()
        self.started_at = time.monotonic()
        self.timed_out = False

    def run(self) -> None:
        """Beat until the job ends (see the class text)."""
        interval = min(self.lease_s / 3.0, 1.0)
        stopped_at: float | None = None
        job = self.ctx.job
        deadline = self.started_at + job.timeout_s
        while not self.done.wait(max(0.01, min(interval, deadline - time.monotonic() + 0.01))):
            if time.monotonic() > deadline and not self.timed_out:
                self.timed_out = True
                self.store.finish(
                    job.id,
                    self.worker,
                    status="failed",
                    error_status=500,
                    message=f"the job ran longer than its run-time limit ({job.timeout_s:g} s)",
                    callbacks=callbacks_for(replace(job, status="failed"), "failed", self.data_dir),
                )
                self.ctx.stop("run-time limit")
            elif self.ctx.stop_reason is None:
                try:
                    ours = self.store.heartbeat(
                        job.id,
                        self.worker,
                        lease_s=self.lease_s,
                        progress=self.ctx.percent if self.ctx.dirty else None,
                        message=self.ctx.message if self.ctx.dirty else None,
                        stages=list(self.ctx.stages) if self.ctx.dirty else None,
                    )
                except Exception as err:  # the database is away for a moment: try again
                    print(f"delineate worker: heartbeat failed: {err}", file=sys.stderr)
                    continue
                self.ctx.dirty = False
                if not ours:
                    self.ctx.stop("the job is no longer this worker's (dismissed or given up)")
            if self.ctx.stop_reason is not None:
                stopped_at = stopped_at or time.monotonic()
                if self.hard_exit and time.monotonic() - stopped_at > self.grace_s:
                    print(
                        f"delineate worker {os.getpid()}: job {job.id} did not stop; exiting", file=sys.stderr
                    )
                    remove_job_files(self.data_dir, job.id)
                    os._exit(3)


def runner(process: str) -> Callable[[dict[str, Any], JobContext], dict[str, str]]:
    """The function that runs `process`'s jobs, as its declaration names it (``module:function``)."""
    module, _, name = PROCESSES[process].runner.partition(":")
    found: Callable[[dict[str, Any], JobContext], dict[str, str]] = getattr(import_module(module), name)
    return found


def run_claimed(
    store: JobStore,
    job: Job,
    worker: str,
    settings: Settings,
    *,
    executor: Any = None,
    hard_exit: bool = True,
    on_context: Any = None,
) -> str:
    """Run a job this worker has claimed, to its end; returns the status it ended in."""
    if not store.mark_started(job.id, worker, host=socket.gethostname(), pid=os.getpid()):
        return "lost"
    outdir = job_dir(settings.data_dir, job.id)
    remove_job_files(settings.data_dir, job.id)  # what an earlier attempt left
    outdir.mkdir(parents=True, exist_ok=True)
    ctx = JobContext(job, outdir, tile_px=settings.tile_px, executor=executor)
    if on_context is not None:
        on_context(ctx)
    store.add_callbacks(job.id, callbacks_for(job, "inProgress", settings.data_dir))
    beat = Heartbeat(
        store,
        ctx,
        worker,
        data_dir=settings.data_dir,
        lease_s=settings.lease_s,
        grace_s=settings.cancel_grace_s,
        hard_exit=hard_exit,
    )
    beat.start()
    try:
        files = runner(job.process)(job.inputs, ctx)
        spec = PROCESSES[job.process].outputs
        results = {name: {"file": f, "mediaType": spec[name]["mediaType"]} for name, f in files.items()}
        done = replace(job, status="successful", results=results)
        stages = [{**s, "progress": 100} for s in ctx.stages]
        if store.finish(
            job.id,
            worker,
            status="successful",
            message="done",
            results=results,
            stages=stages,
            callbacks=callbacks_for(done, "success", settings.data_dir),
        ):
            return "successful"
        remove_job_files(settings.data_dir, job.id)
        return "lost"
    except CancelledError as err:
        if ctx.stop_reason == "shutdown":
            store.requeue(job.id, worker)
        remove_job_files(settings.data_dir, job.id)
        return f"stopped: {err}"
    except Exception as err:  # every failure ends the job, with its reason
        remove_job_files(settings.data_dir, job.id)
        if isinstance(err, CoreError):
            message = str(err)
        else:
            traceback.print_exc(file=sys.stderr)
            message = f"internal error: {type(err).__name__}: {err}"
        store.finish(
            job.id,
            worker,
            status="failed",
            message=message,
            error_status=status_for(err),
            stages=ctx.stages,
            callbacks=callbacks_for(
                replace(job, status="failed", message=message), "failed", settings.data_dir
            ),
        )
        return "failed"
    finally:
        beat.done.set()


def worker_loop(settings: Settings, worker: str) -> int:
    """Claim and run jobs until SIGTERM (a running job goes back to the queue) or the parent dies."""
    from delineate.core.parallel import limit_threads

    limit_threads()
    store = open_store(settings)
    parent = os.getppid()
    current: list[JobContext] = []
    stopping = threading.Event()

    def on_term(signum: int, frame: Any) -> None:
        stopping.set()
        for ctx in current:
            ctx.stop("shutdown")

    signal.signal(signal.SIGTERM, on_term)
    signal.signal(signal.SIGINT, on_term)
    while not stopping.is_set():
        if os.getppid() != parent:
            break
        job = store.claim(worker, lease_s=settings.lease_s)
        if job is None:
            stopping.wait(settings.poll_s)
            continue
        current[:] = []
        run_claimed(store, job, worker, settings, on_context=current.append)
        current[:] = []
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m delineate.app.jobs.worker --id ID``: settings come from the environment."""
    parser = argparse.ArgumentParser(prog="delineate-worker")
    parser.add_argument("--id", required=True, help="this worker's lease name")
    args = parser.parse_args(argv)
    return worker_loop(Settings(), args.id)


if __name__ == "__main__":
    sys.exit(main())
