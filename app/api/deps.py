"""Dependencies of the routes: settings, the job store, the caller's API key, documented errors."""

from __future__ import annotations

import hashlib
import hmac
from functools import lru_cache
from typing import Annotated, Any

from fastapi import Depends, Header, Request, Security
from fastapi.security import APIKeyHeader

from delineate.app.errors import PROBLEM_JSON, UnauthorizedError
from delineate.app.jobs.backends import open_store
from delineate.app.jobs.store import JobStore
from delineate.app.jobs.urlguard import url_port
from delineate.app.settings import Settings, get_settings

API_KEY_HEADER = "X-API-Key"
ANONYMOUS = "anonymous"

_api_key = APIKeyHeader(
    name=API_KEY_HEADER,
    auto_error=False,
    description="An API key from DELINEATE_API_KEYS (not needed when none is set).",
)

SettingsDep = Annotated[Settings, Depends(get_settings)]


@lru_cache(maxsize=8)
def _store_for(database_url: str | None, data_dir: str) -> JobStore:
    return open_store(Settings(database_url=database_url, data_dir=data_dir))


def get_store(settings: SettingsDep) -> JobStore:
    """The job store of the settings (one per process and database)."""
    return _store_for(settings.database_url, str(settings.data_dir))


def key_owner(key: str) -> str:
    """The owner name of a key: a digest, so that no key is stored."""
    return "key-" + hashlib.sha256(key.encode()).hexdigest()[:16]


def get_owner(settings: SettingsDep, key: Annotated[str | None, Security(_api_key)] = None) -> str:
    """Who is calling: the owner of a valid API key, or ``anonymous`` when the server has no keys.

    Raises
    ------
    UnauthorizedError
        Keys are configured and the request has none, or an unknown one.
    """
    if not settings.api_keys:
        return ANONYMOUS
    if not key:
        raise UnauthorizedError(
            f"an API key is needed (header {API_KEY_HEADER})",
            headers={"WWW-Authenticate": f'ApiKey header="{API_KEY_HEADER}"'},
        )
    for known in settings.api_keys:
        if hmac.compare_digest(key.encode(), known.encode()):
            return key_owner(known)
    raise UnauthorizedError(
        "unknown API key", headers={"WWW-Authenticate": f'ApiKey header="{API_KEY_HEADER}"'}
    )


StoreDep = Annotated[JobStore, Depends(get_store)]
OwnerDep = Annotated[str, Depends(get_owner)]
Prefer = Annotated[str | None, Header(max_length=1000, description="`respond-async` for an asynchronous job")]
IdempotencyKey = Annotated[
    str | None,
    Header(
        alias="Idempotency-Key",
        min_length=1,
        max_length=200,
        description="Resubmitting with the same key returns the same job",
    ),
]


_LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})


def settings_of(request: Request) -> Settings:
    """The settings of the request's app (respecting a test's dependency override)."""
    factory = request.app.dependency_overrides.get(get_settings, get_settings)
    settings: Settings = factory()
    return settings


def request_base(request: Request, settings: Settings) -> str | None:
    """The base URL of links for `request`; None when its Host header is not allowed.

    ``public_url`` when configured; else the request's own scheme and Host, if that host is a
    loopback name, the address the request came in on, or one of ``allowed_hosts``.
    """
    if settings.public_url:
        return settings.public_url.rstrip("/")
    host = (request.url.hostname or "").lower().rstrip(".").strip("[]")
    server = request.scope.get("server") or (None, None)
    allowed = {h.lower().rstrip(".") for h in settings.allowed_hosts}
    if "*" in allowed or host in allowed or host in _LOOPBACK_NAMES or (server[0] and host == server[0]):
        return str(request.base_url).rstrip("/")
    return None


def base_url(request: Request) -> str:
    """The service's base URL as the client sees it (checked by the app's Host middleware)."""
    checked = getattr(request.state, "base_url", None)
    if isinstance(checked, str):
        return checked
    return request_base(request, settings_of(request)) or str(request.base_url).rstrip("/")


def own_ports(request: Request, settings: Settings) -> set[int]:
    """The ports this service answers on (the request's server socket and the public URL)."""
    ports: set[int] = set()
    server = request.scope.get("server")
    if server and server[1]:
        ports.add(int(server[1]))
    if settings.public_url:
        public = url_port(settings.public_url)
        if public:
            ports.add(public)
    return ports


PROBLEM_SCHEMA: dict[str, Any] = {
    "type": "object",
    "required": ["type", "title", "status", "detail"],
    "properties": {
        "type": {"type": "string"},
        "title": {"type": "string"},
        "status": {"type": "integer"},
        "detail": {"type": "string"},
    },
}
_WHY = {
    400: "Bad request",
    401: "No or unknown API key",
    403: "Input refused",
    404: "Not found",
    409: "Conflict",
    413: "Too large",
    415: "Unsupported media type",
    422: "Unprocessable input",
    429: "Too many jobs queued",
    500: "Server error",
}


def problems(*codes: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` entries for problem+json errors."""
    return {
        code: {"description": _WHY.get(code, "Error"), "content": {PROBLEM_JSON: {"schema": PROBLEM_SCHEMA}}}
        for code in codes
    }
