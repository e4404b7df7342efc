"""`stz cosim` under interrupts and oversized requests (issue 16): SIGINT ends
it with exit status 130 and SIGTERM with 143, one line on stderr, no partial
folder, however the signal falls among the FMU calls (before: exit 2, exit 0
with a full result, or a traceback); a stop time or step whose series would not
fit in memory is refused in one line before any FMU is built or loaded."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from stz_core.cli import main

ROOT = Path(__file__).resolve().parents[2]
N_CELLS = 20

# The CLI in a child that signals itself at a random moment after the master loop
# starts (the master's check of the step is the last thing before the FMUs are set up).
_SELF_SIGNALLING = textwrap.dedent("""
    import os, random, signal, sys, threading, time
    import stz_fmu.hosts.cosim as cosim
    from stz_core.cli import main

    sig, delay = getattr(signal, sys.argv[1]), float(sys.argv[2])
    check_step = cosim.check_step

    def check_then_arm(*args, **kwargs):
        check_step(*args, **kwargs)
        def fire():
            time.sleep(delay)
            os.kill(os.getpid(), sig)
        threading.Thread(target=fire, daemon=True).start()

    cosim.check_step = check_then_arm
    sys.exit(main(sys.argv[3:]))
""")


def _loaded(pid: int, library: str) -> bool:
    """Whether the process ``pid`` has ``library`` mapped."""
    try:
        return library in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def _cosim_args(fmus, out: Path, stop: str = "0.5") -> list[str]:
    return ["cosim", "--fmu-dir", str(fmus.gouge.parent), "--set", f"n_cells={N_CELLS}",
            "--loader", "stiffness=1e11", "--stop-time", stop, "--step", "1e-4", "--out", str(out)]


@pytest.mark.parametrize(("sig", "status", "line", "tries"),
                         [("SIGINT", 130, "stz: interrupted", 8), ("SIGTERM", 143, "stz: terminated", 4)])
def test_an_interrupt_anywhere_in_the_master_loop_ends_cleanly(fmus, tmp_path, sig, status, line, tries):
    rng = random.Random(16)
    for k in range(tries):
        delay = rng.uniform(0.0, 0.8) if k else 0.0  # the first at once: during the FMUs' set-up
        work = tmp_path / f"try{k}"
        work.mkdir()
        proc = subprocess.run(
            [sys.executable, "-c", _SELF_SIGNALLING, sig, str(delay), *_cosim_args(fmus, work / "out")],
            capture_output=True, text=True, timeout=300, cwd=work,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
        assert (proc.returncode, proc.stderr.strip()) == (status, line), (delay, proc.stdout, proc.stderr)
        assert list(work.iterdir()) == [], delay  # no result, no partial folder


def test_sigint_to_a_real_cosim_process_exits_130(fmus, tmp_path):
    """The signal from outside, as Ctrl-C sends it, once the co-simulation is under way."""
    proc = subprocess.Popen([sys.executable, "-m", "stz_core.cli", *_cosim_args(fmus, tmp_path / "out", "5")],
                            stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=tmp_path,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        deadline = time.monotonic() + 120
        while not _loaded(proc.pid, "SpringBlockLoader.so"):  # both FMUs are loaded: the loop is near
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.05)
        time.sleep(0.5)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=240)  # the FMU call under way ends first (a cold first
        # step compiles the engine, which can take a minute on a loaded machine)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert (proc.returncode, err.strip()) == (130, "stz: interrupted"), (out, err)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("args", "fragment"), [
    (["--stop-time", "1e5"], "82 GiB > MAX_RESULT_BYTES"),
    (["--step", "1e-300"], "communication steps"),
    (["--stop-time", "1e300", "--step", "1e-300"], "inf communication steps"),
    (["--step", "nan"], "--step must be a positive finite number"),
    (["--stop-time", "inf"], "--stop-time must be a positive finite number"),
    (["--step", "0"], "--step must be a positive finite number"),
])
def test_an_oversized_or_unreal_cosim_is_refused_before_the_work(tmp_path, capsys, args, fragment):
    """--fmu-dir names no FMUs: the refusal comes before they are looked for (or built)."""
    out = tmp_path / "out"
    assert main(["cosim", "--fmu-dir", str(tmp_path / "none"), *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("stz: error:") and fragment in err, err
    assert list(tmp_path.iterdir()) == []


def test_the_api_refuses_an_oversized_cosim_before_loading(tmp_path):
    from stz_fmu.hosts.cosim import cosimulate

    from stz_core.registry import ParameterError

    with pytest.raises(ParameterError, match="memory limit"):
        cosimulate(tmp_path / "absent.fmu", tmp_path / "absent.fmu", {}, {"stiffness": 1e11}, 1e5, 1e-4)


# The CLI in a child whose gouge takes 60 s over its first step (as a first step that compiles
# the engine on a cold cache can take long), and which sends itself SIGINT twice during it.
_LONG_FIRST_STEP = textwrap.dedent("""
    import os, signal, sys, threading, time
    import stz_fmu.hosts.host as host
    from stz_core.cli import main

    load = host.load

    def load_then_slow_down(path, name, *args, **kwargs):
        slave = load(path, name, *args, **kwargs)
        if name == "gouge":
            model = next(m for n, m in sys.modules.items() if n.endswith(".fmu.pythonfmu.gouge_model"))
            step = model.GougeModel.step_model
            calls = []

            def slow_first_step(self, t, h):
                if not calls:
                    calls.append(t)
                    threading.Thread(target=ctrl_c_twice, daemon=True).start()
                    time.sleep(60)
                return step(self, t, h)

            model.GougeModel.step_model = slow_first_step
        return slave

    def ctrl_c_twice():
        for _ in range(2):
            time.sleep(0.5)
            os.kill(os.getpid(), signal.SIGINT)

    host.load = load_then_slow_down
    sys.exit(main(sys.argv[1:]))
""")


def test_a_second_ctrl_c_interrupts_a_long_fmu_call(fmus, tmp_path):
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-c", _LONG_FIRST_STEP, *_cosim_args(fmus, tmp_path / "out")],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert (proc.returncode, proc.stderr.strip()) == (130, "stz: interrupted"), proc.stderr
    assert time.monotonic() - t0 < 50  # well before the 60 s step would have ended
    assert list(tmp_path.iterdir()) == []
