"""``/processes``: the list, each process's description, and its execution endpoint.

Each process has its own execution route with its own request body (the
process's inputs model), so the OpenAPI document describes every input with
its bounds; ``/processes/{processID}/execution`` answers unknown ids.
"""

# no `from __future__ import annotations`: FastAPI reads the per-process body types at run time

from typing import Any

from fastapi import APIRouter, Request, Response

from delineate.app.api.deps import IdempotencyKey, OwnerDep, Prefer, SettingsDep, StoreDep, base_url, problems
from delineate.app.api.execution import execute
from delineate.app.errors import NoSuchProcessError
from delineate.core import __version__
from delineate.schemas.jobs import ProcessDescription, ProcessList, StatusInfo
from delineate.schemas.processes import GEOJSON, GEOTIFF, JSON, PNG, PROCESSES, Execute, ProcessSpec

router = APIRouter(tags=["Processes"])

JOB_CONTROL = ["sync-execute", "async-execute", "dismiss"]
TRANSMISSION = ["value", "reference"]


def _links(spec: ProcessSpec, base: str) -> list[dict[str, Any]]:
    href = f"{base}/processes/{spec.id}"
    return [
        {"href": href, "rel": "self", "type": "application/json", "title": "process description"},
        {
            "href": f"{href}/execution",
            "rel": "http://www.opengis.net/def/rel/ogc/1.0/execute",
            "type": "application/json",
            "title": "execute the process",
        },
    ]


def summary(spec: ProcessSpec, base: str) -> dict[str, Any]:
    """A process as the list shows it."""
    return {
        "id": spec.id,
        "title": spec.title,
        "description": spec.description,
        "version": __version__,
        "keywords": spec.keywords,
        "jobControlOptions": JOB_CONTROL,
        "outputTransmission": TRANSMISSION,
        "links": _links(spec, base),
    }


def _file_schema(media_type: str) -> dict[str, Any]:
    """The schema of a file input's value (OGC: what the value is, not how it is passed).

    A client passes it by reference, ``{"href": ..., "type": ...}``: a path under a data
    root or an upload's href.
    """
    if media_type == GEOJSON:
        return {"type": "object", "contentMediaType": media_type}
    return {"type": "string", "contentEncoding": "binary", "contentMediaType": media_type}


def _plain(schema: dict[str, Any]) -> dict[str, Any]:
    """A field schema without pydantic's `null` branch, title and a default of null."""
    options = [s for s in schema.get("anyOf", []) if s.get("type") != "null"]
    out = dict(options[0]) if len(options) == 1 else dict(schema)
    out.pop("title", None)
    out.update({key: schema[key] for key in ("default", "description") if key in schema})
    if out.get("default", 0) is None:
        del out["default"]
    return out


def input_descriptions(spec: ProcessSpec) -> dict[str, Any]:
    """OGC input descriptions made from the process's inputs model."""
    props = spec.inputs.model_json_schema()["properties"]
    out = {}
    for name, field in spec.inputs.model_fields.items():
        extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
        media_type = extra.get("x-media-type")
        is_list = props[name].get("type") == "array" and media_type is not None
        max_items = props[name].get("maxItems")
        schema = _file_schema(str(media_type)) if media_type is not None else _plain(props[name])
        choices = [{k: v for k, v in c.items() if k != "title"} for c in props[name].get("anyOf", [])
                   if "enum" in c]
        if media_type is not None and choices:  # a named choice or a file (the road detector)
            schema = {"oneOf": [*choices, schema],
                      **({"default": props[name]["default"]} if "default" in props[name] else {})}
        out[name] = {
            "title": name.replace("_", " "),
            "description": field.description or "",
            "minOccurs": 1 if field.is_required() else 0,
            "maxOccurs": (max_items or "unbounded") if is_list else 1,
            "schema": schema,
        }
    return out


def description(spec: ProcessSpec, base: str) -> dict[str, Any]:
    """The full process description."""
    outputs = {
        name: {
            "title": o["title"],
            "description": o["description"],
            "schema": {
                "type": "object" if o["mediaType"] in (JSON, GEOJSON) else "string",
                "contentMediaType": o["mediaType"],
                **({"contentEncoding": "binary"} if o["mediaType"] in (PNG, GEOTIFF) else {}),
            },
        }
        for name, o in spec.outputs.items()
    }
    return {**summary(spec, base), "inputs": input_descriptions(spec), "outputs": outputs}


@router.get("/processes", summary="The processes", response_model=ProcessList)
def list_processes(request: Request) -> dict[str, Any]:
    """Every process this service runs."""
    base = base_url(request)
    return {
        "processes": [summary(s, base) for s in PROCESSES.values()],
        "links": [{"href": f"{base}/processes", "rel": "self", "type": "application/json"}],
    }


@router.get(
    "/processes/{processID}",
    summary="A process's description",
    response_model=ProcessDescription,
    response_model_by_alias=True,
    responses=problems(404),
)
def describe_process(processID: str, request: Request) -> dict[str, Any]:
    """The inputs (with their bounds) and outputs of a process."""
    spec = PROCESSES.get(processID)
    if spec is None:
        raise NoSuchProcessError(f"no process {processID!r}; there are {', '.join(PROCESSES)}")
    return description(spec, base_url(request))


_RESULTS_200 = {
    "description": "The results (a document, or with response 'raw' the output itself)",
    "content": {
        "application/json": {"schema": {"type": "object"}},
        GEOJSON: {"schema": {"type": "object"}},
        PNG: {"schema": {"type": "string", "format": "binary"}},
        GEOTIFF: {"schema": {"type": "string", "format": "binary"}},
    },
}
_CREATED_201 = {
    "description": "Accepted: the job runs asynchronously",
    "model": StatusInfo,
    "headers": {"Location": {"description": "the job's URL", "schema": {"type": "string"}}},
}
EXECUTION_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: _RESULTS_200,
    201: _CREATED_201,
    **problems(400, 401, 403, 404, 409, 413, 422, 429, 500),
}


def _execution_route(spec: ProcessSpec) -> None:
    body_type = Execute[spec.inputs]  # type: ignore[name-defined]

    async def endpoint(
        request: Request,
        body: body_type,
        settings: SettingsDep,
        store: StoreDep,
        owner: OwnerDep,
        prefer: Prefer = None,
        idempotency_key: IdempotencyKey = None,
    ) -> Response:
        return await execute(
            spec.id,
            body,
            request,
            settings=settings,
            store=store,
            owner=owner,
            prefer=prefer,
            idempotency_key=idempotency_key,
        )

    endpoint.__doc__ = (
        f"Run {spec.title.lower()}: synchronously (small inputs) or, with `Prefer: "
        "respond-async`, as a job (201 and Location)."
    )
    router.add_api_route(
        f"/processes/{spec.id}/execution",
        endpoint,
        methods=["POST"],
        summary=f"Execute {spec.id}",
        operation_id=f"execute_{spec.id.replace('-', '_')}",
        responses=EXECUTION_RESPONSES,
        response_class=Response,
        tags=["Processes"],
    )


for _spec in PROCESSES.values():
    _execution_route(_spec)


@router.post(
    "/processes/{processID}/execution",
    summary="Execute a process (unknown ids)",
    responses={**problems(404)},
    status_code=404,
)
def execute_unknown(processID: str) -> None:
    """Known processes have their own route above; any other id is answered 404."""
    raise NoSuchProcessError(f"no process {processID!r}; there are {', '.join(PROCESSES)}")
