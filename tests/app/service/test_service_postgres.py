"""``delineate serve`` with the PostgreSQL job store: the same jobs, a dead worker, a restart."""

from __future__ import annotations

import os
import signal
import uuid

import psycopg
import pytest
from servicekit import submit, wait_job


@pytest.fixture
def database(postgres_url):
    """A fresh database of its own on the test server."""
    name = f"delineate_{uuid.uuid4().hex[:8]}"
    with psycopg.connect(postgres_url, autocommit=True) as conn:
        conn.execute(f"CREATE DATABASE {name}")
    yield postgres_url.rsplit("/", 1)[0] + f"/{name}"
    with psycopg.connect(postgres_url, autocommit=True) as conn:
        conn.execute(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")


def test_jobs_with_the_postgres_store(make_server, database, small, large):
    from app.jobs.backends import PostgresStore

    srv = make_server(workers=2, env={"DELINEATE_DATABASE_URL": database}).start()
    with srv.client() as c:
        slow = submit(c, {"image": {"href": str(large / "image.tif")}, "resolution": 2}).json()["jobID"]
        quick = [submit(c, {"image": {"href": str(small / "image.tif")}}).json()["jobID"] for _ in range(2)]
        wait_job(c, slow, until=("running",))
        store = PostgresStore(database)
        while (pid := store.get(slow).worker_pid) is None:
            pass
        os.kill(pid, signal.SIGKILL)
        assert [wait_job(c, i, timeout=120)["status"] for i in [slow, *quick]] == ["successful"] * 3
        assert store.get(slow).attempts == 2
        more = [submit(c, {"image": {"href": str(small / "image.tif")}}).json()["jobID"] for _ in range(2)]
    srv.stop(signal.SIGKILL)
    assert not (srv.data_dir / "jobs.sqlite").exists()
    srv.start()
    with srv.client() as c:
        assert [wait_job(c, i, timeout=120)["status"] for i in more] == ["successful"] * 2
