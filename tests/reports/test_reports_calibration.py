"""The calibration study's variants and table (the runs themselves are the report's)."""

from __future__ import annotations

import pytest
from stz_reports import calibration, claims
from stz_reports.runs import full_resolution

from stz_core.registry import PRESETS, REGISTRY, ParameterError, resolve


def test_every_calibrated_change_is_reverted_once_to_its_table_one_value() -> None:
    reverts = [v for v in calibration.variants() if v.label.startswith("revert ")]
    assert sorted(v.label[len("revert "):] for v in reverts) == sorted(PRESETS["calibrated"])
    for v in reverts:
        (name, value), = v.overrides.items()
        assert value == REGISTRY[name].default and v.preset == "calibrated"


def test_reverting_a_alone_is_rejected_by_the_registry_with_a_reason() -> None:
    with pytest.raises(ParameterError, match="mu0"):
        resolve("calibrated", {"A": REGISTRY["A"].default})


def test_sensitivity_table_marks_verdicts_that_differ_from_the_calibrated_preset() -> None:
    vs = [v for v in calibration.variants() if v.label in ("calibrated", "table1")]
    verdicts = {"calibrated": [claims.Verdict(c.key, "x", True) for c in claims.CLAIMS],
                "table1": [claims.Verdict(c.key, "y", c.key != "S5") for c in claims.CLAIMS]}
    text = calibration.markdown(full_resolution(), vs, verdicts, {"revert A": "mu0 negative"}, 1.0)
    assert "| S5 | PASS | **FAIL** |" in text
    assert "| S1 | PASS | PASS |" in text
    assert f"| passed | {len(claims.CLAIMS)} | {len(claims.CLAIMS) - 1} |" in text
    assert "**revert A**: not runnable: mu0 negative" in text


def test_scan_grid_varies_friction_stiffness_time_scale_and_thickness() -> None:
    grid = calibration.scan_grid()
    for name in ("xi0", "shear_modulus", "tau_fr", "thickness"):
        assert len({over[name] for _, over in grid}) == 2 or name == "xi0"
    assert len({over["xi0"] for _, over in grid}) == 3
    for _, over in grid:
        resolve("calibrated", over)  # every point is a valid parameter set


def test_update_doc_replaces_only_the_generated_table(tmp_path) -> None:
    doc = tmp_path / "calibration.md"
    doc.write_text(f"intro\n{calibration.DOC_START}\nold table\n{calibration.DOC_END}\noutro\n")
    assert calibration.update_doc(doc, "| new |")
    assert doc.read_text() == f"intro\n{calibration.DOC_START}\n| new |\n{calibration.DOC_END}\noutro\n"
    plain = tmp_path / "plain.md"
    plain.write_text("no markers\n")
    assert not calibration.update_doc(plain, "| new |")
    assert plain.read_text() == "no markers\n"
    assert not calibration.update_doc(tmp_path / "missing.md", "| new |")
