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

#: The service's own problem types, where OGC API – Processes names none: name → (status,
#: title, what it means). A problem's ``type`` is ``{base URL}/problems/{name}``, and a GET
#: there answers with this description (:mod:`delineate.app.api.capabilities`).
PROBLEM_TYPES: dict[str, tuple[int, str, str]] = {
    "bad-request": (400, "Bad Request", "The request cannot be used as sent: a refused URL scheme or "
                    "query parameter, inputs that do not go together, a malformed body."),
    "unauthorized": (401, "Unauthorized", "No API key (header X-API-Key), or one the service does not know."),
    "forbidden": (403, "Forbidden", "An input names a file the service may not read: outside its data "
                  "roots, or a link that points out of them."),
    "not-found": (404, "Not Found", "No such resource, or one that belongs to another API key."),
    "method-not-allowed": (405, "Method Not Allowed", "The resource does not take this HTTP method."),
    "conflict": (409, "Conflict", "The request conflicts with the state: an Idempotency-Key reused with "
                 "another request, an edit of a graph version that is no longer the current one."),
    "payload-too-large": (413, "Payload Too Large", "An upload or an input above the service's limits."),
    "unsupported-media-type": (415, "Unsupported Media Type", "The body is not JSON, or has no JSON "
                               "Content-Type."),
    "invalid-input": (422, "Invalid input", "An input or parameter is out of its bounds or of the wrong "
                      "type, or names a file the job cannot use (no CRS, no lines, not readable)."),
    "callback-refused": (422, "Callback refused", "A subscriber URI names a target the service may not "
                         "POST to (loopback, private, link-local, the service itself)."),
    "queue-full": (429, "Too many jobs", "Too many jobs are waiting; try again later."),
    "job-failed": (500, "Job failed", "The job ran and failed; the problem's status is that of the cause "
                   "(a 4xx: its inputs, a 5xx: the service)."),
    "internal-error": (500, "Internal Server Error", "The service failed; the request may be tried again."),
}
_BY_STATUS = {status: name for name, (status, *_) in reversed(PROBLEM_TYPES.items())
              if name not in ("callback-refused", "job-failed")}


class ServiceError(Exception):
    """An error of the service itself (not of core); its status comes from :data:`STATUS_CODES`.

    ``problem_type`` is the problem's ``type``: OGC's exception URI where the
    standard names one, else the name of one of :data:`PROBLEM_TYPES` (None:
    the one of the status); ``headers`` go on the response.
    """

    problem_type: str | None = None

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


def problem_type_uri(status: int, name: str | None, base: str | None) -> str:
    """The ``type`` of a problem.

    An absolute URI (`name` with a colon) as it is; else ``{base}/problems/{name}`` for one of
    :data:`PROBLEM_TYPES` (by default the one of `status`); ``about:blank`` without a trusted
    base or for a status none describes.
    """
    if name is not None and ":" in name:
        return name
    name = name or _BY_STATUS.get(status)
    return f"{base}/problems/{name}" if name in PROBLEM_TYPES and base else "about:blank"


def problem(status: int, detail: str, *, title: str | None = None, type_: str | None = None,
            base: str | None = None, **extra: object) -> JSONResponse:
    """A problem+json response; `type_` and `base` as :func:`problem_type_uri` takes them.

    The title is the problem type's (the HTTP reason phrase for a type that has none).
    """
    name = type_ if type_ in PROBLEM_TYPES else _BY_STATUS.get(status) if type_ is None else None
    body: dict[str, object] = {
        "type": problem_type_uri(status, type_, base),
        "title": title or (PROBLEM_TYPES[name][1] if name else HTTPStatus(status).phrase),
        "status": status, "detail": detail, **extra}
    return JSONResponse(body, status_code=status, media_type=PROBLEM_JSON)


def _base(request: Request) -> str | None:
    """The request's trusted base URL (set by the app's Host check; None before or without it)."""
    base = getattr(request.state, "base_url", None)
    return base if isinstance(base, str) else None


def add_exception_handlers(app: FastAPI) -> None:
    """Install the handlers that turn every error into problem+json."""

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        response = problem(exc.status_code, str(exc.detail), base=_base(request))
        response.headers.update(exc.headers or {})
        return response

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = [{"loc": list(e.get("loc", ())), "msg": e.get("msg", "")} for e in exc.errors()]
        first = errors[0] if errors else {"loc": [], "msg": "invalid request"}
        where = ".".join(str(p) for p in first["loc"])
        return problem(422, f"{where}: {first['msg']}", base=_base(request), errors=errors)

    @app.exception_handler(ServiceError)
    async def _service(request: Request, exc: ServiceError) -> JSONResponse:
        response = problem(status_for(exc), str(exc), type_=exc.problem_type, base=_base(request))
        response.headers.update(exc.headers)
        return response

    @app.exception_handler(CallbackRefused)
    async def _callback(request: Request, exc: CallbackRefused) -> JSONResponse:
        return problem(422, str(exc), type_="callback-refused", base=_base(request))

    @app.exception_handler(CoreError)
    async def _core(request: Request, exc: CoreError) -> JSONResponse:
        return problem(status_for(exc), str(exc), base=_base(request))

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        return problem(500, f"internal error: {type(exc).__name__}", base=_base(request))
