"""Property test: the random FMI call sequences of test_fmu_property.py against
the native FMUs (tests/fmu/native_call_sequences.py: the same sequences and
oracle, with FMI 2.0's statuses for refusals), each in a fresh process: no
crash, no violation."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from native_fixtures import native_fmus

RUNNER = Path(__file__).with_name("native_call_sequences.py")
ROOT = Path(__file__).resolve().parents[2]


def _run(fmu_dir: Path, first: int, count: int) -> list[dict]:
    env = dict(os.environ, PYTHONPATH=str(ROOT), OPENBLAS_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, str(RUNNER), str(fmu_dir), str(first), str(count)],
                          capture_output=True, text=True, env=env, timeout=900)
    assert proc.returncode == 0, f"the runner itself failed: {proc.stderr[-2000:]}"
    return [json.loads(line) for line in proc.stdout.splitlines() if line.strip()]


def _check(records: list[dict], expected: int) -> None:
    assert len(records) == expected
    bad = [r for r in records if r["exit"] != 0 or r["violations"]]
    assert not bad, json.dumps(bad[:3], indent=1)
    assert {r["fmu"] for r in records} == {"gouge", "loader"}
    assert sum(r["calls"] for r in records) > 10 * expected


def test_random_call_sequences_on_the_native_fmus(tmp_path_factory):
    _check(_run(native_fmus(tmp_path_factory).gouge.parent, 0, 40), 40)


@pytest.mark.slow
def test_many_random_call_sequences_on_the_native_fmus(tmp_path_factory):
    _check(_run(native_fmus(tmp_path_factory).gouge.parent, 1000, 150), 150)
