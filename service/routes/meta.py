"""GET /health, /scenarios, /parameters."""

from __future__ import annotations

from fastapi import APIRouter

from ..deps import DispatcherDep, StoreDep
from ..schemas.meta import HealthPublic, ScenarioPublic
from ..schemas.parameters import ParametersPublic
from ..services import meta

router = APIRouter(tags=["meta"])


@router.get("/health", response_model=HealthPublic, summary="liveness and load")
def health(store: StoreDep, dispatcher: DispatcherDep) -> HealthPublic:
    return meta.health(store=store, dispatcher=dispatcher)


@router.get("/scenarios", response_model=list[ScenarioPublic], summary="the paper's registered runs")
def scenarios() -> list[ScenarioPublic]:
    return meta.scenarios()


@router.get("/parameters", response_model=ParametersPublic, summary="the parameter registry and the presets")
def parameters() -> ParametersPublic:
    return meta.parameters()
