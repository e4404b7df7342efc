"""StzGouge.fmu: FMU state round trips, independent instances, and refusal of
bad inputs, time jumps and bad parameters without losing the state."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard, fmi2Fatal
from fmu_fixtures import OUTPUT_NAMES, assert_close, failing_layers, start_values, step_core
from stz_fmu.hosts import host

from stz_core.registry import REGISTRY, resolve

N_CELLS = 30
DT = 1e-4
#: A strain rate below the registry's range (whatever its sign convention).
BELOW_RATE_RANGE = (REGISTRY["strain_rate"].minimum if REGISTRY["strain_rate"].minimum is not None
                    else -REGISTRY["strain_rate"].maximum) - 1.0


def _run(slave: host.LoadedSlave, t0: float, n: int, dt: float = DT) -> np.ndarray:
    """n steps from t0; the outputs after each."""
    out = []
    for k in range(n):
        slave.fmu.doStep(t0 + k * dt, dt)
        out.append(slave.get_reals(OUTPUT_NAMES))
    return np.array(out)


def test_get_set_state_and_serialize_restore_identically(fmus):
    p = resolve(overrides={"n_cells": N_CELLS, "xi0": 0.004})
    a = host.load(fmus.gouge, "a", start_values(p))
    # another instance on another grid: identical continuation there shows that
    # the state carries the parameters and the whole chi field
    b = host.load(fmus.gouge, "b", {"n_cells": 50})
    try:
        _run(a, 0.0, 12)
        state = a.fmu.getFMUstate()
        blob = a.fmu.serializeFMUstate(state)
        first = _run(a, 12 * DT, 10)
        a.fmu.setFMUstate(state)
        again = _run(a, 12 * DT, 10)
        np.testing.assert_array_equal(again, first)
        restored = b.fmu.deSerializeFMUstate(blob)
        b.fmu.setFMUstate(restored)
        elsewhere = _run(b, 12 * DT, 10)
        np.testing.assert_array_equal(elsewhere, first)
        b.fmu.freeFMUstate(restored)
        a.fmu.freeFMUstate(state)
    finally:
        a.close()
        b.close()
    # and the continued run is the core's
    times = np.arange(23) * DT
    ref = step_core(p, times, steps=[DT] * 22)
    for i, name in enumerate(OUTPUT_NAMES):
        assert_close(first[:, i], ref[name][13:], 1e-10, name)


def test_two_instances_with_different_parameters_are_independent(fmus):
    pa = resolve(overrides={"n_cells": N_CELLS, "pressure": 40e6})
    pb = resolve(overrides={"n_cells": 45, "pressure": 20e6, "strain_rate": 300.0})
    a = host.load(fmus.gouge, "a", start_values(pa))
    b = host.load(fmus.gouge, "b", start_values(pb))
    try:
        out_a, out_b = [], []
        for k in range(15):  # interleaved, with different step sizes
            a.fmu.doStep(k * DT, DT)
            b.fmu.doStep(2 * k * DT, DT)
            b.fmu.doStep((2 * k + 1) * DT, DT)
            out_a.append(a.get_reals(OUTPUT_NAMES))
            out_b.append(b.get_reals(OUTPUT_NAMES))
    finally:
        a.close()
        b.close()
    ref_a = step_core(pa, np.arange(16) * DT, steps=[DT] * 15)
    ref_b = step_core(pb, np.arange(31) * DT, steps=[DT] * 30)
    for i, name in enumerate(OUTPUT_NAMES):
        assert_close(np.array(out_a)[:, i], ref_a[name][1:], 1e-10, name)
        assert_close(np.array(out_b)[:, i], ref_b[name][2::2], 1e-10, name)


@pytest.mark.parametrize(
    ("name", "value"),
    [("strain_rate", math.nan), ("strain_rate", math.inf), ("strain_rate", BELOW_RATE_RANGE), ("rho", -0.1),
     ("rho", math.nan)],
)
def test_bad_inputs_give_discard_and_a_message_and_leave_the_state(fmus, name, value):
    p = resolve(overrides={"n_cells": N_CELLS})
    s = host.load(fmus.gouge, "bad", start_values(p))
    try:
        _run(s, 0.0, 5)
        before = s.get_reals(OUTPUT_NAMES)
        s.set({name: value})
        with pytest.raises(FMICallException) as exc:
            s.fmu.doStep(5 * DT, DT)
        assert exc.value.status == fmi2Discard
        errors = s.messages("error")
        assert errors and f"'{name}'" in errors[-1] and "state is unchanged" in errors[-1]
        assert s.get_reals(OUTPUT_NAMES) == before
        s.set({name: float(p[name])})
        after = _run(s, 5 * DT, 5)
    finally:
        s.close()
    ref = step_core(p, np.arange(11) * DT, steps=[DT] * 10)
    for i, n in enumerate(OUTPUT_NAMES):
        assert_close(after[:, i], ref[n][6:], 1e-10, n)


@pytest.mark.parametrize("current_time", [0.0, 7 * DT, 3 * DT, math.nan])
def test_do_step_refuses_a_current_time_that_is_not_its_own(fmus, current_time):
    s = host.load(fmus.gouge, "jump", {"n_cells": N_CELLS})
    try:
        _run(s, 0.0, 5)
        before = s.get_reals(OUTPUT_NAMES)
        with pytest.raises(FMICallException) as exc:
            s.fmu.doStep(current_time, DT)
        assert exc.value.status == fmi2Discard
        assert "is not the FMU's time" in s.messages("error")[-1]
        assert s.get_reals(OUTPUT_NAMES) == before
        s.fmu.doStep(5 * DT, DT)  # its own time still works
    finally:
        s.close()


@pytest.mark.parametrize(
    ("start", "named"),
    [({"pressure": -1.0}, "'pressure'"), ({"n_cells": 1}, "'n_cells'"),
     ({"diffusion_form": "cubic"}, "'diffusion_form'"), ({"preset": "nonesuch"}, "'nonesuch'"),
     ({"B": 100.0}, "'A', 'B', 'chi_hat'")],
)
def test_bad_parameters_are_refused_at_initialization_with_a_message(fmus, start, named, capfd):
    """exitInitializationMode returns fmi2Fatal on purpose (an exception in fmpy);
    the instance stays intact: later calls are refused, and freeing it is safe."""
    s = host.load(fmus.gouge, "badparam", start, initialize=False)
    try:
        s.fmu.enterInitializationMode()
        with pytest.raises(FMICallException) as exc:
            s.fmu.exitInitializationMode()
        assert exc.value.status == fmi2Fatal
        refusal = [m for m in s.messages("error") if "initialization refused" in m]
        assert refusal and named in refusal[0]
        assert named in capfd.readouterr().err  # said on stderr too: fmpy hides the log by default
        with pytest.raises(FMICallException) as exc:
            s.fmu.doStep(0.0, DT)
        assert exc.value.status == fmi2Discard
        assert named in s.messages("error")[-1]
        # the instance is intact: its variables still read
        assert s.get_reals(["shear_stress"]) == [float(resolve()["initial_stress"])]
    finally:
        s.close()


def test_host_load_turns_refused_parameters_into_an_error_naming_them(fmus):
    with pytest.raises(host.InitializationError, match="'pressure'"):
        host.load(fmus.gouge, "badparam", {"pressure": -1.0})


def test_parameters_are_fixed_after_initialization(fmus):
    s = host.load(fmus.gouge, "fixed", {"n_cells": N_CELLS})
    try:
        s.set({"pressure": 1e6})
        assert s.get_reals(["pressure"]) == [float(resolve()["pressure"])]
        assert "fixed after initialization" in s.messages("error")[-1]
    finally:
        s.close()


def test_each_instance_logs_to_its_own_record(fmus):
    a = host.load(fmus.gouge, "a", {"n_cells": N_CELLS})
    b = host.load(fmus.gouge, "b", {"n_cells": N_CELLS})
    try:
        b.set({"rho": -1.0})
        with pytest.raises(FMICallException):
            b.fmu.doStep(0.0, DT)
        a.fmu.doStep(0.0, DT)
        assert any("'rho'" in m for m in b.messages("error"))
        assert a.messages("error") == []
    finally:
        a.close()
        b.close()


def test_a_solver_failure_gives_discard_with_a_message_and_leaves_the_state(fmus):
    """The solver is made to fail by replacing the integrator of the FMU's own
    vendored core for one step (the host's stz_core is a different module)."""
    p = resolve(overrides={"n_cells": N_CELLS})
    s = host.load(fmus.gouge, "solver", start_values(p))
    try:
        _run(s, 0.0, 4)
        before = s.get_reals(OUTPUT_NAMES)
        with failing_layers(f"stzgouge_{fmus.source_hash}", lambda core: core.SolverError(
                "integrator failed at t = 0 s: injected for the test")), \
                pytest.raises(FMICallException) as exc:
            s.fmu.doStep(4 * DT, DT)
        assert exc.value.status == fmi2Discard
        assert "injected for the test" in s.messages("discard")[-1]
        assert s.get_reals(OUTPUT_NAMES) == before
        after = _run(s, 4 * DT, 4)
    finally:
        s.close()
    ref = step_core(p, np.arange(9) * DT, steps=[DT] * 8)
    for i, n in enumerate(OUTPUT_NAMES):
        assert_close(after[:, i], ref[n][5:], 1e-10, n)
