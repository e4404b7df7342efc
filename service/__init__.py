"""The STZ gouge HTTP service: FastAPI app, run store, worker pool, web page."""

from .app import create_app
from .settings import Settings

__all__ = ["Settings", "create_app"]
