"""Completion callbacks (OGC ``subscriber``): POSTed from the outbox table, retried with back-off.

The worker that ends a job queues its callback in the same transaction
(:meth:`JobStore.finish`); the supervisor's sender delivers it. A delivery
that fails (no answer, or a status other than 2xx) is tried again after
``callback_backoff_s``, doubling each time, up to ``callback_attempts``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable
from typing import Any

from delineate.app.jobs.documents import callbacks_for, remove_job_files
from delineate.app.jobs.store import Job, JobStore


def deliver_due(store: JobStore, *, attempts: int, backoff_s: float, client: Any = None) -> int:
    """Try every callback that is due; returns how many were delivered."""
    import httpx

    http = client or httpx.Client(timeout=10.0, follow_redirects=False)
    delivered = 0
    try:
        for cb in store.due_callbacks():
            try:
                response = http.post(cb.url, json=cb.payload, headers={"User-Agent": "delineate-callback"})
                error = None if 200 <= response.status_code < 300 else f"HTTP {response.status_code}"
            except httpx.HTTPError as err:
                error = f"{type(err).__name__}: {err}"
            if error is None:
                delivered += 1
                store.callback_result(cb.id, error=None, retry_at=None)
            else:
                n = cb.attempts + 1
                retry_at = time.time() + backoff_s * 2 ** (n - 1) if n < attempts else None
                store.callback_result(cb.id, error=error, retry_at=retry_at)
    finally:
        if client is None:
            http.close()
    return delivered


def notify_failed(store: JobStore, jobs: Iterable[Job], data_dir: Any) -> None:
    """Jobs the supervisor gave up on: delete what they left and queue their failed-callbacks."""
    for job in jobs:
        remove_job_files(data_dir, job.id)
        store.add_callbacks(job.id, callbacks_for(job, "failed", data_dir))


class CallbackSender(threading.Thread):
    """Delivers callbacks in the background until stopped."""

    def __init__(self, store: JobStore, *, attempts: int, backoff_s: float, interval_s: float = 0.5) -> None:
        super().__init__(daemon=True, name="callbacks")
        self.store, self.attempts, self.backoff_s, self.interval_s = store, attempts, backoff_s, interval_s
        self.stopped = threading.Event()

    def run(self) -> None:
        """Deliver due callbacks every `interval_s` until stopped."""
        import httpx

        with httpx.Client(timeout=10.0) as http:
            while not self.stopped.wait(self.interval_s):
                try:
                    deliver_due(self.store, attempts=self.attempts, backoff_s=self.backoff_s, client=http)
                except Exception as err:  # the database is away for a moment
                    print(f"delineate: callbacks: {err}")
