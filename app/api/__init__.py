"""The HTTP service (FastAPI): OGC API – Processes over Delineate's core."""

from delineate.app.api.main import create_app

__all__ = ["create_app"]
