"""The C layer (stz_fmu.shared.c_layer), the compiled engine of the pythonfmu FMUs,
against GougeLayer on the numba engine (the core's compiled engine), and the built
FMUs that carry it.

The C stepper must take the numba engine's steps to the last bit (also
tests/fmu/test_native_layer.py), so the FMU's results do not depend on which of the
two runs it: states (with the integrator's history) cross between them, refusals and
solver failures carry the core's messages, and an FMU without its library (another
platform, or a build without a C compiler) gives the same numbers on numba.  A fresh
host stepping the FMU must not import numba or scipy.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmu_fixtures import OUTPUT_NAMES
from native_fixtures import native_lib
from stz_fmu.build import build, without_native_layer
from stz_fmu.shared import c_layer

from stz_core.layer import GougeLayer, LayerState, SolverError
from stz_core.registry import ParameterError, resolve

PARAMS = {"n_cells": 16, "B": 0.37}
DT = 1e-4


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return native_lib(tmp_path_factory)


def _pair(lib, **over):
    p = resolve(overrides={**PARAMS, **over})
    return lib.layer(p), GougeLayer(p, resolved=True)


def _same(a, b) -> bool:
    return a.shear_stress == b.shear_stress and np.array_equal(a.chi, b.chi) and \
        np.array_equal(a.plastic_strain_rate, b.plastic_strain_rate) and a.time == b.time


@pytest.mark.parametrize("direction", ["numba to C", "C to numba"])
def test_a_state_with_its_history_continues_bit_for_bit_in_the_other_implementation(lib, direction):
    """A state taken mid-run (the integrator's history in it), through JSON, restored into
    a fresh layer of the other implementation: the same steps as the uninterrupted run."""
    c, numba = _pair(lib)
    source, target = (numba, lib.layer(c.params)) if direction == "numba to C" else \
        (c, GougeLayer(c.params, resolved=True))
    for _ in range(7):
        source.advance(DT, 100.0, 0.0)
    saved = source.get_state()
    assert saved.history is not None
    target.set_state(LayerState.from_dict(json.loads(json.dumps(saved.to_dict()))))
    assert target.get_state().history is not None
    for _ in range(20):
        assert _same(source.advance(DT, 100.0, 0.0), target.advance(DT, 100.0, 0.0))
    # a change of input restarts both the same way
    assert _same(source.advance(DT, 50.0, 1e-4), target.advance(DT, 50.0, 1e-4))


#: Histories that are not plausible: (array, index, value); value None removes the array and
#: index None drops the last column of a 2-d array.
TAMPERED = {
    "order": ("iv", 0, 99), "ipiv": ("ipiv", 3, 10**9), "nan": ("D", (2, 1), np.nan),
    "inputs": ("fs", 7, 50.0), "rtol": ("fs", 4, 1e-3), "shape": ("D", None, 0.0), "missing": ("lu", 0, None),
}


@pytest.mark.parametrize("tamper", sorted(TAMPERED))
def test_a_history_that_is_not_plausible_restarts_the_c_layer_as_it_restarts_the_core(lib, tamper):
    """The C loops index with the history's row interchanges unchecked: a history that is
    not one of this integrator under the state's inputs is not installed; the layer
    restarts from the state, as the core does and as without a history."""
    c, numba = _pair(lib)
    for _ in range(5):
        numba.advance(DT, 100.0, 0.0)
    saved = numba.get_state()
    h = {k: np.array(v, copy=True) for k, v in saved.history.items()}
    key, index, value = TAMPERED[tamper]
    if value is None:
        del h[key]
    elif index is None:
        h[key] = h[key][:, :-1]
    else:
        h[key][index] = value
    bad = LayerState(saved.time, saved.x, saved.next_step, saved.strain_rate, saved.rho, h)
    bare = LayerState(saved.time, saved.x, saved.next_step, saved.strain_rate, saved.rho)
    c.set_state(bad)
    numba.set_state(bare)
    assert c.get_state().history is None
    for _ in range(5):
        assert _same(c.advance(DT, 100.0, 0.0), numba.advance(DT, 100.0, 0.0))


def test_a_state_of_another_grid_is_refused_and_the_layer_kept(lib):
    c, _ = _pair(lib)
    c.advance(DT, 100.0, 0.0)
    before = c.get_state()
    with pytest.raises(ValueError, match="needs 19"):
        c.set_state(LayerState(0.0, np.ones(10), None))
    assert np.array_equal(c.get_state().x, before.x)


def test_a_solver_failure_has_the_cores_message_and_leaves_the_state(lib):
    """A real failure (the step budget spent: R0 = 1e6, eps0 = 100) in both implementations:
    the same message (the parameters that differ named), the state unchanged, and the next
    step equal to the core's."""
    p = resolve(overrides={"n_cells": 30, "R0": 1e6, "eps0": 100.0})
    c, numba = lib.layer(p), GougeLayer(p, resolved=True)
    c.advance(1e-6, 100.0, 0.0)
    numba.advance(1e-6, 100.0, 0.0)
    before = c.get_state()
    with pytest.raises(SolverError) as mine:
        c.advance(1e-3, 100.0, 0.0)
    with pytest.raises(SolverError) as theirs:
        numba.advance(1e-3, 100.0, 0.0)
    assert str(mine.value) == str(theirs.value)
    assert "step budget" in str(mine.value) and "R0=1000000.0" in str(mine.value)
    after = c.get_state()
    assert np.array_equal(after.x, before.x) and after.time == before.time
    assert _same(c.advance(1e-6, 100.0, 0.0), numba.advance(1e-6, 100.0, 0.0))


def test_a_signal_interrupts_a_long_c_step_within_a_slice_and_leaves_the_state(lib):
    """A step that runs until its budget is spent (R0 = 1e6, eps0 = 100: 0.7 s here) is
    integrated in slices of about 0.05 s, so a signal's handler (here SIGALRM raising
    KeyboardInterrupt, as Ctrl-C does in a Python host) acts long before the step would
    end; the state is as before, and the next step restarts from it as the core does."""
    import signal
    import time

    p = resolve(overrides={"n_cells": 30, "R0": 1e6, "eps0": 100.0})
    c, numba = lib.layer(p), GougeLayer(p, resolved=True)
    c.advance(1e-6, 100.0, 0.0)
    numba.advance(1e-6, 100.0, 0.0)
    start = time.perf_counter()
    with pytest.raises(SolverError):
        lib.layer(p).advance(1e-3, 100.0, 0.0)
    whole = time.perf_counter() - start
    before = c.get_state()

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGALRM, interrupt)
    try:
        start = time.perf_counter()
        signal.setitimer(signal.ITIMER_REAL, 0.05)
        with pytest.raises(KeyboardInterrupt):
            c.advance(1e-3, 100.0, 0.0)
        interrupted = time.perf_counter() - start
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
    assert interrupted < 0.5 * whole, (interrupted, whole)
    after = c.get_state()
    assert np.array_equal(after.x, before.x) and after.time == before.time and after.history is None
    numba.set_state(LayerState(before.time, before.x, before.next_step, before.strain_rate, before.rho))
    assert _same(c.advance(1e-6, 100.0, 0.0), numba.advance(1e-6, 100.0, 0.0))


def test_the_c_layer_runs_only_the_compiled_engine(lib):
    with pytest.raises(ValueError, match="not engine = 'scipy'"):
        lib.layer(resolve(overrides={"engine": "scipy"}))


def test_a_library_generated_from_another_registry_is_refused(lib, monkeypatch):
    """The C layer takes its parameters by position in the registry: a library whose
    table is not this registry's (another build's) must not be used."""
    from stz_core import registry

    renamed = {("renamed" if k == "B" else k): v for k, v in registry.REGISTRY.items()}
    monkeypatch.setattr(registry, "REGISTRY", renamed)
    with pytest.raises(c_layer.LibraryMismatchError, match="another parameter table"):
        c_layer.LayerLibrary(lib.path)


def test_bad_inputs_are_refused_before_the_c_code_as_the_core_refuses_them(lib):
    c, numba = _pair(lib)
    for dt, g, r in [(None, 100.0, 0.0), (DT, None, 0.0), (DT, 100.0, float("inf")), (-DT, 100.0, 0.0),
                     (DT, [100.0], 0.0)]:
        with pytest.raises(ParameterError) as mine:
            c.advance(dt, g, r)
        with pytest.raises(ParameterError) as theirs:
            numba.advance(dt, g, r)
        assert str(mine.value) == str(theirs.value)
    assert c.get_state().time == 0.0


# ---------------------------------------------------------------- the built FMUs

#: A fresh host process: steps an FMU through N points holding the inputs, optionally saving
#: (serialized) or restoring the FMU state at point K; prints the outputs, the log lines about
#: the engine and which heavy modules it imported.
HOST = textwrap.dedent("""
    import json, sys
    from stz_fmu.hosts import host, host3
    path, mode, file = sys.argv[1], sys.argv[2], sys.argv[3]
    v3 = "3" in path.rsplit("/", 1)[-1]
    start = {"n_cells": 16, "B": 0.37, "strain_rate": 100.0, "rho": 5e-4}
    s = host3.load3(path, "h", start) if v3 else host.load(path, "h", start)
    get = s.get_floats if v3 else s.get_reals
    names = %r
    rows, t, dt = [], 0.0, 1e-4
    for k in range(30):
        if k == 12 and mode == "save":
            state = s.fmu.getFMUState() if v3 else s.fmu.getFMUstate()
            data = (s.fmu.serializeFMUState(state) if v3 else s.fmu.serializeFMUstate(state))
            open(file, "wb").write(bytes(data))
        if k == 12 and mode == "restore":
            data = open(file, "rb").read()
            state = s.fmu.deserializeFMUState(data) if v3 else s.fmu.deSerializeFMUstate(data)
            s.fmu.setFMUState(state) if v3 else s.fmu.setFMUstate(state)
        s.fmu.doStep(t, dt)
        t = (k + 1) * dt
        rows.append(get(names))
    engine = [m for m in s.messages() if "engine = compiled" in m]
    s.close()
    print(json.dumps({"rows": rows, "engine": engine,
                      "imported": sorted(m for m in ("numba", "scipy") if m in sys.modules)}))
""") % (OUTPUT_NAMES,)


def _host(fmu: Path, mode: str = "run", file: Path | None = None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run([sys.executable, "-c", HOST, str(fmu), mode, str(file or "")], capture_output=True,
                          text=True, timeout=600, env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def _core_rows() -> list[list[float]]:
    layer = GougeLayer(resolve(overrides=PARAMS))
    rows = []
    for _ in range(30):
        o = layer.advance(DT, 100.0, 5e-4)
        rows.append([getattr(o, n) for n in OUTPUT_NAMES])
    return rows


@pytest.fixture(scope="module")
def stripped(fmus, tmp_path_factory):
    """The FMI 2.0 and 3.0 gouge FMUs without their native library."""
    folder = tmp_path_factory.mktemp("stripped")
    return {v: without_native_layer(path, folder / path.name) for v, path in (("2", fmus.gouge),
                                                                              ("3", fmus.gouge3))}


@pytest.mark.parametrize("fmi", ["2", "3"])
def test_a_fresh_host_steps_the_fmu_in_c_without_numba_bit_for_bit_like_the_core(fmus, fmi):
    names = zipfile.ZipFile(fmus.gouge if fmi == "2" else fmus.gouge3).namelist()
    assert any(n.endswith("/native/libstz_layer.so") for n in names)
    assert fmus.no_native_layer is None
    got = _host(fmus.gouge if fmi == "2" else fmus.gouge3)
    assert got["imported"] == []
    assert got["engine"] == ["engine = compiled runs in C (the FMU's native layer library)"]
    assert got["rows"] == _core_rows()


@pytest.mark.parametrize("fmi", ["2", "3"])
def test_without_its_library_the_fmu_runs_on_numba_and_says_why_with_the_same_numbers(stripped, fmi):
    got = _host(stripped[fmi])
    assert "numba" in got["imported"]
    assert len(got["engine"]) == 1 and "numba: this FMU carries no native layer library" in got["engine"][0]
    assert got["rows"] == _core_rows()


def test_a_library_for_another_platform_is_not_loaded(fmus, tmp_path):
    """The library is used only on the platform it was compiled for (platform.txt)."""
    other = tmp_path / fmus.gouge.name
    with zipfile.ZipFile(fmus.gouge) as src, zipfile.ZipFile(other, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            dst.writestr(item, b"Plan9-mips\n" if item.filename.endswith("native/platform.txt") else data)
    got = _host(other)
    assert "compiled for Plan9-mips, this host is" in got["engine"][0]
    assert got["rows"] == _core_rows()


@pytest.mark.parametrize("fmi", ["2", "3"])
@pytest.mark.parametrize("direction", ["C to numba", "numba to C"])
def test_a_serialized_fmu_state_continues_bit_for_bit_in_the_other_implementation(fmus, stripped, tmp_path,
                                                                                   fmi, direction):
    """A state serialized by a host whose FMU runs in C, restored by one whose FMU runs on
    numba (and the other way), at the same point: the rows after it are the uninterrupted
    run's (the state carries the integrator's history in one layout)."""
    c_fmu = fmus.gouge if fmi == "2" else fmus.gouge3
    saver, restorer = (c_fmu, stripped[fmi]) if direction == "C to numba" else (stripped[fmi], c_fmu)
    state = tmp_path / "state.bin"
    saved = _host(saver, "save", state)
    restored = _host(restorer, "restore", state)
    assert saved["rows"] == _core_rows()
    assert restored["rows"][12:] == saved["rows"][12:]


def test_a_build_without_a_c_compiler_makes_fmus_that_run_on_numba(tmp_path, monkeypatch):
    """No ``cc`` on PATH: the build still succeeds, says why the gouge FMUs carry no library
    (and ``stz fmu build`` prints it), and the FMUs run on numba."""
    from stz_fmu.native import compile as native_compile

    def missing() -> str:
        raise native_compile.CompilerMissingError("no C compiler: 'cc' is not on PATH")

    monkeypatch.setattr(native_compile, "find_compiler", missing)
    result = build(tmp_path / "dist")
    assert result.no_native_layer == "no C compiler: 'cc' is not on PATH"
    for path in (result.gouge, result.gouge3):
        assert not [n for n in zipfile.ZipFile(path).namelist() if "/native/" in n]
    got = _host(result.gouge)
    assert "numba" in got["imported"] and got["rows"] == _core_rows()
    bindir = Path(sys.executable).parent
    env = {**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"}, "PATH": str(bindir)}
    done = subprocess.run([str(bindir / "stz"), "fmu", "build", "--out", str(tmp_path / "cli")], env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "note: the gouge FMUs carry no native layer library (no C compiler" in done.stderr


def test_a_compiler_that_fails_on_the_sources_leaves_the_fmus_on_numba(tmp_path, monkeypatch):
    from stz_fmu.native import compile as native_compile

    def failing(*args, **kwargs):
        raise native_compile.CompileError("cc failed on the native sources:\nstz_layer.c:1: error: injected")

    monkeypatch.setattr(native_compile, "compile_library", failing)
    result = build(tmp_path / "dist")
    assert result.no_native_layer == "cc failed on the native sources:"
    assert not [n for n in zipfile.ZipFile(result.gouge).namelist() if "/native/" in n]
