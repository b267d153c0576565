"""Helpers of the service tests: a real ``delineate serve`` on loopback, scenes, polling."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx

from delineate.app.jobs.backends import SQLiteStore

FINISHED = ("successful", "failed", "dismissed")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Server:
    """A ``delineate serve`` process (API + workers) with its own data dir and settings."""

    def __init__(
        self,
        data_dir: Path,
        *,
        roots: list[Path],
        keys: list[str] | None = None,
        workers: int = 2,
        env: dict[str, str] | None = None,
        port: int | None = None,
        host: str = "127.0.0.1",
    ) -> None:
        self.host = host
        self.data_dir, self.roots, self.keys, self.workers = data_dir, roots, keys or [], workers
        self.port = port or free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.extra_env = env or {}
        self.proc: subprocess.Popen[bytes] | None = None
        self.log_path = data_dir.parent / f"{data_dir.name}-serve.log"

    def start(self, *, workers: int | None = None, timeout: float = 60) -> Server:
        inherited = {k: v for k, v in os.environ.items() if not k.startswith("DELINEATE_")}
        env = {
            **inherited,
            "DELINEATE_DATA_ROOTS": json.dumps([str(r) for r in self.roots]),
            "DELINEATE_API_KEYS": ",".join(self.keys),
            "DELINEATE_LEASE_S": "3",
            "DELINEATE_POLL_S": "0.05",
            "DELINEATE_CALLBACK_BACKOFF_S": "0.2",
            "DELINEATE_CANCEL_GRACE_S": "3",
            **self.extra_env,
        }
        n = self.workers if workers is None else workers
        log = open(self.log_path, "ab")  # noqa: SIM115
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "delineate.app.cli",
                "serve",
                "--host",
                self.host,
                "--port",
                str(self.port),
                "--data-dir",
                str(self.data_dir),
                "--workers",
                str(n),
            ],
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{self.base}/health", timeout=1).status_code == 200:
                    return self
            except httpx.HTTPError:
                time.sleep(0.1)
            if self.proc.poll() is not None:
                raise RuntimeError(f"delineate serve exited with {self.proc.returncode}: {self.log()}")
        self.stop(signal.SIGKILL)
        raise RuntimeError(f"delineate serve did not come up: {self.log()}")

    def log(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 30) -> None:
        if self.proc is None or self.proc.poll() is not None:
            return
        self.proc.send_signal(sig)
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()
        if sig == signal.SIGKILL:  # the children die with it (PDEATHSIG); wait until they have
            time.sleep(0.5)

    def store(self) -> SQLiteStore:
        return SQLiteStore(self.data_dir / "jobs.sqlite")

    def client(self, key: str | None = None) -> httpx.Client:
        headers = {"X-API-Key": key} if key else {}
        return httpx.Client(base_url=self.base, headers=headers, timeout=120)


def wait_job(
    client: httpx.Client,
    job_id: str,
    *,
    timeout: float = 90,
    until: tuple[str, ...] = FINISHED,
) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while True:
        status = client.get(f"/jobs/{job_id}").json()
        if status.get("status") in until:
            return status
        if time.monotonic() > deadline:
            raise AssertionError(f"job {job_id} still {status.get('status')} after {timeout} s: {status}")
        time.sleep(0.05)


def eventually(check: Any, timeout: float = 15) -> bool:
    """Whether `check()` becomes true within `timeout` seconds."""
    deadline = time.monotonic() + timeout
    while not check():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def submit(
    client: httpx.Client,
    inputs: dict[str, Any],
    *,
    process: str = "road-extraction",
    headers: dict[str, str] | None = None,
    **body: Any,
) -> httpx.Response:
    return client.post(
        f"/processes/{process}/execution",
        json={"inputs": inputs, **body},
        headers={"Prefer": "respond-async", **(headers or {})},
    )


def finished_road_job(client: httpx.Client, scene: Path) -> str:
    """The id of a successful road-extraction job on a synthetic scene's image, with its reference."""
    inputs = {"image": {"href": str(scene / "image.tif")},
              "reference": {"href": str(scene / "reference.geojson")}}
    job_id = str(submit(client, inputs).json()["jobID"])
    assert wait_job(client, job_id)["status"] == "successful"
    return job_id


def edges_layer(graph: dict[str, Any]) -> list[dict[str, Any]]:
    """The features of a road-graph GeoJSON (the CLI's) as the service's ``roads`` output has them."""
    from delineate.core.graph import flat_properties

    return [{**f, "properties": flat_properties(f["properties"])} for f in graph["features"]
            if f["properties"]["kind"] == "road"]


def files_under(folder: Path) -> set[str]:
    """Every file below `folder` except the store's own (SQLite, WAL, locks, logs). A folder removed
    while it is walked (a dismissed job's, cleaned up by its worker) is passed over."""
    skip = ("jobs.sqlite", "serve-")
    return {
        str((Path(top) / name).relative_to(folder))
        for top, _, names in os.walk(folder)  # unlike Path.rglob, os.walk ignores vanished folders
        for name in names if not name.startswith(skip)
    }


def postgres_binaries() -> Path | None:
    """The folder of initdb/pg_ctl (Debian puts them in /usr/lib/postgresql/N/bin)."""
    found = shutil.which("pg_ctl")
    if found:
        return Path(found).resolve().parent
    for candidate in sorted(Path("/usr/lib/postgresql").glob("*/bin"), reverse=True):
        if (candidate / "pg_ctl").exists():
            return candidate
    return None


class Postgres:
    """A throwaway PostgreSQL cluster in a temporary folder, on a loopback port (for the store tests)."""

    def __init__(self, bindir: Path) -> None:
        import tempfile

        self.bindir = bindir
        self.root = Path(tempfile.mkdtemp(prefix="delineate-pg-"))
        self.port = free_port()
        self.url = f"postgresql://delineate@127.0.0.1:{self.port}/delineate"
        self.prefix: list[str] = []
        if os.geteuid() == 0:  # postgres refuses to run as root: run it as the postgres user
            import pwd

            user = pwd.getpwnam("postgres")
            os.chown(self.root, user.pw_uid, user.pw_gid)
            self.prefix = ["runuser", "-u", "postgres", "--"]

    def _run(self, *args: str) -> None:
        subprocess.run([*self.prefix, *args], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)

    def start(self) -> Postgres:
        data = self.root / "data"
        self._run(
            str(self.bindir / "initdb"),
            "-D",
            str(data),
            "-A",
            "trust",
            "-U",
            "delineate",
            "--no-sync",
            "-E",
            "UTF8",
        )
        self._run(
            str(self.bindir / "pg_ctl"),
            "-D",
            str(data),
            "-l",
            str(self.root / "log"),
            "-w",
            "-o",
            f"-h 127.0.0.1 -p {self.port} -k {self.root} -F",
            "start",
        )
        self._run(
            str(self.bindir / "createdb"),
            "-h",
            "127.0.0.1",
            "-p",
            str(self.port),
            "-U",
            "delineate",
            "delineate",
        )
        return self

    def stop(self) -> None:
        subprocess.run(
            [
                *self.prefix,
                str(self.bindir / "pg_ctl"),
                "-D",
                str(self.root / "data"),
                "-m",
                "fast",
                "-w",
                "stop",
            ],
            check=False,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.STDOUT,
        )
        shutil.rmtree(self.root, ignore_errors=True)
