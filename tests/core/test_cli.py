"""The stz command line: outputs, formats and errors."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stz_core.cli import main

FAST = ["--set", "n_cells=30", "--set", "strain_end=0.4", "--set", "output_interval=0.02"]


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path) as f:
        return list(csv.DictReader(f))


def test_scenarios_lists_all_21(capsys):
    assert main(["scenarios"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 21
    names = {ln.split()[0] for ln in lines}
    assert "r100-frictional-vibrated" in names and "iv-high-long" in names


def test_run_writes_every_output(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "r100-frictional-unvibrated", "--quiet", "--out", str(out), *FAST]) == 0
    for name in ["timeseries.csv", "fields.npz", "summary.json", "stress-strain.png", "compactivity.png"]:
        assert (out / name).stat().st_size > 0, name
    rows = _rows(out / "timeseries.csv")
    assert {"time", "strain", "shear_stress", "mu", "slip", "localization_fraction"} <= set(rows[0])
    assert len(rows) == 21
    assert float(rows[-1]["strain"]) == pytest.approx(0.4, rel=1e-6)
    assert float(rows[-1]["time"]) == pytest.approx(0.4 / 100.0, rel=1e-12)
    # SI: stress in Pa = mu * p
    assert float(rows[-1]["shear_stress"]) == pytest.approx(float(rows[-1]["mu"]) * 40e6, rel=1e-12)
    f = np.load(out / "fields.npz")
    assert f["chi"].shape == (21, 30) and f["plastic_strain_rate"].shape == (21, 30)
    assert f["y"].shape == (30,) and f["time"].shape == (21,)
    s = json.loads((out / "summary.json").read_text())
    assert s["parameters"]["n_cells"]["value"] == 30
    assert s["parameters"]["xi0"]["value"] == 0.004 and s["parameters"]["rho"]["value"] == 0.0
    assert s["parameters"]["pressure"]["unit"] == "Pa"
    assert s["code_version"] and s["run_time_s"] > 0
    assert "stick_slip_events" in s["diagnostics"]


def test_progress_bar_on_stderr_unless_quiet(tmp_path):
    cmd = [sys.executable, "-m", "stz_core.cli", "run", "r10-frictionless-vibrated",
           "--out", str(tmp_path / "a"), *FAST]
    loud = subprocess.run(cmd, capture_output=True, text=True, check=True)
    assert "%" in loud.stderr
    quiet = subprocess.run([*cmd, "--quiet"], capture_output=True, text=True, check=True)
    assert quiet.stderr == ""


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["run", "r5-frictional-unvibrated"], "unknown scenario"),
        (["run", "r10-frictional-unvibrated", "--set", "bogus=1"], "unknown parameter 'bogus'"),
        (["run", "r10-frictional-unvibrated", "--set", "rho=-1"], "'rho'"),
        (["run", "r10-frictional-unvibrated", "--set", "pressure=nan"], "'pressure'"),
        (["run", "r10-frictional-unvibrated", "--set", "n_cells=many"], "'n_cells'"),
        (["run", "r10-frictional-unvibrated", "--preset", "nope"], "unknown preset"),
        (["steady", "--rates", "1:x:3"], "--rates"),
        (["steady", "--rates=-1,2"], "--rates"),
        (["sweep", "r10-frictional-unvibrated", "--grid", "B=0.1,abc"], "'B'"),
    ],
)
def test_bad_input_is_one_line_and_leaves_nothing(tmp_path, capsys, args, fragment):
    out = tmp_path / "out"
    assert main([*args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err
    assert len(err.splitlines()) == 1 and err.startswith("stz: error:")
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # no partial folder either


def test_failed_run_leaves_previous_results_untouched(tmp_path, monkeypatch):
    out = tmp_path / "run"
    assert main(["run", "r10-frictional-unvibrated", "--quiet", "--out", str(out), *FAST]) == 0
    before = (out / "timeseries.csv").read_bytes()

    import stz_core.io as io_mod

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(io_mod, "write_csv", boom)
    with pytest.raises(RuntimeError):
        main(["run", "r10-frictional-unvibrated", "--quiet", "--out", str(out), *FAST])
    assert (out / "timeseries.csv").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_steady_writes_csv_with_the_four_cases(tmp_path):
    out = tmp_path / "steady"
    assert main(["steady", "--rates", "1,100,1e4", "--out", str(out)]) == 0
    rows = _rows(out / "steady.csv")
    assert list(rows[0]) == ["case", "strain_rate", "chi", "mu", "status"]
    cases = {r["case"] for r in rows}
    assert cases == {"frictionless-unvibrated", "frictionless-vibrated",
                     "frictional-unvibrated", "frictional-vibrated"}
    fu = [r for r in rows if r["case"] == "frictionless-unvibrated"]
    assert all(float(r["chi"]) == pytest.approx(0.3, rel=1e-9) for r in fu)
    assert (out / "steady.png").stat().st_size > 0
    assert main(["steady", "--rates", "0.1:1e3:5", "--out", str(tmp_path / "s2")]) == 0
    assert len({r["strain_rate"] for r in _rows(tmp_path / "s2" / "steady.csv")}) == 5


def test_params_lists_the_registry(capsys):
    assert main(["params"]) == 0
    out = capsys.readouterr().out
    assert "pressure" in out and "preset table1" in out


def test_run_with_an_added_vibration_episode(tmp_path):
    out = tmp_path / "ep"
    assert main(["run", "r100-frictional-unvibrated", "--quiet", "--out", str(out), *FAST,
                 "--episode", "0.1:0.3:5e-4:0.02"]) == 0
    rows = _rows(out / "timeseries.csv")
    rho = {round(float(r["strain"]), 6): float(r["rho"]) for r in rows}
    assert rho[0.06] == 0.0 and rho[0.2] == 5e-4 and rho[0.36] == 0.0
    s = json.loads((out / "summary.json").read_text())
    assert max(s["loading"]["rho"]["values"]) == 5e-4
    for bad in ["0.3:0.1:1e-4", "a:b:c", "0.1:0.2", "0.1:0.2:-1"]:
        assert main(["run", "r100-frictional-unvibrated", "--quiet", "--out", str(tmp_path / "x"),
                     *FAST, "--episode", bad]) == 2
    assert not (tmp_path / "x").exists()
