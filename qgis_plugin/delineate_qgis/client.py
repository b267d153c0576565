"""A Delineate server over QGIS's network access manager (proxies, SSL settings, no extra package).

Every failure becomes one :class:`DelineateError` with one readable line: the
server's problem+json ``title``/``detail``, or the network error; never a traceback.
"""

from __future__ import annotations

import contextlib
import json
import mimetypes
import os
import time
import uuid
from typing import Any

from qgis.core import QgsApplication, QgsAuthMethodConfig, QgsBlockingNetworkRequest
from qgis.PyQt.QtCore import QByteArray, QUrl
from qgis.PyQt.QtNetwork import QNetworkRequest

API_KEY_HEADER = b"X-API-Key"
FINISHED = ("successful", "failed", "dismissed")


class DelineateError(Exception):
    """One line for QGIS's log and the algorithm dialog."""


def api_key_from_authcfg(authcfg: str) -> str | None:
    """The API key of a QGIS authentication configuration (kept in QGIS's authentication database).

    A *Basic* configuration holds the key as its password (any user name); an *API Header*
    configuration (QGIS 3.26 and later) as its ``X-API-Key`` header; an *ESRI token* one as its token.
    """
    if not authcfg:
        return None
    manager = QgsApplication.authManager()
    config = QgsAuthMethodConfig()
    ok = manager.loadAuthenticationConfig(authcfg, config, True)
    if isinstance(ok, tuple):  # some bindings return (ok, config)
        ok, config = ok[0], ok[1]
    if not ok or not config.isValid():
        raise DelineateError(
            f"authentication configuration {authcfg!r} could not be read from QGIS's authentication "
            "database (is the master password set?)"
        )
    items = config.configMap()
    for key in ("X-API-Key", "x-api-key", "password", "token"):
        if items.get(key):
            return str(items[key])
    raise DelineateError(f"authentication configuration {authcfg!r} holds no API key (set its password)")


def _problem(status: int, content: bytes) -> str:
    """The readable part of an error response (problem+json title and detail, else the text)."""
    text = content.decode("utf-8", "replace").strip()
    try:
        doc = json.loads(text)
    except ValueError:
        return text.splitlines()[0][:300] if text else f"HTTP {status}"
    if isinstance(doc, dict):
        title, detail = doc.get("title"), doc.get("detail")
        if isinstance(detail, list):  # pydantic's validation errors
            detail = "; ".join(
                f"{'.'.join(str(p) for p in d.get('loc', [])[1:])}: {d.get('msg')}"
                if isinstance(d, dict)
                else str(d)
                for d in detail
            )
        parts = [str(p) for p in (title, detail) if p]
        if parts:
            return " ".join(" ".join(parts).split())
    return " ".join(text.split())[:300]


class Client:
    """The HTTP calls the algorithms make, blocking (they run in Processing's worker thread)."""

    def __init__(self, base: str, api_key: str | None = None, *, poll_s: float = 0.3) -> None:
        base = base.strip().rstrip("/")
        if not base.startswith(("http://", "https://")):
            raise DelineateError(f"the server URL must start with http:// or https://, got {base!r}")
        self.base, self.api_key, self.poll_s = base, api_key, poll_s

    # ------------------------------------------------------------------ requests

    def _request(self, path: str, content_type: str | None = None) -> QNetworkRequest:
        request = QNetworkRequest(QUrl(path if path.startswith("http") else self.base + path))
        if self.api_key:
            request.setRawHeader(API_KEY_HEADER, self.api_key.encode())
        request.setRawHeader(b"Accept", b"application/json, application/geo+json, */*")
        if content_type:
            request.setHeader(QNetworkRequest.ContentTypeHeader, content_type)
        return request

    def call(
        self,
        method: str,
        path: str,
        body: bytes | None = None,
        *,
        content_type: str | None = None,
        headers: dict[str, str] | None = None,
    ) -> tuple[int, bytes, dict[str, str]]:
        """``(status, body, headers)`` of a request; a network failure or an HTTP error raises."""
        request = self._request(path, content_type)
        for name, value in (headers or {}).items():
            request.setRawHeader(name.encode(), value.encode())
        blocking = QgsBlockingNetworkRequest()
        if method == "GET":
            error = blocking.get(request, True)
        elif method == "POST":
            error = blocking.post(request, QByteArray(body or b""))
        elif method == "DELETE":
            error = blocking.deleteResource(request)
        else:  # pragma: no cover - the algorithms use only these
            raise ValueError(method)
        reply = blocking.reply()
        status = reply.attribute(QNetworkRequest.HttpStatusCodeAttribute)
        content = bytes(reply.content())
        if status is None or (error != QgsBlockingNetworkRequest.NoError and not status):
            message = blocking.errorMessage() or "no response"
            raise DelineateError(f"cannot reach the Delineate server {self.base}: {message}")
        status = int(status)
        if status >= 400:
            raise DelineateError(f"Delineate server: {status} {_problem(status, content)}")
        found = {bytes(k).decode().lower(): bytes(reply.rawHeader(k)).decode() for k in reply.rawHeaderList()}
        return status, content, found

    def json(self, method: str, path: str, doc: Any = None, **kw: Any) -> Any:
        """A JSON request and its JSON answer."""
        body = None if doc is None else json.dumps(doc).encode()
        _, content, _ = self.call(method, path, body, content_type="application/json" if body else None, **kw)
        try:
            return json.loads(content.decode("utf-8"))
        except ValueError as err:
            raise DelineateError(f"Delineate server: {path} did not answer JSON") from err

    def upload(self, path: str) -> str:
        """Upload a file (``POST /uploads``, multipart); its ``href`` for job inputs."""
        boundary = uuid.uuid4().hex
        name = os.path.basename(path)
        media = mimetypes.guess_type(name)[0] or "application/octet-stream"
        with open(path, "rb") as fh:
            data = fh.read()
        body = (
            (
                f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="{name}"\r\n'
                f"Content-Type: {media}\r\n\r\n"
            ).encode()
            + data
            + f"\r\n--{boundary}--\r\n".encode()
        )
        _, content, _ = self.call(
            "POST", "/uploads", body, content_type=f"multipart/form-data; boundary={boundary}"
        )
        return str(json.loads(content.decode())["href"])

    # ------------------------------------------------------------------ processes and jobs

    def describe(self, process: str) -> dict[str, Any]:
        """``GET /processes/{id}``."""
        return dict(self.json("GET", f"/processes/{process}"))

    def submit(
        self, process: str, inputs: dict[str, Any], files: dict[str, str], idempotency_key: str | None = None
    ) -> str:
        """Post a job; file inputs by path first, uploaded when the server refuses the path (403).

        `files` maps an input name to a local path; the rest of `inputs` is sent as is.
        """
        headers = {"Prefer": "respond-async"}
        if idempotency_key:
            headers["Idempotency-Key"] = idempotency_key
        by_path = {**inputs, **{name: {"href": os.path.abspath(p)} for name, p in files.items()}}
        try:
            doc = self.json("POST", f"/processes/{process}/execution", {"inputs": by_path}, headers=headers)
        except DelineateError as err:
            if not files or " 403 " not in f" {err} ":
                raise
            uploaded = {name: {"href": self.upload(p)} for name, p in files.items()}
            doc = self.json(
                "POST", f"/processes/{process}/execution", {"inputs": {**inputs, **uploaded}}, headers=headers
            )
        return str(doc["jobID"])

    def wait(self, job_id: str, feedback: Any = None, timeout_s: float = 24 * 3600) -> dict[str, Any]:
        """Poll a job to its end: progress into `feedback`; a cancel there dismisses the job."""
        deadline = time.monotonic() + timeout_s
        said = None
        while True:
            if feedback is not None and feedback.isCanceled():
                self.dismiss(job_id)
                raise DelineateError(f"cancelled: job {job_id} dismissed on the server")
            status = dict(self.json("GET", f"/jobs/{job_id}"))
            if feedback is not None:
                if status.get("progress") is not None:
                    feedback.setProgress(float(status["progress"]))
                message = status.get("message")
                if message and message != said:
                    feedback.pushInfo(f"job {job_id}: {message}")
                    said = message
            if status.get("status") in FINISHED:
                if status["status"] != "successful":
                    raise DelineateError(
                        f"job {job_id} {status['status']}: {status.get('message') or 'no message'}"
                    )
                return status
            if time.monotonic() > deadline:
                raise DelineateError(f"job {job_id} did not finish within {timeout_s:g} s")
            time.sleep(self.poll_s)

    def dismiss(self, job_id: str) -> None:
        """``DELETE /jobs/{id}`` (stops a running job); a failure here is not worth a second error."""
        with contextlib.suppress(DelineateError):
            self.call("DELETE", f"/jobs/{job_id}")

    def result(self, job_id: str, name: str) -> bytes:
        """One output of a finished job, as its bytes."""
        return self.call("GET", f"/jobs/{job_id}/results/{name}")[1]

    def run(
        self,
        process: str,
        inputs: dict[str, Any],
        files: dict[str, str],
        outputs: tuple[str, ...],
        feedback: Any = None,
    ) -> dict[str, bytes]:
        """Submit, wait and fetch `outputs` (those the job has)."""
        job_id = self.submit(process, inputs, files)
        if feedback is not None:
            feedback.pushInfo(f"{process} job {job_id} on {self.base}")
        self.wait(job_id, feedback)
        available = self.json("GET", f"/jobs/{job_id}/results")
        return {name: self.result(job_id, name) for name in outputs if name in available}
