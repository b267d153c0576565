"""``/uploads``: files streamed to disk (multipart), size-limited, usable as job inputs by ``href``.

The body is parsed as it arrives (python-multipart's streaming parser) and
the ``file`` part is written straight to ``DATA_DIR/uploads/ID/NAME``; past
``max_upload_bytes`` the request is answered 413 and the partial file is
removed, so a refused upload leaves nothing behind; so is a body without its
closing boundary (400), whose file may be cut short.
"""

from __future__ import annotations

import re
import shutil
import time
import uuid
from pathlib import Path
from typing import IO, Annotated, Any

from fastapi import APIRouter, Request, Response
from fastapi import Path as PathParam
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse
from python_multipart.exceptions import MultipartParseError
from python_multipart.multipart import MultipartParser, parse_options_header

from delineate.app.api.deps import OwnerDep, SettingsDep, StoreDep, base_url, problems
from delineate.app.errors import BadRequestError, NotFoundError, PayloadTooLargeError
from delineate.app.jobs.documents import iso, remove_upload_files
from delineate.app.jobs.store import Upload
from delineate.schemas.jobs import UploadInfo

router = APIRouter(tags=["Uploads"])

_SAFE = re.compile(r"[^A-Za-z0-9._-]+")
UploadId = Annotated[str, PathParam(max_length=64)]


def safe_name(filename: str) -> str:
    """A file name without folders or unusual characters (its extension kept)."""
    name = _SAFE.sub("_", Path(filename.replace("\\", "/")).name).strip("._") or "upload"
    return name[-120:]


class _Receiver:
    """python-multipart callbacks writing the ``file`` part to `folder`."""

    def __init__(self, folder: Path, limit: int) -> None:
        self.folder, self.limit = folder, limit
        self.header_field = b""
        self.header_value = b""
        self.headers: dict[bytes, bytes] = {}
        self.out: IO[bytes] | None = None
        self.path: Path | None = None
        self.filename = ""
        self.size = 0
        self.too_large = False
        self.ended = False

    def callbacks(self) -> dict[str, Any]:
        return {
            "on_part_begin": self.part_begin,
            "on_header_field": self.field,
            "on_header_value": self.value,
            "on_header_end": self.header_end,
            "on_headers_finished": self.headers_done,
            "on_part_data": self.data,
            "on_part_end": self.part_end,
            "on_end": self.end,
        }

    def part_begin(self) -> None:
        self.headers = {}

    def field(self, data: bytes, start: int, end: int) -> None:
        self.header_field += data[start:end]

    def value(self, data: bytes, start: int, end: int) -> None:
        self.header_value += data[start:end]

    def header_end(self) -> None:
        self.headers[self.header_field.lower()] = self.header_value
        self.header_field, self.header_value = b"", b""

    def headers_done(self) -> None:
        _, params = parse_options_header(self.headers.get(b"content-disposition", b""))
        if params.get(b"name") == b"file" and b"filename" in params and self.path is None:
            self.filename = params[b"filename"].decode("utf-8", "replace")
            self.folder.mkdir(parents=True)
            self.path = self.folder / safe_name(self.filename)
            self.out = open(self.path, "wb")  # noqa: SIM115 - closed in part_end or close

    def data(self, data: bytes, start: int, end: int) -> None:
        if self.out is None:
            return
        self.size += end - start
        if self.size > self.limit:
            self.too_large = True
            raise PayloadTooLargeError(f"the upload is larger than the limit of {self.limit} bytes")
        self.out.write(data[start:end])

    def part_end(self) -> None:
        self.close()

    def end(self) -> None:
        self.ended = True

    def close(self) -> None:
        if self.out is not None:
            self.out.close()
            self.out = None


_BODY = {
    "content": {
        "multipart/form-data": {
            "schema": {
                "type": "object",
                "required": ["file"],
                "properties": {"file": {"type": "string", "format": "binary", "description": "the file"}},
            }
        }
    },
    "required": True,
}


@router.post(
    "/uploads",
    summary="Upload a file",
    status_code=201,
    response_model=UploadInfo,
    openapi_extra={"requestBody": _BODY},
    responses={
        201: {"headers": {"Location": {"schema": {"type": "string"}}}},
        **problems(400, 401, 413, 415),
    },
)
async def upload(request: Request, settings: SettingsDep, store: StoreDep, owner: OwnerDep) -> JSONResponse:
    """Stream a file (form field `file`) to the server; its `href` can be given as an input."""
    ctype, params = parse_options_header(request.headers.get("content-type", ""))
    if ctype != b"multipart/form-data" or not params.get(b"boundary"):
        raise BadRequestError("send the file as multipart/form-data in a field named 'file'")
    declared = request.headers.get("content-length", "")
    if declared.isdigit() and int(declared) > settings.max_upload_bytes + 64 * 1024:
        raise PayloadTooLargeError(
            f"the upload is larger than the limit of {settings.max_upload_bytes} bytes"
        )
    upload_id = uuid.uuid4().hex
    folder = Path(settings.data_dir) / "uploads" / upload_id
    receiver = _Receiver(folder, settings.max_upload_bytes)
    try:
        parser = MultipartParser(params[b"boundary"], receiver.callbacks())  # type: ignore[arg-type]
        async for chunk in request.stream():
            parser.write(chunk)
        parser.finalize()
        receiver.close()
        if not receiver.ended:  # a body cut short: the file in it may be too
            raise BadRequestError("the multipart body ends before its closing boundary; nothing was kept")
        if receiver.path is None:
            raise BadRequestError("no file in the request: send it in a form field named 'file'")
    except MultipartParseError as err:
        receiver.close()
        shutil.rmtree(folder, ignore_errors=True)
        raise BadRequestError(f"a malformed multipart body: {err}") from err
    except BaseException:
        receiver.close()
        shutil.rmtree(folder, ignore_errors=True)
        raise
    record = Upload(upload_id, owner, receiver.filename, str(receiver.path), receiver.size, time.time())
    try:
        await run_in_threadpool(store.add_upload, record)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    info = _info(record, base_url(request))
    return JSONResponse(info, status_code=201, headers={"Location": info["href"]})


def _info(record: Upload, base: str) -> dict[str, Any]:
    return {
        "id": record.id,
        "href": f"{base}/uploads/{record.id}",
        "filename": record.filename,
        "size": record.size,
        "created": iso(record.created),
    }


def _owned(store: Any, upload_id: str, owner: str) -> Upload:
    record = store.get_upload(upload_id)
    if record is None or record.owner != owner:
        raise NotFoundError(f"no upload {upload_id}")
    return record


@router.get(
    "/uploads/{uploadId}", summary="An upload", response_model=UploadInfo, responses=problems(401, 404)
)
def get_upload(uploadId: UploadId, request: Request, store: StoreDep, owner: OwnerDep) -> dict[str, Any]:
    """What was uploaded (the file itself is only read by jobs)."""
    return _info(_owned(store, uploadId, owner), base_url(request))


@router.delete(
    "/uploads/{uploadId}",
    summary="Delete an upload",
    status_code=204,
    response_class=Response,
    responses=problems(401, 404),
)
def delete_upload(uploadId: UploadId, store: StoreDep, owner: OwnerDep) -> Response:
    """Remove an upload and its file (a queued job that names it fails to read it)."""
    record = _owned(store, uploadId, owner)
    store.delete_upload(record.id)
    remove_upload_files(record)
    return Response(status_code=204)
