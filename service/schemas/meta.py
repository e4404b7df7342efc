"""Models of the scenario list and the health check."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field


class EpisodePublic(BaseModel):
    """A vibration episode of a scenario (strains are imposed shear strain)."""

    start_strain: float
    end_strain: float
    intensity: float
    ramp_strain: float


class ScenarioPublic(BaseModel):
    """A registered run of the paper."""

    name: str
    description: str
    figure: str
    settings: dict[str, float | int | str] = Field(description="what this scenario sets")
    parameters: dict[str, float | int | str] = Field(description="resolved with the default preset")
    episodes: list[EpisodePublic]


class WorkerPublic(BaseModel):
    """One slot of the pool."""

    pid: int | None
    run_id: str | None


class HealthPublic(BaseModel):
    """Liveness and load."""

    status: Literal["ok", "degraded"]
    code_version: str
    backend: Literal["local", "dask"]
    workers: int
    busy: int
    max_busy_seen: int
    queued: int
    running: int
    worker_slots: list[WorkerPublic]
