"""HTTP errors: every failure is ``application/problem+json`` (RFC 9457).

One table maps exception types to status codes, as TiTiler's
``add_exception_handlers`` does; the most specific type wins.
"""

from __future__ import annotations

from http import HTTPStatus

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from core.errors import (
    CoreError,
    CRSError,
    EmptyInputError,
    InvalidInputError,
    OutputExistsError,
    RasterIOError,
    ResourceLimitError,
    VectorIOError,
)

PROBLEM_JSON = "application/problem+json"

#: Exception type → HTTP status, most specific first.
STATUS_CODES: tuple[tuple[type[Exception], int], ...] = (
    (ResourceLimitError, 413),
    (CRSError, 422),
    (EmptyInputError, 422),
    (InvalidInputError, 422),
    (RasterIOError, 422),
    (VectorIOError, 422),
    (OutputExistsError, 409),
    (CoreError, 400),
)


def status_for(exc: Exception) -> int:
    """The status code of an exception (500 when it is not in the table)."""
    for kind, status in STATUS_CODES:
        if isinstance(exc, kind):
            return status
    return 500


def problem(status: int, detail: str, *, title: str | None = None, type_: str = "about:blank",
            **extra: object) -> JSONResponse:
    """A problem+json response."""
    body: dict[str, object] = {"type": type_, "title": title or HTTPStatus(status).phrase,
                               "status": status, "detail": detail, **extra}
    return JSONResponse(body, status_code=status, media_type=PROBLEM_JSON)


def add_exception_handlers(app: FastAPI) -> None:
    """Install the handlers that turn every error into problem+json."""

    @app.exception_handler(StarletteHTTPException)
    async def _http(_: Request, exc: StarletteHTTPException) -> JSONResponse:
        return problem(exc.status_code, str(exc.detail))

    @app.exception_handler(RequestValidationError)
    async def _validation(_: Request, exc: RequestValidationError) -> JSONResponse:
        errors = [{"loc": list(e.get("loc", ())), "msg": e.get("msg", "")} for e in exc.errors()]
        first = errors[0] if errors else {"loc": [], "msg": "invalid request"}
        where = ".".join(str(p) for p in first["loc"])
        return problem(422, f"{where}: {first['msg']}", errors=errors)

    @app.exception_handler(CoreError)
    async def _core(_: Request, exc: CoreError) -> JSONResponse:
        return problem(status_for(exc), str(exc))

    @app.exception_handler(Exception)
    async def _unexpected(_: Request, exc: Exception) -> JSONResponse:
        return problem(500, f"internal error: {type(exc).__name__}")
