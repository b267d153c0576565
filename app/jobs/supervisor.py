"""``delineate serve``'s supervisor: the API process, the workers, the reaper and the callbacks.

One process that runs no job and serves no request. It

* recovers the store at start (:meth:`JobStore.recover`): running jobs whose
  worker is dead are re-queued or failed, accepted ones simply stay queued;
* starts the API (uvicorn) and N worker processes (``python -m
  app.jobs.worker``), or, with a Dask scheduler, a :class:`DaskDispatcher`;
* watches its children: a worker that dies has its job re-queued or failed
  at once (by its lease name) and is replaced; a dead API is restarted;
* every second, gives up on expired leases and on jobs past their run-time
  limit, and delivers due callbacks in a thread of its own;
* on SIGTERM/SIGINT stops the workers (running jobs go back to the queue)
  and the API. Children get SIGKILL if the supervisor itself is killed
  (``PR_SET_PDEATHSIG``), so no orphan keeps claiming jobs.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from delineate.app.jobs.backends import open_store
from delineate.app.jobs.callbacks import CallbackSender, notify_failed
from delineate.app.jobs.documents import remove_job_files, remove_upload_files
from delineate.app.jobs.store import JobStore
from delineate.app.jobs.urlguard import url_port
from delineate.app.settings import Settings

_PR_SET_PDEATHSIG = 1


try:  # loaded here, once: a preexec hook runs between fork and exec and should do no more than a call
    _prctl: Any = ctypes.CDLL(None, use_errno=True).prctl
except (OSError, AttributeError):  # not Linux
    _prctl = None


def _die_with_parent(sig: int) -> Callable[[], None] | None:
    """A preexec hook asking the kernel to send `sig` to the child when the supervisor dies."""
    if _prctl is None:
        return None

    def hook() -> None:
        _prctl(_PR_SET_PDEATHSIG, sig)

    return hook


def settings_env(settings: Settings) -> dict[str, str]:
    """The settings as DELINEATE_* variables, for child processes."""
    env: dict[str, str] = {}
    for name, value in settings.model_dump(mode="json").items():
        key = f"DELINEATE_{name.upper()}"
        if value is None:
            continue
        env[key] = json.dumps(value) if isinstance(value, list | dict) else str(value)
    return env


class Supervisor:
    """Runs the service until it is told to stop (see the module text)."""

    def __init__(
        self,
        settings: Settings,
        *,
        host: str,
        port: int,
        api: bool = True,
        log: Callable[[str], None] | None = None,
    ) -> None:
        self.settings = settings.model_copy(update={"data_dir": Path(settings.data_dir).resolve()})
        self.host, self.port, self.api = host, port, api
        self.log = log or (lambda msg: print(f"delineate serve: {msg}", file=sys.stderr, flush=True))
        self.workers: dict[str, subprocess.Popen[bytes]] = {}
        self.api_proc: subprocess.Popen[bytes] | None = None
        self.stopping = threading.Event()
        self.dispatcher: Any = None
        self._lock: IO[str] | None = None
        self._last_purge = float("-inf")
        self.env = {**os.environ, **settings_env(self.settings)}

    # ------------------------------------------------------------------ children

    def _spawn(self, args: list[str], sig: int) -> subprocess.Popen[bytes]:
        return subprocess.Popen([sys.executable, *args], env=self.env, preexec_fn=_die_with_parent(sig))

    def _start_worker(self) -> None:
        name = f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"
        self.workers[name] = self._spawn(["-m", "delineate.app.jobs.worker", "--id", name], signal.SIGKILL)

    def _start_api(self) -> None:
        self.api_proc = self._spawn(
            [
                "-m",
                "uvicorn",
                "delineate.app.api.main:create_app",
                "--factory",
                "--host",
                self.host,
                "--port",
                str(self.port),
                "--log-level",
                "warning",
                "--no-access-log",
                "--timeout-graceful-shutdown",
                "5",
            ],
            signal.SIGTERM,
        )

    def worker_pids(self) -> list[int]:
        """Process ids of the local workers."""
        return [p.pid for p in self.workers.values()]

    # ------------------------------------------------------------------ the loop

    def _acquire_lock(self) -> None:
        path = self.settings.data_dir / f"serve-{socket.gethostname()}.lock"
        path.parent.mkdir(parents=True, exist_ok=True)
        fh = open(path, "w")  # noqa: SIM115 - held for the life of the server
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.close()
            from delineate.core.errors import CoreError

            raise CoreError(f"another delineate serve is running on {self.settings.data_dir}") from None
        fh.write(f"{os.getpid()}\n")
        fh.flush()
        self._lock = fh

    def _reap(self, store: JobStore) -> None:
        for name, proc in list(self.workers.items()):
            code = proc.poll()
            if code is None:
                continue
            del self.workers[name]
            how = f"signal {-code}" if code < 0 else f"exit status {code}"
            retried, failed = store.release_worker(name, f"its worker process (pid {proc.pid}) died ({how})")
            notify_failed(store, failed, self.settings.data_dir)
            if retried or failed:
                self.log(
                    f"worker {proc.pid} died ({how}): {len(retried)} job(s) re-queued, {len(failed)} failed"
                )
            if not self.stopping.is_set():
                self._start_worker()
        if self.api_proc is not None and self.api_proc.poll() is not None and not self.stopping.is_set():
            self.log(f"the API process exited ({self.api_proc.returncode}); starting it again")
            self._start_api()

    def _sweep(self, store: JobStore) -> None:
        for what, (retried, failed) in (
            ("lease expired", store.expire_leases()),
            ("run-time limit", store.timed_out()),
        ):
            notify_failed(store, failed, self.settings.data_dir)
            if retried or failed:
                self.log(f"{what}: {len(retried)} job(s) re-queued, {len(failed)} failed")
        # once a minute is soon enough for a retention of days; a short one is kept more closely
        if time.monotonic() - self._last_purge > min(60.0, self.settings.job_ttl_s / 4):
            self._last_purge = time.monotonic()
            purged = store.purge_finished(time.time() - self.settings.job_ttl_s)
            for job_id in purged:
                remove_job_files(self.settings.data_dir, job_id)
            if purged:
                self.log(f"{len(purged)} finished job(s) older than the retention removed")
        for upload in store.old_uploads(time.time() - self.settings.upload_ttl_s):
            if store.delete_upload(upload.id):
                remove_upload_files(upload)

    def run(self, *, workers: int) -> int:
        """Start everything and supervise until SIGTERM/SIGINT; the exit status."""
        self._acquire_lock()
        store = open_store(self.settings)
        retried, failed = store.recover()
        notify_failed(store, failed, self.settings.data_dir)
        self.log(
            f"job store {getattr(store, 'url', '?').split('@')[-1]}: {store.count_active()} job(s) "
            f"queued or running; recovered {len(retried)} re-queued, {len(failed)} failed"
        )
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, lambda *_: self.stopping.set())
        if self.api:
            self._start_api()
            self.log(f"API on http://{self.host}:{self.port}")
        if self.settings.dask:
            from delineate.app.jobs.dask import DaskDispatcher

            self.dispatcher = DaskDispatcher(self.settings, store, slots=workers or None)
            self.log(
                f"jobs run on the Dask cluster at {self.settings.executor} "
                f"({self.dispatcher.slots} at a time)"
            )
        else:
            for _ in range(workers):
                self._start_worker()
            self.log(f"{workers} worker process(es): {' '.join(map(str, self.worker_pids()))}")
        ports = {self.port} if self.api else set()
        public = url_port(self.settings.public_url) if self.settings.public_url else None
        ports |= {public} if public else set()
        sender = CallbackSender(
            store,
            attempts=self.settings.callback_attempts,
            backoff_s=self.settings.callback_backoff_s,
            allow_hosts=self.settings.callback_allow_hosts,
            own_ports=ports,
        )
        sender.start()
        last_sweep = 0.0
        try:
            while not self.stopping.wait(0.2):
                try:
                    self._reap(store)
                    if self.dispatcher is not None:
                        self.dispatcher.step()
                    if time.monotonic() - last_sweep > 1.0:
                        self._sweep(store)
                        last_sweep = time.monotonic()
                except Exception as err:  # the database is away for a moment: go on
                    self.log(f"supervisor: {type(err).__name__}: {err}")
        finally:
            sender.stopped.set()
            self.shutdown()
        return 0

    def shutdown(self) -> None:
        """Stop the children: workers put their running jobs back in the queue."""
        self.stopping.set()
        children = [*self.workers.values(), *([self.api_proc] if self.api_proc else [])]
        for proc in children:
            with contextlib.suppress(ProcessLookupError):
                proc.terminate()
        deadline = time.monotonic() + self.settings.cancel_grace_s + 5
        for proc in children:
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if self.dispatcher is not None:
            self.dispatcher.close()
        self.log("stopped")
