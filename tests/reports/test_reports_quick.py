"""`stz report --quick` end to end, the report's file handling, and figure determinism."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from stz_reports import claims, figures
from stz_reports.build import REPORT_PRESETS
from stz_reports.runs import Resolution, gather

from stz_core.cli import main

FIGURES = ("fig2-steady", "fig3-stress-strain", "fig4-compactivity", "fig5-iv-stress-strain",
           "fig6-iv-compactivity", "localization", "stick-slip", "convergence")


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int]:
    out = tmp_path_factory.mktemp("report")
    (out / "keep.txt").write_text("not generated")  # must survive: only generated items are replaced
    code = main(["report", "--quick", "--out", str(out), "--workers", "2"])
    return out, code


def test_quick_report_writes_every_figure_with_its_data(quick_report: tuple[Path, int]) -> None:
    out, code = quick_report
    assert code == 0
    for preset in REPORT_PRESETS:
        for name in FIGURES:
            for ext in ("png", "svg", "csv"):
                f = out / "figures" / preset / f"{name}.{ext}"
                assert f.is_file() and f.stat().st_size > 100, f
    assert (out / "keep.txt").read_text() == "not generated"
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary left behind


def test_quick_report_claims_table_has_a_verdict_per_claim_and_preset(quick_report: tuple[Path, int]) -> None:
    out, _ = quick_report
    text = (out / "claims.md").read_text()
    sections = re.findall(r"^## (\w+) \(section ", text, flags=re.M)
    assert sections == [c.key for c in claims.CLAIMS] and len(sections) >= 15
    for preset in REPORT_PRESETS:
        rows = re.findall(rf"^\| `{preset}` \| .* \| (PASS|FAIL|N/A|INDETERMINATE|UNDER-RESOLVED) \|$", text,
                          flags=re.M)
        assert len(rows) == len(claims.CLAIMS)


def test_quick_readme_shows_every_figure_and_says_it_is_quick(quick_report: tuple[Path, int]) -> None:
    out, _ = quick_report
    text = (out / "README.md").read_text()
    assert "--quick" in text
    for preset in REPORT_PRESETS:
        for name in FIGURES:
            assert f"](figures/{preset}/{name}.png)" in text
    assert "co-simulation" in text.lower()


def test_bad_arguments_are_one_line_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["report", "--quick", "--workers", "0", "--out", str(tmp_path / "x")]) == 2
    assert "--workers" in capsys.readouterr().err
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["report", "--quick", "--out", str(f)]) == 2
    err = capsys.readouterr().err
    assert "not a folder" in err and err.count("\n") == 1
    assert f.read_text() == "x"


def test_figures_are_byte_identical_when_redrawn(tmp_path: Path) -> None:
    tiny = Resolution("tiny", 20, 1.5, (10, 20, 40))
    ev = gather(["table1"], tiny, workers=2)["table1"]
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    figures.write_all(ev, a)
    figures.write_all(ev, b)
    names = sorted(p.name for p in a.iterdir())
    assert len(names) == 3 * len(FIGURES)
    for n in names:
        assert (a / n).read_bytes() == (b / n).read_bytes(), n
