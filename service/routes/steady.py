"""POST /steady and its figures."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Path
from fastapi.responses import FileResponse

from ..deps import SettingsDep
from ..schemas.steady import SteadyCreate, SteadyPublic
from ..services import steady as service

router = APIRouter(prefix="/steady", tags=["steady"])


@router.post("", response_model=SteadyPublic, summary="homogeneous steady states against strain rate")
def create_steady(body: SteadyCreate, settings: SettingsDep) -> SteadyPublic:
    return service.compute_steady(request=body, settings=settings)


@router.get(
    "/{key}/steady.{fmt}",
    response_class=FileResponse,
    summary="the figure of a steady-state request",
    responses={404: {"description": "unknown key"}, 200: {"content": {"image/png": {}, "image/svg+xml": {}}}},
)
def steady_figure(
    key: Annotated[str, Path(pattern=r"^[0-9a-f]{24}$")], fmt: Literal["png", "svg"], settings: SettingsDep
) -> FileResponse:
    path = service.steady_figure_path(key=key, fmt=fmt, settings=settings)
    return FileResponse(path, media_type="image/png" if fmt == "png" else "image/svg+xml")
