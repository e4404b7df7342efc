"""The core modules the FMU-side code uses, in one place.

In the repository this is the installed :mod:`stz_core`.  Inside an FMU the
build replaces this file by one that imports the private copy of the core
vendored next to it, so that a host process which imports another
``stz_core`` (or loads another build) still runs the code it was built with.

``layer`` (scipy, the engines) is imported on first use, so that the CLI's
parser, which reads only the loader's parameters, starts without it.
"""

from typing import TYPE_CHECKING

from stz_core import registry

if TYPE_CHECKING:
    from stz_core import layer

__all__ = ["layer", "registry"]


def __getattr__(name: str) -> object:
    if name == "layer":
        from stz_core import layer

        globals()["layer"] = layer
        return layer
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
