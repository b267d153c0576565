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

from delineate.app.jobs.urlguard import CallbackRefused
from delineate.core.errors import (
    CancelledError,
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
OGC_EXCEPTIONS = "http://www.opengis.net/def/exceptions/ogcapi-processes-1/1.0/"


class ServiceError(Exception):
    """An error of the service itself (not of core); its status comes from :data:`STATUS_CODES`.

    ``problem_type`` is the problem's ``type`` URI (OGC's exception URIs where
    the standard names one); ``headers`` go on the response.
    """

    problem_type = "about:blank"

    def __init__(self, detail: str, *, headers: dict[str, str] | None = None) -> None:
        super().__init__(detail)
        self.headers = headers or {}


class BadRequestError(ServiceError):
    """A request the service cannot read (a refused URL scheme, inputs that do not go together)."""


class InputRefusedError(ServiceError):
    """An input names a file the service may not read (outside the data roots, a link pointing out)."""


class UnauthorizedError(ServiceError):
    """No API key, or an unknown one."""


class NotFoundError(ServiceError):
    """No such resource (or one that belongs to another key)."""


class NoSuchProcessError(NotFoundError):
    """An unknown process id."""

    problem_type = OGC_EXCEPTIONS + "no-such-process"


class NoSuchJobError(NotFoundError):
    """An unknown (or dismissed, or another key's) job."""

    problem_type = OGC_EXCEPTIONS + "no-such-job"


class ResultNotReadyError(NotFoundError):
    """The job has not finished yet."""

    problem_type = OGC_EXCEPTIONS + "result-not-ready"


class ConflictError(ServiceError):
    """The request conflicts with the state (an Idempotency-Key reused with another request)."""


class PayloadTooLargeError(ServiceError):
    """An upload above the size limit."""


class QueueFullError(ServiceError):
    """Too many jobs waiting; try again later."""

#: Exception type → HTTP status, most specific first.
STATUS_CODES: tuple[tuple[type[Exception], int], ...] = (
    (UnauthorizedError, 401),
    (InputRefusedError, 403),
    (NotFoundError, 404),
    (ConflictError, 409),
    (PayloadTooLargeError, 413),
    (QueueFullError, 429),
    (BadRequestError, 400),
    (CallbackRefused, 422),
    (CancelledError, 409),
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
        response = problem(exc.status_code, str(exc.detail))
        response.headers.update(exc.headers or {})
        return response

    @app.exception_handler(RequestValidationError)
    async def _validation(_: Request, exc: RequestValidationError) -> JSONResponse:
        errors = [{"loc": list(e.get("loc", ())), "msg": e.get("msg", "")} for e in exc.errors()]
        first = errors[0] if errors else {"loc": [], "msg": "invalid request"}
        where = ".".join(str(p) for p in first["loc"])
        return problem(422, f"{where}: {first['msg']}", errors=errors)

    @app.exception_handler(ServiceError)
    async def _service(_: Request, exc: ServiceError) -> JSONResponse:
        response = problem(status_for(exc), str(exc), type_=exc.problem_type)
        response.headers.update(exc.headers)
        return response

    @app.exception_handler(CallbackRefused)
    async def _callback(_: Request, exc: CallbackRefused) -> JSONResponse:
        return problem(422, str(exc), title="Callback refused")

    @app.exception_handler(CoreError)
    async def _core(_: Request, exc: CoreError) -> JSONResponse:
        return problem(status_for(exc), str(exc))

    @app.exception_handler(Exception)
    async def _unexpected(_: Request, exc: Exception) -> JSONResponse:
        return problem(500, f"internal error: {type(exc).__name__}")
