"""The editing API's edge: tracing and following requests, graph edits, versions, evaluation.

Points are ``[lon, lat]`` (WGS 84, RFC 7946 order). The image a tool works
on is given either as a file (``{"image": {"href": ...}}``, the same rules as
job inputs) or as a finished road job (``{"job": "<jobID>"}``: that job's
input image).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from delineate.schemas.processes import Href

Lon = Annotated[float, Field(ge=-180, le=180)]
Lat = Annotated[float, Field(ge=-90, le=90)]
LonLat = Annotated[tuple[Lon, Lat], Field(description="[lon, lat] in WGS 84")]
BaseVersion = Annotated[
    int | None,
    Field(
        None,
        ge=0,
        le=1_000_000_000,
        description="The version this edit was made on; 409 when the graph has moved on since.",
    ),
]
ElementId = Annotated[int, Field(ge=0, le=2**53, description="an edge_id or vertex_id of the graph")]


class _OnImage(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    image: Href | None = Field(None, description="The orthophoto (a path under a data root, or an upload).")
    job: str | None = Field(
        None, min_length=1, max_length=64, description="A finished road-extraction job: its input image."
    )

    @model_validator(mode="after")
    def _one_image(self) -> Any:
        if (self.image is None) == (self.job is None):
            raise ValueError("give either 'image' or 'job'")
        return self


class TraceRequest(_OnImage):
    """``POST /v1/trace``: the least-cost road through two or more points."""

    points: list[LonLat] = Field(min_length=2, max_length=100, description="Clicked points, in order.")
    resolution: float | None = Field(
        None, ge=0.1, le=100, description="Trace at this ground resolution, metres (default: the image's)."
    )


class FollowRequest(_OnImage):
    """``POST /v1/follow``: follow a road from a seed until the road is lost."""

    seed: LonLat = Field(description="A point on the road.")
    towards: LonLat | None = Field(None, description="A point ahead along the road (gives the direction).")
    direction_deg: float | None = Field(
        None, ge=-360, le=360, description="Or the direction as an azimuth, degrees clockwise from north."
    )
    max_length: float = Field(2000.0, ge=10, le=5000, description="Stop after this many metres.")

    @model_validator(mode="after")
    def _one_direction(self) -> Any:
        if (self.towards is None) == (self.direction_deg is None):
            raise ValueError("give either 'towards' or 'direction_deg'")
        return self


class _Edit(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    base_version: BaseVersion = None


class AddEdge(_Edit):
    """A new road through the points (traced on the job's image, or straight), noded into the graph."""

    action: Literal["add_edge"]
    points: list[LonLat] = Field(min_length=2, max_length=200)
    trace: bool = Field(True, description="Trace the road between the points on the image (else straight).")


class DeleteEdge(_Edit):
    """Delete an edge (and vertices left without an edge)."""

    action: Literal["delete_edge"]
    edge_id: ElementId


class MoveVertex(_Edit):
    """Move a vertex; its edges' ends follow."""

    action: Literal["move_vertex"]
    vertex_id: ElementId
    to: LonLat


class Join(_Edit):
    """Join two vertices with a new edge (straight, or traced on the image)."""

    action: Literal["join"]
    a: ElementId
    b: ElementId
    trace: bool = Field(False, description="Trace the road between the two vertices (else straight).")


class SplitEdge(_Edit):
    """Split an edge at its point nearest to `at` (a new vertex there)."""

    action: Literal["split_edge"]
    edge_id: ElementId
    at: LonLat


GraphEdit = Annotated[AddEdge | DeleteEdge | MoveVertex | Join | SplitEdge, Field(discriminator="action")]


class UndoRequest(BaseModel):
    """``POST /jobs/{id}/graph/undo`` (the body is optional)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    base_version: BaseVersion = None


class EvaluateRequest(BaseModel):
    """``POST /jobs/{id}/graph/evaluate`` (the body is optional)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    reference: Href | None = Field(None, description="Reference road lines (default: the job's reference).")
    dont_evaluate: Href | None = Field(None, description="Polygons left out of the evaluation.")
    version: int | None = Field(None, ge=0, le=1_000_000_000, description="Default: the current version.")
    tolerance: float = Field(8.0, gt=0, le=1000, description="Buffer half-width in metres.")
    apls_snap: float = Field(4.0, gt=0, le=1000, description="APLS control-point snap distance, metres.")


class LineGeometry(BaseModel):
    """A GeoJSON LineString (lon/lat)."""

    type: Literal["LineString"]
    coordinates: list[list[float]]


class LineFeature(BaseModel):
    """A GeoJSON Feature with a LineString: what ``/v1/trace`` and ``/v1/follow`` answer."""

    type: Literal["Feature"]
    geometry: LineGeometry
    properties: dict[str, Any]


class VersionInfo(BaseModel):
    """One version of a job's graph."""

    version: int
    action: str = Field(description="original, add_edge, delete_edge, move_vertex, join, split_edge, undo")
    created: str | None
    edges: int
    detail: dict[str, Any] = Field(default_factory=dict)


class GraphVersions(BaseModel):
    """The caller's versions of a job's graph; ``current`` is the one ``GET /graph`` returns."""

    versions: list[VersionInfo]
    current: int


class EditResult(BaseModel):
    """The version an edit (or undo) made, and the graph at it."""

    version: int
    graph: dict[str, Any]
