"""The job store: the one source of truth about jobs, in SQLite or PostgreSQL.

Plain SQL behind one interface (:class:`JobStore`), with two dialects:
:class:`~delineate.app.jobs.backends.SQLiteStore` (one file in the data folder, WAL
mode; write transactions are ``BEGIN IMMEDIATE``) and
:class:`~delineate.app.jobs.backends.PostgresStore` (psycopg 3; claims use ``FOR UPDATE
SKIP LOCKED`` so several hosts share one queue).

A job's life, as rows change::

    accepted ──claim──► running ──finish──► successful | failed
       ▲                   │ lease expired / worker died
       └──── attempts < max ┘ (else failed, with the reason)
    any ──dismiss──► dismissed

A running job has a *lease*: ``lease_owner`` (the worker that claimed it)
and ``lease_expires``, renewed by the worker's heartbeat. Every update a
worker makes names its lease, so a worker that lost its job (dismissed, or
given up as dead and handed to another worker) learns it at its next
heartbeat and stops. Nothing is kept in memory: a server restart finds the
accepted jobs still queued and the running ones with an expired lease or a
dead worker, and re-queues or fails them (:meth:`JobStore.recover`).
"""

from __future__ import annotations

import json
import os
import socket
import threading
import time
import uuid
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from delineate.app.errors import ConflictError, QueueFullError
from delineate.app.jobs.versions import GRAPH_SCHEMA, GraphVersion, GraphVersionStore
from delineate.core.parallel import owner_alive

__all__ = ["ACTIVE", "Callback", "GraphVersion", "Job", "JobStore", "Upload"]

SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    process TEXT NOT NULL,
    owner TEXT NOT NULL,
    status TEXT NOT NULL,
    inputs TEXT NOT NULL,
    options TEXT NOT NULL,
    idempotency_key TEXT,
    request_hash TEXT,
    message TEXT NOT NULL DEFAULT '',
    progress INTEGER NOT NULL DEFAULT 0,
    stages TEXT NOT NULL DEFAULT '[]',
    created DOUBLE PRECISION NOT NULL,
    started DOUBLE PRECISION,
    finished DOUBLE PRECISION,
    updated DOUBLE PRECISION NOT NULL,
    attempts INTEGER NOT NULL DEFAULT 0,
    max_attempts INTEGER NOT NULL,
    timeout_s DOUBLE PRECISION NOT NULL,
    lease_owner TEXT,
    lease_expires DOUBLE PRECISION,
    worker_host TEXT,
    worker_pid INTEGER,
    results TEXT,
    error_status INTEGER,
    UNIQUE (owner, idempotency_key)
);
CREATE INDEX IF NOT EXISTS jobs_by_status ON jobs (status, created);
CREATE INDEX IF NOT EXISTS jobs_by_owner ON jobs (owner, created);
CREATE TABLE IF NOT EXISTS callbacks (
    id {serial} PRIMARY KEY,
    job_id TEXT NOT NULL,
    url TEXT NOT NULL,
    payload TEXT NOT NULL,
    attempts INTEGER NOT NULL DEFAULT 0,
    next_at DOUBLE PRECISION NOT NULL,
    state TEXT NOT NULL DEFAULT 'pending',
    last_error TEXT
);
CREATE INDEX IF NOT EXISTS callbacks_due ON callbacks (state, next_at);
CREATE TABLE IF NOT EXISTS uploads (
    id TEXT PRIMARY KEY,
    owner TEXT NOT NULL,
    filename TEXT NOT NULL,
    path TEXT NOT NULL,
    size BIGINT NOT NULL,
    created DOUBLE PRECISION NOT NULL
);
""" + GRAPH_SCHEMA

ACTIVE = ("accepted", "running")


@dataclass(frozen=True)
class Job:
    """One row of ``jobs``, JSON columns decoded."""

    id: str
    process: str
    owner: str
    status: str
    inputs: dict[str, Any]
    options: dict[str, Any]
    created: float
    updated: float
    max_attempts: int
    timeout_s: float
    idempotency_key: str | None = None
    request_hash: str | None = None
    message: str = ""
    progress: int = 0
    stages: list[dict[str, Any]] = field(default_factory=list)
    started: float | None = None
    finished: float | None = None
    attempts: int = 0
    lease_owner: str | None = None
    lease_expires: float | None = None
    worker_host: str | None = None
    worker_pid: int | None = None
    results: dict[str, Any] | None = None
    error_status: int | None = None

    @classmethod
    def from_row(cls, row: Any) -> Job:
        """A job from a database row (a mapping)."""
        d = dict(row)
        for key, default in (("inputs", {}), ("options", {}), ("stages", []), ("results", None)):
            d[key] = json.loads(d[key]) if d.get(key) is not None else default
        return cls(**d)


@dataclass(frozen=True)
class Callback:
    """A completion notice waiting to be delivered."""

    id: int
    job_id: str
    url: str
    payload: dict[str, Any]
    attempts: int


@dataclass(frozen=True)
class Upload:
    """A file a client uploaded."""

    id: str
    owner: str
    filename: str
    path: str
    size: int
    created: float


def _dumps(value: Any) -> str:
    return json.dumps(value, separators=(",", ":"), allow_nan=False)


def _pid_alive(pid: int | None) -> bool:
    """Whether a process of this host runs (a zombie, never reaped by a dead parent, does not)."""
    return bool(pid) and owner_alive(int(pid or 0))


class JobStore(GraphVersionStore):
    """Jobs, callbacks, uploads and edited graphs in a SQL database (the dialect is a subclass's).

    Subclasses provide :meth:`_connect`, :meth:`_begin` and the few
    statements that differ between dialects; SQL here uses ``?`` placeholders.
    """

    placeholder = "?"
    serial = "INTEGER"
    skip_locked = ""

    def __init__(self) -> None:
        self._local = threading.local()

    # ------------------------------------------------------------------ plumbing

    def _connect(self) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def _conn(self) -> Any:
        conn = getattr(self._local, "conn", None)
        if conn is None or getattr(self._local, "pid", None) != os.getpid():
            conn = self._connect()
            self._local.conn, self._local.pid = conn, os.getpid()
        return conn

    def _sql(self, sql: str) -> str:
        return sql if self.placeholder == "?" else sql.replace("?", self.placeholder)

    @contextmanager
    def _tx(self) -> Iterator[Any]:
        """A write transaction; yields ``run(sql, params) -> list[dict]``."""
        raise NotImplementedError  # pragma: no cover

    def _query(self, sql: str, params: Sequence[Any] = ()) -> list[dict[str, Any]]:
        with self._tx() as run:
            return run(sql, params)

    def close(self) -> None:
        """Close this thread's connection."""
        conn = getattr(self._local, "conn", None)
        if conn is not None:
            conn.close()
            self._local.conn = None

    def create_schema(self) -> None:
        """Create the tables when missing."""
        with self._tx() as run:
            for statement in SCHEMA.format(serial=self.serial).split(";"):
                if statement.strip():
                    run(statement, ())

    # ------------------------------------------------------------------ jobs: the API side

    def create(
        self,
        *,
        process: str,
        owner: str,
        inputs: dict[str, Any],
        options: dict[str, Any],
        max_attempts: int,
        timeout_s: float,
        max_queue: int,
        idempotency_key: str | None = None,
        request_hash: str | None = None,
    ) -> tuple[Job, bool]:
        """Queue a job; ``(job, True)``, or ``(existing, False)`` for a known Idempotency-Key.

        The key of a dismissed job is released: the request makes a new job.

        Raises
        ------
        ConflictError
            The key was used before with another request.
        QueueFullError
            `max_queue` jobs are accepted or running.
        """
        now = time.time()
        with self._tx() as run:
            self._lock_queue(run)
            if idempotency_key is not None:
                rows = run(
                    "SELECT * FROM jobs WHERE owner = ? AND idempotency_key = ?", (owner, idempotency_key)
                )
                job = Job.from_row(rows[0]) if rows else None
                if job is not None and job.status == "dismissed":
                    # a dismissed job is gone for its client: the key is free for a new one
                    run("UPDATE jobs SET idempotency_key = NULL WHERE id = ? RETURNING id", (job.id,))
                    job = None
                if job is not None:
                    if job.request_hash != request_hash:
                        raise ConflictError("this Idempotency-Key was used with another request")
                    return job, False
            n = run("SELECT COUNT(*) AS n FROM jobs WHERE status IN ('accepted', 'running')", ())[0]["n"]
            if n >= max_queue:
                raise QueueFullError(
                    f"{n} jobs are queued or running (the limit is {max_queue}); try again later",
                    headers={"Retry-After": "10"},
                )
            job_id = uuid.uuid4().hex
            rows = run(
                "INSERT INTO jobs (id, process, owner, status, inputs, options, idempotency_key, "
                "request_hash, message, created, updated, max_attempts, timeout_s) "
                "VALUES (?, ?, ?, 'accepted', ?, ?, ?, ?, 'accepted', ?, ?, ?, ?) RETURNING *",
                (
                    job_id,
                    process,
                    owner,
                    _dumps(inputs),
                    _dumps(options),
                    idempotency_key,
                    request_hash,
                    now,
                    now,
                    max_attempts,
                    timeout_s,
                ),
            )
        return Job.from_row(rows[0]), True

    def _lock_queue(self, run: Any) -> None:
        """Serialize job creation (queue length and idempotency checks); SQLite's BEGIN IMMEDIATE does."""

    def get(self, job_id: str) -> Job | None:
        """A job by id."""
        rows = self._query("SELECT * FROM jobs WHERE id = ?", (job_id,))
        return Job.from_row(rows[0]) if rows else None

    def list_jobs(
        self,
        *,
        owner: str | None = None,
        status: Sequence[str] = (),
        process: Sequence[str] = (),
        created: tuple[float | None, float | None] = (None, None),
        duration_s: tuple[float | None, float | None] = (None, None),
        limit: int = 100,
        offset: int = 0,
    ) -> tuple[list[Job], int]:
        """A page of jobs, newest first, and how many match in all.

        `created` bounds the creation time (epoch seconds, both ends included, None open);
        `duration_s` the run time in seconds, finished (or now) minus started: a job that
        has not started has none and is left out when either bound is given.
        """
        where: list[str] = ["1 = 1"]
        params: list[Any] = []
        if owner is not None:
            where.append("owner = ?")
            params.append(owner)
        for column, values in (("status", status), ("process", process)):
            if values:
                where.append(f"{column} IN ({', '.join('?' * len(values))})")
                params.extend(values)
        for op, bound in zip((">=", "<="), created, strict=True):
            if bound is not None:
                where.append(f"created {op} ?")
                params.append(bound)
        for op, bound in zip((">=", "<="), duration_s, strict=True):
            if bound is not None:
                where.append(f"started IS NOT NULL AND COALESCE(finished, ?) - started {op} ?")
                params.extend([time.time(), bound])
        cond = " AND ".join(where)
        with self._tx() as run:
            total = run(f"SELECT COUNT(*) AS n FROM jobs WHERE {cond}", params)[0]["n"]
            rows = run(
                f"SELECT * FROM jobs WHERE {cond} ORDER BY created DESC, id LIMIT ? OFFSET ?",
                [*params, limit, offset],
            )
        return [Job.from_row(r) for r in rows], int(total)

    def count_active(self) -> int:
        """Jobs accepted or running."""
        return int(
            self._query("SELECT COUNT(*) AS n FROM jobs WHERE status IN ('accepted', 'running')")[0]["n"]
        )

    def dismiss(self, job_id: str, *, message: str = "dismissed by the client") -> Job | None:
        """Mark a job dismissed (its worker stops at its next heartbeat); None if already dismissed."""
        now = time.time()
        rows = self._query(
            "UPDATE jobs SET status = 'dismissed', message = ?, updated = ?, "
            "finished = COALESCE(finished, ?) WHERE id = ? AND status <> 'dismissed' "
            "RETURNING *",
            (message, now, now, job_id),
        )
        return Job.from_row(rows[0]) if rows else None

    def purge_finished(self, before: float, *, limit: int = 100) -> list[str]:
        """Forget finished jobs (successful, failed, dismissed) that ended before `before`.

        Their callbacks and edited graph versions go with them; a job with a
        callback still to deliver is kept until it is delivered or given up.
        Returns the ids, oldest first (the caller removes their files).
        """
        rows = self._query(
            "SELECT id FROM jobs WHERE status NOT IN ('accepted', 'running') AND finished IS NOT NULL "
            "AND finished < ? AND NOT EXISTS (SELECT 1 FROM callbacks c WHERE c.job_id = jobs.id "
            "AND c.state = 'pending') ORDER BY finished LIMIT ?",
            (before, limit),
        )
        gone = []
        for row in rows:
            with self._tx() as run:
                deleted = run(
                    "DELETE FROM jobs WHERE id = ? AND status NOT IN ('accepted', 'running') RETURNING id",
                    (row["id"],),
                )
                if deleted:
                    run("DELETE FROM callbacks WHERE job_id = ?", (row["id"],))
                    run("DELETE FROM graph_versions WHERE job_id = ?", (row["id"],))
                    gone.append(str(row["id"]))
        return gone

    # ------------------------------------------------------------------ jobs: the worker side

    def claim(self, worker: str, *, lease_s: float, processes: Sequence[str] = ()) -> Job | None:
        """Take the oldest accepted job: it becomes running, leased to `worker`."""
        now = time.time()
        only = f" AND process IN ({', '.join('?' * len(processes))})" if processes else ""
        rows = self._query(
            "UPDATE jobs SET status = 'running', attempts = attempts + 1, lease_owner = ?, "
            "lease_expires = ?, started = ?, updated = ?, message = 'started', "
            "progress = 0, stages = '[]', worker_host = NULL, worker_pid = NULL "
            f"WHERE id = (SELECT id FROM jobs WHERE status = 'accepted'{only} ORDER BY created, id "
            f"LIMIT 1{self.skip_locked}) AND status = 'accepted' RETURNING *",
            (worker, now + lease_s, now, now, *processes),
        )
        return Job.from_row(rows[0]) if rows else None

    def mark_started(self, job_id: str, worker: str, *, host: str, pid: int) -> bool:
        """Record where a claimed job runs; False when it is not (any longer) this worker's to start."""
        rows = self._query(
            "UPDATE jobs SET worker_host = ?, worker_pid = ?, updated = ? WHERE id = ? "
            "AND lease_owner = ? AND status = 'running' AND worker_pid IS NULL RETURNING id",
            (host, pid, time.time(), job_id, worker),
        )
        return bool(rows)

    def heartbeat(
        self,
        job_id: str,
        worker: str,
        *,
        lease_s: float,
        progress: int | None = None,
        message: str | None = None,
        stages: list[dict[str, Any]] | None = None,
    ) -> bool:
        """Renew the lease (and report progress); False when the job is no longer this worker's."""
        now = time.time()
        rows = self._query(
            "UPDATE jobs SET lease_expires = ?, updated = ?, progress = COALESCE(?, progress), "
            "message = COALESCE(?, message), stages = COALESCE(?, stages) "
            "WHERE id = ? AND lease_owner = ? AND status = 'running' RETURNING id",
            (
                now + lease_s,
                now,
                progress,
                message,
                None if stages is None else _dumps(stages),
                job_id,
                worker,
            ),
        )
        return bool(rows)

    def heartbeat_unstarted(self, job_id: str, worker: str, *, lease_s: float) -> bool:
        """Renew the lease of a claimed job whose worker has not started it (queued on a cluster)."""
        rows = self._query(
            "UPDATE jobs SET lease_expires = ? WHERE id = ? AND lease_owner = ? "
            "AND status = 'running' AND worker_pid IS NULL RETURNING id",
            (time.time() + lease_s, job_id, worker),
        )
        return bool(rows)

    def finish(
        self,
        job_id: str,
        worker: str,
        *,
        status: str,
        message: str,
        results: dict[str, Any] | None = None,
        error_status: int | None = None,
        stages: list[dict[str, Any]] | None = None,
        callbacks: Sequence[tuple[str, dict[str, Any]]] = (),
    ) -> bool:
        """End a running job (successful or failed) and queue its callbacks; False if not ours."""
        assert status in ("successful", "failed")
        now = time.time()
        with self._tx() as run:
            rows = run(
                "UPDATE jobs SET status = ?, message = ?, progress = COALESCE(?, progress), "
                "finished = ?, updated = ?, "
                "results = ?, error_status = ?, stages = COALESCE(?, stages), lease_owner = NULL, "
                "lease_expires = NULL WHERE id = ? AND lease_owner = ? AND status = 'running' "
                "RETURNING id",
                (
                    status,
                    message,
                    100 if status == "successful" else None,
                    now,
                    now,
                    None if results is None else _dumps(results),
                    error_status,
                    None if stages is None else _dumps(stages),
                    job_id,
                    worker,
                ),
            )
            if rows:
                self._add_callbacks(run, job_id, callbacks, now)
        return bool(rows)

    def requeue(self, job_id: str, worker: str, *, message: str = "re-queued: its worker stopped") -> bool:
        """Give a running job back to the queue without counting the attempt (a clean shutdown)."""
        rows = self._query(
            "UPDATE jobs SET status = 'accepted', attempts = attempts - 1, lease_owner = NULL, "
            "lease_expires = NULL, worker_pid = NULL, worker_host = NULL, message = ?, "
            "updated = ? WHERE id = ? AND lease_owner = ? AND status = 'running' RETURNING id",
            (message, time.time(), job_id, worker),
        )
        return bool(rows)

    def _give_up(self, where: str, params: Sequence[Any], reason: str) -> tuple[list[Job], list[Job]]:
        """Re-queue (attempts left) or fail the running jobs matching `where`: ``(retried, failed)``."""
        now = time.time()
        with self._tx() as run:
            retried = run(
                "UPDATE jobs SET status = 'accepted', lease_owner = NULL, lease_expires = NULL, "
                "worker_pid = NULL, worker_host = NULL, message = ?, updated = ? "
                f"WHERE status = 'running' AND attempts < max_attempts AND {where} RETURNING *",
                (f"re-queued: {reason}", now, *params),
            )
            failed = run(
                "UPDATE jobs SET status = 'failed', lease_owner = NULL, lease_expires = NULL, "
                "message = ?, finished = ?, updated = ?, error_status = 500 "
                f"WHERE status = 'running' AND {where} RETURNING *",
                (reason, now, now, *params),
            )
        return [Job.from_row(r) for r in retried], [Job.from_row(r) for r in failed]

    def expire_leases(self) -> tuple[list[Job], list[Job]]:
        """Running jobs whose lease ran out (their worker stopped renewing it)."""
        return self._give_up(
            "lease_expires < ?", (time.time(),), "its worker stopped responding (lease expired)"
        )

    def release_worker(self, worker: str, reason: str) -> tuple[list[Job], list[Job]]:
        """The running jobs of a worker known to be dead."""
        return self._give_up("lease_owner = ?", (worker,), reason)

    def recover(self, host: str | None = None) -> tuple[list[Job], list[Job]]:
        """At start-up: running jobs whose worker process on `host` is gone, and expired leases."""
        host = host or socket.gethostname()
        rows = self._query(
            "SELECT id, worker_pid, lease_owner FROM jobs WHERE status = 'running' AND worker_host = ?",
            (host,),
        )
        retried, failed = [], []
        for row in rows:
            if not _pid_alive(row["worker_pid"]):
                r, f = self._give_up(
                    "id = ? AND lease_owner = ?",
                    (row["id"], row["lease_owner"]),
                    f"its worker (pid {row['worker_pid']}) died; the server restarted",
                )
                retried += r
                failed += f
        r, f = self.expire_leases()
        return retried + r, failed + f

    def timed_out(self) -> tuple[list[Job], list[Job]]:
        """Fail the running jobs past their run-time limit (with a 30 s grace for a worker's own check)."""
        now = time.time()
        rows = self._query(
            "UPDATE jobs SET status = 'failed', message = ?, finished = ?, updated = ?, "
            "error_status = 500, lease_owner = NULL, lease_expires = NULL "
            "WHERE status = 'running' AND started + timeout_s + 30 < ? RETURNING *",
            ("the job ran longer than its run-time limit", now, now, now),
        )
        return [], [Job.from_row(r) for r in rows]

    # ------------------------------------------------------------------ callbacks

    def _add_callbacks(
        self, run: Any, job_id: str, callbacks: Sequence[tuple[str, dict[str, Any]]], now: float
    ) -> None:
        for url, payload in callbacks:
            run(
                "INSERT INTO callbacks (job_id, url, payload, next_at) VALUES (?, ?, ?, ?)",
                (job_id, url, _dumps(payload), now),
            )

    def add_callbacks(self, job_id: str, callbacks: Sequence[tuple[str, dict[str, Any]]]) -> None:
        """Queue callbacks for a job."""
        with self._tx() as run:
            self._add_callbacks(run, job_id, callbacks, time.time())

    def due_callbacks(self, *, limit: int = 20, hold_s: float = 60.0) -> list[Callback]:
        """Take the callbacks due now (held for `hold_s` so that no other sender takes them)."""
        now = time.time()
        rows = self._query(
            "UPDATE callbacks SET next_at = ? WHERE id IN (SELECT id FROM callbacks "
            f"WHERE state = 'pending' AND next_at <= ? ORDER BY next_at LIMIT ?{self.skip_locked}) "
            "RETURNING *",
            (now + hold_s, now, limit),
        )
        return [
            Callback(r["id"], r["job_id"], r["url"], json.loads(r["payload"]), r["attempts"]) for r in rows
        ]

    def callback_result(self, callback_id: int, *, error: str | None, retry_at: float | None) -> None:
        """Record a delivery: done (no error), retry at `retry_at`, or given up (no `retry_at`)."""
        state = "delivered" if error is None else ("pending" if retry_at is not None else "failed")
        self._query(
            "UPDATE callbacks SET state = ?, attempts = attempts + 1, last_error = ?, "
            "next_at = COALESCE(?, next_at) WHERE id = ? RETURNING id",
            (state, error, retry_at, callback_id),
        )

    def callbacks_of(self, job_id: str) -> list[dict[str, Any]]:
        """Every callback of a job (for tests and diagnosis)."""
        return self._query("SELECT * FROM callbacks WHERE job_id = ? ORDER BY id", (job_id,))

    # ------------------------------------------------------------------ uploads

    def add_upload(self, upload: Upload) -> None:
        """Record a stored upload."""
        self._query(
            "INSERT INTO uploads (id, owner, filename, path, size, created) "
            "VALUES (?, ?, ?, ?, ?, ?) RETURNING id",
            (upload.id, upload.owner, upload.filename, upload.path, upload.size, upload.created),
        )

    def get_upload(self, upload_id: str) -> Upload | None:
        """An upload by id."""
        rows = self._query("SELECT * FROM uploads WHERE id = ?", (upload_id,))
        return Upload(**rows[0]) if rows else None

    def delete_upload(self, upload_id: str) -> Upload | None:
        """Forget an upload (the caller removes its file)."""
        rows = self._query("DELETE FROM uploads WHERE id = ? RETURNING *", (upload_id,))
        return Upload(**rows[0]) if rows else None

    def old_uploads(self, before: float) -> list[Upload]:
        """Uploads older than `before`."""
        return [Upload(**r) for r in self._query("SELECT * FROM uploads WHERE created < ?", (before,))]
