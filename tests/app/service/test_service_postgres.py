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
    from delineate.app.jobs.backends import PostgresStore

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


def test_graph_edits_with_the_postgres_store(make_server, database, small):
    from delineate.app.jobs.backends import PostgresStore

    srv = make_server(workers=1, env={"DELINEATE_DATABASE_URL": database}).start()
    with srv.client() as c:
        job = wait_job(c, submit(c, {"image": {"href": str(small / "image.tif")}}).json()["jobID"])["jobID"]
        graph = c.get(f"/jobs/{job}/graph").json()
        first = min(f["properties"].get("edge_id", 1e9) for f in graph["features"])
        r = c.post(f"/jobs/{job}/graph/edits", json={"action": "delete_edge", "edge_id": first})
        assert r.status_code == 201, r.text
        assert c.post(f"/jobs/{job}/graph/undo").json()["version"] == 2
        rows = PostgresStore(database).graph_versions(job, "anonymous")
        assert [(r.version, r.action, r.previous) for r in rows] == [(1, "delete_edge", 0), (2, "undo", None)]
        assert c.get(f"/jobs/{job}/graph").json()["features"] == graph["features"]
    srv.stop()
    srv.start()  # the edits outlive the server
    with srv.client() as c:
        assert c.get(f"/jobs/{job}/graph/versions").json()["current"] == 2
