"""Documentation generated from the registry stays in step with it."""

from __future__ import annotations

from pathlib import Path

from stz_core.registry import markdown_table

ROOT = Path(__file__).resolve().parents[2]


def test_readme_parameter_table_is_the_registry():
    text = (ROOT / "README.md").read_text()
    start = text.index("<!-- registry-table:start -->") + len("<!-- registry-table:start -->")
    end = text.index("<!-- registry-table:end -->")
    assert text[start:end].strip() == markdown_table().strip(), (
        "README parameter table is stale: regenerate it with 'stz params --markdown'"
    )
