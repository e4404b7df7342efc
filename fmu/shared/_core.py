"""The core modules the FMU-side code uses, in one place, and the layer it steps.

In the repository these are the installed :mod:`stz_core`'s.  Inside an FMU this
file is vendored with a private copy of the core next to it
(``<package>/stz_core``, ``<package>/fmu/shared/_core.py``), and imports that copy,
so that a host process which imports another ``stz_core`` (or loads another build)
still runs the code it was built with.

Only ``registry`` is imported with this module; the others are imported on first
use, so that the CLI's parser, which reads only the loader's parameters, starts
without them, and an FMU whose layer runs in C (:func:`new_layer`) never imports
numba or scipy.  Inside an FMU a module imported on first use must be found while
the instance that needs it lives, whatever became of the folders the instances
before it were extracted to (fmpy deletes an instance's folder when it is freed,
and the package stays imported): each instance puts its own copy of the package
first on the package's search paths (:func:`attach`); every copy is the same code,
since the package's name is a digest of its sources.
"""

from __future__ import annotations

import importlib
import os
import platform
import sys
from collections.abc import Mapping
from typing import Any

#: Whether this is an FMU's vendored copy (``<package>.fmu.shared._core``, the core at
#: ``<package>.stz_core``), not the repository's (``stz_fmu.shared._core``).
VENDORED = __name__.count(".") == 3
#: The package this file belongs to: an FMU's private package, or the repository's.
_PACKAGE = __name__.split(".")[0]
_CORE = f"{_PACKAGE}.stz_core" if VENDORED else "stz_core"

# (imported by name, not by an import statement: the build refuses vendored code that
# imports stz_core absolutely)
registry: Any = importlib.import_module(f"{_CORE}.registry")

#: The core modules imported on first use (module attributes ``bdf_state``, ``grid``,
#: ``integrators``, ``layer``).
LAZY = frozenset({"bdf_state", "grid", "integrators", "layer"})

__all__ = ["attach", "compiled_engine", "new_layer", "registry"]

#: The native layer library once loaded (a :class:`stz_fmu.shared.c_layer.LayerLibrary`),
#: and why the compiled engine runs on numba while it is not.
_library: Any = None
_why_not = ("the repository's code, not an FMU's" if not VENDORED
            else "no instance has been attached yet")


def __getattr__(name: str) -> Any:
    if name in LAZY:
        module = importlib.import_module(f"{_CORE}.{name}")
        globals()[name] = module
        return module
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def attach(resources: str | None) -> None:
    """Inside an FMU: put the copy of the package in an instance's ``resources`` folder
    first on the package's search paths, and load the native layer library of its
    ``native/`` folder if none is loaded yet.  Nothing to do in the repository."""
    if not VENDORED or not resources:
        return
    base = os.path.join(os.fspath(resources), _PACKAGE)
    for name, module in list(sys.modules.items()):
        path = getattr(module, "__path__", None)
        if (name == _PACKAGE or name.startswith(_PACKAGE + ".")) and isinstance(path, list):
            folder = os.path.join(base, *name.split(".")[1:])
            # the folders of freed instances are gone: dropped, so the list stays as long as
            # the instances alive
            path[:] = [folder, *(p for p in path if p != folder and os.path.isdir(p))]
    if _library is None:
        _load_library(os.path.join(base, "native"))


def _load_library(native: str) -> None:
    """Load ``native/libstz_layer.so`` if it is there and compiled for this platform
    (``native/platform.txt``), else record why not."""
    global _library, _why_not
    try:
        with open(os.path.join(native, "platform.txt")) as f:
            built_for = f.read().strip()
    except OSError:
        _why_not = ("this FMU carries no native layer library "
                    "(built without a C compiler, or copied without it)")
        return
    here = f"{platform.system()}-{platform.machine()}"
    if built_for != here:
        _why_not = f"its native layer library is compiled for {built_for}, this host is {here}"
        return
    from . import c_layer

    try:
        _library = c_layer.LayerLibrary(os.path.join(native, "libstz_layer.so"))
    except Exception as exc:
        _why_not = f"its native layer library could not be loaded ({exc})"


def compiled_engine() -> str:
    """Which implementation runs ``engine = compiled`` (for the FMU's log)."""
    return "C (the FMU's native layer library)" if _library is not None else f"numba: {_why_not}"


def new_layer(params: Mapping[str, Any]) -> Any:
    """The gouge layer of a resolved parameter set: the C layer
    (:class:`stz_fmu.shared.c_layer.CLayer`) for ``engine = compiled`` where an FMU's
    native library is loaded, else :class:`stz_core.layer.GougeLayer`."""
    if _library is not None and params["engine"] == "compiled":
        from . import c_layer

        return c_layer.CLayer(_library, params)
    return __getattr__("layer").GougeLayer(params, resolved=True)
