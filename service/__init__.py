"""The STZ gouge HTTP service: FastAPI app, run store, worker pool, web page.

The public names are loaded on first use, so worker processes that import
``stz_service.worker`` do not pay for FastAPI.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

__all__ = ["Settings", "create_app"]

if TYPE_CHECKING:
    from .app import create_app
    from .settings import Settings


def __getattr__(name: str):
    if name == "create_app":
        from .app import create_app

        return create_app
    if name == "Settings":
        from .settings import Settings

        return Settings
    raise AttributeError(f"module 'service' has no attribute {name!r}")
