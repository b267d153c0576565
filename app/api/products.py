"""``/jobs/{id}/products``: a finished road job's display products (what the viewer draws).

The worker writes them beside the outputs (:mod:`delineate.app.jobs.products`): the
orthophoto (in colour), its panchromatic band and the MASK warped to EPSG:3857 as
PNG with their lon/lat bounds and world files, the road-segs, reference and
TP/FP/FN pieces as GeoJSON, and the graph as a GeoPackage. Jobs of other processes, and road jobs whose folder
holds no products, have none (an empty list).
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Path, Request
from fastapi.responses import FileResponse

from delineate.app.api.deps import OwnerDep, SettingsDep, StoreDep, base_url, problems
from delineate.app.api.jobs import JobId, owned_job
from delineate.app.errors import NotFoundError, ResultNotReadyError
from delineate.app.jobs.documents import job_dir
from delineate.app.jobs.products import products_dir, read_manifest
from delineate.schemas.jobs import ProductList
from delineate.schemas.processes import GEOJSON, GEOTIFF, PNG

router = APIRouter(tags=["Jobs"])


def _products(settings: Any, store: Any, job_id: str, owner: str) -> tuple[str, dict[str, Any]]:
    job = owned_job(store, job_id, owner)
    if job.status != "successful":
        raise ResultNotReadyError(f"job {job.id} is {job.status}: it has no products")
    return job.id, read_manifest(job_dir(settings.data_dir, job.id))


@router.get(
    "/jobs/{jobId}/products",
    summary="A job's display products",
    response_model=ProductList,
    response_model_exclude_none=True,
    responses=problems(401, 404),
)
def list_products(
    jobId: JobId, request: Request, settings: SettingsDep, store: StoreDep, owner: OwnerDep
) -> dict[str, Any]:
    """What a map page draws: pictures in EPSG:3857 with their lon/lat bbox, layers as GeoJSON."""
    job_id, manifest = _products(settings, store, jobId, owner)
    base = f"{base_url(request)}/jobs/{job_id}/products"
    return {
        "products": {
            name: {
                "href": f"{base}/{name}",
                "type": entry["mediaType"],
                "title": entry["title"],
                **({"bbox": entry["bbox"]} if "bbox" in entry else {}),
            }
            for name, entry in manifest.items()
        }
    }


@router.get(
    "/jobs/{jobId}/products/{name}",
    summary="One display product",
    response_class=FileResponse,
    responses={
        200: {
            "description": "The file",
            "content": {PNG: {}, GEOJSON: {}, GEOTIFF: {}, "application/geopackage+sqlite3": {},
                        "text/plain": {}},
        },
        **problems(401, 404),
    },
)
def get_product(
    jobId: JobId,
    name: Annotated[str, Path(max_length=64)],
    settings: SettingsDep,
    store: StoreDep,
    owner: OwnerDep,
) -> FileResponse:
    """A product of a successful job as a file."""
    job_id, manifest = _products(settings, store, jobId, owner)
    entry = manifest.get(name)
    if entry is None:
        have = ", ".join(manifest) or "none"
        raise NotFoundError(f"job {job_id} has no product {name!r}; it has {have}")
    return FileResponse(
        products_dir(job_dir(settings.data_dir, job_id)) / entry["file"],
        media_type=entry["mediaType"],
        filename=entry["file"],
    )
