"""GET /: the web page (plain HTML and JavaScript shipped in the package), and
its files under /static/."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException

STATIC = Path(__file__).resolve().parent.parent / "static"
#: The kinds of file the page is made of; nothing else in the folder is served.
PAGE_SUFFIXES = (".html", ".js", ".css", ".png", ".svg")


class PageFiles(StaticFiles):
    """The page's own files: those in ``service/static/`` (not below it) whose suffix is
    in :data:`PAGE_SUFFIXES`, listed at start.  The folder is also a Python package
    (so a wheel carries it); its ``__init__.py`` and caches are not served."""

    def __init__(self) -> None:
        super().__init__(directory=STATIC)
        self.names = frozenset(p.name for p in STATIC.iterdir() if p.is_file() and p.suffix in PAGE_SUFFIXES)

    async def get_response(self, path: str, scope):
        if path not in self.names:
            raise HTTPException(status_code=404, detail=f"no page file '{path[:100]}'")
        return await super().get_response(path, scope)


router = APIRouter(tags=["page"])


@router.get("/", response_class=FileResponse, include_in_schema=False)
def index() -> FileResponse:
    return FileResponse(STATIC / "index.html", media_type="text/html")
