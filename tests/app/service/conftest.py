"""Fixtures of the service tests: synthetic scenes under a data root, live servers."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from servicekit import Server

from delineate.core.synth import generate_scene

KEYS = ["alpha-key-0001", "beta-key-0002"]


@pytest.fixture(scope="session")
def data_root(tmp_path_factory) -> Path:
    """A data root with a small scene (512² at 2 m) and a slower one (2,000² at 1 m)."""
    root = tmp_path_factory.mktemp("data-root")
    generate_scene(root / "small", seed=3, kind="rural", size=512, resolution=2.0)
    generate_scene(root / "large", seed=5, kind="rural", size=2000, resolution=1.0)
    return root


@pytest.fixture(scope="session")
def small(data_root) -> Path:
    return data_root / "small"


@pytest.fixture(scope="session")
def large(data_root) -> Path:
    return data_root / "large"


@pytest.fixture(scope="session")
def server(tmp_path_factory, data_root) -> Iterator[Server]:
    """One server for most tests: two API keys, two workers, small upload limit, 256-px tiles."""
    srv = Server(
        tmp_path_factory.mktemp("served") / "data",
        roots=[data_root],
        keys=KEYS,
        env={"DELINEATE_MAX_UPLOAD_BYTES": str(4 * 1024**2), "DELINEATE_TILE_PX": "256"},
    )
    srv.start()
    yield srv
    srv.stop()


@pytest.fixture
def make_server(tmp_path, data_root) -> Iterator[Callable[..., Server]]:
    """A factory of servers of the test's own, all stopped at its end."""
    made: list[Server] = []

    def make(**kw) -> Server:
        srv = Server(tmp_path / f"data{len(made)}", roots=kw.pop("roots", [data_root]), **kw)
        made.append(srv)
        return srv

    yield make
    for srv in made:
        srv.stop()


@pytest.fixture(scope="session")
def postgres_url() -> Iterator[str]:
    """A PostgreSQL server: DELINEATE_TEST_POSTGRES_DSN if set, else a throwaway one of our own."""
    import os

    from servicekit import Postgres, postgres_binaries

    if os.environ.get("DELINEATE_TEST_POSTGRES_DSN"):
        yield os.environ["DELINEATE_TEST_POSTGRES_DSN"]
        return
    bindir = postgres_binaries()
    if bindir is None:
        pytest.fail("the store tests need PostgreSQL's server binaries: scripts/system-packages.sh "
                    "installs them (make test runs it)")
    pg = Postgres(bindir).start()
    yield pg.url
    pg.stop()


@pytest.fixture(params=["sqlite", "postgresql"])
def store(request, tmp_path):
    """An empty job store of each kind."""
    from delineate.app.jobs.backends import PostgresStore, SQLiteStore

    if request.param == "sqlite":
        s = SQLiteStore(tmp_path / "jobs.sqlite")
    else:
        s = PostgresStore(request.getfixturevalue("postgres_url"))
        s.create_schema()
        with s._tx() as run:
            for table in ("jobs", "callbacks", "uploads", "graph_versions"):
                run(f"DELETE FROM {table}", ())
    s.create_schema()
    yield s
    s.close()


@pytest.fixture(scope="module")
def viewer_scene(tmp_path_factory) -> Path:
    """A 512² scene at 2 m in a data root of its own, for each viewer test module."""
    return generate_scene(tmp_path_factory.mktemp("viewer-root") / "scene", seed=3, size=512,
                          resolution=2.0).outdir


@pytest.fixture(scope="module")
def viewer_server(tmp_path_factory, viewer_scene) -> Iterator[Server]:
    """A server of the module's own (both API keys, one worker) over `viewer_scene`."""
    srv = Server(tmp_path_factory.mktemp("viewer-served") / "data", roots=[viewer_scene.parent], keys=KEYS,
                 workers=1)
    srv.start()
    yield srv
    srv.stop()
