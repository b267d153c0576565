"""Completion callbacks (OGC ``subscriber``): POSTed from the outbox table, retried with back-off.

The worker that ends a job queues its callback in the same transaction
(:meth:`JobStore.finish`); the supervisor's sender delivers it. A delivery
that fails (no answer, or a status other than 2xx) is tried again after
``callback_backoff_s``, doubling each time, up to ``callback_attempts``.

Each URL is checked again at send time (:mod:`delineate.app.jobs.urlguard`)
and the POST goes to the address that was checked, without following
redirects or environment proxies; a refused target is given up at once.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable, Sequence
from typing import Any

from delineate.app.jobs.documents import callbacks_for, remove_job_files
from delineate.app.jobs.store import Job, JobStore
from delineate.app.jobs.urlguard import CallbackRefused, check_callback_url


def http_client() -> Any:
    """The client callbacks are sent with: no redirects, no proxies from the environment."""
    import httpx

    return httpx.Client(timeout=10.0, follow_redirects=False, trust_env=False)


def deliver_due(
    store: JobStore,
    *,
    attempts: int,
    backoff_s: float,
    client: Any = None,
    allow_hosts: Sequence[str] = (),
    own_ports: Iterable[int] = (),
) -> int:
    """Try every callback that is due; returns how many were delivered."""
    import httpx

    http = client or http_client()
    ports = set(own_ports)
    delivered = 0
    try:
        for cb in store.due_callbacks():
            try:
                target = check_callback_url(cb.url, allow_hosts=allow_hosts, own_ports=ports)
            except CallbackRefused as err:
                store.callback_result(cb.id, error=f"refused: {err}", retry_at=None)
                continue
            try:
                response = http.post(
                    target.url,
                    json=cb.payload,
                    headers={"User-Agent": "delineate-callback", "Host": target.host_header},
                    extensions={"sni_hostname": target.server_name},
                    follow_redirects=False,
                )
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

    def __init__(
        self,
        store: JobStore,
        *,
        attempts: int,
        backoff_s: float,
        interval_s: float = 0.5,
        allow_hosts: Sequence[str] = (),
        own_ports: Iterable[int] = (),
    ) -> None:
        super().__init__(daemon=True, name="callbacks")
        self.store, self.attempts, self.backoff_s, self.interval_s = store, attempts, backoff_s, interval_s
        self.allow_hosts, self.own_ports = list(allow_hosts), set(own_ports)
        self.stopped = threading.Event()

    def run(self) -> None:
        """Deliver due callbacks every `interval_s` until stopped."""
        with http_client() as http:
            while not self.stopped.wait(self.interval_s):
                try:
                    deliver_due(
                        self.store,
                        attempts=self.attempts,
                        backoff_s=self.backoff_s,
                        client=http,
                        allow_hosts=self.allow_hosts,
                        own_ports=self.own_ports,
                    )
                except Exception as err:  # the database is away for a moment
                    print(f"delineate: callbacks: {err}")
