"""Throughput of the HTTP service and the latency of GET /jobs/{id} under that load; prints JSON.

A real ``delineate serve`` on loopback (SQLite store, local worker processes)
runs road-extraction jobs on a synthetic 2,000 × 2,000 scene at 1 m, with 1
and with 2 workers, at the default LD resolution (4 m) and at 2 m. Jobs are
submitted asynchronously all at once; throughput is jobs finished per minute
from the first submission to the last result. Meanwhile one client polls
GET /jobs/{id} back to back and records each answer's latency.

    python bench/service.py [--jobs 16] [--size 2000]
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx

from delineate.core.synth import generate_scene


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start(data_dir: Path, root: Path, workers: int) -> tuple[subprocess.Popen, str]:
    port = free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("DELINEATE_")}
    env.update(DELINEATE_DATA_ROOTS=str(root), DELINEATE_POLL_S="0.05", DELINEATE_MAX_QUEUE="1000")
    cmd = [sys.executable, "-m", "delineate.app.cli", "serve", "--port", str(port), "--data-dir",
           str(data_dir), "--workers", str(workers)]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    for _ in range(600):
        try:
            if httpx.get(f"{base}/health", timeout=1).status_code == 200:
                return proc, base
        except httpx.HTTPError:
            time.sleep(0.1)
    raise RuntimeError("the server did not start")


def run_jobs(c: httpx.Client, image: Path, n: int, resolution: float) -> list[str]:
    body = {"inputs": {"image": {"href": str(image)}, "resolution": resolution}}
    ids = [c.post("/processes/road-extraction/execution", json=body,
                  headers={"Prefer": "respond-async"}).json()["jobID"] for _ in range(n)]
    return ids


def wait_all(c: httpx.Client, ids: list[str]) -> None:
    pending = set(ids)
    while pending:
        for job_id in list(pending):
            status = c.get(f"/jobs/{job_id}").json()["status"]
            if status in ("successful", "failed", "dismissed"):
                assert status == "successful", c.get(f"/jobs/{job_id}").json()
                pending.discard(job_id)
        time.sleep(0.2)


def measure(base: str, image: Path, n: int, resolution: float) -> dict[str, float]:
    with httpx.Client(base_url=base, timeout=60) as c:
        wait_all(c, run_jobs(c, image, 2, resolution))  # warm the workers up
        latencies: list[float] = []
        stop = threading.Event()
        t0 = time.perf_counter()
        ids = run_jobs(c, image, n, resolution)

        def poll() -> None:
            with httpx.Client(base_url=base, timeout=60) as p:
                i = 0
                while not stop.is_set():
                    t = time.perf_counter()
                    assert p.get(f"/jobs/{ids[i % len(ids)]}").status_code == 200
                    latencies.append(time.perf_counter() - t)
                    i += 1

        poller = threading.Thread(target=poll)
        poller.start()
        wait_all(c, ids)
        elapsed = time.perf_counter() - t0
        stop.set()
        poller.join()
    lat = sorted(latencies)
    return {"jobs": n, "seconds": round(elapsed, 2), "jobs_per_minute": round(60 * n / elapsed, 1),
            "get_job_latency_ms": {"requests": len(lat), "p50": round(1000 * statistics.median(lat), 2),
                                   "p95": round(1000 * lat[int(0.95 * (len(lat) - 1))], 2),
                                   "p99": round(1000 * lat[int(0.99 * (len(lat) - 1))], 2),
                                   "max": round(1000 * lat[-1], 2)}}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--jobs", type=int, default=16)
    parser.add_argument("--size", type=int, default=2000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="delineate-bench-") as tmp:
        root = Path(tmp) / "data"
        scene = generate_scene(root / "scene", seed=5, kind="rural", size=args.size, resolution=1.0)
        out: dict[str, object] = {"scene": f"{args.size}² px at 1 m (synthetic rural)",
                                  "cpus": os.cpu_count(), "load_average": os.getloadavg(), "store": "SQLite",
                                  "runs": []}
        for workers in (1, 2):
            proc, base = start(Path(tmp) / f"served-{workers}", root, workers)
            try:
                for resolution in (4.0, 2.0):
                    result = measure(base, scene.image, args.jobs, resolution)
                    out["runs"].append({"workers": workers, "ld_resolution_m": resolution, **result})  # type: ignore[attr-defined]
            finally:
                proc.terminate()
                proc.wait(timeout=30)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
