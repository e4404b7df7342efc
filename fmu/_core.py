"""The core modules the FMU-side code uses, in one place.

In the repository this is the installed :mod:`stz_core`.  Inside an FMU the
build replaces this file by one that imports the private copy of the core
vendored next to it, so that a host process which imports another
``stz_core`` (or loads another build) still runs the code it was built with.
"""

from stz_core import layer, registry

__all__ = ["layer", "registry"]
