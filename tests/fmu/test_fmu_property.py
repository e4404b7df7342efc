"""Property test: random sequences of FMI calls (right and wrong order, good
and bad values, unknown references, wrong types, state save, serialization and
restore), each in a fresh process (tests/fmu/fmu_call_sequences.py), against an
oracle written from the FMI 2.0 state machine.  The host process must exit
normally every time and every call must have the outcome the oracle predicts."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

RUNNER = Path(__file__).with_name("fmu_call_sequences.py")
ROOT = Path(__file__).resolve().parents[2]


def _run(fmu_dir: Path, ranges: list[tuple[int, int]]) -> list[dict]:
    """Run the seed ranges, one runner process per range, at most two at a time."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), OPENBLAS_NUM_THREADS="1")
    procs = [subprocess.Popen([sys.executable, str(RUNNER), str(fmu_dir), str(first), str(count)],
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
             for first, count in ranges]
    records = []
    for proc in procs:
        out, _ = proc.communicate(timeout=900)
        assert proc.returncode == 0, f"the runner itself failed ({proc.returncode})"
        records.extend(json.loads(line) for line in out.splitlines() if line.strip())
    return records


def _check(records: list[dict], expected: int) -> None:
    assert len(records) == expected
    bad = [r for r in records if r["exit"] != 0 or r["violations"]]
    assert not bad, json.dumps(bad[:3], indent=1)
    # the sequences did exercise both FMUs and did make calls
    assert {r["fmu"] for r in records} == {"gouge", "loader"}
    assert sum(r["calls"] for r in records) > 10 * expected


def test_random_call_sequences_never_crash_the_host(fmus):
    _check(_run(fmus.gouge.parent, [(0, 12)]), 12)


@pytest.mark.slow
def test_many_random_call_sequences_never_crash_the_host(fmus):
    _check(_run(fmus.gouge.parent, [(1000, 100), (2000, 100)]), 200)
