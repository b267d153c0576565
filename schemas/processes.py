"""The inputs of the service's processes, with the bounds of core's parameter dataclasses.

Each process has one pydantic model of its inputs; the OGC process
description (``GET /processes/{id}``) and the OpenAPI request bodies are made
from these models, and the job functions receive them validated. Files are
given by reference, ``{"href": "..."}``: a path (or ``file://`` URL) under
one of the server's data roots, or the ``href`` an upload returned.
"""

from __future__ import annotations

import base64
import json
from typing import Annotated, Any, Generic, Literal, TypeVar

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    HttpUrl,
    StrictInt,
    WithJsonSchema,
    field_validator,
    model_validator,
)

from delineate.core.stages import Stage

#: core's bounds, repeated here so that the API process does not import the algorithms
#: (tests/app/service/test_service_api.py checks that they agree with core.roads)
RESOLUTION_RANGE_M = (1.0, 8.0)
#: the line detector's (the classic detector's LD resolutions, and the second resolution's)
LINE_DETECTOR_RANGE_M = (2.0, 8.0)
OPERATING_POINTS = ("conservative", "balanced", "complete")
#: core.stereo's bounds of a fixed number of matches N (StereoParams.n_matches)
STEREO_MATCHES_RANGE = (1, 100_000)

#: Media types of the files the processes read and write.
GEOTIFF = "image/tiff; application=geotiff"
GEOJSON = "application/geo+json"
JSON = "application/json"
PNG = "image/png"
ONNX = "application/onnx"

OperatingPoint = Literal["conservative", "balanced", "complete"]
Detector = Literal["auto", "learned", "classic"]


#: The members of an OGC qualified input value, ``{"value": ..., "mediaType": ...}``.
QUALIFIED_VALUE_KEYS = frozenset({"value", "mediaType", "encoding", "schema"})
#: Longest href that is not a ``data:`` URL (an inline file, see :func:`inline_file`).
MAX_HREF_CHARS = 4096
#: Longest ``data:`` URL: an inline file of up to about 48 MiB (base64).
MAX_DATA_URL_CHARS = 64 * 1024**2


class Href(BaseModel):
    """A file by reference (OGC qualified input value ``{"href": ..., "type": ...}``)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    href: str = Field(
        min_length=1,
        max_length=MAX_DATA_URL_CHARS,
        description="A path or file:// URL under a data root, an upload's href, or the file itself as a "
        "data: URL (RFC 2397, base64).",
    )
    type: str | None = Field(None, max_length=200, description="Media type (informative).")

    @field_validator("href")
    @classmethod
    def _not_too_long(cls, value: str) -> str:
        if len(value) > MAX_HREF_CHARS and not value.startswith("data:"):
            raise ValueError(f"an href has at most {MAX_HREF_CHARS} characters")
        return value


def inline_file(value: Any) -> Any:
    """A file input given inline, as an href that holds it; anything else unchanged.

    OGC's inline form ``{"value": ..., "mediaType": ..., "encoding": ...}`` becomes a base64
    ``data:`` URL (a JSON value, GeoJSON, is encoded as its text first).
    """
    if not (isinstance(value, dict) and "value" in value and set(value) <= QUALIFIED_VALUE_KEYS):
        return value
    data, media_type = value["value"], value.get("mediaType")
    if not isinstance(media_type, str) or not media_type or any(c in media_type for c in ",\r\n"):
        raise ValueError("a file given inline needs its mediaType")
    if isinstance(data, dict | list):
        text = base64.b64encode(json.dumps(data, allow_nan=False).encode()).decode("ascii")
    elif isinstance(data, str) and value.get("encoding", "base64") in ("base64", "binary"):
        text = "".join(data.split())
    else:
        raise ValueError("a file given inline is base64 text (encoding base64) or a JSON value")
    return {"href": f"data:{media_type};base64,{text}", "type": media_type}


def unwrap_qualified(value: Any) -> Any:
    """A literal input given as an OGC qualified value (``{"value": 4}``) as the value itself."""
    if isinstance(value, dict) and "value" in value and set(value) <= QUALIFIED_VALUE_KEYS:
        return value["value"]
    return value


class _Inputs(BaseModel):
    # NaN and ±Infinity (which Python's JSON reader accepts) are not numbers a process takes
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _qualified_values(cls, data: Any) -> Any:
        # OGC API – Processes lets a literal input be a bare value or {"value": ..., "mediaType": ...}
        if not isinstance(data, dict):
            return data
        # and a file by reference ({"href": ...}) or inline ({"value": ..., "mediaType": ...})
        files = {name for name, field in cls.model_fields.items()
                 if isinstance(field.json_schema_extra, dict) and "x-media-type" in field.json_schema_extra}

        def one(key: str, value: Any) -> Any:
            if key not in files:
                return unwrap_qualified(value)
            if isinstance(value, list):
                return [inline_file(v) for v in value]
            return inline_file(value)

        return {key: one(key, value) for key, value in data.items()}

    def hrefs(self) -> list[tuple[str, Href]]:
        """Every file input as ``(name, href)`` (``images[2]`` for list items)."""
        out: list[tuple[str, Href]] = []
        for name in type(self).model_fields:
            value = getattr(self, name)
            if isinstance(value, Href):
                out.append((name, value))
            elif isinstance(value, list):
                out.extend((f"{name}[{i}]", v) for i, v in enumerate(value) if isinstance(v, Href))
        return out


Resolution = Annotated[float, Field(ge=RESOLUTION_RANGE_M[0], le=RESOLUTION_RANGE_M[1])]
LineDetectorResolution = Annotated[float, Field(ge=LINE_DETECTOR_RANGE_M[0], le=LINE_DETECTOR_RANGE_M[1])]
#: "auto" or a fixed N; "auto" as a one-value enum (not JSON Schema's const): a process
#: description's schemas are OpenAPI 3.0's
MatchCount = (Annotated[Literal["auto"], WithJsonSchema({"type": "string", "enum": ["auto"]})]
              | Annotated[StrictInt, Field(ge=STEREO_MATCHES_RANGE[0], le=STEREO_MATCHES_RANGE[1])])


class RoadExtractionInputs(_Inputs):
    """Inputs of ``road-extraction``: LD → SF → SNL, plus HRA when a DEM is given."""

    image: Href = Field(
        description="The orthophoto (GeoTIFF/COG with a CRS, 1–4 bands).",
        json_schema_extra={"x-media-type": GEOTIFF},
    )
    images: list[Href] = Field(
        default_factory=list,
        max_length=16,
        description="More orthophotos of the same ground (used by the 3-D refinement; needs dem).",
        json_schema_extra={"x-media-type": GEOTIFF},
    )
    dem: Href | None = Field(
        None,
        description="Digital elevation model: adds the 3-D refinement (HRA).",
        json_schema_extra={"x-media-type": GEOTIFF},
    )
    dsm: Href | None = Field(
        None,
        description="Digital surface model (canopy and buildings; needs dem).",
        json_schema_extra={"x-media-type": GEOTIFF},
    )
    reference: Href | None = Field(
        None,
        description="Reference road lines: the report gets the scores.",
        json_schema_extra={"x-media-type": GEOJSON},
    )
    detector: Detector | Href = Field(
        "auto",
        description="Road evidence: auto (the learned model for images of 1.5 m or finer, else the "
        "classic line detector), learned, classic, or an ONNX road model file.",
        json_schema_extra={"x-media-type": ONNX},
    )
    resolution: Resolution | None = Field(
        None, description="LD ground resolution, metres per pixel (1–8 with the learned detector, 2–8 with "
        "the classic one); default 1 with the learned detector, 4 with the classic one."
    )
    views: Literal[1, 2, 4, 8] = Field(
        1, description="Learned detector: flips and quarter turns of each tile its probability is averaged "
        "over; 8 is the better evidence, about seven times slower than 1."
    )
    operating_point: OperatingPoint = Field("balanced", description="Trade completeness for correctness.")
    augmented: bool = Field(True, description="The augmented linker (focused search along dead ends).")
    second_resolution: LineDetectorResolution | None = Field(
        None, description="Also delineate at this resolution (conservative) and superimpose."
    )
    dem_units: Literal["m", "ft", "us-ft"] | None = Field(
        None, description="Vertical unit of the DEM and DSM (needs dem); default from their CRS."
    )

    @model_validator(mode="after")
    def _together(self) -> RoadExtractionInputs:
        if self.dem is None and (self.dsm is not None or self.images or self.dem_units is not None):
            raise ValueError("dsm, dem_units and images are used by the 3-D refinement: give dem too")
        if self.second_resolution is not None and self.second_resolution == self.resolution:
            raise ValueError("second_resolution must differ from resolution")
        if self.second_resolution is not None and self.detector not in ("auto", "classic"):
            raise ValueError("second_resolution applies to the classic detector")
        classic = self.detector == "classic" or self.second_resolution is not None
        if classic and self.resolution is not None and self.resolution < LINE_DETECTOR_RANGE_M[0]:
            raise ValueError(f"the classic line detector works at {LINE_DETECTOR_RANGE_M[0]:g}–"
                             f"{LINE_DETECTOR_RANGE_M[1]:g} m per pixel, got resolution {self.resolution:g}")
        return self


class StereoMatchingInputs(_Inputs):
    """Inputs of ``stereo-matching``: certified correspondences and a dense disparity."""

    left: Href = Field(
        description="Left image of the pair (a CRS is not needed).",
        json_schema_extra={"x-media-type": GEOTIFF, "x-crs": False},
    )
    right: Href = Field(
        description="Right image of the pair.", json_schema_extra={"x-media-type": GEOTIFF, "x-crs": False}
    )
    fundamental: list[float] | None = Field(
        None,
        min_length=9,
        max_length=9,
        description="Fundamental matrix, row by row (9 numbers; x_rightᵀ F x_left = 0). When absent the pair "
        "is taken as rectified (conjugates on the same row) and F is estimated from the matches.",
    )
    dense: bool = Field(True, description="Also compute the dense disparity.")
    matches: MatchCount = Field(
        "auto",
        description="N, the initial matches sought in order of increasing ambiguity; auto: one per "
        "candidate that passes the uniqueness test, so N follows the pair's area and texture.",
    )


class EvaluationInputs(_Inputs):
    """Inputs of ``evaluation``: a derived road network scored against a reference."""

    derived: Href = Field(description="Derived road lines.", json_schema_extra={"x-media-type": GEOJSON})
    reference: Href = Field(description="Reference road lines.", json_schema_extra={"x-media-type": GEOJSON})
    dont_evaluate: Href | None = Field(
        None,
        description="Polygons left out of the evaluation.",
        json_schema_extra={"x-media-type": GEOJSON, "x-polygons": True},
    )
    tolerance: float = Field(8.0, gt=0, le=1000, description="Buffer half-width in metres.")
    apls_snap: float = Field(4.0, gt=0, le=1000, description="APLS control-point snap distance, metres.")


class OutputFormat(BaseModel):
    """The format asked of an output (OGC ``format.yaml``); each output has one media type."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    mediaType: str | None = Field(None, max_length=200)
    encoding: str | None = Field(None, max_length=100)
    schema_: str | dict[str, Any] | None = Field(None, alias="schema")


class OutputSpec(BaseModel):
    """How one output is returned."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, populate_by_name=True)

    transmissionMode: Literal["value", "reference"] | None = Field(
        None, description="Inline value (a picture as base64) or a link (default: JSON inline, pictures "
        "by link)."
    )
    format: OutputFormat | None = Field(None, description="The output's media type (it has one).")


class Subscriber(BaseModel):
    """Completion callbacks (OGC ``subscriber``): POSTed, retried with back-off."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    successUri: HttpUrl | None = Field(None, description="Gets the results document.")
    inProgressUri: HttpUrl | None = Field(None, description="Gets the status when the job starts.")
    failedUri: HttpUrl | None = Field(None, description="Gets the status when the job fails.")


I = TypeVar("I", bound=_Inputs)  # noqa: E741


class Execute(BaseModel, Generic[I]):
    """An execute request (OGC API – Processes Part 1, ``execute.yaml``)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    inputs: I
    outputs: dict[str, OutputSpec] | None = Field(None, description="Outputs to return (default: all).")
    response: Literal["document", "raw"] = Field(
        "document", description="A results document, or the one requested output as is."
    )
    subscriber: Subscriber | None = None


class ProcessSpec(BaseModel):
    """A process, declared once: inputs model, outputs, progress stages and the runner.

    ``stages`` gives, in order, the share of the job's progress bar (percent from, to) that
    each stage fills; ``runner`` names the worker's function as ``"module:function"``
    (imported only in the worker, so that the API process never loads the algorithms).
    """

    model_config = ConfigDict(arbitrary_types_allowed=True)

    id: str
    title: str
    description: str
    inputs: type[_Inputs]
    outputs: dict[str, dict[str, Any]]
    stages: dict[str, tuple[int, int]]
    runner: str
    keywords: list[str] = Field(default_factory=list)


PROCESSES: dict[str, ProcessSpec] = {
    p.id: p
    for p in (
        ProcessSpec(
            id="road-extraction",
            title="Road extraction",
            description="The road network of an orthophoto as a topological graph: linear delineation (MASK, "
            "minimum spanning forest, RPATHS), the semantic filter and the semantic network "
            "linker; with a DEM, the high-resolution 3-D analysis.",
            inputs=RoadExtractionInputs,
            keywords=["roads", "orthophoto", "LD", "SNL", "HRA"],
            runner="delineate.app.jobs.processes:run_road_extraction",
            stages={
                # the learned detector's tiles come first; a classic job starts at LD's band
                Stage.DETECTION: (2, 30),
                Stage.LD_TILES: (30, 60),
                Stage.LD_TILES_SECOND: (60, 70),
                Stage.LINKING: (70, 85),
                Stage.REFINE_3D: (85, 92),
                Stage.EVALUATION: (92, 95),
                Stage.WRITING: (95, 100),
            },
            outputs={
                "roads": {
                    "title": "Roads",
                    "mediaType": GEOJSON,
                    "description": "The road graph's edges, RFC 7946 GeoJSON: a LineString per edge, list "
                    "values as comma-separated text (a Shapefile or a CSV takes them). The graph with its "
                    "vertices in one file: GET /jobs/{jobId}/graph.",
                },
                "vertices": {
                    "title": "Road vertices",
                    "mediaType": GEOJSON,
                    "description": "The road graph's vertices (intersections and road ends): a Point each, "
                    "with vertex_id and degree; the edges' from and to name them.",
                },
                "report": {
                    "title": "Report",
                    "mediaType": JSON,
                    "description": "Counts, timings, parameters, and scores with a reference.",
                },
                "overlay": {
                    "title": "Overlay picture",
                    "mediaType": PNG,
                    "description": "The roads drawn on the image.",
                },
                "ribbons": {
                    "title": "Road ribbons",
                    "mediaType": GEOJSON,
                    "description": "With a DEM: the 3-D road ribbons (position and width).",
                },
            },
        ),
        ProcessSpec(
            id="stereo-matching",
            title="Stereo matching",
            description="Certified correspondences between two images (wavelet features, uniqueness, "
            "mutual matches, scene overlay, epipolar and Mahalanobis filters) and a dense "
            "disparity.",
            inputs=StereoMatchingInputs,
            keywords=["stereo", "matching", "disparity"],
            runner="delineate.app.jobs.processes:run_stereo_matching",
            stages={Stage.MATCHING: (2, 90), Stage.WRITING: (90, 100)},
            outputs={
                "matches": {
                    "title": "Matches",
                    "mediaType": JSON,
                    "description": "The matches.json document.",
                },
                "disparity": {
                    "title": "Disparity",
                    "mediaType": GEOTIFF,
                    "description": "Dense disparity (when dense).",
                },
                "overlay": {
                    "title": "Overlay picture",
                    "mediaType": PNG,
                    "description": "The matches drawn on the pair.",
                },
            },
        ),
        ProcessSpec(
            id="evaluation",
            title="Evaluation",
            description="Completeness, correctness, quality, APLS, junctions and centre-line offset of a "
            "derived road network against a reference.",
            inputs=EvaluationInputs,
            keywords=["evaluation", "APLS", "completeness", "correctness"],
            runner="delineate.app.jobs.processes:run_evaluation",
            stages={Stage.EVALUATION: (2, 90), Stage.WRITING: (90, 100)},
            outputs={
                "report": {"title": "Report", "mediaType": JSON, "description": "The evaluation report."},
                "pieces": {
                    "title": "TP/FP/FN pieces",
                    "mediaType": GEOJSON,
                    "description": "The matched and unmatched pieces: lines with class (TP, FP, FN), side "
                    "and length_m.",
                },
                "overlay": {
                    "title": "Overlay picture",
                    "mediaType": PNG,
                    "description": "TP green, FP red, FN blue.",
                },
            },
        ),
    )
}

#: Outputs returned inline (as values) unless a request asks for a link.
INLINE_BY_DEFAULT = frozenset({JSON, GEOJSON})
