"""The C parameter tables of the native FMUs, generated from the registries.

:func:`registry_sources` writes ``stz_registry.h`` and ``stz_registry.c``: every
parameter of :data:`stz_core.registry.REGISTRY` and of
:data:`stz_fmu.shared.loader_params.LOADER_REGISTRY` (name, unit, description, kind,
default, range with its inclusive ends, choices) and every preset of
:data:`stz_core.registry.PRESETS`, with an index constant per parameter
(``STZP_<name>``, ``LDRP_<name>``) and per choice (``STZC_<name>_<choice>``)
for the C code to name them by.  Numbers are written as C99 hexadecimal
floating constants, so the C tables hold the registry's values exactly.  The
build writes them afresh every time; nothing in them is kept by hand.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from typing import Any

from stz_core import registry

from ..shared.loader_params import LOADER_REGISTRY

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def c_string(text: str) -> str:
    """``text`` as a C string literal (ASCII; anything else escaped as octal bytes)."""
    out = []
    for b in text.encode("utf-8"):
        ch = chr(b)
        if ch in '"\\':
            out.append("\\" + ch)
        elif 32 <= b < 127 and ch != "?":
            out.append(ch)
        else:
            out.append(f"\\{b:03o}")
    return '"' + "".join(out) + '"'


def c_double(x: float) -> str:
    """``x`` as an exact C99 constant (hexadecimal floating, the decimal in a comment)."""
    x = float(x)
    if x != x or x in (float("inf"), float("-inf")):
        raise ValueError(f"{x!r} has no C constant")
    return f"{x.hex()} /* {x!r} */"


def _ident(name: str) -> str:
    if not _IDENT.match(name):
        raise ValueError(f"'{name}' is not usable as a C identifier")
    return name


def _default(p: Any) -> float:
    return float(p.choices.index(p.default)) if p.kind == "choice" else float(p.default)


def _table(prefix: str, table: str, params: Iterable[Any]) -> tuple[list[str], list[str]]:
    """Header lines (index constants) and source lines (the table) of ``params``."""
    params = list(params)
    head = [f"#define {prefix}COUNT {len(params)}", "enum {"]
    head += [f"    {prefix}{_ident(p.name)} = {i}," for i, p in enumerate(params)]
    head.append("};")
    src: list[str] = []
    for p in params:
        if p.kind == "choice":
            for j, choice in enumerate(p.choices):
                head.append(f"#define STZC_{_ident(p.name)}_{_ident(choice)} {j}")
            src.append(f"static const char *const {prefix}choices_{p.name}[] = "
                       f"{{{', '.join(c_string(ch) for ch in p.choices)}}};")
    head.append(f"extern const stz_param {table}[{prefix}COUNT];")
    kinds = {"real": "STZ_KIND_REAL", "integer": "STZ_KIND_INTEGER", "choice": "STZ_KIND_CHOICE"}
    src.append(f"const stz_param {table}[{prefix}COUNT] = {{")
    for p in params:
        choices = f"{prefix}choices_{p.name}" if p.kind == "choice" else "NULL"
        src.append(
            f"    {{{c_string(p.name)}, {c_string(p.unit)}, {c_string(p.description)}, {kinds[p.kind]},\n"
            f"     {c_double(_default(p))},\n"
            f"     {int(p.minimum is not None)}, {int(p.maximum is not None)}, "
            f"{c_double(p.minimum if p.minimum is not None else 0.0)}, "
            f"{c_double(p.maximum if p.maximum is not None else 0.0)},\n"
            f"     {int(p.min_inclusive)}, {int(p.max_inclusive)}, {len(p.choices)}, {choices}}},")
    src.append("};")
    return head, src


def _presets(presets: Mapping[str, Mapping[str, Any]]) -> tuple[list[str], list[str]]:
    names = sorted(presets)
    head = [f"#define STZ_N_PRESETS {len(names)}",
            f"#define STZ_DEFAULT_PRESET {names.index(registry.DEFAULT_PRESET)}",
            "extern const stz_preset STZ_PRESETS[STZ_N_PRESETS];"]
    src: list[str] = []
    for k, name in enumerate(names):
        rows = []
        for key, value in presets[name].items():
            p = registry.REGISTRY[key]
            v = float(p.choices.index(value)) if p.kind == "choice" else float(value)
            rows.append(f"    {{STZP_{_ident(key)}, {c_double(v)}}},")
        rows = rows or ["    {0, 0.0}, /* none */"]
        src += [f"static const stz_preset_value preset_{k}[] = {{  /* {name} */", *rows, "};"]
    src.append("const stz_preset STZ_PRESETS[STZ_N_PRESETS] = {")
    src += [f"    {{{c_string(name)}, {len(presets[name])}, preset_{k}}}," for k, name in enumerate(names)]
    src.append("};")
    return head, src


def _budget() -> list[str]:
    """The step budget of an integration (:func:`stz_core.integrators.step_budget`)."""
    from stz_core import integrators

    return [f"#define STZ_STEPS_PER_STRAIN {c_double(integrators.STEPS_PER_STRAIN)}",
            f"#define STZ_MIN_STEPS {c_double(integrators.MIN_STEPS)}",
            f"#define STZ_MAX_STEPS {c_double(integrators.MAX_STEPS)}"]


def registry_sources() -> dict[str, str]:
    """``{"stz_registry.h": ..., "stz_registry.c": ...}`` from the registries of this process
    (and the step budget of stz_core.integrators)."""
    gh, gs = _table("STZP_", "STZ_PARAMS", registry.REGISTRY.values())
    lh, ls = _table("LDRP_", "LOADER_PARAMS", LOADER_REGISTRY.values())
    ph, ps = _presets(registry.PRESETS)
    banner = ("/* Generated by fmu/native/codegen.py from stz_core/registry.py, its presets,\n"
              " * fmu/shared/loader_params.py and stz_core/integrators.py at build time; do not edit. */")
    header = "\n".join([banner, "#ifndef STZ_REGISTRY_H", "#define STZ_REGISTRY_H", "",
                        '#include "stz_params.h"', "", *gh, "", *ph, "", *lh, "", *_budget(), "",
                        "#endif", ""])
    source = "\n".join([banner, "#include <stddef.h>", "", '#include "stz_registry.h"', "",
                        *gs, "", *ps, "", *ls, ""])
    return {"stz_registry.h": header, "stz_registry.c": source}
