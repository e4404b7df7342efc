"""The CLI when its reader goes away or the user interrupts it (issue 16):
`stz scenarios | true` and `stz params | head -1` end without a BrokenPipe
traceback; Ctrl-C during a sweep prints one line, no worker tracebacks."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


@pytest.mark.parametrize("args", [["scenarios"], ["params"], ["params", "--markdown"]])
def test_a_reader_that_closes_the_pipe_gets_no_traceback(tmp_path, args):
    """The pipe's reader is gone before the command writes (as `| true`)."""
    proc = subprocess.Popen([sys.executable, "-m", "stz_core.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=tmp_path, env=ENV)
    proc.stdout.close()
    with proc.stderr:
        err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert err == "", err
    assert proc.returncode == 1


def test_head_of_params_gets_no_traceback(tmp_path):
    """`stz params | head -1` through a real shell pipe."""
    proc = subprocess.run(f"'{sys.executable}' -m stz_core.cli params | head -1", shell=True,
                          capture_output=True, text=True, cwd=tmp_path, env=ENV, timeout=60)
    assert proc.stderr == "", proc.stderr
    assert len(proc.stdout.splitlines()) == 1


def _sweep_started(cwd: Path) -> subprocess.Popen:
    """A sweep of 8 points on 2 workers in its own session, once its first progress line is out."""
    grid = ["--grid", "B=0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "stz_core.cli", "sweep", "r100-frictional-unvibrated", *grid,
         "--workers", "2", "--set", "n_cells=30", "--set", "strain_end=0.5", "--out", str(cwd / "OUT")],
        stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, cwd=cwd, env=ENV,
        start_new_session=True,
    )
    line = proc.stderr.readline()
    if "points done" not in line:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        raise AssertionError(f"the sweep printed no progress line: {line!r}")
    return proc


def test_ctrl_c_during_a_sweep_prints_one_line_and_no_worker_traceback(tmp_path):
    """SIGINT to the whole process group, as Ctrl-C in a terminal sends it."""
    proc = _sweep_started(tmp_path)
    try:
        os.killpg(proc.pid, signal.SIGINT)
        rest = proc.communicate(timeout=60)[1]
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    lines = [ln for ln in rest.splitlines() if "points done" not in ln]
    assert lines == ["stz: interrupted"], rest
    assert proc.returncode == 130
    assert list(tmp_path.iterdir()) == []


def test_sigterm_to_a_sweep_ends_its_workers_too(tmp_path):
    """`kill PID` of a sweep: its pool's workers (forked with the CLI's SIGTERM
    handler) are ended, not left computing or waiting after the command exits."""
    proc = _sweep_started(tmp_path)
    try:
        proc.send_signal(signal.SIGTERM)
        rest = proc.communicate(timeout=60)[1]
        gone = False
        for _ in range(40):
            try:
                os.killpg(proc.pid, 0)
            except ProcessLookupError:
                gone = True
                break
            time.sleep(0.05)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        proc.stderr.close()
    assert proc.returncode == 143
    assert [ln for ln in rest.splitlines() if "points done" not in ln] == ["stz: terminated"], rest
    assert gone, "a worker outlived the sweep"
    assert list(tmp_path.iterdir()) == []
