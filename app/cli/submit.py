"""``delineate submit``: post a job to a Delineate server, wait with a progress bar, fetch its files."""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import click

from delineate.app.cli.options import PlainProgress, echo_json, overwrite_opt, plain_interval_s, quiet_opt
from delineate.core.fileio import atomic_write_bytes, check_folder, check_output

EXTENSIONS = {
    "application/geo+json": ".geojson",
    "application/json": ".json",
    "image/png": ".png",
    "image/tiff; application=geotiff": ".tif",
}
FINISHED = ("successful", "failed", "dismissed")


def _check(response: Any) -> Any:
    """The response, or a one-line error with the server's problem detail."""
    if response.status_code >= 400:
        try:
            detail = response.json().get("detail") or response.text
        except ValueError:
            detail = response.text
        raise click.ClickException(f"{response.request.url}: {response.status_code}: {detail}")
    return response


def _file_inputs(description: dict[str, Any]) -> dict[str, bool]:
    """File inputs of a process description → whether each takes several values."""
    return {
        name: d.get("maxOccurs", 1) != 1
        for name, d in description["inputs"].items()
        if "contentMediaType" in d.get("schema", {})
    }


def build_inputs(pairs: tuple[str, ...], description: dict[str, Any], *, upload: Any) -> dict[str, Any]:
    """NAME=VALUE pairs → the execute request's inputs (files by href, other values as JSON)."""
    files = _file_inputs(description)
    inputs: dict[str, Any] = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep or not name:
            raise click.BadParameter(f"{pair!r} is not NAME=VALUE", param_hint="--input")
        if name not in description["inputs"]:
            raise click.BadParameter(
                f"{description['id']} has no input {name!r}; it has {', '.join(description['inputs'])}",
                param_hint="--input",
            )
        if name in files:
            href = (
                upload(value)
                if upload is not None and os.path.isfile(value)
                else (os.path.abspath(value) if os.path.exists(value) else value)
            )
            item: Any = {"href": href}
            if files[name]:
                inputs.setdefault(name, []).append(item)
            else:
                inputs[name] = item
        else:
            try:
                inputs[name] = json.loads(value)
            except ValueError:
                inputs[name] = value
    return inputs


def derived_key(process: str, pairs: tuple[str, ...], description: dict[str, Any]) -> str:
    """An Idempotency-Key from the request itself: the process, the values and each file's content.

    Local files count by their SHA-256 (not their name or time), other values as given, so the
    same files with the same inputs always give the same key, and a new or changed file a new one.
    """
    files = _file_inputs(description)
    parts: list[list[str]] = []
    for pair in pairs:
        name, _, value = pair.partition("=")
        if name in files and os.path.isfile(value):
            digest = hashlib.sha256()
            with open(value, "rb") as fh:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    digest.update(block)
            parts.append([name, "sha256:" + digest.hexdigest()])
        else:
            parts.append([name, value])
    parts.sort(key=lambda p: p[0])  # stable: list inputs keep their order
    text = json.dumps([process, parts], separators=(",", ":"))
    return "delineate-" + hashlib.sha256(text.encode()).hexdigest()


def _wait(http: Any, url: str, *, timeout: float, quiet: bool) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    show = not quiet and sys.stderr.isatty()
    bar = click.progressbar(length=100, label="job", file=sys.stderr) if show else None
    # off a terminal (a scheduler's log): a plain line at least every 30 s, and one when it is done
    plain = PlainProgress(plain_interval_s()) if not quiet and not show else None
    done = 0
    try:
        if bar is not None:
            bar.__enter__()
        while True:
            status = _check(http.get(url)).json()
            pct = int(status.get("progress") or 0)
            if plain is not None:
                plain("job", 100 if status["status"] == "successful" else min(pct, 99), 100)
            if bar is not None and pct > done:
                bar.label = (status.get("message") or "job")[:40]
                bar.update(pct - done)
                done = pct
            if status["status"] in FINISHED:
                return status
            if time.monotonic() > deadline:
                raise click.ClickException(f"the job did not finish within {timeout:g} s: {url}")
            time.sleep(0.5)
    finally:
        if bar is not None:
            bar.__exit__(None, None, None)
        if plain is not None:
            plain.close()


@click.command(short_help="Submit a job to a Delineate server and wait for it.")
@click.argument("process")
@click.option(
    "-i",
    "--input",
    "pairs",
    multiple=True,
    metavar="NAME=VALUE",
    help="An input; files as paths (under the server's data roots) or hrefs, other values as JSON. "
    "Repeat for lists (-i images=a.tif -i images=b.tif).",
)
@click.option(
    "--server",
    envvar="DELINEATE_SERVER",
    default="http://127.0.0.1:8000",
    show_default=True,
    help="The server's base URL [env DELINEATE_SERVER].",
)
@click.option("--api-key", envvar="DELINEATE_API_KEY", default=None, help="API key [env DELINEATE_API_KEY].")
@click.option("--upload", is_flag=True, default=False, help="Upload local files given as file inputs first.")
@click.option(
    "-o",
    "--output-dir",
    type=click.Path(file_okay=False),
    default=None,
    help="Download the results here (roads.geojson, report.json, overlay.png, ...).",
)
@click.option("--idempotency-key", default=None, help="Resubmitting with the same key returns the same job.")
@click.option(
    "--idempotent",
    is_flag=True,
    default=False,
    help="Derive the Idempotency-Key from the process, the inputs and the SHA-256 of each input file, "
    "so that a rerun over the same files returns the job already made instead of submitting again.",
)
@click.option("--no-wait", is_flag=True, default=False, help="Print the job's status and return at once.")
@click.option(
    "--timeout",
    type=click.FloatRange(min=1),
    default=3600.0,
    show_default=True,
    help="Seconds to wait for the job.",
)
@overwrite_opt
@quiet_opt
def submit(
    process: str,
    pairs: tuple[str, ...],
    server: str,
    api_key: str | None,
    upload: bool,
    output_dir: str | None,
    idempotency_key: str | None,
    idempotent: bool,
    no_wait: bool,
    timeout: float,
    overwrite: bool,
    quiet: bool,
) -> None:
    """Run PROCESS (road-extraction, stereo-matching, evaluation) on a server.

    Prints the job's final status as JSON; exits 1 when the job failed.
    """
    import httpx

    if idempotent and idempotency_key:
        raise click.UsageError("give --idempotency-key or --idempotent, not both")
    if output_dir:
        check_folder(output_dir)  # before the job is made, not after it ran
    headers = {"X-API-Key": api_key} if api_key else {}
    with httpx.Client(base_url=server.rstrip("/"), headers=headers, timeout=60.0) as http:
        try:
            description = _check(http.get(f"/processes/{process}")).json()

            def send(path: str) -> str:
                with open(path, "rb") as fh:
                    return str(
                        _check(http.post("/uploads", files={"file": (Path(path).name, fh)})).json()["href"]
                    )

            if idempotent:
                idempotency_key = derived_key(process, pairs, description)
            body = {"inputs": build_inputs(pairs, description, upload=send if upload else None)}
            extra = {"Idempotency-Key": idempotency_key} if idempotency_key else {}
            response = http.post(
                f"/processes/{process}/execution", json=body, headers={"Prefer": "respond-async", **extra}
            )
            if response.status_code == 409 and idempotent:
                raise click.ClickException(
                    f"already submitted: the server has a job for these files (Idempotency-Key "
                    f"{idempotency_key}) made from another request; with --upload each run's upload has "
                    "an href of its own, so name files under the server's data roots for reruns to find "
                    "their job"
                )
            created = _check(response)
            url = created.headers.get("Location") or f"/jobs/{created.json()['jobID']}"
            status = created.json() if no_wait else _wait(http, url, timeout=timeout, quiet=quiet)
            if status["status"] == "successful" and output_dir:
                _download(http, status["jobID"], Path(output_dir), overwrite=overwrite)
        except httpx.HTTPError as err:
            raise click.ClickException(f"{server}: {err}") from err
    echo_json(status)
    if status["status"] == "failed":
        click.echo(f"delineate: job {status['jobID']} failed: {status.get('message')}", err=True)
        sys.exit(1)


def _download(http: Any, job_id: str, outdir: Path, *, overwrite: bool) -> None:
    doc = _check(http.get(f"/jobs/{job_id}/results")).json()
    for name in doc:
        response = _check(http.get(f"/jobs/{job_id}/results/{name}"))
        media = response.headers.get("content-type", "").split(",")[0]
        ext = next((e for m, e in EXTENSIONS.items() if media.startswith(m.split(";")[0])), "")
        target = check_output(outdir / f"{name}{ext}", overwrite=overwrite)
        atomic_write_bytes(target, response.content, overwrite=overwrite)
