"""numba's cache of the compiled engine: loaded without refreshing the compiler,
to the same machine code and the same numbers as numba's own loading."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("numba")

ROOT = Path(__file__).resolve().parents[2]

_RUN = """
import json, sys
quick = sys.argv[1] == "quick"
from stz_core import numba_cache
numba_cache._QUICK_LOAD = quick
from stz_core import bdf
from stz_core.run import run
from stz_core.spec import RunSpec
r = RunSpec("r10-frictional-unvibrated", "table1",
            {"n_cells": 30, "strain_end": 0.05, "engine": "compiled"}).resolve()
res = run(r)
steps = bdf.steps
print(json.dumps({
    "quick_cache": type(steps._cache).__name__,
    "hits": sum(steps.stats.cache_hits.values()), "misses": sum(steps.stats.cache_misses.values()),
    "registries_loaded": "numba.np.arraymath" in sys.modules,
    "stress": res.series["shear_stress"].tolist(), "chi": res.chi[-1].tolist(),
}))
"""


def _run(mode: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", _RUN, mode], capture_output=True, text=True, timeout=600,
                         env=env, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_quick_loading_gives_numbas_machine_code_and_numbers():
    numba_way = _run("numba")  # also warms the cache if this copy of the code is new
    quick = _run("quick")
    assert numba_way["quick_cache"] == "FunctionCache" and quick["quick_cache"] == "QuickLoadCache"
    assert quick["hits"] >= 1 and quick["misses"] == 0  # loaded from the cache, not compiled
    assert numba_way["registries_loaded"] and not quick["registries_loaded"]
    assert quick["stress"] == numba_way["stress"] and quick["chi"] == numba_way["chi"]  # bit for bit
    assert max(quick["stress"]) > 0.0
