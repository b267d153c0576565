"""docker/: the image is slim and non-root, the compose file parses and wires the four services.

(No Docker engine on the test machines: the files are checked as YAML and text, not built.)
"""

from __future__ import annotations

from pathlib import Path

import yaml

DOCKER = Path(__file__).resolve().parents[3] / "docker"


def test_compose_file_wires_api_workers_scheduler_and_postgres():
    doc = yaml.safe_load((DOCKER / "compose.yaml").read_text())
    services = doc["services"]
    assert set(services) == {"api", "workers", "scheduler", "postgres"}
    for name in ("api", "workers", "scheduler"):
        env = services[name]["environment"]
        assert env["DELINEATE_EXECUTOR"] == "tcp://scheduler:8786"
        assert env["DELINEATE_DATABASE_URL"].startswith("postgresql://")
        assert "jobs:/srv/delineate" in services[name]["volumes"]
    assert services["api"]["command"][:2] == ["delineate", "serve"]
    assert services["workers"]["command"][:3] == ["dask", "worker", "tcp://scheduler:8786"]
    assert services["api"]["depends_on"]["postgres"]["condition"] == "service_healthy"
    assert set(doc["volumes"]) == {"jobs", "pgdata"}


def test_dockerfile_is_slim_and_non_root():
    text = (DOCKER / "Dockerfile").read_text()
    assert "FROM python:3.11-slim" in text
    users = [line.split()[1] for line in text.splitlines() if line.startswith("USER ")]
    assert users and users[-1] != "root"
    assert '"delineate", "serve"' in text
