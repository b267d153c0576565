"""The two dialects of the job store: SQLite (one file, the default) and PostgreSQL (several hosts)."""

from __future__ import annotations

import os
import sqlite3
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from delineate.app.jobs.store import SCHEMA, JobStore

__all__ = ["PostgresStore", "SQLiteStore", "open_store"]


class SQLiteStore(JobStore):
    """The job store in one SQLite file (WAL: readers never wait for the writer)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        super().__init__()
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.url = f"sqlite:///{self.path}"

    def _connect(self) -> sqlite3.Connection:
        conn = sqlite3.connect(self.path, timeout=60, isolation_level=None, check_same_thread=False)
        conn.row_factory = sqlite3.Row
        conn.execute("PRAGMA journal_mode = WAL")
        conn.execute("PRAGMA synchronous = NORMAL")
        conn.execute("PRAGMA busy_timeout = 60000")
        return conn

    @contextmanager
    def _tx(self) -> Iterator[Any]:
        conn = self._conn()

        def run(sql: str, params: Sequence[Any]) -> list[dict[str, Any]]:
            return [dict(r) for r in conn.execute(sql, tuple(params)).fetchall()]

        conn.execute("BEGIN IMMEDIATE")
        try:
            yield run
        except BaseException:
            conn.execute("ROLLBACK")
            raise
        conn.execute("COMMIT")


class PostgresStore(JobStore):
    """The job store in PostgreSQL (``postgresql://user@host:port/db``), for several hosts."""

    placeholder = "%s"
    serial = "BIGSERIAL"
    skip_locked = " FOR UPDATE SKIP LOCKED"

    def __init__(self, url: str) -> None:
        super().__init__()
        self.url = url

    def _connect(self) -> Any:
        import psycopg
        from psycopg.rows import dict_row

        return psycopg.connect(self.url, autocommit=True, row_factory=dict_row, connect_timeout=10)

    def _conn(self) -> Any:
        conn = super()._conn()
        if conn.closed or conn.broken:
            self._local.conn = None
            conn = super()._conn()
        return conn

    def _lock_queue(self, run: Any) -> None:
        run("SELECT pg_advisory_xact_lock(7340167)", ())

    def _lock_graph(self, run: Any, job_id: str, owner: str) -> None:
        run("SELECT pg_advisory_xact_lock(7340169, hashtext(?))", (f"{job_id}/{owner}",))

    @contextmanager
    def _tx(self) -> Iterator[Any]:
        conn = self._conn()
        with conn.transaction(), conn.cursor() as cur:

            def run(sql: str, params: Sequence[Any]) -> list[dict[str, Any]]:
                cur.execute(self._sql(sql), tuple(params))
                return list(cur.fetchall()) if cur.description else []

            yield run

    def create_schema(self) -> None:
        """Create the tables when missing (serialized: several servers may start at once)."""
        with self._tx() as run:
            run("SELECT pg_advisory_xact_lock(7340168)", ())
            for statement in SCHEMA.format(serial=self.serial).split(";"):
                if statement.strip():
                    run(statement, ())


def open_store(settings: Any) -> JobStore:
    """The store the settings name (PostgreSQL for a ``postgresql://`` URL, else SQLite), schema ready."""
    url = settings.database_url
    store: JobStore
    if url and url.startswith(("postgresql://", "postgres://")):
        store = PostgresStore(url)
    elif url and url.startswith("sqlite:///"):
        store = SQLiteStore(url.removeprefix("sqlite:///"))
    elif url:
        from delineate.app.errors import BadRequestError

        raise BadRequestError(f"DELINEATE_DATABASE_URL must be postgresql://… or sqlite:///…, got {url!r}")
    else:
        store = SQLiteStore(Path(settings.data_dir) / "jobs.sqlite")
    store.create_schema()
    return store
