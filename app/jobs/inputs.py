"""Inputs by reference: which files a job may read, checked before the job is accepted.

An ``href`` is one of

* a path, or a ``file://`` URL, of a regular file under one of the data
  roots (``DELINEATE_DATA_ROOTS``); relative paths are looked up under each
  root in turn. The path is resolved with every link followed, so ``..`` and
  symbolic links that point out of the roots are refused (403);
* the ``href`` of an upload of the same API key (``http(s)://…/uploads/ID``);
* the file itself, as a base64 ``data:`` URL (what an OGC inline value,
  ``{"value": ..., "mediaType": ...}``, becomes in the inputs model): it is
  kept as an upload of the key (:func:`store_inline`) and checked as one.

Other URLs (remote ``http``, ``ftp``, ``s3``, GDAL's ``/vsi…`` paths) are
refused (400): the service never fetches anything.

Rasters must open with an allowed driver (no VRT, which may name other
files), declare no more pixels than the limit (read from the header, so a
decompression bomb is refused without decoding it) and, for the road job,
have a CRS. Vector files must be of an allowed kind, below the size limit,
and hold lines (or polygons, for ``dont_evaluate``).
"""

from __future__ import annotations

import base64
import binascii
import os
import re
import shutil
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import unquote, urlsplit

from delineate.app.errors import BadRequestError, InputRefusedError
from delineate.app.jobs.store import Upload
from delineate.core.errors import CoreError, CRSError, InvalidInputError, RasterIOError, ResourceLimitError
from delineate.schemas.processes import GEOJSON, ONNX, Href

#: GDAL raster drivers an input may use: none of them reads other files or URLs.
RASTER_DRIVERS = ("GTiff", "COG", "PNG", "JPEG", "JP2OpenJPEG", "GPKG")
VECTOR_SUFFIXES = frozenset({".geojson", ".json", ".gpkg", ".shp", ".fgb"})
_UPLOAD_PATH = re.compile(r"(?:.*/)?uploads/([0-9a-f]{32})")


@dataclass(frozen=True)
class CheckedInputs:
    """The job's inputs with every href replaced by its resolved path."""

    values: dict[str, Any]
    pixels: int
    uploads: tuple[str, ...] = ()
    #: the uploads made of inline files (:func:`store_inline`)
    inline: tuple[Upload, ...] = ()


def _under(path: Path, roots: list[Path]) -> bool:
    return any(path == root or path.is_relative_to(root) for root in roots)


def resolve_href(href: str, *, roots: list[Path], owner: str, store: Any) -> Path:
    """The local file an href names.

    Raises
    ------
    BadRequestError
        A URL scheme other than file, or a remote URL (400).
    InputRefusedError
        A file outside the data roots, once links are followed (403).
    InvalidInputError
        No such file or upload (422).
    """
    text = href.strip()
    if not text or "\x00" in text:
        raise BadRequestError(f"not a usable href: {href!r}")
    parts = urlsplit(text)
    scheme = parts.scheme.lower()
    if scheme in ("http", "https"):
        match = _UPLOAD_PATH.fullmatch(parts.path)
        if match is None:
            raise BadRequestError(
                f"{text}: remote files are not fetched; upload the file (POST /uploads) "
                "or name it under a data root"
            )
        upload = store.get_upload(match.group(1))
        if upload is None or upload.owner != owner:
            raise InvalidInputError(f"{text}: no such upload")
        return Path(upload.path)
    if scheme == "file":
        if parts.netloc not in ("", "localhost"):
            raise BadRequestError(f"{text}: file URLs must be local (file:///path)")
        text = unquote(parts.path)
    elif scheme and not (len(scheme) == 1 and os.name == "nt"):
        shown = text if len(text) <= 100 else text[:60] + "…"
        raise BadRequestError(
            f"{shown}: the URL scheme {scheme!r} is not accepted; give a path under a "
            "data root, or an upload's href"
        )
    if text.startswith("/vsi"):
        raise BadRequestError(f"{text}: GDAL virtual file systems are not accepted")
    if not roots:
        raise InputRefusedError(
            f"{text}: this server has no data roots (DELINEATE_DATA_ROOTS); upload the "
            "file instead (POST /uploads)"
        )
    real_roots = [Path(os.path.realpath(r)) for r in roots]
    candidates = [Path(text)] if os.path.isabs(text) else [r / text for r in real_roots]
    for candidate in candidates:
        real = Path(os.path.realpath(candidate))
        if not _under(real, real_roots):
            raise InputRefusedError(f"{text} is outside the data roots (links are followed)")
        if real.is_file():
            return real
    raise InvalidInputError(f"{text}: no such file under the data roots")


@contextmanager
def as_sent(path: Path, href: str, roots: list[Path]) -> Iterator[None]:
    """Re-raise a core error about `path` naming the file as the client did (`href`).

    The server's own folders (where a relative href was found, what a link points to) are
    not the client's business.
    """
    try:
        yield
    except CoreError as err:
        text = str(err).replace(str(path), href)
        for root in sorted({str(r) for r in roots} | {os.path.realpath(r) for r in roots}, key=len,
                           reverse=True):
            text = text.replace(root.rstrip("/") + "/", "")
        raise type(err)(text) from None


def check_raster(path: Path, *, name: str, max_pixels: int, need_crs: bool) -> int:
    """Open a raster's header and return its declared pixel count (see the module text)."""
    return raster_header(path, name=name, max_pixels=max_pixels, need_crs=need_crs)[0]


def raster_header(path: Path, *, name: str, max_pixels: int, need_crs: bool) -> tuple[int, float | None]:
    """A raster's declared pixel count and ground resolution in metres, once checked."""
    import rasterio

    from delineate.core.raster import inspect_raster

    with open(path, "rb") as fh:
        head = fh.read(64).lstrip()
    if head.startswith(b"<"):  # VRT, WMS and other XML descriptions name other files or URLs
        raise RasterIOError(f"{name}: XML raster descriptions (VRT, WMS) are not accepted")
    try:
        with rasterio.Env(GDAL_DISABLE_READDIR_ON_OPEN="EMPTY_DIR"), rasterio.open(path) as ds:
            driver = ds.driver
    except rasterio.errors.RasterioIOError as err:
        raise RasterIOError(f"{name}: not a raster this service reads ({', '.join(RASTER_DRIVERS)})") from err
    if driver not in RASTER_DRIVERS:
        raise RasterIOError(f"{name}: {driver} rasters are not accepted ({', '.join(RASTER_DRIVERS)} are)")
    info = inspect_raster(path, max_pixels=max_pixels)
    if need_crs and info.grid.crs is None:
        raise CRSError(f"{name}: the raster has no CRS")
    height, width = info.grid.shape
    return int(height) * int(width), info.ground_resolution_m


def check_resolutions(inputs: Any, image_m: dict[str, float]) -> None:
    """Refuse a `resolution` (or `second_resolution`) the job could not read its images at.

    Core reads an image at most ``MAX_UPSAMPLING`` times finer than its pixels, and
    the classic line detector works at 2–8 m only; the job would fail, so such a
    resolution is refused before the job is made (422). Without a `resolution` the
    job's default for the detector and the image is checked.
    """
    from delineate.core.raster import MAX_UPSAMPLING
    from delineate.core.roads.job import (
        CLASSIC_LD_RESOLUTION_M,
        LEARNED_FINEST_IMAGE_M,
        LEARNED_LD_RESOLUTION_M,
    )
    from delineate.core.roads.pipeline import LINE_DETECTOR_RANGE_M

    detector = getattr(inputs, "detector", "classic")
    multi = getattr(inputs, "second_resolution", None) is not None
    for field in ("resolution", "second_resolution"):
        for label, src_m in image_m.items():
            res = getattr(inputs, field, None)
            # the detector the job picks: the classic one for a second resolution and, under auto,
            # on coarse images
            coarse = detector == "classic" or multi or (detector == "auto" and src_m > LEARNED_FINEST_IMAGE_M)
            if res is None and field == "resolution" and hasattr(inputs, "resolution"):
                res = CLASSIC_LD_RESOLUTION_M if coarse else LEARNED_LD_RESOLUTION_M  # the job's default
            if res is None:
                continue
            if label == "image" and coarse and res < LINE_DETECTOR_RANGE_M[0]:
                raise InvalidInputError(
                    f"{field}: the image gets the classic line detector, which works at "
                    f"{LINE_DETECTOR_RANGE_M[0]:g}–{LINE_DETECTOR_RANGE_M[1]:g} m per pixel, not {res:g} m")
            if res * MAX_UPSAMPLING < src_m:
                raise InvalidInputError(
                    f"{field}: {res:g} m is more than {MAX_UPSAMPLING:g}× finer than the {src_m:g} m "
                    f"pixels of {label}; the road job needs imagery of at most "
                    f"{MAX_UPSAMPLING * res:g} m pixels at this resolution"
                )


def check_line_detection_size(inputs: Any, values: dict[str, Any]) -> None:
    """Refuse a road job whose image is too small (or too thin) for line detection (422), as the job would.

    `values` are the inputs with their files resolved to paths; the job's
    parameters are worked out as the worker will (detector, resolution) and
    :func:`delineate.core.roads.job.check_image_size` reads the image's header.
    Other processes are left alone.
    """
    if not hasattr(inputs, "operating_point") or not values.get("image"):
        return
    from delineate.core.roads.job import check_image_size, road_params

    params = road_params(values["image"], detector=values.get("detector", "auto"),
                         point=values["operating_point"], resolution_m=values.get("resolution"),
                         augmented=values.get("augmented", True),
                         second_resolution_m=values.get("second_resolution"))
    check_image_size(values["image"], params)


def check_vector(path: Path, *, name: str, max_bytes: int, polygons: bool) -> None:
    """Check that a vector file is of an allowed kind and size and holds lines (or polygons)."""
    from delineate.core.vector import read_lines, read_polygons

    if path.suffix.lower() not in VECTOR_SUFFIXES:
        raise InvalidInputError(f"{name}: a vector file must be one of {', '.join(sorted(VECTOR_SUFFIXES))}")
    size = path.stat().st_size
    if size > max_bytes:
        raise ResourceLimitError(f"{name}: {size} bytes is above the limit of {max_bytes}")
    if polygons:
        if not read_polygons(path).features:
            raise InvalidInputError(f"{name}: no polygon features")
    else:
        read_lines(path)


def check_model(path: Path, *, name: str) -> None:
    """Load a road model once to refuse a corrupt or wrong-shape file before the job is accepted."""
    from delineate.core.roads.detector import load_model

    try:
        load_model(path, threads=1)
    except InvalidInputError as err:
        raise InvalidInputError(f"{name}: {str(err).replace(str(path), path.name)}") from err


#: File suffixes of inline inputs by media type (GDAL and the vector readers go by them).
_INLINE_SUFFIXES = {"image/tiff": ".tif", "image/png": ".png", "image/jpeg": ".jpg",
                    "application/geo+json": ".geojson", "application/json": ".geojson"}


def store_inline(href: str, *, label: str, settings: Any, owner: str, store: Any) -> Upload:
    """Keep an inline file (a base64 ``data:`` URL) as an upload of `owner` and return it.

    Raises
    ------
    BadRequestError
        Not a base64 data: URL, or not base64 text (400).
    ResourceLimitError
        Larger than ``max_upload_bytes`` once decoded (413).
    """
    head, comma, text = href.partition(",")
    media_type, _, encoding = head.removeprefix("data:").rpartition(";")
    if not comma or encoding != "base64":
        raise BadRequestError(f"{label}: an inline file is a base64 data: URL (data:TYPE;base64,...)")
    if len(text) * 3 // 4 > settings.max_upload_bytes:
        raise ResourceLimitError(
            f"{label}: the inline file is above the limit of {settings.max_upload_bytes} bytes")
    try:
        data = base64.b64decode(text, validate=True)
    except (binascii.Error, ValueError):
        raise BadRequestError(f"{label}: the inline file's value is not base64 text") from None
    upload_id = uuid.uuid4().hex
    suffix = _INLINE_SUFFIXES.get(media_type.split(";")[0].strip().lower(), ".bin")
    path = Path(settings.data_dir) / "uploads" / upload_id / f"{label.replace('[', '-').rstrip(']')}{suffix}"
    path.parent.mkdir(parents=True)
    path.write_bytes(data)
    record = Upload(upload_id, owner, path.name, str(path), len(data), time.time())
    try:
        store.add_upload(record)
    except BaseException:
        shutil.rmtree(path.parent, ignore_errors=True)
        raise
    return record


def check_inputs(inputs: Any, *, settings: Any, owner: str, store: Any) -> CheckedInputs:
    """Resolve and check every file input of a process's inputs model.

    An inline file (a ``data:`` URL) is kept as an upload of the owner first, and removed
    again when an input is refused.
    """
    inline: list[Upload] = []
    try:
        return _check_inputs(inputs, settings=settings, owner=owner, store=store, inline=inline)
    except BaseException:
        forget_inline(CheckedInputs({}, 0, inline=tuple(inline)), store)
        raise


def _check_inputs(inputs: Any, *, settings: Any, owner: str, store: Any,
                  inline: list[Upload]) -> CheckedInputs:
    values = inputs.model_dump(mode="json")
    fields = type(inputs).model_fields
    pixels = 0
    uploads = []
    image_m: dict[str, float] = {}
    sent_as: dict[str, str] = {}  # label → the href as the user sent it (for messages)
    for label, href in inputs.hrefs():
        assert isinstance(href, Href)
        field_name = label.split("[")[0]
        extra = fields[field_name].json_schema_extra or {}
        assert isinstance(extra, dict)
        sent = href.href
        if sent.startswith("data:"):
            record = store_inline(sent, label=label, settings=settings, owner=owner, store=store)
            inline.append(record)
            path, sent = Path(record.path), f"the inline {label} ({record.size} bytes)"
            uploads.append(str(path))
        else:
            try:
                path = resolve_href(sent, roots=settings.data_roots, owner=owner, store=store)
            except (BadRequestError, InputRefusedError) as err:
                raise type(err)(f"{label}: {err}") from err
            if _UPLOAD_PATH.fullmatch(urlsplit(sent).path or ""):
                uploads.append(str(path))
        sent_as[label] = sent
        with as_sent(path, sent, settings.data_roots):
            if extra.get("x-media-type") == ONNX:
                check_model(path, name=label)
            elif extra.get("x-media-type") == GEOJSON:
                check_vector(path, name=label, max_bytes=settings.max_vector_bytes,
                             polygons=bool(extra.get("x-polygons")))
            else:
                n, ground_m = raster_header(
                    path, name=label, max_pixels=settings.max_pixels, need_crs=bool(extra.get("x-crs", True))
                )
                pixels += n
                if field_name in ("image", "images") and ground_m:
                    image_m[label] = ground_m
        if "[" in label:
            values[field_name][int(label.split("[")[1].rstrip("]"))] = str(path)
        else:
            values[field_name] = str(path)
    check_resolutions(inputs, image_m)
    if "image" in sent_as:
        with as_sent(Path(values["image"]), sent_as["image"], settings.data_roots):
            check_line_detection_size(inputs, values)
    return CheckedInputs(values, pixels, tuple(uploads), tuple(inline))


def forget_inline(checked: CheckedInputs, store: Any) -> None:
    """Remove the uploads made of a request's inline files (its job was not created)."""
    for record in checked.inline:
        store.delete_upload(record.id)
        shutil.rmtree(Path(record.path).parent, ignore_errors=True)
