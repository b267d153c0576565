"""``POST /v1/roads``: the road job for scripts, files as plain strings, the GeoJSON as the answer."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request, Response
from fastapi.exceptions import RequestValidationError
from pydantic import ValidationError

from delineate.app.api.deps import IdempotencyKey, OwnerDep, Prefer, SettingsDep, StoreDep, problems
from delineate.app.api.execution import execute
from delineate.schemas.jobs import StatusInfo
from delineate.schemas.processes import GEOJSON, Execute, OutputSpec, RoadExtractionInputs
from delineate.schemas.roads import RoadGraphOut, RoadsRequest

router = APIRouter(tags=["Shortcuts"])


@router.post(
    "/v1/roads",
    summary="Road extraction, plain REST",
    response_class=Response,
    responses={
        200: {
            "description": "The road graph's edges (the roads output: RFC 7946 GeoJSON, a LineString per "
            "edge whose from and to name its vertices)",
            "content": {GEOJSON: {"schema": RoadGraphOut.model_json_schema()}},
        },
        201: {"description": "Accepted: poll the Location", "model": StatusInfo},
        **problems(400, 401, 403, 409, 413, 422, 429, 500),
    },
)
async def roads(
    body: RoadsRequest,
    request: Request,
    settings: SettingsDep,
    store: StoreDep,
    owner: OwnerDep,
    prefer: Prefer = None,
    idempotency_key: IdempotencyKey = None,
) -> Response:
    """`curl --json '{"image": "/data/a.tif"}' …/v1/roads > roads.geojson`; `Prefer: respond-async` for a job.

    The body is JSON (`Content-Type: application/json`); a form body is answered 415.
    """
    try:
        inputs = body.to_inputs()
    except ValidationError as err:
        errors: Any = err.errors()
        raise RequestValidationError(errors) from err
    request_doc: Execute[RoadExtractionInputs] = Execute[RoadExtractionInputs](
        inputs=inputs, outputs={"roads": OutputSpec()}, response="raw"
    )
    return await execute(
        "road-extraction",
        request_doc,
        request,
        settings=settings,
        store=store,
        owner=owner,
        prefer=prefer,
        idempotency_key=idempotency_key,
    )
