"""``delineate serve``: the HTTP API and its job workers, with one command."""

from __future__ import annotations

import ipaddress
from pathlib import Path

import click

from delineate.app.settings import Settings
from delineate.core.fileio import check_folder


def is_loopback(host: str) -> bool:
    """Whether `host` names this machine only."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@click.command(short_help="Run the HTTP service (OGC API – Processes) and its workers.")
@click.option("--host", default="127.0.0.1", show_default=True, help="Address the API listens on.")
@click.option("--port", type=click.IntRange(0, 65535), default=8000, show_default=True)
@click.option(
    "--data-dir",
    type=click.Path(file_okay=False),
    default=None,
    help="Job store (SQLite) and job files [default: DELINEATE_DATA_DIR or ./delineate-data].",
)
@click.option(
    "--workers",
    type=click.IntRange(0, 256),
    default=None,
    help="Worker processes [default: DELINEATE_WORKERS, 2]; with Dask, jobs at a time "
    "[default: the cluster's threads].",
)
@click.option(
    "--executor",
    default=None,
    metavar="local|tcp://HOST:PORT",
    help="Where jobs run [default: DELINEATE_EXECUTOR, local].",
)
@click.option(
    "--no-api", is_flag=True, default=False, help="Run only the workers (another host serves the API)."
)
def serve(
    host: str, port: int, data_dir: str | None, workers: int | None, executor: str | None, no_api: bool
) -> None:
    """Serve the processes over HTTP; jobs run in worker processes, never in the API's.

    Settings come from DELINEATE_* variables (see app/settings.py): DATA_ROOTS
    (folders inputs may be read from), API_KEYS, DATABASE_URL (postgresql://
    for a shared store), MAX_QUEUE, JOB_TIMEOUT_S, MAX_ATTEMPTS and more. With
    no API keys configured, the server listens on loopback only.
    """
    from delineate.app.jobs.supervisor import Supervisor

    updates: dict[str, object] = {}
    if data_dir is not None:
        updates["data_dir"] = Path(data_dir)
    if executor is not None:
        updates["executor"] = executor
    settings = _settings(updates)
    check_folder(settings.data_dir)  # the job store and job files: refused now, not on the first job
    _check_store(settings)
    if not settings.api_keys:
        if not is_loopback(host):
            click.echo(
                f"delineate serve: no API keys configured (DELINEATE_API_KEYS): not listening on "
                f"{host}; binding 127.0.0.1 only",
                err=True,
            )
            host = "127.0.0.1"
        else:
            click.echo(
                "delineate serve: no API keys configured (DELINEATE_API_KEYS): loopback only, "
                "no authentication",
                err=True,
            )
    n = workers if workers is not None else (0 if settings.dask else settings.workers)
    Supervisor(settings, host=host, port=port, api=not no_api).run(workers=n)


def _settings(updates: dict[str, object]) -> Settings:
    """The settings from the environment, a bad variable as one line (exit 2)."""
    from pydantic import ValidationError

    try:
        return Settings().model_copy(update=updates)
    except ValidationError as exc:
        err = exc.errors()[0]
        name = "DELINEATE_" + (str(err["loc"][0]).upper() if err["loc"] else "*")
        raise click.ClickException(f"{name}: {err['msg']} (got {err.get('input')!r})") from None


def _check_store(settings: Settings) -> None:
    """Open the job store once before starting, so that a bad or unreachable one is one line (exit 2)."""
    from delineate.app.jobs.backends import open_store

    where = (settings.database_url or str(settings.data_dir)).split("@")[-1]  # no password
    try:
        store = open_store(settings)
    except Exception as exc:  # any failure to open it here is the configuration's or the database's
        reason = " ".join(str(exc).split())
        raise click.ClickException(f"the job store ({where}) cannot be opened: {reason}") from None
    store.close()

