"""Jobs through a real ``delineate serve`` (uvicorn on loopback, worker processes, SQLite)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from http.server import BaseHTTPRequestHandler, HTTPServer
from typing import ClassVar

import httpx
import pytest
from conftest import KEYS
from servicekit import edges_layer, eventually, files_under, submit, wait_job

ALPHA, BETA = KEYS


def cli_roads(image, out, *extra):
    subprocess.run(
        [
            sys.executable,
            "-m",
            "delineate.app.cli",
            "roads",
            str(image),
            "-o",
            str(out),
            "-q",
            "--workers",
            "1",
            *extra,
        ],
        check=True,
    )
    return json.loads(out.read_text())


def test_road_job_async_matches_the_cli(server, small, tmp_path):
    with server.client(ALPHA) as c:
        r = submit(
            c,
            {
                "image": {"href": str(small / "image.tif")},
                "resolution": 4,
                "reference": {"href": str(small / "reference.geojson")},
            },
        )
        assert r.status_code == 201, r.text
        assert r.headers["Preference-Applied"] == "respond-async"
        job_id = r.json()["jobID"]
        assert r.headers["Location"] == f"{server.base}/jobs/{job_id}"
        status = wait_job(c, job_id)
        assert status["status"] == "successful", status
        assert status["progress"] == 100 and status["attempts"] == 1
        assert [s["stage"] for s in status["stages"]][:2] == ["LD tiles", "linking"]
        assert all(s["progress"] == 100 for s in status["stages"])
        results = c.get(f"/jobs/{job_id}/results").json()
        assert set(results) == {"roads", "vertices", "report", "overlay"}
        png = c.get(results["overlay"]["href"])
        assert png.headers["content-type"] == "image/png" and png.content[:4] == b"\x89PNG"
        report = results["report"]
        assert report["evaluation"]["completeness"] is not None
    expected = cli_roads(
        small / "image.tif", tmp_path / "cli.geojson", "--resolution", "4", "--tile-px", "256"
    )
    # the edges as a layer of their own (the vertices are another output)
    assert results["roads"]["features"] == edges_layer(expected)
    assert results["roads"]["features"], "the scene has roads"
    assert {f["geometry"]["type"] for f in results["vertices"]["features"]} == {"Point"}
    assert len(results["vertices"]["features"]) == sum(
        f["properties"]["kind"] == "vertex" for f in expected["features"])


def test_road_job_at_complete_reports_its_unbounded_parameters_as_null(server, small):
    """`complete` leaves bounds off (infinite); the job succeeds and its report says null for them."""
    with server.client(ALPHA) as c:
        r = submit(c, {"image": {"href": str(small / "image.tif")}, "resolution": 4,
                       "operating_point": "complete"})
        assert r.status_code == 201, r.text
        status = wait_job(c, r.json()["jobID"])
        assert status["status"] == "successful", status
        results = c.get(f"/jobs/{status['jobID']}/results").json()
    report, member = results["report"], results["roads"]["delineate"]
    assert report["operating_point"] == "complete"
    assert report["parameters"]["ld"]["sf"]["track"]["min_snr"] is None
    assert report["parameters"] == member["parameters"]


def test_sync_execution_answers_with_the_results(server, small):
    with server.client(ALPHA) as c:
        r = c.post(
            "/processes/road-extraction/execution",
            json={
                "inputs": {"image": {"href": str(small / "image.tif")}},
                "outputs": {"roads": {}, "overlay": {"transmissionMode": "reference"}},
            },
        )
        assert r.status_code == 200, r.text
        doc = r.json()
        assert set(doc) == {"roads", "overlay"}
        assert doc["roads"]["type"] == "FeatureCollection"
        assert doc["overlay"]["href"].endswith("/results/overlay")


def test_raw_response_and_v1_shortcut(server, small):
    with server.client(ALPHA) as c:
        raw = c.post(
            "/processes/road-extraction/execution",
            json={
                "inputs": {"image": {"href": str(small / "image.tif")}},
                "outputs": {"overlay": {}},
                "response": "raw",
            },
        )
        assert raw.status_code == 200 and raw.headers["content-type"] == "image/png"
        v1 = c.post("/v1/roads", json={"image": str(small / "image.tif")})
        assert v1.status_code == 200, v1.text
        assert v1.headers["content-type"].startswith("application/geo+json")
        assert v1.json()["type"] == "FeatureCollection"
        later = c.post(
            "/v1/roads", json={"image": str(small / "image.tif")}, headers={"Prefer": "respond-async"}
        )
        assert later.status_code == 201 and wait_job(c, later.json()["jobID"])["status"] == "successful"


def test_twenty_concurrent_submissions_all_complete(server, small):
    def one(i: int) -> str:
        with server.client(ALPHA if i % 2 else BETA) as c:
            r = submit(c, {"image": {"href": str(small / "image.tif")}, "resolution": 4 + (i % 3)})
            assert r.status_code == 201, r.text
            return str(r.json()["jobID"])

    with ThreadPoolExecutor(20) as pool:
        ids = list(pool.map(one, range(20)))
    assert len(set(ids)) == 20
    with server.client(ALPHA) as a, server.client(BETA) as b:
        statuses = [
            wait_job(a if i % 2 else b, job_id, timeout=180)["status"] for i, job_id in enumerate(ids)
        ]
    assert statuses == ["successful"] * 20


def test_keys_are_needed_and_see_only_their_own_jobs(server, small):
    with (
        server.client(ALPHA) as a,
        server.client(BETA) as b,
        server.client() as anon,
        server.client("wrong-key") as wrong,
    ):
        job_id = submit(a, {"image": {"href": str(small / "image.tif")}}).json()["jobID"]
        for c in (anon, wrong):
            r = c.get(f"/jobs/{job_id}")
            assert r.status_code == 401 and r.headers["content-type"] == "application/problem+json"
            assert submit(c, {"image": {"href": str(small / "image.tif")}}).status_code == 401
        r = b.get(f"/jobs/{job_id}")
        assert r.status_code == 404 and r.json()["type"].endswith("no-such-job")
        assert b.delete(f"/jobs/{job_id}").status_code == 404
        assert b.get(f"/jobs/{job_id}/results").status_code == 404
        assert job_id not in {j["jobID"] for j in b.get("/jobs", params={"limit": 1000}).json()["jobs"]}
        assert job_id in {j["jobID"] for j in a.get("/jobs", params={"limit": 1000}).json()["jobs"]}
        assert anon.get("/processes").status_code == 200  # capabilities are public
        assert wait_job(a, job_id)["status"] == "successful"


def test_job_list_filters_and_pages(server, small):
    with server.client(BETA) as c:
        ids = [submit(c, {"image": {"href": str(small / "image.tif")}}).json()["jobID"] for _ in range(3)]
        for job_id in ids:
            wait_job(c, job_id)
        page = c.get(
            "/jobs", params={"status": "successful", "processID": "road-extraction", "limit": 2}
        ).json()
        assert len(page["jobs"]) == 2 and page["numberMatched"] >= 3
        assert {link["rel"] for link in page["links"]} >= {"self", "next"}
        nxt = c.get(next(link["href"] for link in page["links"] if link["rel"] == "next")).json()
        assert not {j["jobID"] for j in nxt["jobs"]} & {j["jobID"] for j in page["jobs"]}
        assert c.get("/jobs", params={"processID": "evaluation", "status": "running"}).json()["jobs"] == []
        assert c.get("/jobs", params={"status": "nonsense"}).status_code == 422


def test_idempotency_key_returns_the_same_job(server, small):
    body = {"image": {"href": str(small / "image.tif")}, "resolution": 6}
    with server.client(ALPHA) as a, server.client(BETA) as b:
        first = submit(a, body, headers={"Idempotency-Key": "nightly-2026-12-13"})
        again = submit(a, body, headers={"Idempotency-Key": "nightly-2026-12-13"})
        assert first.status_code == again.status_code == 201
        assert first.json()["jobID"] == again.json()["jobID"]
        other = submit(a, {**body, "resolution": 5}, headers={"Idempotency-Key": "nightly-2026-12-13"})
        assert other.status_code == 409
        theirs = submit(b, body, headers={"Idempotency-Key": "nightly-2026-12-13"})
        assert theirs.json()["jobID"] != first.json()["jobID"]  # keys are per API key


def test_upload_then_use_it_as_input(server, small):
    with server.client(ALPHA) as a, server.client(BETA) as b:
        with open(small / "image.tif", "rb") as fh:
            up = a.post("/uploads", files={"file": ("my scene.tif", fh, "image/tiff")})
        assert up.status_code == 201, up.text
        info = up.json()
        assert info["filename"] == "my scene.tif" and info["size"] == (small / "image.tif").stat().st_size
        assert up.headers["Location"] == info["href"]
        r = submit(a, {"image": {"href": info["href"]}})
        assert r.status_code == 201, r.text
        assert wait_job(a, r.json()["jobID"])["status"] == "successful"
        assert submit(b, {"image": {"href": info["href"]}}).status_code == 422  # not theirs
        assert b.get(f"/uploads/{info['id']}").status_code == 404
        assert a.delete(f"/uploads/{info['id']}").status_code == 204
        assert a.get(f"/uploads/{info['id']}").status_code == 404


def test_too_large_upload_is_refused_and_leaves_nothing(server):
    before = files_under(server.data_dir)
    with server.client(ALPHA) as a:
        big = os.urandom(5 * 1024**2)
        r = a.post("/uploads", files={"file": ("big.tif", big)})
        assert r.status_code == 413 and r.headers["content-type"] == "application/problem+json"
        # without a Content-Length the limit is enforced while streaming
        chunks = (big[i : i + 65536] for i in range(0, len(big), 65536))
        boundary = "xyzzy"
        body = (
            b'--xyzzy\r\nContent-Disposition: form-data; name="file"; filename="big.tif"\r\n\r\n',
            *chunks,
            b"\r\n--xyzzy--\r\n",
        )
        r = a.post(
            "/uploads",
            content=iter(body),
            headers={"Content-Type": f"multipart/form-data; boundary={boundary}"},
        )
        assert r.status_code == 413
        assert a.post("/uploads", content=b"plain", headers={"Content-Type": "text/plain"}).status_code == 400
    assert files_under(server.data_dir) == before


def test_dismiss_stops_a_running_job_and_frees_its_files(server, large):
    with server.client(ALPHA) as c:
        job_id = submit(c, {"image": {"href": str(large / "image.tif")}, "resolution": 2}).json()["jobID"]
        wait_job(c, job_id, until=("running",))
        while not (server.data_dir / "jobs" / job_id).exists():
            time.sleep(0.02)
        r = c.delete(f"/jobs/{job_id}")
        assert r.status_code == 200 and r.json()["status"] == "dismissed"
        assert c.get(f"/jobs/{job_id}").status_code == 404
        assert c.delete(f"/jobs/{job_id}").status_code == 404
    assert eventually(lambda: not (server.data_dir / "jobs" / job_id).exists())
    job = server.store().get(job_id)
    assert job is not None and job.status == "dismissed" and job.results is None


class _Hook(BaseHTTPRequestHandler):
    calls: ClassVar[list[tuple[str, dict]]] = []
    fail_first = True

    def do_POST(self):
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        type(self).calls.append((self.path, body))
        first = type(self).fail_first and len(type(self).calls) == 1
        self.send_response(503 if first else 204)
        self.end_headers()

    def log_message(self, *args):
        pass


def test_callbacks_are_posted_and_retried(make_server, small):
    # a loopback hook is an internal target, refused unless the operator allows it
    server = make_server(keys=KEYS, workers=1, env={"DELINEATE_CALLBACK_ALLOW_HOSTS": "127.0.0.1"}).start()
    hook = HTTPServer(("127.0.0.1", 0), _Hook)
    threading.Thread(target=hook.serve_forever, daemon=True).start()
    url = f"http://127.0.0.1:{hook.server_port}"
    try:
        with server.client(ALPHA) as c:
            r = submit(
                c,
                {"image": {"href": str(small / "image.tif")}},
                subscriber={"successUri": f"{url}/done", "inProgressUri": f"{url}/started"},
            )
            job_id = r.json()["jobID"]
            wait_job(c, job_id)
        # two callbacks and the retry of the first (answered 503): the hook must stay up until the
        # retry has come, which can be after the job's last callback when the job is quick
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (
                len(_Hook.calls) >= 3 and "/done" in [p for p, _ in _Hook.calls]):
            time.sleep(0.1)
    finally:
        hook.shutdown()
    paths = [p for p, _ in _Hook.calls]
    assert "/done" in paths and "/started" in paths
    done = next(b for p, b in _Hook.calls if p == "/done")
    assert done["jobID"] == job_id and set(done["results"]) == {"roads", "vertices", "report", "overlay"}
    # the sender records a delivery after the hook has answered: wait for the store to say so
    def states():
        return {r["state"] for r in server.store().callbacks_of(job_id)}

    assert eventually(lambda: states() == {"delivered"}, 15), server.store().callbacks_of(job_id)
    rows = server.store().callbacks_of(job_id)
    assert max(r["attempts"] for r in rows) == 2  # the first delivery got 503 and was retried


def test_queue_limit_and_restart_mid_queue(make_server, small):
    """Jobs queued while no worker runs are all done after a restart; the queue's limit answers 429."""
    srv = make_server(workers=0, env={"DELINEATE_MAX_QUEUE": "6"}).start()
    with srv.client() as c:
        ids = [submit(c, {"image": {"href": str(small / "image.tif")}}).json()["jobID"] for _ in range(6)]
        r = submit(c, {"image": {"href": str(small / "image.tif")}})
        assert r.status_code == 429 and "Retry-After" in r.headers
    srv.stop()
    srv.start(workers=2)
    with srv.client() as c:
        assert [wait_job(c, i)["status"] for i in ids] == ["successful"] * 6


def test_server_killed_mid_job_recovers_every_job(make_server, small, large):
    """SIGKILL the whole server while jobs run: at the next start every job still finishes."""
    srv = make_server(workers=1).start()
    with srv.client() as c:
        slow = submit(c, {"image": {"href": str(large / "image.tif")}, "resolution": 2}).json()["jobID"]
        rest = [submit(c, {"image": {"href": str(small / "image.tif")}}).json()["jobID"] for _ in range(3)]
        wait_job(c, slow, until=("running",))
    srv.stop(signal.SIGKILL)
    assert srv.store().get(slow).status == "running"  # left behind by the dead worker
    srv.start(workers=2)
    with srv.client() as c:
        final = [wait_job(c, i, timeout=120) for i in [slow, *rest]]
    assert [s["status"] for s in final] == ["successful"] * 4
    assert final[0]["attempts"] == 2
    assert "recovered 1 re-queued" in srv.log()


@pytest.mark.parametrize("attempts", [1, 2])
def test_killed_worker_fails_or_retries_the_job(make_server, large, attempts):
    srv = make_server(workers=1, env={"DELINEATE_MAX_ATTEMPTS": str(attempts)}).start()
    with srv.client() as c:
        job_id = submit(c, {"image": {"href": str(large / "image.tif")}, "resolution": 2}).json()["jobID"]
        wait_job(c, job_id, until=("running",))
        store = srv.store()
        deadline = time.monotonic() + 10
        while (pid := store.get(job_id).worker_pid) is None and time.monotonic() < deadline:
            time.sleep(0.02)
        os.kill(pid, signal.SIGKILL)
        status = wait_job(c, job_id, timeout=60)
    if attempts == 1:
        assert status["status"] == "failed"
        assert f"worker process (pid {pid}) died" in status["message"]
        r = httpx.get(f"{srv.base}/jobs/{job_id}/results")
        assert r.status_code == 500 and "died" in r.json()["detail"]
    else:
        assert status["status"] == "successful" and status["attempts"] == 2
    assert not (attempts == 1 and (srv.data_dir / "jobs" / job_id).exists())


def test_run_time_limit_fails_the_job(make_server, large):
    srv = make_server(workers=1, env={"DELINEATE_JOB_TIMEOUT_S": "1", "DELINEATE_TILE_PX": "256"}).start()
    with srv.client() as c:
        job_id = submit(c, {"image": {"href": str(large / "image.tif")}, "resolution": 2}).json()["jobID"]
        status = wait_job(c, job_id, timeout=30)
    assert status["status"] == "failed" and "run-time limit" in status["message"], status
    with srv.client() as c:
        failed = c.get(f"/jobs/{job_id}/results").json()
    assert failed["type"] == f"{srv.base}/problems/job-failed" and failed["jobID"] == job_id
    assert "run-time limit" in failed["detail"]
    assert eventually(lambda: not (srv.data_dir / "jobs" / job_id).exists(), 30)  # the worker stopped it


def test_finished_jobs_are_removed_after_the_retention(make_server, small):
    """DELINEATE_JOB_TTL_S: the supervisor forgets a finished job, its files and edits."""
    srv = make_server(workers=1, env={"DELINEATE_JOB_TTL_S": "2"}).start()
    with srv.client() as c:
        job_id = submit(c, {"image": {"href": str(small / "image.tif")}}).json()["jobID"]
        assert wait_job(c, job_id, timeout=60)["status"] == "successful"
        assert (srv.data_dir / "jobs" / job_id).is_dir()
        assert eventually(lambda: c.get(f"/jobs/{job_id}").status_code == 404, 20)
        assert c.get(f"/jobs/{job_id}/results").status_code == 404
    # the supervisor forgets the job in the store first and then deletes its folder, so the 404 can
    # come a moment before the folder is gone (the test once looked in between)
    assert eventually(lambda: not (srv.data_dir / "jobs" / job_id).exists(), 10)
    assert eventually(lambda: "older than the retention removed" in srv.log(), 10)


def test_without_keys_the_server_listens_on_loopback_only(make_server):
    srv = make_server(workers=0, host="0.0.0.0").start()
    assert "(DELINEATE_API_KEYS): not listening on 0.0.0.0; binding 127.0.0.1 only" in srv.log()
    assert httpx.get(f"{srv.base}/health").status_code == 200
    assert httpx.get(f"{srv.base}/jobs").status_code == 200  # no keys: no authentication, loopback only
