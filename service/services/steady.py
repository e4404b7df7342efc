"""Steady states: computed at once (they take about a second), cached with their figure."""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import numpy as np

from stz_core.io import write_json
from stz_core.registry import ParameterError
from stz_core.steady import CASES, as_rows, default_rates, steady_curves, steady_params

from ..schemas.parameters import overrides_dict
from ..schemas.steady import RateRange, SteadyCreate, SteadyPoint, SteadyPublic
from ..settings import Settings
from .errors import InvalidRequestError, NotFoundError
from .runs import _fields_of
from .versions import code_version

KEY = re.compile(r"^[0-9a-f]{24}$")
FORMATS = ("png", "svg")


def _rates(request: SteadyCreate) -> np.ndarray:
    r = request.rates
    if r is None:
        return default_rates()
    if isinstance(r, RateRange):
        return np.geomspace(r.start, r.stop, r.count)
    return np.asarray(r, dtype=float)


def compute_steady(*, request: SteadyCreate, settings: Settings) -> SteadyPublic:
    """Steady states of the requested cases, and their figure (cached by request)."""
    from stz_core.plotting import steady_figure

    try:
        params = steady_params(request.preset, overrides_dict(request.parameters))
    except ParameterError as exc:
        raise InvalidRequestError(str(exc), [f"parameters.{n}" for n in _fields_of(str(exc))]) from None
    rates = _rates(request)
    cases = list(dict.fromkeys(request.cases or CASES))
    blob = json.dumps(
        {"p": params, "rates": rates.tolist(), "cases": cases, "v": code_version()}, sort_keys=True
    )
    key = hashlib.sha256(blob.encode()).hexdigest()[:24]
    folder = settings.steady_dir / key
    cached = folder / "steady.json"
    if cached.is_file():
        rows = json.loads(cached.read_text())["points"]
    else:
        rows = as_rows(steady_curves(params, rates, cases))
        folder.mkdir(parents=True, exist_ok=True)
        title = f"p = {float(params['pressure']) / 1e6:g} MPa"
        for fmt in FORMATS:
            tmp = folder / f".steady.{fmt}.tmp.{fmt}"
            steady_figure(tmp, rows, title)
            tmp.replace(folder / f"steady.{fmt}")
        write_json(cached, {"points": rows})
    return SteadyPublic(
        key=key,
        pressure=float(params["pressure"]),
        points=[SteadyPoint(**r) for r in rows],
        figures={fmt: f"/steady/{key}/steady.{fmt}" for fmt in FORMATS},
    )


def steady_figure_path(*, key: str, fmt: str, settings: Settings) -> Path:
    """A cached steady-state figure."""
    path = settings.steady_dir / key / f"steady.{fmt}" if KEY.match(key) and fmt in FORMATS else None
    if path is None or not path.is_file():
        raise NotFoundError(f"no steady-state figure '{key}'")
    return path
