"""`stz report` stopped by SIGTERM or Ctrl-C while its pool computes the runs and
while it draws the figures: it ends at once with one line and its exit status,
no worker process outlives it, and no report item is left in the folder."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

#: A behavioural bound, not a timing: the pool's workers are ended, not waited for
#: (a figure takes about a second, the remaining runs and figures many).
EXIT_BOUND_S = 5.0


def _alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _last_of(what: str) -> Callable[[str], bool]:
    """The progress line ``what k/n`` with k = n: the pool has finished those."""
    def seen(text: str) -> bool:
        if not text.startswith(what + " "):
            return False
        k, n = text.split()[-1].split("/")
        return k == n
    return seen


def _first(what: str) -> Callable[[str], bool]:
    """The first progress line that starts with ``what``."""
    return lambda text: text.startswith(what)


#: The pool's runs, its perturbed runs (only those the passing claims read), and the
#: figures' pool (after the last perturbed run).
PHASES = {"runs": _first("runs 10/"), "perturbed runs": _first("perturbed runs 10/"),
          "figures": _last_of("perturbed runs")}


@pytest.mark.parametrize("phase", sorted(PHASES))
@pytest.mark.parametrize(("sig", "status", "line"), [(signal.SIGTERM, 143, "stz: terminated"),
                                                     (signal.SIGINT, 130, "stz: interrupted")])
def test_a_signal_ends_the_report_and_its_workers_at_once(tmp_path: Path, phase, sig, status, line) -> None:
    out = tmp_path / "report"
    proc = subprocess.Popen([sys.executable, "-m", "stz_core.cli", "report", "--quick", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            start_new_session=True)
    try:
        seen = []
        for text in proc.stderr:
            seen.append(text)
            if PHASES[phase](text):
                break
        assert seen and PHASES[phase](seen[-1]), seen
        sent = time.monotonic()
        if sig == signal.SIGINT:
            os.killpg(proc.pid, sig)  # the whole group, as a terminal's Ctrl-C
        else:
            proc.send_signal(sig)  # the command alone, as `kill PID`: it must end its workers itself
        rest = proc.communicate(timeout=60)[1]
        took = time.monotonic() - sent
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        proc.stderr.close()
    assert proc.returncode == status
    assert [ln for ln in rest.splitlines() if not ln.startswith(("runs ", "perturbed runs "))] == [line], rest
    assert took < EXIT_BOUND_S, took
    deadline = time.monotonic() + 2.0
    while _alive(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(proc.pid), "a worker outlived the report"
    assert not out.exists() or list(out.iterdir()) == []
