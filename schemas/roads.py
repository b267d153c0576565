"""The plain-REST road shortcut (``POST /v1/roads``) and the road graph document."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from delineate.schemas.processes import (
    Href,
    LineDetectorResolution,
    OperatingPoint,
    Resolution,
    RoadExtractionInputs,
)

DETECTORS = ("auto", "learned", "classic")

if TYPE_CHECKING:
    from delineate.core.graph import RoadGraph


class RoadsRequest(BaseModel):
    """``POST /v1/roads``: the road-extraction inputs with files as plain strings."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    image: str = Field(
        min_length=1, max_length=4096, description="Path under a data root, or an upload href."
    )
    images: list[str] = Field(default_factory=list, max_length=16)
    dem: str | None = Field(None, min_length=1, max_length=4096)
    dsm: str | None = Field(None, min_length=1, max_length=4096)
    reference: str | None = Field(None, min_length=1, max_length=4096)
    resolution: Resolution | None = None
    second_resolution: LineDetectorResolution | None = None
    operating_point: OperatingPoint = "balanced"
    detector: str = Field("auto", min_length=1, max_length=4096,
                          description="auto, learned, classic, or a model file (data root or upload).")
    views: Literal[1, 2, 4, 8] = Field(1, description="Learned detector: flips and quarter turns averaged.")

    def to_inputs(self) -> RoadExtractionInputs:
        """The equivalent road-extraction inputs (raises ``ValidationError`` as they do)."""

        def ref(value: str | None) -> Href | None:
            return None if value is None else Href(href=value)

        return RoadExtractionInputs(
            image=Href(href=self.image),
            images=[Href(href=v) for v in self.images],
            dem=ref(self.dem),
            dsm=ref(self.dsm),
            reference=ref(self.reference),
            resolution=self.resolution,
            second_resolution=self.second_resolution,
            operating_point=self.operating_point,
            detector=self.detector if self.detector in DETECTORS else Href(href=self.detector),
            views=self.views,
        )


class RoadGraphOut(BaseModel):
    """A road graph, or one of its layers, as RFC 7946 GeoJSON with the ``delineate`` member."""

    type: Literal["FeatureCollection"] = "FeatureCollection"
    features: list[dict[str, Any]]
    delineate: dict[str, Any] = Field(default_factory=dict)

    @classmethod
    def from_core(cls, graph: RoadGraph) -> RoadGraphOut:
        """The document :meth:`delineate.core.graph.RoadGraph.write_geojson` writes, as a model."""
        import json
        import tempfile
        from pathlib import Path

        with tempfile.TemporaryDirectory() as tmp:
            path = graph.write_geojson(Path(tmp) / "roads.geojson")
            return cls.model_validate(json.loads(path.read_text()))
