"""``stz fmu build --native``: the native FMUs built by the command line, and a
one-line error with exit status 2 where there is no C compiler."""

from __future__ import annotations

import zipfile

from fmpy.validation import validate_fmu

from stz_core.cli import main


def test_stz_fmu_build_native_writes_valid_native_fmus(tmp_path, capsys):
    assert main(["fmu", "build", "--native", "--out", str(tmp_path / "out")]) == 0
    printed = capsys.readouterr().out.split()
    names = {p.rsplit("/", 1)[-1] for p in printed if p != "None"}
    assert names == {"StzGouge.fmu", "SpringBlockLoader.fmu", "StzGouge3.fmu", "SpringBlockLoader3.fmu",
                     "StzGougeSpringBlock.ssp"}
    with zipfile.ZipFile(tmp_path / "out" / "StzGougeSpringBlock.ssp") as z:  # the native pair inside
        for name in ("StzGouge.fmu", "SpringBlockLoader.fmu"):
            assert z.read(f"resources/{name}") == (tmp_path / "out" / name).read_bytes()
    for name in names - {"StzGougeSpringBlock.ssp"}:
        path = tmp_path / "out" / name
        assert validate_fmu(str(path)) == []
        with zipfile.ZipFile(path) as z:
            files = z.namelist()
        assert any(f.startswith("sources/") and f.endswith("model.c") for f in files)
        assert not any(f.endswith(".py") for f in files)  # no Python inside
        with zipfile.ZipFile(path) as z:  # and its documentation says what it is
            page = z.read("documentation/index.html").decode()
        assert "native" in page and "libm" in page, name
        assert "Python C API" not in page, name
        assert "pythonfmu" not in page.replace("the pythonfmu FMU of", ""), name


def test_stz_fmu_build_native_without_a_compiler_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    assert main(["fmu", "build", "--native", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "C compiler" in err and "cc" in err
    assert not (tmp_path / "out" / "StzGouge.fmu").exists()
