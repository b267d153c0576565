"""The HTTP service (FastAPI): OGC API – Processes over Delineate's core."""

from app.api.main import create_app

__all__ = ["create_app"]
