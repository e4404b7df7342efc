"""Probe: does a Python host exit cleanly after it has used the FMUs?

Each run is a fresh interpreter (a subprocess, one at a time) that loads
StzGouge.fmu and SpringBlockLoader.fmu through fmpy, sets good and bad inputs
(NaN, infinite, negative, out of range), steps both, frees both and exits
normally (``sys.exit``, so the interpreter and then the C runtime run all their
exit handlers).  A run counts as a crash if its exit status is not 0 (a signal
such as SIGABRT from glibc's heap checks, or SIGSEGV, included).

``--unguarded`` disables the FMUs' exit guard (``stz_fmu.pythonfmu.shell.guard_process_exit``)
in the child, to compare with the unprotected pythonfmu binary.  ``--valgrind``
runs one child under valgrind's memcheck instead and counts the invalid memory
accesses reported inside the FMU binaries (the exit-time use-after-free shows
as an invalid read in ``finalizePythonInterpreter``); ``--core-only`` runs the
core the same way without any FMU, for comparison.

    python benchmarks/probe_fmu_exit.py --runs 200 [--malloc-debug] [--unguarded]
    python benchmarks/probe_fmu_exit.py --valgrind [--unguarded | --core-only]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = textwrap.dedent("""
    import math, sys, faulthandler
    faulthandler.enable()
    from stz_fmu.hosts import host
    gouge_path, loader_path, unguarded = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
    g = host.load(gouge_path, "gouge", {"n_cells": 20})
    b = host.load(loader_path, "loader", {"stiffness": 1e9, "block_mass": 1e3})
    if unguarded:
        for name, module in list(sys.modules.items()):
            if name.endswith(".fmu.pythonfmu.shell"):
                module._RELEASERS.clear()
    times = {"gouge": 0.0, "loader": 0.0}
    inputs = [(100.0, 5e-4), (math.nan, 0.0), (-1.0, 0.0), (200.0, -0.1), (math.inf, 0.0),
              (50.0, 0.0), (1e9, 0.0), (100.0, 1e-3)]
    for k, (rate, rho) in enumerate(inputs):
        g.set({"strain_rate": rate, "rho": rho})
        b.set({"shear_stress": [1e6, math.nan, 2e6][k % 3], "load_velocity": [2.0, -5e4, 1.0][k % 3]})
        for name, s in (("gouge", g), ("loader", b)):
            try:
                s.fmu.doStep(times[name], 1e-4)
                times[name] += 1e-4
            except Exception:  # a refused step (fmi2Discard): the FMU's time stays
                pass
        g.get_reals(["shear_stress", "slip"])
        b.get_reals(["velocity", "strain_rate"])
    g.close()
    b.close()
    sys.exit(0)
""")


#: The same good inputs stepped through the core directly, without any FMU (``--core-only``).
CORE_CHILD = textwrap.dedent("""
    import sys, faulthandler
    faulthandler.enable()
    from stz_core.layer import GougeLayer
    from stz_core.registry import resolve
    layer = GougeLayer(resolve(overrides={"n_cells": 20}))
    for rate, rho in [(100.0, 5e-4), (50.0, 0.0), (100.0, 1e-3)]:
        layer.advance(1e-4, rate, rho)
    sys.exit(0)
""")


def child_command(fmus: Path, unguarded: bool, core_only: bool = False) -> list[str]:
    if core_only:
        return [sys.executable, "-c", CORE_CHILD]
    return [sys.executable, "-c", CHILD, str(fmus / "StzGouge.fmu"), str(fmus / "SpringBlockLoader.fmu"),
            "1" if unguarded else "0"]


def child_env(malloc_debug: bool) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT), OPENBLAS_NUM_THREADS="1")
    if malloc_debug:
        env["PYTHONMALLOC"] = "debug"
    return env


def run_many(fmus: Path, runs: int, malloc_debug: bool, unguarded: bool) -> int:
    crashes: list[str] = []
    seconds: list[float] = []
    for i in range(runs):
        start = time.perf_counter()
        done = subprocess.run(child_command(fmus, unguarded), env=child_env(malloc_debug),
                              capture_output=True, text=True, timeout=300)
        seconds.append(time.perf_counter() - start)
        if done.returncode != 0:
            tail = done.stderr.strip().splitlines()[-1:] or ["(no stderr)"]
            crashes.append(f"run {i}: exit status {done.returncode}: {tail[0][:200]}")
    mode = ("PYTHONMALLOC=debug" if malloc_debug else "default allocator") + (
        ", exit guard disabled" if unguarded else ", exit guard on")
    print(f"{runs} runs ({mode}): {len(crashes)} crashes; median run {statistics.median(seconds):.2f} s")
    for line in crashes:
        print("  " + line)
    return len(crashes)


def run_valgrind(fmus: Path, unguarded: bool, core_only: bool = False) -> int:
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        raise SystemExit("valgrind is not installed")
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "memcheck.txt"
        env = child_env(False)
        env["PYTHONMALLOC"] = "malloc"  # let memcheck see every Python allocation
        subprocess.run([valgrind, "--num-callers=12", f"--log-file={log}",
                        *child_command(fmus, unguarded, core_only)],
                       env=env, capture_output=True, text=True, timeout=1800)
        text = log.read_text()
    records = re.split(r"\n==\d+== \n", text)
    invalid = [r for r in records if re.search(r"Invalid (read|write|free)", r)]
    # ld.so's own string reads while it maps libraries are a known memcheck false positive
    outside_loader = [r for r in invalid if "dl-load.c" not in r]
    inside = [r for r in invalid if re.search(r"StzGouge\.so|SpringBlockLoader\.so", r)]
    mode = "core only, no FMU" if core_only else ("exit guard disabled" if unguarded else "exit guard on")
    print(f"valgrind memcheck ({mode}): {len(invalid)} invalid accesses, {len(outside_loader)} outside "
          f"ld.so's library mapping, {len(inside)} inside the FMU binaries")
    for r in inside:
        print(textwrap.indent("\n".join(r.strip().splitlines()[:6]), "  "))
    return len(inside)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--malloc-debug", action="store_true", help="PYTHONMALLOC=debug in the children")
    ap.add_argument("--unguarded", action="store_true", help="disable the FMUs' exit guard in the children")
    ap.add_argument("--valgrind", action="store_true", help="one child under valgrind's memcheck")
    ap.add_argument("--core-only", action="store_true",
                    help="with --valgrind: step the core directly, without the FMUs, for comparison")
    ap.add_argument("--fmu-dir", type=Path, default=None, help="prebuilt FMUs (default: build them afresh)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="stz_exit_probe_") as tmp:
        fmus = args.fmu_dir
        if fmus is None:
            from stz_fmu.build import build

            fmus = build(Path(tmp)).gouge.parent
        if args.valgrind:
            run_valgrind(fmus, args.unguarded, args.core_only)
        else:
            run_many(fmus, args.runs, args.malloc_debug, args.unguarded)


if __name__ == "__main__":
    main()
