"""The CLI's --out: it never destroys what is not a previous result of the same
command, refuses an unwritable output or an oversized request before any work,
and leaves no partial folder on SIGTERM."""

from __future__ import annotations

import contextlib
import importlib
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from stz_core.cli import main

TINY = ["--set", "n_cells=30", "--set", "strain_end=0.05", "--quiet"]
SWEEP = ["r100-frictional-unvibrated", "--grid", "B=0.1,0.2", "--workers", "1", *TINY]
ROOT = Path(__file__).resolve().parents[2]


def _user_folder(d: Path) -> dict[str, bytes]:
    """A folder of the user's own files; returns their contents."""
    (d / "src").mkdir(parents=True)
    (d / "notes.txt").write_text("x\n")
    (d / "src" / "model.f90").write_text("program p\nend\n")
    return _snapshot(d)


def _snapshot(d: Path) -> dict[str, bytes]:
    """Every path under ``d`` with its content (folders as a placeholder)."""
    return {str(p.relative_to(d)): p.read_bytes() if p.is_file() else b"<dir>" for p in sorted(d.rglob("*"))}


def _one_line_error(capsys, *fragments: str) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("stz: error:"), err
    for f in fragments:
        assert f in err, err
    return err


COMMAND_ARGS = {
    "run": ["run", "r100-frictional-unvibrated", *TINY],
    "steady": ["steady", "--rates", "1,100"],
    "sweep": ["sweep", *SWEEP],
}


@pytest.mark.parametrize("command", list(COMMAND_ARGS))
def test_out_dot_in_a_folder_of_other_files_is_refused(tmp_path, monkeypatch, capsys, command):
    """The reproduction of the issue: `cd d; stz run ... --out .` deleted notes.txt and src/."""
    d = tmp_path / "d"
    before = _user_folder(d)
    monkeypatch.chdir(d)
    assert main([*COMMAND_ARGS[command], "--out", "."]) == 2
    _one_line_error(capsys, "not empty")
    assert _snapshot(d) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]  # no partial folder beside it


@pytest.mark.parametrize("args", list(COMMAND_ARGS.values()), ids=list(COMMAND_ARGS))
def test_a_folder_of_other_files_is_kept(tmp_path, capsys, args):
    d = tmp_path / "d"
    before = _user_folder(d)
    assert main([*args, "--out", str(d)]) == 2
    _one_line_error(capsys, str(d), "not empty")
    assert _snapshot(d) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]


@pytest.mark.parametrize("args", list(COMMAND_ARGS.values()), ids=list(COMMAND_ARGS))
def test_out_file_is_refused_and_the_file_kept(tmp_path, capsys, args):
    f = tmp_path / "results.txt"
    f.write_text("my results\n")
    assert main([*args, "--out", str(f)]) == 2
    _one_line_error(capsys, "is not a folder")
    assert f.read_text() == "my results\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.txt"]


def test_a_previous_result_of_the_same_kind_is_replaced_of_another_kind_refused(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "r100-frictional-unvibrated", *TINY, "--out", str(out)]) == 0
    (out / "stress-strain.svg").write_text("a figure format this run did not write\n")
    assert main(["run", "r10-frictional-unvibrated", *TINY, "--out", str(out)]) == 0
    assert not (out / "stress-strain.svg").exists()  # replaced whole (a user's file is refused instead)
    assert "r10-frictional-unvibrated" in (out / "summary.json").read_text()
    capsys.readouterr()
    assert main(["steady", "--rates", "1,100", "--out", str(out)]) == 2
    _one_line_error(capsys, "run result, not a steady result")
    assert "r10-frictional-unvibrated" in (out / "summary.json").read_text()
    assert main(["steady", "--rates", "1,100", "--out", str(tmp_path / "st")]) == 0
    assert main(["steady", "--rates", "1,10,100", "--out", str(tmp_path / "st")]) == 0
    assert len((tmp_path / "st" / "steady.csv").read_text().splitlines()) == 1 + 3 * 4
    assert main(["sweep", *SWEEP, "--out", str(tmp_path / "sw")]) == 0
    assert main(["sweep", *SWEEP, "--out", str(tmp_path / "sw")]) == 0
    assert sorted(p.name for p in (tmp_path / "sw").iterdir()) == [
        "index.csv", "point-0000", "point-0001", "stz-result.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "st", "sw"]


def test_an_empty_folder_may_receive_a_result(tmp_path):
    out = tmp_path / "empty"
    out.mkdir()
    assert main(["steady", "--rates", "1,100", "--out", str(out)]) == 0
    assert (out / "steady.csv").is_file()


def _unwritable(tmp_path: Path) -> list[str]:
    f = tmp_path / "a-file"
    f.write_text("x\n")
    return ["/proc/x", str(f / "out")]


def _forbid(monkeypatch, target: str) -> None:
    """Make the command's computation fail loudly if it is ever started."""
    module, name = target.rsplit(".", 1)

    def computed(*a, **k):
        raise AssertionError(f"{target} was called: the output was not checked before the work")

    monkeypatch.setattr(importlib.import_module(module), name, computed)


COMMANDS = {
    "run": (["run", "r100-frictional-unvibrated", *TINY], "stz_core.run.run"),
    "steady": (["steady", "--rates", "1,100"], "stz_core.steady.steady_curves"),
    "sweep": (["sweep", *SWEEP], "stz_core.sweep._run_local"),
    "report": (["report", "--quick", "--workers", "1"], "stz_reports.build.gather"),
    "cosim": (["cosim", "--loader", "stiffness=1e9"], "stz_fmu.build.build"),
    "fmu build": (["fmu", "build"], "stz_fmu.build.build"),
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_an_unwritable_out_is_refused_before_the_work(tmp_path, monkeypatch, capsys, command):
    args, work = COMMANDS[command]
    if command in ("report", "cosim", "fmu build"):
        pytest.importorskip("stz_fmu.build" if command != "report" else "stz_reports.build")
    _forbid(monkeypatch, work)
    for out in _unwritable(tmp_path):
        assert main([*args, "--out", out]) == 2, out
        _one_line_error(capsys, "cannot write", out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


@pytest.mark.parametrize("command", ["report", "cosim"])
def test_report_and_cosim_keep_a_folder_of_other_files(tmp_path, monkeypatch, capsys, command):
    args, work = COMMANDS[command]
    pytest.importorskip("stz_fmu.build" if command == "cosim" else "stz_reports.build")
    _forbid(monkeypatch, work)
    d = tmp_path / "d"
    before = _user_folder(d)
    (d / "README.md").write_text("# my project\n")
    before = _snapshot(d)
    assert main([*args, "--out", str(d)]) == 2
    _one_line_error(capsys, str(d))
    assert _snapshot(d) == before


def test_a_report_may_be_added_to_a_folder_without_report_items(tmp_path):
    """The report writes into its folder (the default is the reports package):
    a folder with other files but none of the report's is fine, and so is the
    committed report, which carries the marker."""
    from stz_core import results

    d = tmp_path / "d"
    _user_folder(d)
    assert results.check_output(d, results.REPORT) == d
    assert results.kind_of(ROOT / "reports") == results.REPORT
    assert results.check_output(ROOT / "reports", results.REPORT) == ROOT / "reports"


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["steady", "--rates", "1:10:100000000"], "400000000 steady states"),
        (["run", "r100-frictional-unvibrated", "--set", "strain_end=10000", "--set", "output_interval=1e-6"],
         "1e+10 samples"),
        (["run", "r100-frictional-unvibrated", "--set", "n_cells=20000", "--set", "strain_end=10000"],
         "1e+06 samples"),
        (["sweep", "r100-frictional-unvibrated", "--grid", "output_interval=0.01,1e-6",
          "--set", "strain_end=1000"], "1e+09 samples"),
    ],
    ids=["steady-rates", "run-samples", "run-cells", "sweep-point"],
)
def test_an_output_too_big_for_memory_is_refused_up_front(tmp_path, capsys, args, fragment):
    out = tmp_path / "out"
    assert main([*args, "--out", str(out)]) == 2
    err = _one_line_error(capsys, fragment, "MAX_RESULT_BYTES = 1 GiB")
    assert "Error" not in err.split("error:", 1)[1]  # no exception name: a sentence
    assert list(tmp_path.iterdir()) == []


def test_the_memory_limit_admits_the_largest_ordinary_runs():
    """The paper's runs at the default interval and the full registry grid fit."""
    from stz_core.registry import resolve
    from stz_core.results import check_run_size

    check_run_size(resolve(overrides={"n_cells": 2000, "strain_end": 20.0}))
    check_run_size(resolve(overrides={"n_cells": 200, "strain_end": 1000.0}))


_SELF_TERMINATING = textwrap.dedent("""
    import os, signal, sys
    import stz_core.plotting as plotting
    from stz_core.cli import main

    def figure_then_sigterm(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)  # arrives while the result folder is half written
        raise AssertionError("SIGTERM did not stop the writer")

    plotting.run_figures = figure_then_sigterm
    plotting.steady_figure = figure_then_sigterm
    sys.exit(main(sys.argv[1:]))
""")


@pytest.mark.parametrize(
    "args",
    [["run", "r100-frictional-unvibrated", *TINY], ["steady", "--rates", "1,100"]],
    ids=["run", "steady"],
)
def test_sigterm_while_writing_leaves_no_partial_folder(tmp_path, args):
    out = tmp_path / "OUT"
    proc = subprocess.run([sys.executable, "-c", _SELF_TERMINATING, *args, "--out", str(out)],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert list(tmp_path.iterdir()) == []
    assert proc.returncode == 128 + signal.SIGTERM, proc.stderr
    assert proc.stderr.strip() == "stz: terminated"


def test_sigterm_during_a_sweep_leaves_no_partial_folder(tmp_path):
    """A sweep builds its folder while it computes: SIGTERM after the first point."""
    out = tmp_path / "OUT"
    grid = ["--grid", "B=0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "stz_core.cli", "sweep", "r100-frictional-unvibrated", *grid,
         "--workers", "1", "--set", "n_cells=30", "--set", "strain_end=0.3", "--out", str(out)],
        stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(ROOT)}, start_new_session=True,
    )
    try:
        line = proc.stderr.readline()
        assert "1/8 points done" in line, line
        assert any(p.name.endswith(".partial") for p in tmp_path.iterdir())  # it was being written
        proc.send_signal(signal.SIGTERM)
        rest = proc.communicate(timeout=60)[1]
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)  # the sweep and any pool worker it left behind
        proc.wait()
    assert list(tmp_path.iterdir()) == []
    assert proc.returncode == 128 + signal.SIGTERM, rest


# -- strict JSON ---------------------------------------------------------------------------------------------


def _strict(text: str) -> object:
    """Parse as strict JSON: a bare NaN, Infinity or -Infinity is an error (as in ``JSON.parse``)."""
    def refuse(name: str) -> object:
        raise ValueError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def _json_files(folder: Path) -> list[Path]:
    return sorted(folder.rglob("*.json"))


def test_every_json_file_of_run_sweep_and_steady_is_strict(tmp_path, capsys):
    """A frictionless run has no stick-slip events, so its recurrence strain is
    undefined: written as null, never as a bare NaN."""
    run_out, sweep_out, steady_out = tmp_path / "run", tmp_path / "sweep", tmp_path / "steady"
    assert main(["run", "r10-frictionless-unvibrated", *TINY, "--out", str(run_out)]) == 0
    assert main(["sweep", *SWEEP, "--out", str(sweep_out)]) == 0
    assert main(["steady", "--rates", "1,100", "--out", str(steady_out)]) == 0
    files = [*_json_files(run_out), *_json_files(sweep_out), *_json_files(steady_out)]
    names = {f.name for f in files}
    assert {"summary.json", "stz-result.json"} <= names
    assert len([f for f in files if f.name == "summary.json"]) == 3  # the run and two sweep points
    for f in files:
        _strict(f.read_text())
    summary = _strict((run_out / "summary.json").read_text())
    assert summary["diagnostics"]["stick_slip_events"] == 0
    assert summary["diagnostics"]["recurrence_strain"] is None


def test_strict_json_writer_replaces_every_non_finite_number(tmp_path):
    from stz_core.io import json_text, write_json

    data = {"a": float("nan"), "b": [1.0, float("inf"), -float("inf")], "c": np.float64("nan"),
            "d": np.array([0.5, np.nan]), "e": (np.int64(3), True, None, "NaN")}
    write_json(tmp_path / "x.json", data)
    got = _strict((tmp_path / "x.json").read_text())
    assert got == {"a": None, "b": [1.0, None, None], "c": None, "d": [0.5, None],
                   "e": [3, True, None, "NaN"]}
    assert "\n" not in json_text(data, indent=None)
    assert _strict(json_text(data, indent=None)) == got


@pytest.mark.parametrize("preset", [None, "table1", "calibrated"])
def test_the_summary_names_the_preset_also_the_default(tmp_path, preset):
    from stz_core.registry import DEFAULT_PRESET

    out = tmp_path / "run"
    extra = [] if preset is None else ["--preset", preset]
    assert main(["run", "r100-frictional-unvibrated", *TINY, *extra, "--out", str(out)]) == 0
    summary = _strict((out / "summary.json").read_text())
    assert summary["preset"] == (preset or DEFAULT_PRESET) == (preset or "table1")
