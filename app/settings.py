"""Service configuration: environment variables with the ``DELINEATE_`` prefix.

Served through :func:`get_settings`, a cached dependency that tests override
(``app.dependency_overrides[get_settings] = lambda: Settings(...)``). Core code
never reads settings; it gets explicit arguments.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """What an operator can configure, each with its environment variable."""

    model_config = SettingsConfigDict(env_prefix="DELINEATE_", extra="ignore")

    data_dir: Path = Field(Path("./delineate-data"), description="Job store and job files.")
    data_roots: list[Path] = Field(default_factory=list,
                                   description="Folders whose files may be named as inputs by href.")
    max_upload_bytes: int = Field(2 * 1024**3, ge=1, description="Largest accepted upload.")
    max_pixels: int = Field(1_000_000_000, ge=1, description="Largest declared raster size.")


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process's settings, read once from the environment."""
    return Settings()
