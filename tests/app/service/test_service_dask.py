"""The same jobs on a Dask LocalCluster: one Dask task per job, the LD tiles as Dask tasks of their own."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import pytest
from servicekit import edges_layer, submit, wait_job

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    from distributed import Client, LocalCluster

    with (
        LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc,
        Client(lc) as client,
    ):
        yield lc, client


def _tile_tasks(client) -> int:
    def count(dask_scheduler):
        prefix = dask_scheduler.task_prefixes.get("process_tile")
        return (
            0
            if prefix is None
            else int(prefix.state_counts.get("forgotten", 0) + prefix.state_counts.get("memory", 0))
        )

    return int(client.run_on_scheduler(count))


def test_jobs_run_on_the_cluster_and_fan_out_their_tiles(make_server, cluster, small, tmp_path):
    lc, client = cluster
    srv = make_server(workers=0, env={"DELINEATE_EXECUTOR": lc.scheduler_address, "DELINEATE_TILE_PX": "256"})
    srv.start(workers=0)
    with srv.client() as c:
        ids = [
            submit(c, {"image": {"href": str(small / "image.tif")}, "resolution": 2}).json()["jobID"]
            for _ in range(2)
        ]
        final = [wait_job(c, i, timeout=120) for i in ids]
        assert [s["status"] for s in final] == ["successful"] * 2, final
        roads = c.get(f"/jobs/{ids[0]}/results").json()["roads"]
    assert "Dask cluster" in srv.log()
    assert _tile_tasks(client) >= 2 * 4  # 512 LD px in 256-px tiles: 4 tiles a job
    store = srv.store()
    assert all(store.get(i).worker_pid not in (None, os.getpid(), srv.proc.pid) for i in ids)
    cli = tmp_path / "cli.geojson"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "delineate.app.cli",
            "roads",
            str(small / "image.tif"),
            "-o",
            str(cli),
            "-q",
            "--resolution",
            "2",
            "--tile-px",
            "256",
            "--workers",
            "1",
        ],
        check=True,
    )
    assert roads["features"] == edges_layer(json.loads(cli.read_text()))


def test_a_dead_dask_worker_fails_or_retries_its_job(make_server, cluster, large):
    lc, _ = cluster
    srv = make_server(workers=0, env={"DELINEATE_EXECUTOR": lc.scheduler_address})
    srv.start(workers=1)
    with srv.client() as c:
        job_id = submit(c, {"image": {"href": str(large / "image.tif")}, "resolution": 2}).json()["jobID"]
        wait_job(c, job_id, until=("running",))
        store = srv.store()
        while (pid := store.get(job_id).worker_pid) is None:
            pass
        os.kill(pid, signal.SIGKILL)
        status = wait_job(c, job_id, timeout=90)
    assert status["status"] in ("successful", "failed")
    assert status["status"] == "failed" or status["attempts"] == 2, status
