"""Scenarios, the registry and health."""

from __future__ import annotations

from dataclasses import asdict

from stz_core.registry import DEFAULT_PRESET, REGISTRY
from stz_core.scenarios import SCENARIOS

from ..dispatcher import Dispatcher
from ..schemas.meta import EpisodePublic, HealthPublic, ScenarioPublic, WorkerPublic
from ..schemas.parameters import ParametersPublic, parameter_public, presets_public
from ..store import Store
from .versions import code_version


def scenarios() -> list[ScenarioPublic]:
    """Every registered scenario, resolved with the default preset."""
    return [
        ScenarioPublic(
            name=s.name,
            description=s.description,
            figure=s.figure,
            settings=dict(s.settings),
            parameters=s.params(),
            episodes=[EpisodePublic(**asdict(e)) for e in s.episodes],
        )
        for s in SCENARIOS.values()
    ]


def parameters() -> ParametersPublic:
    """The registry and the presets."""
    return ParametersPublic(
        parameters=[parameter_public(p) for p in REGISTRY.values()],
        presets=presets_public(),
        default_preset=DEFAULT_PRESET,
    )


def health(*, store: Store, dispatcher: Dispatcher) -> HealthPublic:
    """Liveness and load."""
    pool = dispatcher.pool
    info = pool.worker_info()
    ok = dispatcher.alive() and dispatcher.error is None
    return HealthPublic(
        status="ok" if ok else "degraded",
        code_version=code_version(),
        backend=pool.kind,
        workers=pool.n,
        busy=sum(1 for _, r in info if r is not None),
        max_busy_seen=pool.max_busy_seen,
        queued=store.count("queued"),
        running=store.count("running"),
        worker_slots=[WorkerPublic(pid=p, run_id=r) for p, r in info],
    )
