"""Service configuration: environment variables with the ``DELINEATE_`` prefix.

Served through :func:`get_settings`, a cached dependency that tests override
(``delineate.app.dependency_overrides[get_settings] = lambda: Settings(...)``). Core code
never reads settings; it gets explicit arguments.

Lists (``DELINEATE_DATA_ROOTS``, ``DELINEATE_API_KEYS``) are given as a JSON
array or as comma-separated text: ``DELINEATE_API_KEYS=key-one,key-two``.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict


def _split_list(value: Any) -> Any:
    """A JSON array or comma-separated text as a list; anything else unchanged."""
    if not isinstance(value, str):
        return value
    text = value.strip()
    if text.startswith("["):
        return json.loads(text)
    return [part.strip() for part in text.split(",") if part.strip()]


class Settings(BaseSettings):
    """What an operator can configure, each with its environment variable."""

    model_config = SettingsConfigDict(env_prefix="DELINEATE_", extra="ignore")

    data_dir: Path = Field(Path("./delineate-data"), description="Job store and job files.")
    data_roots: Annotated[list[Path], NoDecode] = Field(
        default_factory=list, description="Folders whose files may be named as inputs by href."
    )
    max_upload_bytes: int = Field(2 * 1024**3, ge=1, description="Largest accepted upload.")
    max_pixels: int = Field(1_000_000_000, ge=1, description="Largest declared raster size.")
    max_vector_bytes: int = Field(256 * 1024**2, ge=1, description="Largest vector input file.")

    # -- security
    api_keys: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="Accepted API keys (header X-API-Key); none: the server binds loopback only.",
    )

    public_url: str | None = Field(
        None,
        pattern=r"^https?://[^/?#\s]+(/[^?#\s]*)?$",
        description="The service's public base URL (e.g. https://roads.example.org/api), used in every link "
        "and Location; default: taken from the request, whose Host must then be allowed.",
    )
    allowed_hosts: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="Host names a request may name in its Host header when public_url is not set "
        "(besides loopback names and the address the request came in on); '*' allows any.",
    )
    cors_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=lambda: ["*"],
        description="Origins whose web pages may call the API (CORS; the key goes in X-API-Key, no "
        "cookies are used); '*' any, an empty list none.",
    )
    callback_allow_hosts: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="Callback hosts (names, addresses or CIDR networks) allowed although private or "
        "loopback, for on-premises use; other callbacks go to public addresses only.",
    )

    # -- jobs
    database_url: str | None = Field(
        None, description="postgresql://… for a shared PostgreSQL job store; default: SQLite in data_dir."
    )
    executor: str = Field(
        "local", description="'local' (a process pool) or tcp://host:port of a Dask scheduler."
    )
    workers: int = Field(2, ge=0, le=256, description="Local worker processes (or Dask job slots).")
    max_queue: int = Field(200, ge=1, description="Accepted + running jobs beyond which submissions get 429.")
    job_timeout_s: float = Field(3600.0, gt=0, description="Longest run time of a job.")
    lease_s: float = Field(30.0, gt=0, description="A running job's lease; a worker renews it at a third.")
    max_attempts: int = Field(
        2, ge=1, le=10, description="Runs of a job whose worker died, before it is marked failed."
    )
    poll_s: float = Field(0.2, gt=0, le=10, description="How often an idle worker looks for a job.")
    cancel_grace_s: float = Field(10.0, gt=0, description="Time a stopped job gets before its worker exits.")
    sync_timeout_s: float = Field(
        600.0, gt=0, description="A synchronous execution waits this long for its job, then answers 201."
    )
    tile_px: int = Field(1024, ge=128, le=8192, multiple_of=8, description="LD tile size of a job.")
    callback_attempts: int = Field(6, ge=1, le=20, description="Deliveries tried per callback.")
    callback_backoff_s: float = Field(2.0, gt=0, description="First retry delay; doubles each attempt.")
    upload_ttl_s: float = Field(7 * 86400.0, gt=0, description="Unused uploads are removed after this.")
    job_ttl_s: float = Field(
        30 * 86400.0, gt=0,
        description="Finished jobs (their record, files and edits) are removed this long after they ended.",
    )

    @field_validator("data_roots", "api_keys", "allowed_hosts", "cors_origins", "callback_allow_hosts",
                     mode="before")
    @classmethod
    def _lists(cls, value: Any) -> Any:
        return _split_list(value)

    @property
    def dask(self) -> bool:
        """Whether jobs run on a Dask cluster."""
        return self.executor.startswith(("tcp://", "tls://", "inproc://", "ucx://"))


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process's settings, read once from the environment."""
    return Settings()
