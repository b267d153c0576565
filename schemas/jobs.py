"""Documents of the OGC API – Processes edge: links, capabilities, processes, jobs, uploads."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

JobStatus = Literal["accepted", "running", "successful", "failed", "dismissed"]
JOB_STATUSES: tuple[str, ...] = ("accepted", "running", "successful", "failed", "dismissed")
FINISHED: frozenset[str] = frozenset({"successful", "failed", "dismissed"})


def _is_none(value: object) -> bool:
    return value is None


class Link(BaseModel):
    """A web link (OGC ``link.yaml``); members without a value are left out, not ``null``."""

    href: str
    rel: str | None = Field(None, exclude_if=_is_none)
    type: str | None = Field(None, exclude_if=_is_none)
    title: str | None = Field(None, exclude_if=_is_none)


class LandingPage(BaseModel):
    """The landing page."""

    title: str
    description: str
    links: list[Link]


class ProblemType(BaseModel):
    """A problem type of the service: the ``type`` of its problem+json answers."""

    type: str
    title: str
    status: int = Field(description="the HTTP status a problem of this type usually has")
    description: str


class Conformance(BaseModel):
    """The conformance classes the service implements."""

    conformsTo: list[str]


class ProcessSummary(BaseModel):
    """A process in the list."""

    id: str
    title: str
    description: str
    version: str
    keywords: list[str] = Field(default_factory=list)
    jobControlOptions: list[str]
    outputTransmission: list[str]
    links: list[Link]


class ProcessList(BaseModel):
    """Every process."""

    processes: list[ProcessSummary]
    links: list[Link]


class InputDescription(BaseModel):
    """One input of a process (OGC ``inputDescription.yaml``)."""

    model_config = ConfigDict(populate_by_name=True)

    title: str
    description: str
    minOccurs: int = 1
    maxOccurs: int | Literal["unbounded"] = 1
    schema_: dict[str, Any] = Field(alias="schema")


class OutputDescription(BaseModel):
    """One output of a process (OGC ``outputDescription.yaml``)."""

    model_config = ConfigDict(populate_by_name=True)

    title: str
    description: str
    schema_: dict[str, Any] = Field(alias="schema")


class ProcessDescription(ProcessSummary):
    """A process with its inputs and outputs."""

    inputs: dict[str, InputDescription]
    outputs: dict[str, OutputDescription]


class StageInfo(BaseModel):
    """Progress of one stage of a job."""

    stage: str
    progress: int = Field(ge=0, le=100)
    message: str = ""


class StatusInfo(BaseModel):
    """A job's status (OGC ``statusInfo.yaml``), with the stages it went through."""

    jobID: str
    processID: str
    type: Literal["process"] = "process"
    status: JobStatus
    message: str | None = None
    created: str | None = None
    started: str | None = None
    finished: str | None = None
    updated: str | None = None
    progress: int | None = Field(None, ge=0, le=100)
    attempts: int = 0
    stages: list[StageInfo] = Field(default_factory=list)
    links: list[Link] = Field(default_factory=list)


class JobList(BaseModel):
    """A page of jobs, newest first."""

    jobs: list[StatusInfo]
    numberMatched: int
    links: list[Link]


class UploadInfo(BaseModel):
    """A stored upload: give its ``href`` as a file input."""

    id: str
    href: str
    filename: str
    size: int
    created: str


class Product(BaseModel):
    """A display product of a job (a picture or a layer the viewer draws)."""

    href: str
    type: str
    title: str
    bbox: list[float] | None = Field(
        None, min_length=4, max_length=4, description="west, south, east, north (degrees) of a picture"
    )


class ProductList(BaseModel):
    """A job's display products by name (image, mask, segs, reference, evaluation, gpkg, ...)."""

    products: dict[str, Product]
