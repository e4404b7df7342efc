"""Caller mistakes and calls out of order: each is refused with a logged
message that names it, the FMU's variables are unchanged, the instance keeps
working, and the host process survives (issue 10, and the FMI 2.0 state machine)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard, fmi2Fatal
from fmu_fixtures import OUTPUT_NAMES, assert_close, failing_layers, step_core
from stz_fmu.hosts import host

from stz_core.registry import resolve

ROOT = Path(__file__).resolve().parents[2]
N_CELLS = 20
DT = 1e-4


def _readings(s: host.LoadedSlave) -> list:
    """Every variable of the instance, read through the FMI getters."""
    out = []
    for kind, get in (("Real", s.fmu.getReal), ("Integer", s.fmu.getInteger), ("String", s.fmu.getString)):
        out.extend(get([v.valueReference for v in s.variables.values() if v.type == kind]))
    return out


def _same(a: list, b: list) -> bool:
    return all((x == y) or (isinstance(x, float) and math.isnan(x) and math.isnan(y))
               for x, y in zip(a, b, strict=True))


def _refused(s: host.LoadedSlave, call, *named: str) -> None:
    """``call`` returns fmi2OK, logs one more error naming every string in
    ``named``, and changes no variable."""
    before, errors = _readings(s), len(s.messages("error"))
    call()
    assert len(s.messages("error")) == errors + 1, s.messages()
    message = s.messages("error")[-1]
    for text in named:
        assert text in message, message
    assert _same(_readings(s), before)


def _continues_like_the_core(s: host.LoadedSlave, done: int, more: int = 3) -> None:
    """The gouge still steps on, exactly as the core stepped identically."""
    out = []
    for k in range(done, done + more):
        s.fmu.doStep(k * DT, DT)
        out.append(s.get_reals(OUTPUT_NAMES))
    ref = step_core(resolve(overrides={"n_cells": N_CELLS}), np.arange(done + more + 1) * DT,
                    steps=[DT] * (done + more))
    for i, name in enumerate(OUTPUT_NAMES):
        assert_close(np.array(out)[:, i], ref[name][done + 1:], 1e-10, name)


@pytest.fixture
def gouge(fmus):
    s = host.load(fmus.gouge, "gouge", {"n_cells": N_CELLS})
    s.fmu.doStep(0.0, DT)
    yield s
    s.close()


# ----------------------------------------------------------------- variables
def test_setting_an_output_is_refused(gouge):
    vr = gouge.vr("shear_stress")
    _refused(gouge, lambda: gouge.fmu.setReal([vr], [1.0]), "'shear_stress'", "output", "cannot be set")
    _continues_like_the_core(gouge, 1)


@pytest.mark.parametrize("vr", [9999, 2**31 + 5, 2**32 - 1])
def test_unknown_value_references_are_refused_and_read_nan(gouge, vr):
    _refused(gouge, lambda: gouge.fmu.setReal([vr], [1.0]), f"unknown value reference {vr}")
    _refused(gouge, lambda: gouge.fmu.setInteger([vr], [3]), f"unknown value reference {vr}")
    _refused(gouge, lambda: gouge.fmu.setString([vr], ["x"]), f"unknown value reference {vr}")
    holder = []
    _refused(gouge, lambda: holder.append(gouge.fmu.getReal([gouge.vr("slip"), vr])), f"{vr}")
    assert holder[0][0] == gouge.get_reals(["slip"])[0] and math.isnan(holder[0][1])
    _refused(gouge, lambda: holder.append(gouge.fmu.getInteger([vr])), f"{vr}")
    _refused(gouge, lambda: holder.append(gouge.fmu.getString([vr])), f"{vr}")
    assert holder[1:] == [[0], [b""]]
    _continues_like_the_core(gouge, 1)


def test_a_variable_of_another_type_is_refused(gouge):
    real, integer, string = gouge.vr("slip"), gouge.vr("n_cells"), gouge.vr("preset")
    _refused(gouge, lambda: gouge.fmu.getInteger([real]), "'slip'", "Real", "not Integer")
    _refused(gouge, lambda: gouge.fmu.getReal([integer]), "'n_cells'", "Integer")
    _refused(gouge, lambda: gouge.fmu.getString([real]), "'slip'")
    _refused(gouge, lambda: gouge.fmu.setReal([string], [1.0]), "'preset'", "String")
    _refused(gouge, lambda: gouge.fmu.getBoolean([real]), "'slip'")
    _continues_like_the_core(gouge, 1)


def test_a_null_string_is_refused(fmus):
    s = host.load(fmus.gouge, "null", initialize=False)
    try:
        _refused(s, lambda: s.fmu.setString([s.vr("preset")], [None]), "'preset'", "NULL")
    finally:
        s.close()


def test_a_call_with_one_bad_reference_sets_nothing(gouge):
    rate = gouge.vr("strain_rate")
    _refused(gouge, lambda: gouge.fmu.setReal([rate, 9999], [300.0, 1.0]), "9999", "none of the 2 values")
    assert gouge.get_reals(["strain_rate"]) == [float(resolve()["strain_rate"])]


def test_parameters_and_inputs_after_terminate_are_refused(fmus):
    s = host.load(fmus.loader, "loader", {"stiffness": 1e9})
    try:
        s.fmu.doStep(0.0, DT)
        s.fmu.terminate()
        _refused(s, lambda: s.set({"shear_stress": 1e6}), "'shear_stress'", "terminated")
        _refused(s, lambda: s.set({"stiffness": 1e8}), "'stiffness'", "fixed after initialization")
        with pytest.raises(FMICallException) as exc:
            s.fmu.doStep(DT, DT)
        assert exc.value.status == fmi2Discard
        assert "terminated" in s.messages("error")[-1]
        # getters still work after terminate (FMI 2.0)
        assert s.get_reals(["load_position"])[0] == pytest.approx(2.0 * DT, rel=1e-12)
        _refused(s, s.fmu.terminate, "fmi2Terminate", "terminated")
    finally:
        s.close()


# ----------------------------------------------------------------- order of calls
def test_calls_out_of_order_are_refused_without_a_state_change(fmus):
    s = host.load(fmus.gouge, "order", {"n_cells": N_CELLS}, start_time=None, initialize=False)
    try:
        with pytest.raises(FMICallException) as exc:
            s.fmu.doStep(0.0, DT)
        assert exc.value.status == fmi2Discard
        assert "instantiated" in s.messages("error")[-1]
        _refused(s, s.fmu.exitInitializationMode, "fmi2ExitInitializationMode", "instantiated")
        _refused(s, s.fmu.terminate, "fmi2Terminate")
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        _refused(s, s.fmu.enterInitializationMode, "fmi2EnterInitializationMode", "initialization mode")
        _refused(s, lambda: s.fmu.setupExperiment(startTime=5.0), "fmi2SetupExperiment")
        s.fmu.exitInitializationMode()
        _refused(s, s.fmu.exitInitializationMode, "fmi2ExitInitializationMode", "step mode")
        _refused(s, s.fmu.enterInitializationMode, "fmi2EnterInitializationMode", "step mode")
        _refused(s, lambda: s.set({"n_cells": 40}), "'n_cells'", "fixed after initialization")
        _continues_like_the_core(s, 0)  # the refused setupExperiment(5.0) did not move the clock
    finally:
        s.close()


def test_refused_parameters_make_simulate_fmu_raise(fmus, capfd):
    """fmpy's simulate_fmu used to return two rows at t = 0 as if it had run."""
    with pytest.raises(FMICallException) as exc:
        simulate_fmu(str(fmus.gouge), start_values={"pressure": -1.0}, stop_time=1e-3, output_interval=1e-4)
    assert exc.value.status == fmi2Fatal
    assert "'pressure'" in capfd.readouterr().err
    with pytest.raises(FMICallException):
        simulate_fmu(str(fmus.loader), start_values={"damping": -1.0}, stop_time=1e-3, output_interval=1e-4)
    assert "'damping'" in capfd.readouterr().err


def test_a_refused_instance_refuses_everything_and_can_be_reset(fmus):
    s = host.load(fmus.gouge, "refused", {"n_cells": 1}, initialize=False)
    try:
        s.fmu.enterInitializationMode()
        with pytest.raises(FMICallException):
            s.fmu.exitInitializationMode()
        _refused(s, lambda: s.set({"strain_rate": 10.0}), "'n_cells'")
        _refused(s, s.fmu.getFMUstate, "'n_cells'")
        _refused(s, s.fmu.terminate, "'n_cells'")
        s.fmu.reset()  # pythonfmu makes a new instance: it works again
        s.fmu.setupExperiment(startTime=0.0)
        s.set({"n_cells": N_CELLS})
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        _continues_like_the_core(s, 0)
    finally:
        s.close()


# ----------------------------------------------------------------- FMU states
@pytest.mark.parametrize(
    ("blob", "named"),
    [(b"garbage", "not one this FMU wrote"), (b"", "0 bytes"), (b"[1, 2]", "JSON list"),
     (b"\xff\xfe", "not one this FMU wrote"),
     (json.dumps({"format": "stz-spring-block-state/2"}).encode(), "'stz-spring-block-state/2'"),
     (json.dumps({"format": "stz-gouge-fmu-state/1"}).encode(), "'stz-gouge-fmu-state/1'"),
     (json.dumps({"format": "stz-gouge-fmu-state/2"}).encode(), "no entry 'phase'")],
)
def test_unreadable_and_incomplete_states_are_refused(gouge, blob, named):
    state = gouge.fmu.deSerializeFMUstate(blob)
    _refused(gouge, lambda: gouge.fmu.setFMUstate(state), "fmi2SetFMUstate refused", named)
    gouge.fmu.freeFMUstate(state)
    _continues_like_the_core(gouge, 1)


def _tampered(gouge: host.LoadedSlave, change) -> bytes:
    state = gouge.fmu.getFMUstate()
    d = json.loads(gouge.fmu.serializeFMUstate(state))
    gouge.fmu.freeFMUstate(state)
    change(d)
    return json.dumps(d).encode()


@pytest.mark.parametrize(
    ("change", "named"),
    [(lambda d: d["model"]["layer"].update(x=d["model"]["layer"]["x"][:-1]), "entries"),
     (lambda d: d["model"]["layer"]["x"].__setitem__(0, float("nan")), "not finite"),
     (lambda d: d["model"]["params"].update(pressure=-1.0), "'pressure'"),
     (lambda d: d.update(phase="flying"), "flying"),
     (lambda d: d.update(time="soon"), "'soon'"),
     (lambda d: d["values"].pop("pressure"), "lacks ['pressure']"),
     (lambda d: d["values"].update(n_cells="many"), "'n_cells'"),
     (lambda d: d["inputs"].update(rho="lots"), "'rho'"),
     (lambda d: d.pop("model"), "no entry 'model'")],
)
def test_states_with_a_wrong_part_are_refused_as_a_whole(gouge, change, named):
    state = gouge.fmu.deSerializeFMUstate(_tampered(gouge, change))
    _refused(gouge, lambda: gouge.fmu.setFMUstate(state), "fmi2SetFMUstate refused", named)
    gouge.fmu.freeFMUstate(state)
    _continues_like_the_core(gouge, 1)


def test_a_state_saved_before_initialization_restores_that_phase(fmus):
    s = host.load(fmus.gouge, "early", {"n_cells": N_CELLS}, initialize=False)
    try:
        early = s.fmu.getFMUstate()
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        s.fmu.doStep(0.0, DT)
        s.fmu.setFMUstate(early)  # back to instantiated: parameters may be set again
        s.set({"n_cells": N_CELLS})
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        s.fmu.freeFMUstate(early)
        _continues_like_the_core(s, 0)
    finally:
        s.close()


# ----------------------------------------------------------------- the host survives
_MISTAKES = {
    "setReal on an output": "f.setReal([s.vr('shear_stress')], [1.0])",
    "getReal of an unknown reference": "f.getReal([9999])",
    "setReal of an unknown reference": "f.setReal([9999], [1.0])",
    "deSerializeFMUstate of garbage": "f.setFMUstate(f.deSerializeFMUstate(b'garbage'))",
    "setFMUstate of an incomplete state":
        "f.setFMUstate(f.deSerializeFMUstate(b'{\"format\": \"stz-gouge-fmu-state/2\"}'))",
    "a printf format in a logged value": "s.set({'preset': '%s%s%n%x'}); f.enterInitializationMode()",
}


@pytest.mark.parametrize("mistake", list(_MISTAKES))
def test_the_host_process_survives_each_mistake_and_exits_normally(fmus, mistake):
    """Each of these crashed the host (SIGSEGV) before: after the mistake the
    instance steps on, is freed, and the process exits with status 0."""
    script = textwrap.dedent(f"""
        import sys
        from stz_fmu.hosts import host
        s = host.load({str(fmus.gouge)!r}, "x", {{"n_cells": 20}}, initialize=False)
        f = s.fmu
        {_MISTAKES[mistake]}
        try:
            f.enterInitializationMode(); f.exitInitializationMode()
            for k in range(3):
                f.doStep(k * 1e-4, 1e-4)
        except Exception as exc:
            print("refused:", exc)
        print(s.get_reals(["shear_stress"])[0])
        s.close()
        sys.exit(0)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert done.returncode == 0, done.stderr[-2000:]
    if "printf" in mistake:  # the preset is refused at initialization; the value is shown literally
        assert "'%s%s%n%x'" in done.stderr
    else:
        assert float(done.stdout.split()[-1]) > 0.0  # it stepped on and sheared the layer


def test_an_internal_error_in_the_model_is_refused_not_raised_into_the_binary(fmus, gouge):
    """A defect in the model code (here an injected ZeroDivisionError in the
    vendored core) gives fmi2Discard with a message, not fmi2Fatal and a crash."""
    before = _readings(gouge)
    with failing_layers(f"stzgouge_{fmus.source_hash}",
                        lambda core: ZeroDivisionError("injected for the test")), \
            pytest.raises(FMICallException) as exc:
        gouge.fmu.doStep(DT, DT)
    assert exc.value.status == fmi2Discard
    assert "internal error" in gouge.messages("error")[-1]
    assert "injected for the test" in gouge.messages("error")[-1]
    assert _same(_readings(gouge), before)
    _continues_like_the_core(gouge, 1)
