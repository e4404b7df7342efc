"""The run specification: resolved once, carried as JSON, the same run as before."""

from __future__ import annotations

import json
import re
import sys

import numpy as np
import pytest

from stz_core import registry
from stz_core.cli import main
from stz_core.loading import VibrationEpisode
from stz_core.registry import ParameterError
from stz_core.run import run
from stz_core.scenarios import get
from stz_core.spec import ResolvedRun, RunSpec

TINY = {"n_cells": 16, "strain_end": 0.8, "output_interval": 0.05, "B": 0.37}
EXTRA = VibrationEpisode(0.65, 0.75, 1e-3, 0.02)


def _json(d: dict) -> dict:
    return json.loads(json.dumps(d, allow_nan=False))


@pytest.fixture
def resolve_calls(monkeypatch):
    """Count every call of the registry's resolve, under whatever name a loaded
    module imported it."""
    original = registry.resolve
    calls: list[tuple] = []

    def counting(*args, **kwargs):
        calls.append((args, kwargs))
        return original(*args, **kwargs)

    for mod in list(sys.modules.values()):
        if getattr(mod, "resolve", None) is original:
            monkeypatch.setattr(mod, "resolve", counting)
    return calls


def test_dict_forms_round_trip_through_json():
    spec = RunSpec("iv-medium-short", "calibrated", {"n_cells": 16, "rho_floor": 1e-9}, (EXTRA,))
    d = _json(spec.to_dict())
    assert RunSpec.from_dict(d) == spec and RunSpec.from_dict(d).to_dict() == d
    resolved = spec.resolve()
    rd = _json(resolved.to_dict())
    back = ResolvedRun.from_dict(rd)
    assert back == resolved
    assert back.to_dict() == rd
    # exactly: every float and the kind of every value survive
    for name, value in resolved.params.items():
        assert type(back.params[name]) is type(value) and back.params[name] == value
    assert back.loading.rho.times == resolved.loading.rho.times


def test_resolve_is_defaults_preset_scenario_then_overrides():
    r = RunSpec("r100-frictionless-unvibrated", "calibrated", {"rho": 1e-4}).resolve()
    preset = registry.PRESETS["calibrated"]
    assert r.params["xi0"] == 0.0 and r.params["strain_rate"] == 100.0  # the scenario's settings
    assert r.params["rho"] == 1e-4  # the override wins over the scenario's rho = 0
    assert all(r.params[k] == v for k, v in preset.items() if k not in ("xi0", "rho", "strain_rate"))
    assert r.loading.strain_rate.values == (100.0,) and r.loading.rho.values == (1e-4,)
    plain = RunSpec().resolve()
    assert plain.params == registry.DEFAULTS and plain.episodes == ()


def test_episodes_give_the_loading_by_hand():
    # iv-medium-short at 100/s: rho* 5e-4 from strain 0.5 to 0.6, ramped over 0.02;
    # the extra episode: 1e-3 from 0.65 to 0.75, ramped over 0.02; time = strain / 100
    r = RunSpec("iv-medium-short", None, TINY, (EXTRA,)).resolve()
    strains = [0.0, 0.5, 0.52, 0.58, 0.6, 0.65, 0.67, 0.73, 0.75]
    np.testing.assert_allclose(r.loading.rho.times, np.array(strains) / 100.0, rtol=1e-12, atol=0)
    assert r.loading.rho.values == (0.0, 0.0, 5e-4, 5e-4, 0.0, 0.0, 1e-3, 1e-3, 0.0)
    assert r.episodes == (*get("iv-medium-short").episodes, EXTRA)
    sc = get("iv-medium-short")
    assert r.loading == sc.loading(sc.params(None, TINY), (EXTRA,))


def test_run_of_the_resolved_form_is_bit_for_bit_the_former_call():
    sc = get("iv-medium-short")
    params = sc.params(None, TINY)
    before = run(params, sc.loading(params, (EXTRA,)))
    resolved = RunSpec("iv-medium-short", None, TINY, (EXTRA,)).resolve()
    now = run(resolved)
    carried = run(ResolvedRun.from_dict(_json(resolved.to_dict())))
    for r in (now, carried):
        assert r.params == before.params
        for name, values in before.series.items():
            np.testing.assert_array_equal(r.series[name], values, err_msg=name)
        np.testing.assert_array_equal(r.chi, before.chi)
    assert max(before.series["rho"]) == 1e-3  # the extra episode was in the run


def test_stz_run_resolves_once(tmp_path, resolve_calls):
    assert main(["run", "iv-medium-short", "--quiet", "--out", str(tmp_path / "r"),
                 "--set", "n_cells=16", "--set", "strain_end=0.7", "--set", "output_interval=0.05",
                 "--episode", "0.62:0.68:1e-3:0.02"]) == 0
    assert len(resolve_calls) == 1
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert max(summary["loading"]["rho"]["values"]) == 1e-3


def test_a_sweep_resolves_once_per_point_and_the_worker_not_at_all(tmp_path, monkeypatch, resolve_calls):
    from stz_core import sweep as sw

    payloads: list[dict] = []

    def in_process(args, workers, store, on_done):  # the pool's work, in this process
        for i, (d,) in enumerate(args):
            payloads.append(_json(d))  # what travels to a worker is plain JSON
            store(i, sw.compute_point(d))

    monkeypatch.setattr(sw, "_run_local", in_process)
    sw.sweep("r100-frictional-unvibrated", {"B": [0.2, 0.37]}, tmp_path / "sw",
             overrides={"n_cells": 16, "strain_end": 0.2, "output_interval": 0.05}, workers=1)
    assert len(resolve_calls) == 2
    assert [p["parameters"]["B"] for p in payloads] == [0.2, 0.37]
    before = len(resolve_calls)
    sw.compute_point(payloads[0])
    assert len(resolve_calls) == before


def test_a_service_job_resolves_once(tmp_path, resolve_calls):
    pytest.importorskip("fastapi")
    from stz_service.dispatcher import job_of
    from stz_service.runner import compute
    from stz_service.schemas.runs import RunCreate
    from stz_service.services.runs import submit_run
    from stz_service.settings import Settings
    from stz_service.store import Store

    class Wake:
        def wake(self) -> None:
            pass

    settings = Settings(data_dir=tmp_path / "data", workers=1)
    store = Store(tmp_path / "data" / "runs.sqlite")
    over = {"n_cells": 16, "strain_end": 0.7, "output_interval": 0.05}
    request = RunCreate.model_validate({"scenario": "iv-medium-short", "parameters": over})
    rec, created = submit_run(request=request, store=store, dispatcher=Wake(), settings=settings)
    assert created and len(resolve_calls) == 1
    stored = store.get(rec.id)  # read back through SQLite, as the dispatcher does
    result = compute(job_of(stored, tmp_path / "out", settings))
    assert len(resolve_calls) == 1
    store.close()
    ref = run(RunSpec("iv-medium-short", None, over).resolve())
    np.testing.assert_array_equal(result.series["shear_stress"], ref.series["shear_stress"])
    assert max(result.series["rho"]) == 5e-4  # the scenario's episode reached the worker


def test_a_store_from_before_the_resolved_run_is_upgraded(tmp_path):
    import sqlite3

    pytest.importorskip("fastapi")
    from stz_service.store import SCHEMA, Store

    path = tmp_path / "old.sqlite"
    old = sqlite3.connect(path)
    old.executescript(SCHEMA.replace(",\n    run TEXT", ""))
    old.close()
    store = Store(path)
    rec = store.insert(run_id="a" * 32, key="k", scenario=None, preset=None, request={},
                       params={"n_cells": 3}, code_version="x")
    assert rec.run is None
    d = RunSpec().resolve().to_dict()
    assert store.insert(run_id="b" * 32, key="k2", scenario=None, preset=None, request={},
                        params=d["parameters"], code_version="x", run=d).run == d
    store.close()


@pytest.mark.parametrize(
    ("mutate", "fragment"),
    [
        (lambda d: d["parameters"].pop("pressure"), "missing keys ['pressure']"),
        (lambda d: d["parameters"].update(bogus=1.0), "unknown keys ['bogus']"),
        (lambda d: d["parameters"].update(rho=-1.0), "'rho'"),
        (lambda d: d["parameters"].update(A=0.1, B=1.0), "mu0"),
        (lambda d: d["loading"]["rho"].update(values=["x"]), "must be numbers"),
        (lambda d: d["loading"]["rho"].update(values=[0.0, 1.0]), "equally many"),
        (lambda d: d.pop("episodes"), "missing keys ['episodes']"),
        (lambda d: d["spec"].update(overrides=[1]), "'overrides' must be a mapping"),
        (lambda d: d["episodes"].append({"start": 1}), "bad episode"),
    ],
)
def test_a_malformed_dict_form_is_refused_by_name(mutate, fragment):
    d = _json(RunSpec("r10-frictional-vibrated").resolve().to_dict())
    mutate(d)
    with pytest.raises(ParameterError, match=re.escape(fragment)):
        ResolvedRun.from_dict(d)


def test_bad_specifications_are_refused_by_name():
    with pytest.raises(ParameterError, match="unknown scenario"):
        RunSpec("r5-frictional-unvibrated").resolve()
    with pytest.raises(ParameterError, match="unknown preset"):
        RunSpec(None, "nope").resolve()
    with pytest.raises(ParameterError, match="overlap"):
        RunSpec("iv-medium-short", None, {}, (VibrationEpisode(0.55, 0.7, 1e-3),)).resolve()
    resolved = RunSpec(None, None, {"n_cells": 5, "strain_end": 0.01}).resolve()
    with pytest.raises(TypeError, match="pass no loading"):
        run(resolved, resolved.loading)


@pytest.mark.parametrize("scenario", [None, "iv-medium-short"])
def test_a_loading_that_never_reaches_strain_end_is_refused_on_strain_rate(tmp_path, scenario):
    pytest.importorskip("fastapi")
    from stz_service.schemas.runs import RunCreate
    from stz_service.services.errors import InvalidRequestError
    from stz_service.services.runs import resolve_request
    from stz_service.settings import Settings

    request = RunCreate.model_validate({"scenario": scenario, "parameters": {"strain_rate": 0.0}})
    with pytest.raises(InvalidRequestError, match="never reaches") as info:
        resolve_request(request=request, settings=Settings(data_dir=tmp_path))
    assert info.value.fields == ["parameters.strain_rate"]


def test_the_service_key_is_the_resolved_parameters_and_episodes(tmp_path):
    pytest.importorskip("fastapi")
    from stz_service.services.runs import request_key

    iv = RunSpec("iv-medium-short", None, {"n_cells": 16}).resolve()
    same_values = RunSpec(None, None, {**iv.params}).resolve()  # the same parameters, no episode
    assert same_values.params == iv.params
    key = request_key(resolved=_json(iv.to_dict()), version="v")
    explicit = RunSpec("iv-medium-short", "table1", {"n_cells": 16}).resolve()  # the default preset named
    assert key == request_key(resolved=explicit.to_dict(), version="v")
    assert key != request_key(resolved=same_values.to_dict(), version="v")
    assert key != request_key(resolved=iv.to_dict(), version="w")
