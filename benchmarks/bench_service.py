"""Service benchmark on loopback (127.0.0.1 only; every loop is bounded in count and time).

1. Status-poll latency: ``--pollers`` concurrent keep-alive clients each send
   ``--polls`` GET /runs/{id} (stopped after ``--time-limit`` s at the latest).
2. Identical-request latency: POST /runs of a request whose run has succeeded
   (answered from the store), from the same number of clients.
3. Throughput: ``--runs`` distinct small model runs (the real runner) through
   a service with N workers and with one worker, and the core alone (run +
   write_run in a loop in this process), in runs per minute.

Usage: python benchmarks/bench_service.py [--workers N] [--pollers 50] [--polls 40] [--runs 12]
Prints a Markdown block for docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from service_fixtures import LONG, Server

#: A small model run: about a second with its figures.
RUN = {"n_cells": 60, "strain_end": 1.0}
POLL_TARGET_MS = 20.0
HIT_TARGET_MS = 50.0


async def _client(
    host: str,
    port: int,
    requests: list[bytes],
    deadline: float,
    out: list[float],
    interval: float,
    server_times: list[float] | None = None,
) -> None:
    reader, writer = await asyncio.open_connection(host, port)
    try:
        for raw in requests:
            if time.monotonic() > deadline:
                break
            t0 = time.perf_counter()
            writer.write(raw)
            await writer.drain()
            head = await reader.readuntil(b"\r\n\r\n")
            status = int(head.split(b" ", 2)[1])
            length = 0
            for line in head.split(b"\r\n"):
                low = line.lower()
                if low.startswith(b"content-length:"):
                    length = int(line.split(b":", 1)[1])
                elif low.startswith(b"server-timing:") and server_times is not None:
                    server_times.append(float(low.split(b"dur=", 1)[1]) / 1e3)
            await reader.readexactly(length)
            out.append(time.perf_counter() - t0)
            if interval > 0:
                await asyncio.sleep(max(0.0, interval - (time.perf_counter() - t0)))
            if status not in (200, 202):
                raise RuntimeError(f"status {status}")
    finally:
        writer.close()


def _request(method: str, path: str, body: dict | None = None) -> bytes:
    data = b"" if body is None else json.dumps(body).encode()
    head = f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: keep-alive\r\n"
    if body is not None:
        head += f"Content-Type: application/json\r\nContent-Length: {len(data)}\r\n"
    return (head + "\r\n").encode() + data


def load(
    server: Server,
    raw: bytes,
    clients: int,
    per_client: int,
    time_limit: float,
    interval: float = 0.0,
    server_times: list[float] | None = None,
) -> list[float]:
    """Latencies (s) of ``clients`` x ``per_client`` identical requests; each client waits
    ``interval`` s from one request to the next (0: back to back)."""

    async def go() -> list[float]:
        out: list[float] = []
        deadline = time.monotonic() + time_limit
        tasks = []
        for _k in range(clients):  # started one after another, spread over one interval
            coro = _client(
                "127.0.0.1", server.port, [raw] * per_client, deadline, out, interval, server_times
            )
            tasks.append(asyncio.create_task(coro))
            await asyncio.sleep(interval / clients if interval else 0)
        await asyncio.gather(*tasks)
        return out

    return asyncio.run(go())


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, round(q / 100 * (len(xs) - 1)))] * 1e3


def throughput(workers: int, n_runs: int, root: Path, timeout: float) -> float:
    """Runs per minute of ``n_runs`` distinct model runs through a fresh service."""
    data = root / f"tp-{workers}"
    s = Server(data, "--workers", str(workers)).start()
    try:
        # warm the pool: every worker imports the model once before the clock starts
        warm = [
            s.post("/runs", {"parameters": {**RUN, "strain_end": 0.1, "n_cells": 10 + i}})[1]["id"]
            for i in range(workers)
        ]
        for w in warm:
            s.wait(w, timeout=timeout)
        t0 = time.perf_counter()
        ids = [
            s.post("/runs", {"parameters": {**RUN, "n_cells": RUN["n_cells"] + i}})[1]["id"]
            for i in range(n_runs)
        ]
        finals = [s.wait(i, timeout=timeout) for i in ids]
        wall = time.perf_counter() - t0
    finally:
        s.stop()
    bad = [r["status"] for r in finals if r["status"] != "succeeded"]
    if bad:
        raise RuntimeError(f"runs did not succeed: {bad}")
    return n_runs / wall * 60.0


def core_alone(n_runs: int, root: Path) -> float:
    """Runs per minute of run + write_run in a loop, in this process."""
    from stz_core.io import write_run
    from stz_core.registry import resolve
    from stz_core.run import run

    t0 = time.perf_counter()
    for i in range(n_runs):
        result = run(resolve(overrides={**RUN, "n_cells": RUN["n_cells"] + i}))
        write_run(result, root / f"core-{i}", figure_formats=("png", "svg"))
    return n_runs / (time.perf_counter() - t0) * 60.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--pollers", type=int, default=50)
    ap.add_argument("--polls", type=int, default=40, help="requests per poller")
    ap.add_argument("--runs", type=int, default=12, help="model runs per throughput measurement")
    ap.add_argument("--interval", type=float, default=0.1, help="seconds between one poller's requests")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved throughput measurements (median)")
    ap.add_argument("--time-limit", type=float, default=60.0, help="seconds per latency phase at most")
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="bench-service-"))
    try:
        s = Server(root / "latency", "--workers", "1").start()
        try:
            body = {"scenario": "r100-frictional-vibrated", "parameters": {"n_cells": 30, "strain_end": 0.5}}
            rid = s.post("/runs", body)[1]["id"]
            s.wait(rid)
            load(s, _request("GET", f"/runs/{rid}"), 5, 20, 10)  # warm-up
            get, post = _request("GET", f"/runs/{rid}"), _request("POST", "/runs", body)
            load_before = os.getloadavg()[0]
            poll_app: list[float] = []
            hit_app: list[float] = []
            polls = load(s, get, args.pollers, args.polls, args.time_limit, args.interval, poll_app)
            hits = load(s, post, args.pollers, args.polls, args.time_limit, args.interval, hit_app)
            polls_flat = load(s, get, args.pollers, args.polls, args.time_limit)
            hits_flat = load(s, post, args.pollers, args.polls, args.time_limit)
            # a run that is computing (its record is rebuilt on every poll; its worker uses a core)
            busy = s.post("/runs", {"parameters": LONG})[1]["id"]
            s.wait(busy, ("running",))
            get_busy = _request("GET", f"/runs/{busy}")
            polls_busy = load(s, get_busy, args.pollers, args.polls, args.time_limit, args.interval)
            s.request("DELETE", f"/runs/{busy}")
        finally:
            s.stop()
        ones, manys, cores = [], [], []
        for k in range(args.repeats):  # interleaved, so a change in the machine's load hits both alike
            cores.append(core_alone(max(3, args.runs // 2), root / f"core-{k}"))
            ones.append(throughput(1, args.runs, root / f"one-{k}", 600))
            manys.append(throughput(args.workers, args.runs, root / f"many-{k}", 600))
        one, many = statistics.median(ones), statistics.median(manys)
    finally:
        shutil.rmtree(root, ignore_errors=True)

    ratio = many / one
    print(
        f"`python benchmarks/bench_service.py --workers {args.workers} --pollers {args.pollers} "
        f"--polls {args.polls} --runs {args.runs} --repeats {args.repeats}`, {time.strftime('%Y-%m-%d')}:\n"
    )
    print("| measurement | requests | p50 (ms) | p95 (ms) | p99 (ms) | target | met |")
    print("|---|---|---|---|---|---|---|")
    paced = f"{args.pollers} clients, each every {args.interval:g} s"
    flat = f"{args.pollers} clients back to back (saturation)"
    for name, xs, target in (
        (f"status poll GET /runs/{{id}}, {paced}", polls, POLL_TARGET_MS),
        (f"identical request POST /runs (cache hit), {paced}", hits, HIT_TARGET_MS),
        (f"status poll, time in the service (Server-Timing), {paced}", poll_app, POLL_TARGET_MS),
        (f"identical request, time in the service (Server-Timing), {paced}", hit_app, HIT_TARGET_MS),
        (f"status poll of a running run (its worker computing), {paced}", polls_busy, POLL_TARGET_MS),
        (f"status poll GET /runs/{{id}}, {flat}", polls_flat, POLL_TARGET_MS),
        (f"identical request POST /runs (cache hit), {flat}", hits_flat, HIT_TARGET_MS),
    ):
        p99 = pct(xs, 99)
        print(
            f"| {name} | {len(xs)} | {pct(xs, 50):.2f} | "
            f"{pct(xs, 95):.2f} | {p99:.2f} | p99 < {target:g} | {'yes' if p99 < target else 'no'} |"
        )
    print()
    print(
        f"| {args.runs} runs of n_cells {RUN['n_cells']}, strain {RUN['strain_end']} (png+svg figures) "
        f"| median runs/min | each of {args.repeats} |"
    )
    print("|---|---|---|")
    rows = (
        ("core alone (run + write_run in one process)", cores),
        ("service, 1 worker", ones),
        (f"service, {args.workers} workers", manys),
    )
    for name, xs in rows:
        print(f"| {name} | {statistics.median(xs):.1f} | {', '.join(f'{x:.0f}' for x in xs)} |")
    target = 0.8 * args.workers
    print(
        f"\n{args.workers} workers / 1 worker = {ratio:.2f} (target >= {target:.2f}: "
        f"{'met' if ratio >= target else 'not met'}); mean paced poll {statistics.mean(polls) * 1e3:.2f} ms; "
        f"load average {load_before:.1f} before, {os.getloadavg()[0]:.1f} after on {os.cpu_count()} cores."
    )


if __name__ == "__main__":
    main()
