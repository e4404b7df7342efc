"""The FMUs' exit guard (fmu.pythonfmu.shell_base.guard_process_exit) with any number of
loaded and unloaded copies of a binary: a host that extracts an FMU twice and
frees each copy (freeInstance, then freeLibrary) exits normally, 200 times in a
row for each FMU (issue 16: 5 of 5 exits crashed with SIGSEGV in the guard,
which called into the second copy after it was unmapped)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

HOST = Path(__file__).with_name("two_extraction_host.py")
ROOT = Path(__file__).resolve().parents[2]
FMUS = ("gouge", "gouge3", "loader")


def _exits(fmu: Path, count: int, *flags: str) -> dict:
    proc = subprocess.run([sys.executable, str(HOST), str(fmu), str(count), *flags],
                          capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("which", FMUS)
def test_two_extractions_freed_exit_cleanly(fmus, which):
    report = _exits(getattr(fmus, which), 10)
    assert report == {"exits": 10, "crashes": 0, "statuses": [0] * 10}


@pytest.mark.slow
@pytest.mark.parametrize("which", FMUS)
def test_two_extractions_freed_exit_cleanly_200_times(fmus, which):
    report = _exits(getattr(fmus, which), 200)
    assert report == {"exits": 200, "crashes": 0, "statuses": [0] * 200}


@pytest.mark.parametrize("which", FMUS)
def test_two_stepped_extractions_removed_after_use_exit_cleanly(fmus, which):
    """As fmpy.simulate_fmu does: each copy stepped, freed and its folder removed."""
    report = _exits(getattr(fmus, which), 3, "--step", "--rm")
    assert report["crashes"] == 0, report
