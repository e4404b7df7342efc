"""Property test of the run bounds (issue 16): extreme but admissible parameters, each
run finishes or is refused within a bound, never hangs and never ends in anything but a
one-line error of the core.

Draws: every real parameter of the registry at its default, either end of its range
(the smallest value above an exclusive end), a subnormal where the range starts at 0,
or log-uniform within the range, with a few at once; small grids (3-30 cells) and short
strains, the compiled engine.  They run in a subprocess under an overall timeout, so a
hang fails the test instead of stalling the suite; the bound per run is the step budget
(docs/reliability.md, "Run bounds").
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

#: Draws, and the wall-time bound of one draw (s) on the 2-core CI machine.
N_DRAWS = 400
BOUND_S = 20.0

_WORKER = r"""
import json, math, sys, time
import numpy as np
from stz_core.integrators import SolverError
from stz_core.registry import REGISTRY, ParameterError
from stz_core.results import OutputError, check_run_size
from stz_core.run import run
from stz_core.spec import RunSpec

FIXED = {"strain_end", "output_interval", "n_cells", "engine", "rtol", "atol"}
reals = [p for p in REGISTRY.values() if p.kind == "real" and p.name not in FIXED]

def ends(p):
    lo = p.minimum if p.min_inclusive else float(np.nextafter(p.minimum, np.inf))
    hi = p.maximum if p.max_inclusive else float(np.nextafter(p.maximum, -np.inf))
    vals = [lo, hi]
    if p.minimum == 0.0:
        vals += [5e-324, 1e-320, 1e-309, 3e-308]
    return vals

def draw(rng, k):
    over = {"n_cells": int(rng.choice([3, 4, 7, 12, 30])),
            "strain_end": float(rng.choice([0.01, 0.05, 0.2, 1.0])),
            "output_interval": float(rng.choice([0.001, 0.01]))}
    if k < 2 * len(reals):  # every parameter alone at each end first
        p = reals[k // 2]
        over[p.name] = ends(p)[k % 2]
        return over
    for p in rng.choice(reals, size=int(rng.integers(1, 5)), replace=False):
        e = ends(p)
        u = rng.random()
        if u < 0.6:
            over[p.name] = float(e[int(rng.integers(len(e)))])
        else:
            lo = max(e[0], 1e-300) if e[0] >= 0 else e[0]
            hi = e[1]
            if lo > 0:
                over[p.name] = float(10 ** rng.uniform(math.log10(lo), math.log10(hi)))
            else:
                over[p.name] = float(rng.uniform(lo, hi))
    for name, choices in (("diffusion_form", ("linear", "quadratic", "none")),
                          ("q_source", ("local", "imposed"))):
        if rng.random() < 0.3:
            over[name] = str(rng.choice(choices))
    return over

rng = np.random.default_rng(int(sys.argv[2]))
run(RunSpec(None, None, {"n_cells": 3, "strain_end": 0.01}).resolve())  # the compiled code loaded
for k in range(int(sys.argv[1])):
    over = draw(rng, k)
    t0 = time.perf_counter()
    try:
        r = RunSpec(None, None, over).resolve()
        check_run_size(r.params)
        res = run(r)
        ok = bool(np.all(np.isfinite(res["shear_stress"])) and np.all(np.isfinite(res.chi)))
        out, msg = ("finished" if ok else "non-finite"), ""
    except (ParameterError, OutputError) as exc:
        out, msg = "refused", str(exc)
    except SolverError as exc:
        out, msg = type(exc).__name__, str(exc)
    except Exception as exc:
        out, msg = "crash:" + type(exc).__name__, str(exc)
    print(json.dumps({"over": over, "outcome": out, "message": msg, "wall": time.perf_counter() - t0}),
          flush=True)
"""


def test_extreme_parameters_finish_or_are_refused_within_the_bound(tmp_path):
    """N_DRAWS draws: each one finishes (finite stress and chi) or ends with a one-line
    ParameterError, OutputError or SolverError (naming the parameters), within BOUND_S."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.run([sys.executable, "-c", _WORKER, str(N_DRAWS), "16"], capture_output=True, text=True,
                          env=env, timeout=N_DRAWS * BOUND_S)
    rows = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert len(rows) == N_DRAWS
    (tmp_path / "draws.json").write_text(json.dumps(rows))
    counts: dict[str, int] = {}
    for row in rows:
        counts[row["outcome"]] = counts.get(row["outcome"], 0) + 1
    print("outcomes", counts, "max wall", max(r["wall"] for r in rows), "total", sum(r["wall"] for r in rows))
    bad = [r for r in rows if r["outcome"] not in ("finished", "refused", "SolverError", "StepBudgetError")]
    assert not bad, bad[:5]
    assert all(r["wall"] < BOUND_S for r in rows), max(rows, key=lambda r: r["wall"])
    assert all("\n" not in r["message"] for r in rows)
    solver = [r for r in rows if r["outcome"] in ("SolverError", "StepBudgetError")]
    assert all("=" in r["message"] for r in solver)  # names the parameter values
