"""StzGouge.fmu under fmpy against the core: stepped with the same steps, the
one-shot run, communication-step convergence and tiny steps."""

from __future__ import annotations

import itertools

import numpy as np
from fmpy import simulate_fmu
from fmu_fixtures import OUTPUT_NAMES, assert_close, start_values, step_core
from stz_fmu.hosts import host

from stz_core.loading import LoadingHistory, Schedule
from stz_core.registry import PRESETS, resolve
from stz_core.run import run
from stz_core.scenarios import get

#: Grid and length of the test runs: small enough for seconds, long enough to
#: pass the stress peak (strain 0.5 at 100/s).
N_CELLS = 40
STRAIN_END = 0.5
#: The stepped FMU and the one-shot run are two integrations of the same ODE,
#: each to rtol = 1e-6 (registry default) with different step sequences, so
#: they differ by a global error of a few rtol in the state (stress, strains,
#: chi).  The plastic strain rate depends exponentially on the stress, which
#: amplifies that difference about ten-fold.
ONE_SHOT_RTOL = {
    "shear_stress": 10e-6, "slip": 10e-6, "strain": 10e-6, "mu": 10e-6, "chi_max": 10e-6,
    "chi_mean": 10e-6, "mean_plastic_strain_rate": 100e-6,
}
COMPARED = tuple(ONE_SHOT_RTOL)


def scenario_params() -> dict:
    sc = get("r100-frictional-unvibrated")
    return sc.params(overrides={"n_cells": N_CELLS, "strain_end": STRAIN_END})


def test_paper_scenario_through_simulate_fmu_equals_core_stepped_and_one_shot(fmus):
    p = scenario_params()
    dt = float(p["output_interval"]) / float(p["strain_rate"])
    stop = STRAIN_END / float(p["strain_rate"])
    res = simulate_fmu(str(fmus.gouge), start_values=start_values(p), stop_time=stop,
                       output_interval=dt, output=list(OUTPUT_NAMES))
    times = res["time"]
    assert times[-1] == np.float64(stop) or abs(times[-1] - stop) < 1e-12 * stop
    ref = step_core(p, times)
    for name in OUTPUT_NAMES:
        assert_close(res[name], ref[name], 1e-10, name)
    one = run(p)
    np.testing.assert_allclose(one["time"], times, rtol=1e-12)
    for name in COMPARED:
        assert_close(res[name], one[name], ONE_SHOT_RTOL[name], name)
    # the run passes the stress peak, so the comparison covers softening too
    peak = int(np.argmax(res["shear_stress"]))
    assert 0 < peak < len(times) - 1


def _piecewise(times: list[float], values: list[float]) -> Schedule:
    """A piecewise-constant schedule: value[i] on [times[i], times[i+1])."""
    kt, kv = [0.0], [values[0]]
    for t, v in zip(times[1:], values[1:], strict=True):
        kt += [t, t]
        kv += [kv[-1], v]
    return Schedule(tuple(kt), tuple(kv))


def test_time_varying_rate_and_vibration_episode_as_fmpy_inputs(fmus):
    p = resolve(overrides={"n_cells": N_CELLS, "xi0": 0.004})
    dt = 1e-4
    stop = 5e-3
    # rate 100/s, 300/s from 1 ms, 50/s from 3 ms; vibration 0.05 between 1.5 and 3.5 ms
    rate = _piecewise([0.0, 1e-3, 3e-3], [100.0, 300.0, 50.0])
    rho = _piecewise([0.0, 1.5e-3, 3.5e-3], [0.0, 0.05, 0.0])
    # fmpy input signals: two rows at each jump (left and right value); fmpy
    # places a communication point at each jump and applies the right value
    rows = [(0.0, _right(rate, 0.0), _right(rho, 0.0))]
    for t in sorted((set(rate.times) | set(rho.times)) - {0.0}):
        rows.append((t, rows[-1][1], rows[-1][2]))
        rows.append((t, _right(rate, t), _right(rho, t)))
    rows.append((stop, rows[-1][1], rows[-1][2]))
    signals = np.array(rows, dtype=[("time", float), ("strain_rate", float), ("rho", float)])
    res = simulate_fmu(str(fmus.gouge), start_values={"n_cells": N_CELLS, "xi0": 0.004},
                       stop_time=stop, output_interval=dt, input=signals, output=list(OUTPUT_NAMES))
    times = res["time"]
    held = [(_right(rate, a), _right(rho, a)) for a in times[:-1]]
    ref = step_core(p, times, held)
    for name in OUTPUT_NAMES:
        assert_close(res[name], ref[name], 1e-10, name)
    # The one-shot run takes the same histories with each jump as a 1e-12 s ramp
    # (the core's strain-time inversion needs strictly increasing knots); the
    # ramps change the imposed strain by about 1e-10, far below the tolerance.
    loading = LoadingHistory(_ramped(rate, 1e-12), _ramped(rho, 1e-12))
    one = run({**p, "strain_end": float(ref["strain"][-1]), "output_interval": 1.0}, loading)
    # the one-shot run's last output is at the FMU's final imposed strain
    assert abs(one["time"][-1] - stop) < 1e-9 * stop
    for name in ("shear_stress", "slip", "chi_max"):
        assert_close(res[name][-1:], one[name][-1:], ONE_SHOT_RTOL[name], name)


def _ramped(s: Schedule, width: float) -> Schedule:
    """The piecewise-constant ``s`` with each jump replaced by a linear ramp of ``width`` seconds."""
    times, values = [s.times[0]], [s.values[0]]
    for i in range(1, len(s.times)):
        t = s.times[i]
        times.append(t + width if t == s.times[i - 1] else t)
        values.append(s.values[i])
    return Schedule(tuple(times), tuple(values))


def _right(s: Schedule, t: float) -> float:
    """Value of a piecewise-constant schedule just after ``t`` (right limit)."""
    idx = [i for i, x in enumerate(s.times) if x <= t]
    return float(s.values[idx[-1]])


def _final(fmu_file, start: dict, steps: list[float], inputs=None) -> dict[str, float]:
    """Run the FMU through FMU2Slave with the given step sizes; final outputs.
    ``inputs(t)`` gives (strain_rate, rho) set at the start of each step."""
    s = host.load(fmu_file, "steps", start)
    try:
        t = 0.0
        for h in steps:
            if inputs is not None:
                g, r = inputs(t)
                s.set({"strain_rate": g, "rho": r})
            s.fmu.doStep(t, h)
            t += h
        return dict(zip(OUTPUT_NAMES, s.get_reals(OUTPUT_NAMES), strict=True))
    finally:
        s.close()


def test_communication_step_sizes_converge_to_the_same_answer(fmus):
    # tight solver tolerances, so that the solver's own error (about 10 rtol in
    # chi_max, see the one-shot tolerances) stays far below what is compared
    rtol = 1e-8
    p = resolve(overrides={"n_cells": N_CELLS, "xi0": 0.004, "rtol": rtol, "atol": 1e-3 * rtol})
    start = start_values(p)
    stop = 4e-3
    one = run({**p, "strain_end": stop * float(p["strain_rate"])})
    # constant inputs: every step sequence, including an irregular one, gives the
    # one-shot answer within the solver's tolerance
    rng = np.random.default_rng(3)
    irregular = rng.uniform(0.2, 1.8, 40)
    sequences = {
        "5e-4": [5e-4] * 8,
        "1e-4": [1e-4] * 40,
        "irregular": list(irregular / irregular.sum() * stop),
    }
    for label, steps in sequences.items():
        out = _final(fmus.gouge, start, steps)
        for name in ("shear_stress", "slip", "chi_max"):
            assert_close([out[name]], one[name][-1:], 10 * rtol, f"{label}: {name}")
    # a strain rate ramping from 100 to 300 /s, held at its value at the start of
    # each step: the error against the continuous one-shot run is first order
    ramp = Schedule((0.0, stop), (100.0, 300.0))
    exact = run({**p, "strain_end": 0.5 * (100.0 + 300.0) * stop, "output_interval": 1.0},
                LoadingHistory(ramp, Schedule.constant(float(p["rho"]))))
    assert abs(exact["time"][-1] - stop) < 1e-9 * stop
    errors = []
    for n in (10, 20, 40):
        out = _final(fmus.gouge, start, [stop / n] * n, lambda t: (ramp(t), float(p["rho"])))
        errors.append(abs(out["slip"] - exact["slip"][-1]))
    assert errors[0] > errors[1] > errors[2]
    for coarse, fine in itertools.pairwise(errors):
        assert 1.6 < coarse / fine < 2.5


def test_tiny_steps_down_to_1e_15_s(fmus):
    p = resolve(overrides={"n_cells": N_CELLS})
    steps = [1e-4, 1e-15, 2e-4, 1e-15, 1e-15, 3e-13, 1e-4, 1e-15]
    times = np.concatenate([[0.0], np.cumsum(steps)])
    ref = step_core(p, times, steps=steps)
    s = host.load(fmus.gouge, "tiny", start_values(p))
    try:
        t = 0.0
        got = []
        for h in steps:
            s.fmu.doStep(t, h)
            t += h
            got.append(s.get_reals(OUTPUT_NAMES))
        got = np.array(got)
    finally:
        s.close()
    for i, name in enumerate(OUTPUT_NAMES):
        assert_close(got[:, i], ref[name][1:], 1e-10, name)
    # a 1e-15 s step changes the imposed strain by strain_rate x 1e-15
    strain = got[:, OUTPUT_NAMES.index("strain")]
    expected = float(p["strain_rate"]) * 1e-15
    assert abs((strain[-1] - strain[-2]) - expected) < 1e-3 * expected


def test_preset_and_overrides_resolve_as_in_the_core(fmus):
    """``preset`` selects a registry preset; parameters set to non-default
    values override it (as ``resolve(preset, overrides)`` does)."""
    steps = [1e-4] * 10
    times = np.concatenate([[0.0], np.cumsum(steps)])
    for preset in sorted(PRESETS):
        overrides = {"n_cells": N_CELLS, "pressure": 30e6}
        p = resolve(preset=preset, overrides=overrides)
        s = host.load(fmus.gouge, preset, {**overrides, "preset": preset})
        try:
            used = s.get_reals(["A", "B", "pressure"])
            for k, h in enumerate(steps):
                s.fmu.doStep(times[k], h)
            got = s.get_reals(OUTPUT_NAMES)
        finally:
            s.close()
        assert used == [p["A"], p["B"], 30e6]
        ref = step_core(p, times, steps=steps)
        for value, name in zip(got, OUTPUT_NAMES, strict=True):
            assert_close([value], ref[name][-1:], 1e-10, f"{preset}: {name}")
