"""Wall time of the twelve Fig. 3 runs, and the engine against a straightforward
implementation (scipy BDF with a finite-difference Jacobian on the known
sparsity pattern, same grid, same tolerances) on one case.

Usage: python benchmarks/bench_core.py [--preset P] [--repeats K] [--baseline-case NAME ...]
Prints a Markdown block for docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.sparse import lil_matrix

from stz_core.layer import GougeLayer
from stz_core.run import output_times, run
from stz_core.scenarios import SCENARIOS

FIG3 = [n for n in SCENARIOS if n.startswith("r")]


def straightforward(params: dict, loading) -> tuple[np.ndarray, np.ndarray, int, float]:
    """The same equations through solve_ivp(BDF) with a finite-difference sparse Jacobian."""
    layer = GougeLayer(params)
    n = layer.n
    pattern = lil_matrix((n + 3, n + 3), dtype=bool)
    for i in range(n):
        for j in (i - 1, i, i + 1):
            if 0 <= j < n:
                pattern[i, j] = True
        pattern[i, n] = True
    pattern[n, : n + 1] = True
    pattern[n + 1, : n + 1] = True
    t_out = output_times(loading, float(params["strain_end"]), float(params["output_interval"]))

    def fun(t, y):
        g, r = loading.inputs(t)
        return layer.rhs(y, g, r)

    t0 = time.perf_counter()
    sol = solve_ivp(fun, (0.0, t_out[-1]), layer.get_state().y, method="BDF", t_eval=t_out,
                    jac_sparsity=pattern.tocsc(), rtol=layer.rtol, atol=layer.atol)
    wall = time.perf_counter() - t0
    if not sol.success:
        raise RuntimeError(sol.message)
    mu = sol.y[n] * float(params["pressure"])
    return t_out, mu, sol.nfev, wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--preset", default=None)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--baseline-case", action="append",
                    default=None, help="case(s) for the comparison (repeatable)")
    ap.add_argument("--set", dest="sets", action="append", default=[])
    args = ap.parse_args()
    from stz_core.registry import parse_assignments

    over = parse_assignments(args.sets)
    if not args.baseline_case:
        args.baseline_case = ["r10-frictionless-unvibrated", "r100-frictional-unvibrated"]
    totals = []
    per_case: dict[str, list[float]] = {n: [] for n in FIG3}
    for _ in range(args.repeats):
        total = 0.0
        for name in FIG3:
            sc = SCENARIOS[name]
            p = sc.params(args.preset, over)
            t0 = time.perf_counter()
            r = run(p, sc.loading(p))
            dt = time.perf_counter() - t0
            per_case[name].append(dt)
            total += dt
        totals.append(total)
    n_cells = SCENARIOS[FIG3[0]].params(args.preset, over)["n_cells"]
    print(f"### Twelve Fig. 3 runs (preset {args.preset or 'table1'}, n_cells {n_cells}, strain 7)\n")
    print("| scenario | median wall time (s) |\n|---|---|")
    for name in FIG3:
        print(f"| {name} | {statistics.median(per_case[name]):.3f} |")
    print(f"| **total** | **{statistics.median(totals):.2f}** (median of {args.repeats}) |\n")

    print("### Engine against the straightforward implementation\n")
    print("The straightforward implementation integrates the printed equations (exact yield kink,")
    print("rho_floor = 0) with scipy's BDF and a finite-difference Jacobian on the sparsity pattern;")
    print("the second row per case gives it the engine's smoothed kink too, isolating the Jacobian.\n")
    print("| case | engine (s) | straightforward, exact kink (s) | ratio | same kink handling (s) | ratio "
          "| max stress difference / p |")
    print("|---|---|---|---|---|---|---|")
    for case in args.baseline_case:
        sc = SCENARIOS[case]
        p = sc.params(args.preset, over)
        p_exact = sc.params(args.preset, {**over, "rho_floor": 0.0})
        loading = sc.loading(p)
        fast, slow, same = [], [], []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            r = run(p, loading)
            fast.append(time.perf_counter() - t0)
            _, mu_exact, _, wall = straightforward(p_exact, loading)
            slow.append(wall)
            _, _, _, wall_same = straightforward(p, loading)
            same.append(wall_same)
        err = np.max(np.abs(r["shear_stress"] - mu_exact)) / float(p["pressure"])
        f, s_, m = (statistics.median(x) for x in (fast, slow, same))
        print(f"| {case} | {f:.3f} | {s_:.3f} | {s_ / f:.1f}x | {m:.3f} | {m / f:.1f}x | {err:.1e} |")


if __name__ == "__main__":
    main()
