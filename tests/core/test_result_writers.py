"""Writers of result folders side by side (issue 16): concurrent writers of one
target end each in a result or a one-line refusal, never a raw OSError; the
temporary folders a SIGKILL leaves behind are removed by later writers once
they are provably dead (their owner's lock is free), never while their writer
lives; the files of a result carry the permissions of the umask."""

from __future__ import annotations

import fcntl
import multiprocessing
import os
import signal
import stat
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest

from stz_core import results
from stz_core.cli import main

ROOT = Path(__file__).resolve().parents[2]
TINY = ["--set", "n_cells=30", "--set", "strain_end=0.05", "--quiet"]


def _write_run_folder(target: Path, tag: str) -> str:
    """One writer: a run folder through result_folder; returns 'ok', 'refused' or the raw error."""
    try:
        with results.result_folder(target, results.RUN) as tmp:
            for name in results.run_files(("png",)):
                (tmp / name).write_text(f"{tag}\n")
        return "ok"
    except results.OutputError as exc:
        return "refused" if "\n" not in str(exc) else f"two lines: {exc!r}"
    except Exception as exc:
        return f"raw {type(exc).__name__}: {exc}"


def test_concurrent_writers_in_threads_end_in_a_result_or_a_refusal(tmp_path):
    target = tmp_path / "out"
    n, rounds = 12, 15
    outcomes: list[str] = []
    for r in range(rounds):
        barrier = threading.Barrier(n)

        def writer(i: int, r: int = r, barrier: threading.Barrier = barrier) -> None:
            barrier.wait()
            outcomes.append(_write_run_folder(target, f"{r}.{i}"))

        threads = [threading.Thread(target=writer, args=(i,)) for i in range(n)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    assert [o for o in outcomes if o not in ("ok", "refused")] == []
    assert len(outcomes) == n * rounds
    assert results.kind_of(target) == results.RUN
    assert len({(target / name).read_text() for name in results.run_files(("png",))}) == 1  # one writer's
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def _process_writer(target: str, tag: str, queue) -> None:
    queue.put(_write_run_folder(Path(target), tag))


def test_concurrent_writers_in_processes_end_in_a_result_or_a_refusal(tmp_path):
    target = tmp_path / "out"
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    outcomes = []
    for r in range(6):
        procs = [ctx.Process(target=_process_writer, args=(str(target), f"{r}.{i}", queue)) for i in range(6)]
        for p in procs:
            p.start()
        for p in procs:
            p.join(60)
        outcomes += [queue.get(timeout=10) for _ in procs]
    assert [o for o in outcomes if o not in ("ok", "refused")] == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def _dead_partial(parent: Path, name: str) -> Path:
    """A temporary folder as a writer killed by SIGKILL leaves it: half a result and
    its owner file, whose lock died with the writer."""
    partial = parent / f".{name}.k1ll3d.new.partial"
    partial.mkdir()
    (partial / results.RUN_TIMESERIES).write_text("half\n")
    (partial / results.OWNER).write_text("12345\n")
    return partial


def test_a_dead_writers_partial_folder_is_removed_by_the_next_writer(tmp_path):
    dead = _dead_partial(tmp_path, "out")
    assert _write_run_folder(tmp_path / "out", "new") == "ok"
    assert not dead.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_partial_folder_that_is_not_provably_dead_is_kept(tmp_path):
    unowned = tmp_path / ".out.n0own3r.new.partial"  # no owner file: who knows
    unowned.mkdir()
    alive = _dead_partial(tmp_path, "out")
    fd = os.open(alive / results.OWNER, os.O_RDWR)
    fcntl.flock(fd, fcntl.LOCK_EX)  # its writer is alive
    other = _dead_partial(tmp_path, "other")  # another target's: not this writer's business
    try:
        assert _write_run_folder(tmp_path / "out", "new") == "ok"
        assert unowned.is_dir() and alive.is_dir() and other.is_dir()
    finally:
        os.close(fd)
    assert _write_run_folder(tmp_path / "out", "again") == "ok"
    assert unowned.is_dir() and not alive.exists() and other.is_dir()


_KILLED_WHILE_WRITING = textwrap.dedent("""
    import os, signal, sys
    import stz_core.plotting as plotting
    from stz_core.cli import main

    def figure_then_sigkill(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGKILL)

    plotting.run_figures = figure_then_sigkill
    sys.exit(main(sys.argv[1:]))
""")


def test_sigkill_while_writing_leaves_a_partial_that_the_next_run_removes(tmp_path):
    out = tmp_path / "OUT"
    args = ["run", "r100-frictional-unvibrated", *TINY, "--out", str(out)]
    proc = subprocess.run([sys.executable, "-c", _KILLED_WHILE_WRITING, *args], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    left = [p.name for p in tmp_path.iterdir()]
    assert len(left) == 1 and left[0].startswith(".OUT.") and left[0].endswith(".new.partial"), left
    assert main(args) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["OUT"]


def test_result_files_have_the_umasks_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        assert main(["run", "r100-frictional-unvibrated", *TINY, "--out", str(tmp_path / "run")]) == 0
        assert main(["steady", "--rates", "1,100", "--out", str(tmp_path / "steady")]) == 0
    finally:
        os.umask(old)
    for folder in ("run", "steady"):
        for p in [tmp_path / folder, *(tmp_path / folder).rglob("*")]:
            mode = stat.S_IMODE(p.lstat().st_mode)
            assert mode == (0o755 if p.is_dir() else 0o644), (p, oct(mode))
    assert stat.S_IMODE((tmp_path / "run" / "summary.json").stat().st_mode) == 0o644


@pytest.mark.parametrize("umask", [0o077, 0o002])
def test_other_umasks_are_followed_too(tmp_path, umask):
    old = os.umask(umask)
    try:
        assert _write_run_folder(tmp_path / "out", "x") == "ok"
        from stz_core.io import write_json

        with results.result_folder(tmp_path / "st", results.STEADY) as tmp:
            write_json(tmp / results.STEADY_TABLE, {"a": 1})  # through a temporary file (mkstemp: 0600)
    finally:
        os.umask(old)
    for p in [*(tmp_path / "out").iterdir(), *(tmp_path / "st").iterdir()]:
        assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~umask, p


def test_a_writer_that_finishes_while_a_cleaner_looks_keeps_its_folder(tmp_path, monkeypatch):
    """The window found in CI: a cleaner opens a live writer's owner file, the writer then
    finishes (unlinks the file, drops the lock) and goes on to check and move its folder; the
    cleaner's lock now succeeds, but the folder is not a dead writer's and must stay."""
    target = tmp_path / "out"
    tmp = results._temp_folder(target, "new")
    (tmp / "a.csv").write_text("x\n")
    owner = results._claim(tmp)
    real_open = os.open

    def open_then_writer_finishes(path, *args, **kwargs):
        fd = real_open(path, *args, **kwargs)
        if str(path).endswith(results.OWNER):
            results._release(tmp, owner)  # the writer finishes just after the cleaner opened
        return fd

    monkeypatch.setattr(results.os, "open", open_then_writer_finishes)
    assert results.remove_dead_partials(target) == []
    monkeypatch.setattr(results.os, "open", real_open)
    assert (tmp / "a.csv").read_text() == "x\n"
