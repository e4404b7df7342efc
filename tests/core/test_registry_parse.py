"""Text to a parameter value (the CLI's --set and --grid, forms): only ASCII
number syntax (issue 16: `n_cells=٣٠` and `30_0` were taken as 30 and 300)."""

from __future__ import annotations

import pytest

from stz_core.cli import main
from stz_core.registry import REGISTRY, ParameterError, parse_assignments


@pytest.mark.parametrize("text", ["٣٠", "30_0", "3_0", "１２", "1_000.5", "0x1e", "30 0", "", "e5", "--3"])
@pytest.mark.parametrize("name", ["n_cells", "pressure"])
def test_text_that_is_not_an_ascii_number_is_refused(name, text):
    with pytest.raises(ParameterError, match=f"parameter '{name}'"):
        REGISTRY[name].parse(text)


@pytest.mark.parametrize(("text", "value"), [("30", 30), (" 30 ", 30), ("+30", 30), ("3e1", 30), ("30.0", 30),
                                             ("3.0E1", 30)])
def test_ordinary_integer_text_is_accepted(text, value):
    assert REGISTRY["n_cells"].parse(text) == value


@pytest.mark.parametrize(("text", "value"), [("4e7", 4e7), ("-0.5", -0.5), (".5", 0.5), ("5.", 5.0),
                                             ("1E-3", 1e-3)])
def test_ordinary_real_text_is_accepted(text, value):
    assert REGISTRY["initial_stress"].parse(text) == value


def test_the_cli_refuses_unicode_digits_in_one_line(tmp_path, capsys):
    out = str(tmp_path / "o")
    assert main(["run", "r100-frictional-unvibrated", "--set", "n_cells=٣٠", "--out", out]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "n_cells" in err and "not a number" in err, err
    with pytest.raises(ParameterError):
        parse_assignments(["n_cells=30_0"])
    assert list(tmp_path.iterdir()) == []
