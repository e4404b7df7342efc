"""Random sequences of FMI 2.0 calls against the FMUs, each in a fresh process.

    python tests/fmu/fmu_call_sequences.py FMU_DIR FIRST_SEED COUNT

For each seed a child process is forked from this script (which has imported
fmpy, numpy and scipy and extracted the FMUs once, but never loaded an FMU, so
every child loads the FMU's binary afresh).  The child drives one StzGouge or SpringBlockLoader instance
through fmpy's low-level ``FMU2Slave`` API with a random sequence of calls in
right and wrong order, with good and bad values, unknown value references,
wrong types, and FMU state save, serialization and restore (of good, garbage
and incomplete states), then frees the instance (or, sometimes, leaves it
alive) and exits normally through ``sys.exit``.

An oracle written from the FMI 2.0 co-simulation state machine and the
registries' ranges (not from the FMUs' code) predicts each call's outcome:
accepted (status OK, nothing logged as an error) or refused (a message with
status error logged, every variable unchanged), ``fmi2Discard`` for a refused
step, ``fmi2Fatal`` for refused parameters at exitInitializationMode.  Every
disagreement is a violation.

One JSON line per seed goes to stdout: the seed, the child's exit status (or
signal), the number of calls and the violations (with the call log when there
are any).  The parent never raises on a child's failure; the test reads the
lines.
"""

from __future__ import annotations

import json
import math
import os
import random
import shutil
import signal
import sys
import tempfile
import time
import zipfile
from pathlib import Path
from typing import Any

import numpy as np  # noqa: F401  (imported before forking, as the FMU imports it)
import scipy.integrate  # noqa: F401
from fmpy.fmi1 import FMICallException

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from stz_fmu.hosts import host  # noqa: E402
from stz_fmu.shared.loader_params import LOADER_REGISTRY, resolve_loader  # noqa: E402

from stz_core.registry import DEFAULTS, REGISTRY, ParameterError, resolve  # noqa: E402

STEP = 1e-4
UNKNOWN_VRS = (9999, 2**31 + 5, 2**32 - 1)
TIMEOUT = 60.0

#: Per FMU: inputs (name: good and bad values), parameters (name: type, good
#: and bad values) and outputs.
MODELS: dict[str, dict[str, Any]] = {
    "gouge": {
        "file": "StzGouge.fmu",
        "inputs": {"strain_rate": [100.0, 250.0, 30.0, -1.0, math.nan, math.inf, 1e12],
                   "rho": [0.0, 5e-4, 1e-3, -0.1, math.nan]},
        "parameters": {"n_cells": ("Integer", [10, 16, 1, 0]),
                       "pressure": ("Real", [40e6, 20e6, -1.0, math.inf]),
                       "preset": ("String", ["table1", "calibrated", "nonesuch", "%s%n%x"]),
                       "diffusion_form": ("String", ["linear", "none", "cubic"])},
        "outputs": ["shear_stress", "slip", "strain", "chi_max", "localization_fraction"],
        "start": {"n_cells": 12},
    },
    "loader": {
        "file": "SpringBlockLoader.fmu",
        "inputs": {"shear_stress": [0.0, 1e6, 3e7, math.nan, math.inf],
                   "load_velocity": [2.0, 0.5, -1.0, -5e4, math.inf]},
        "parameters": {"stiffness": ("Real", [1e9, 1e12, 0.0, -1.0]),
                       "block_mass": ("Real", [1e3, 1e5, 0.0]),
                       "damping": ("Real", [0.0, 1e6, -1.0])},
        "outputs": ["strain_rate", "position", "velocity", "spring_stress", "load_position"],
        "start": {"stiffness": 1e9, "block_mass": 1e3},
    },
}


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    return a == b


class Oracle:
    """What the FMI 2.0 state machine and the registries say should happen."""

    def __init__(self, which: str) -> None:
        self.which = which
        self.phase = "instantiated"
        self.time = 0.0
        self.values: dict[str, Any] = {}
        self.set_names: set[str] = set()  # the parameters the master set (applied over the preset)
        self.inputs: dict[str, float] = {}
        self.reset()

    def reset(self) -> None:
        self.phase = "instantiated"
        self.time = 0.0
        self.set_names = set()
        if self.which == "gouge":
            self.values = {"n_cells": DEFAULTS["n_cells"], "pressure": DEFAULTS["pressure"],
                           "preset": "table1", "diffusion_form": DEFAULTS["diffusion_form"]}
            self.inputs = {"strain_rate": float(DEFAULTS["strain_rate"]), "rho": float(DEFAULTS["rho"])}
        else:
            names = ("stiffness", "block_mass", "damping")
            self.values = {k: float(LOADER_REGISTRY[k].default) for k in names}
            self.inputs = {"shear_stress": 0.0,
                           "load_velocity": float(LOADER_REGISTRY["load_velocity"].default)}

    def parameters_valid(self) -> bool:
        try:
            if self.which == "gouge":
                overrides = {k: self.values[k] for k in self.set_names if k != "preset"}
                resolve(preset=self.values["preset"], overrides=overrides)
            else:
                resolve_loader({**self.values, "load_velocity": self.inputs["load_velocity"]})
        except ParameterError:
            return False
        return True

    def inputs_valid(self) -> bool:
        try:
            if self.which == "gouge":
                for name in ("strain_rate", "rho"):
                    REGISTRY[name].validate(self.inputs[name])
            else:
                if not math.isfinite(self.inputs["shear_stress"]):
                    return False
                LOADER_REGISTRY["load_velocity"].validate(self.inputs["load_velocity"])
        except ParameterError:
            return False
        return True

    def snapshot(self) -> dict[str, Any]:
        return {"phase": self.phase, "time": self.time, "values": dict(self.values),
                "set_names": set(self.set_names), "inputs": dict(self.inputs)}

    def restore(self, snap: dict[str, Any]) -> None:
        self.phase, self.time = snap["phase"], snap["time"]
        self.values, self.inputs = dict(snap["values"]), dict(snap["inputs"])
        self.set_names = set(snap["set_names"])


class Sequence:
    """One instance, one random sequence, checked against the oracle."""

    def __init__(self, fmu_dir: Path, seed: int) -> None:
        self.rng = random.Random(seed)
        self.which = self.rng.choice(["gouge", "loader"])
        self.spec = MODELS[self.which]
        self.slave = host.load(fmu_dir / self.which, f"seq{seed}", start_time=None, initialize=False)
        self.fmu = self.slave.fmu
        self.vars = self.slave.variables
        self.oracle = Oracle(self.which)
        self.calls: list[str] = []
        self.violations: list[str] = []
        self.states: list[tuple[Any, dict[str, Any], tuple]] = []  # handle, oracle snapshot, readings
        self.fatal = False

    # ------------------------------------------------------------------ observation
    def readings(self) -> tuple:
        """Every variable read back through the FMI getters."""
        out = []
        for kind, getter in (("Real", self.fmu.getReal), ("Integer", self.fmu.getInteger),
                             ("String", self.fmu.getString)):
            vrs = [v.valueReference for v in self.vars.values() if v.type == kind]
            out.extend(getter(vrs))
        return tuple(out)

    def errors(self) -> int:
        return sum(1 for r in self.slave.log if r.status == "error")

    def check(self, what: str, call: Any, refused: bool, status: int | None = None) -> bool:
        """Run ``call``; compare with the expected outcome.  ``status`` is the
        FMI status the call must fail with (None: it must succeed)."""
        self.calls.append(what + (" [expected refusal]" if refused else ""))
        before, errors = self.readings(), self.errors()
        got = None
        try:
            call()
        except FMICallException as exc:
            got = exc.status
        if got != status:
            self.violations.append(f"{what}: status {got}, expected {status}")
        logged = self.errors() > errors
        if refused and not logged:
            self.violations.append(f"{what}: refused without an error message")
        if not refused and logged:
            last = self.slave.messages("error")[-1]
            self.violations.append(f"{what}: accepted but logged an error: {last}")
        after = self.readings()
        if refused and not all(_same(a, b) for a, b in zip(before, after, strict=True)):
            self.violations.append(f"{what}: refused but a variable changed")
        return not refused

    # ------------------------------------------------------------------ operations
    def op_setup(self) -> None:
        t0 = self.rng.choice([0.0, 0.5])
        ok = self.oracle.phase == "instantiated"
        self.check(f"setupExperiment({t0})", lambda: self.fmu.setupExperiment(startTime=t0), not ok)
        if ok:
            self.oracle.time = t0

    def op_enter(self) -> None:
        ok = self.oracle.phase == "instantiated"
        self.check("enterInitializationMode", self.fmu.enterInitializationMode, not ok)
        if ok:
            self.oracle.phase = "initialization"

    def op_exit(self) -> None:
        if self.oracle.phase != "initialization":
            self.check("exitInitializationMode", self.fmu.exitInitializationMode, True)
            return
        if self.oracle.parameters_valid():
            self.calls.append("exitInitializationMode")
            errors = self.errors()
            try:
                self.fmu.exitInitializationMode()
            except FMICallException as exc:
                self.violations.append(f"exitInitializationMode: status {exc.status} with valid parameters")
            if self.errors() > errors:
                self.violations.append("exitInitializationMode: valid parameters but an error was logged")
            self.oracle.phase = "step"
        else:
            self.calls.append("exitInitializationMode [invalid parameters]")
            try:
                self.fmu.exitInitializationMode()
                self.violations.append("exitInitializationMode: invalid parameters accepted")
            except FMICallException as exc:
                if exc.status != 4:
                    self.violations.append(f"exitInitializationMode: status {exc.status}, expected fatal (4)")
            self.oracle.phase = "refused"
            self.fatal = True

    def op_step(self) -> None:
        kind = self.rng.choice(["own", "own", "own", "jump", "zero", "negative", "nan"])
        t = self.oracle.time + (1e-3 if kind == "jump" else 0.0)
        h = {"zero": 0.0, "negative": -STEP, "nan": math.nan}.get(kind, STEP)
        ok = self.oracle.phase == "step" and kind == "own" and self.oracle.inputs_valid()
        what = f"doStep({t!r}, {h!r})"
        if ok:
            self.calls.append(what)
            errors = self.errors()
            try:
                self.fmu.doStep(t, h)
                self.oracle.time = t + h
            except FMICallException as exc:  # a solver failure may discard a valid step
                if exc.status != 2 or not self.slave.messages("discard"):
                    self.violations.append(f"{what}: status {exc.status} for a valid step")
            if self.errors() > errors:
                self.violations.append(f"{what}: valid step logged an error")
        else:
            self.check(what, lambda: self.fmu.doStep(t, h), True, status=2)

    def op_terminate(self) -> None:
        ok = self.oracle.phase == "step"
        self.check("terminate", self.fmu.terminate, not ok)
        if ok:
            self.oracle.phase = "terminated"

    def op_reset(self) -> None:
        self.calls.append("reset")
        try:
            self.fmu.reset()
        except FMICallException as exc:
            self.violations.append(f"reset: status {exc.status}")
        self.oracle.reset()
        self.fatal = False

    def op_set_input(self) -> None:
        name = self.rng.choice(list(self.spec["inputs"]))
        value = self.rng.choice(self.spec["inputs"][name])
        ok = self.oracle.phase in ("instantiated", "initialization", "step")
        vr = self.vars[name].valueReference
        self.check(f"setReal({name}={value!r})", lambda: self.fmu.setReal([vr], [value]), not ok)
        if ok:
            self.oracle.inputs[name] = value
            got = self.fmu.getReal([vr])[0]
            if not _same(got, float(value)):
                self.violations.append(f"setReal({name}={value!r}) reads back {got!r}")

    def op_set_parameter(self) -> None:
        name = self.rng.choice(list(self.spec["parameters"]))
        kind, choices = self.spec["parameters"][name]
        value = self.rng.choice(choices)
        ok = self.oracle.phase in ("instantiated", "initialization")
        vr = self.vars[name].valueReference
        setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger,
                  "String": self.fmu.setString}[kind]
        self.check(f"set{kind}({name}={value!r})", lambda: setter([vr], [value]), not ok)
        if ok:
            self.oracle.values[name] = value
            self.oracle.set_names.add(name)

    def op_set_two_one_bad(self) -> None:
        """Two values in one call, one of them refused: neither may be set."""
        name = self.rng.choice(list(self.spec["inputs"]))
        bad = self.rng.choice([self.vars[self.spec["outputs"][0]].valueReference, *UNKNOWN_VRS])
        self.check(f"setReal([{name}, vr {bad}])",
                   lambda: self.fmu.setReal([self.vars[name].valueReference, bad], [1.0, 2.0]), True)

    def op_set_output(self) -> None:
        name = self.rng.choice(self.spec["outputs"])
        vr = self.vars[name].valueReference
        self.check(f"setReal(output {name})", lambda: self.fmu.setReal([vr], [1.0]), True)

    def op_unknown(self) -> None:
        vr = self.rng.choice(UNKNOWN_VRS)
        call = self.rng.choice(["getReal", "setReal", "getInteger", "setInteger", "getString", "setString"])
        fn = getattr(self.fmu, call)
        value = {"Real": [1.0], "Integer": [3], "String": ["x"]}[call[3:]]
        if call.startswith("get"):
            self.check(f"{call}(vr {vr})", lambda: fn([vr]), True)
        else:
            self.check(f"{call}(vr {vr})", lambda: fn([vr], value), True)
        if call == "getReal":
            got = self.read_unknown_real(vr)
            if not math.isnan(got):
                self.violations.append(f"getReal(vr {vr}) read {got!r}, expected NaN")

    def read_unknown_real(self, vr: int) -> float:
        """The value a refused getReal of the unknown reference ``vr`` leaves: NaN."""
        return self.fmu.getReal([vr])[0]

    def op_wrong_type(self) -> None:
        name = self.rng.choice(self.spec["outputs"])
        vr = self.vars[name].valueReference
        self.check(f"getInteger(Real {name})", lambda: self.fmu.getInteger([vr]), True)

    def op_get_outputs(self) -> None:
        vrs = [self.vars[n].valueReference for n in self.spec["outputs"]]
        self.check("getReal(outputs)", lambda: self.fmu.getReal(vrs), False)

    def op_get_state(self) -> None:
        ok = self.oracle.phase != "refused"
        holder: list[Any] = []
        self.check("getFMUstate", lambda: holder.append(self.fmu.getFMUstate()), not ok)
        if holder and ok:
            self.states.append((holder[0], self.oracle.snapshot(), self.readings()))
        elif holder:
            self.fmu.freeFMUstate(holder[0])

    def op_serialize_roundtrip(self) -> None:
        if not self.states:
            return
        handle, snap, seen = self.rng.choice(self.states)
        holder: list[Any] = []

        def roundtrip() -> None:
            holder.append(self.fmu.deSerializeFMUstate(self.fmu.serializeFMUstate(handle)))

        self.check("serialize+deSerializeFMUstate", roundtrip, False)
        self.states.append((holder[0], snap, seen))

    def op_set_state(self) -> None:
        if not self.states:
            return
        handle, snap, seen = self.rng.choice(self.states)
        ok = self.oracle.phase != "refused"
        self.check(f"setFMUstate(saved in {snap['phase']} at t={snap['time']!r})",
                   lambda: self.fmu.setFMUstate(handle), not ok)
        if ok:
            self.oracle.restore(snap)
            now = self.readings()
            if not all(_same(a, b) for a, b in zip(seen, now, strict=True)):
                self.violations.append("setFMUstate: the variables differ from those at fmi2GetFMUstate")

    def op_bad_state(self) -> None:
        fmt = "stz-gouge-fmu-state/2" if self.which == "gouge" else "stz-spring-block-state/2"
        blob = self.rng.choice([b"garbage", b"", b"[1, 2]", json.dumps({"format": fmt}).encode(),
                                json.dumps({"format": "another-fmu/1"}).encode(), b"\xff\xfe"])
        holder: list[Any] = []
        self.check(f"deSerializeFMUstate({blob[:30]!r})",
                   lambda: holder.append(self.fmu.deSerializeFMUstate(blob)), False)
        self.check("setFMUstate(unreadable)", lambda: self.fmu.setFMUstate(holder[0]), True)
        self.fmu.freeFMUstate(holder[0])

    def op_free_state(self) -> None:
        if not self.states:
            return
        handle, _, _ = self.states.pop(self.rng.randrange(len(self.states)))
        self.check("freeFMUstate", lambda: self.fmu.freeFMUstate(handle), False)

    OPS = (
        ("op_setup", 3), ("op_enter", 5), ("op_exit", 5), ("op_step", 14), ("op_terminate", 2),
        ("op_reset", 1), ("op_set_input", 8), ("op_set_parameter", 5), ("op_set_two_one_bad", 2),
        ("op_set_output", 2), ("op_unknown", 3), ("op_wrong_type", 1), ("op_get_outputs", 3),
        ("op_get_state", 3), ("op_serialize_roundtrip", 2), ("op_set_state", 3), ("op_bad_state", 2),
        ("op_free_state", 1),
    )

    def run(self, n_calls: int) -> None:
        for name, value in self.spec["start"].items():
            if self.rng.random() < 0.8:
                self.slave.set({name: value})
                self.oracle.values[name] = value
                self.oracle.set_names.add(name)
        names = [n for n, _ in self.OPS]
        weights = [w for _, w in self.OPS]
        for _ in range(n_calls):
            getattr(self, self.rng.choices(names, weights)[0])()
        for handle, _, _ in self.states:
            self.fmu.freeFMUstate(handle)
        if self.rng.random() < 0.9:  # sometimes the host exits with the instance alive
            self.finish()

    def finish(self) -> None:
        """Terminate and free the instance (pythonfmu's binary answers terminate in any phase)."""
        self.fmu.terminate()
        self.fmu.freeInstance()


def child(fmu_dir: Path, seed: int, out: Path) -> int:
    record: dict[str, Any] = {"seed": seed}
    try:
        seq = Sequence(fmu_dir, seed)
        record["fmu"] = seq.which
        seq.run(n_calls=seq.rng.randint(10, 40))
        record["calls"] = len(seq.calls)
        record["violations"] = seq.violations[:10]
        if seq.violations:
            record["call_log"] = seq.calls[-80:]
    except Exception as exc:  # a failure of the harness or of fmpy's wrapper, reported as a violation
        record["violations"] = [f"the sequence raised {exc!r}"]
    out.write_text(json.dumps(record))
    return 3 if record["violations"] else 0


def main() -> None:
    fmu_dir, first, count = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
    # no context manager or finally here: a child leaves through SystemExit and
    # must not run the parent's clean-up
    tmp = Path(tempfile.mkdtemp(prefix="stz_fmi_sequences_"))
    for which, spec in MODELS.items():  # extracted once; each child loads the binary afresh
        with zipfile.ZipFile(fmu_dir / spec["file"]) as z:
            z.extractall(tmp / which)
    for seed in range(first, first + count):
        out = tmp / f"{seed}.json"
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            sys.exit(child(tmp, seed, out))  # a normal exit: all exit handlers run
        deadline = time.monotonic() + TIMEOUT
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                break
            if time.monotonic() > deadline:
                os.kill(pid, signal.SIGKILL)
                _, status = os.waitpid(pid, 0)
                break
            time.sleep(0.002)
        record = json.loads(out.read_text()) if out.exists() else {"seed": seed, "violations": []}
        if os.WIFSIGNALED(status):
            record["exit"] = f"signal {signal.Signals(os.WTERMSIG(status)).name}"
        else:
            record["exit"] = os.WEXITSTATUS(status)
        print(json.dumps(record), flush=True)
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
