"""Wall time of the twelve Fig. 3 runs with both engines, and the engines against a
straightforward implementation (scipy BDF with a finite-difference Jacobian on the
known sparsity pattern, same grid, same tolerances) on two cases.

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
    sol = solve_ivp(fun, (0.0, t_out[-1]), layer.get_state().x, method="BDF", t_eval=t_out,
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
    engines = ("compiled", "scipy")
    run(SCENARIOS[FIG3[0]].params(args.preset, {**over, "strain_end": 0.05}))  # load the compiled code
    totals: dict[str, list[float]] = {e: [] for e in engines}
    per_case: dict[tuple[str, str], list[float]] = {(n, e): [] for n in FIG3 for e in engines}
    for _ in range(args.repeats):
        for engine in engines:
            total = 0.0
            for name in FIG3:
                sc = SCENARIOS[name]
                p = sc.params(args.preset, {**over, "engine": engine})
                t0 = time.perf_counter()
                run(p, sc.loading(p))
                dt = time.perf_counter() - t0
                per_case[name, engine].append(dt)
                total += dt
            totals[engine].append(total)
    p0 = SCENARIOS[FIG3[0]].params(args.preset, over)
    print(f"### Twelve Fig. 3 runs (preset {args.preset or 'table1'}, n_cells {p0['n_cells']}, strain 7, "
          f"rtol {p0['rtol']:g})\n")
    print("| scenario | compiled (s) | scipy (s) | ratio |\n|---|---|---|---|")
    for name in FIG3:
        c, s_ = (statistics.median(per_case[name, e]) for e in engines)
        print(f"| {name} | {c:.3f} | {s_:.3f} | {s_ / c:.1f}x |")
    c, s_ = (statistics.median(totals[e]) for e in engines)
    print(f"| **total** | **{c:.2f}** | **{s_:.2f}** | **{s_ / c:.1f}x** |\n")
    print(f"(medians of {args.repeats})\n")

    print("### Engines against the straightforward implementation\n")
    print("The straightforward implementation integrates the printed equations (exact yield kink,")
    print("rho_floor = 0) with scipy's BDF and a finite-difference Jacobian on the sparsity pattern;")
    print("'same kink' gives it the engine's smoothed kink too, isolating the Jacobian. Ratios are")
    print("straightforward / compiled engine.\n")
    print("| case | compiled (s) | scipy engine (s) | straightforward, exact kink (s) | ratio "
          "| same kink (s) | ratio | max stress difference / p |")
    print("|---|---|---|---|---|---|---|---|")
    for case in args.baseline_case:
        sc = SCENARIOS[case]
        p = sc.params(args.preset, over)
        p_scipy = sc.params(args.preset, {**over, "engine": "scipy"})
        p_exact = sc.params(args.preset, {**over, "rho_floor": 0.0})
        loading = sc.loading(p)
        fast, eng, slow, same = [], [], [], []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            r = run(p, loading)
            fast.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            run(p_scipy, loading)
            eng.append(time.perf_counter() - t0)
            _, mu_exact, _, wall = straightforward(p_exact, loading)
            slow.append(wall)
            _, _, _, wall_same = straightforward(p, loading)
            same.append(wall_same)
        err = np.max(np.abs(r["shear_stress"] - mu_exact)) / float(p["pressure"])
        f, e, s_, m = (statistics.median(x) for x in (fast, eng, slow, same))
        print(f"| {case} | {f:.3f} | {e:.3f} | {s_:.3f} | {s_ / f:.1f}x | {m:.3f} | {m / f:.1f}x "
              f"| {err:.1e} |")


if __name__ == "__main__":
    main()
