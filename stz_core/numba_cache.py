"""numba's compile cache for the compiled engine, kept in one per-user place.

numba caches next to the source file by default.  That fails for the FMU, whose
vendored copy of the core is extracted to a fresh temporary directory by every
host (and deleted afterwards), and for read-only installs it falls back to a
path-keyed user directory.  Here the cache of the compiled modules lives in
``<user cache>/stz-gouge/numba/<digest>``, where the digest is taken over the
contents of every compiled module and the package's import name: every copy of
the same code under the same name (editable, installed) shares one cache, a
copy vendored into an FMU under another package name has its own, and any
change of the code gets a fresh one.  ``NUMBA_CACHE_DIR``, if set, is used
as the base instead of the user cache directory.

Loading a cached function is made cheap (:class:`QuickLoadCache`): numba
refreshes its whole compiler (every typing and lowering registry, which imports
most of ``numba.np`` and scipy.linalg) before it loads a cached function, though
only the compiler needs that; here only the runtime the loaded code calls
(NRT, the allocator) is initialised, and a function that must be compiled still
gets the full refresh from numba's compiler.  A short run's first call then takes
about a third of the time.

Importing this module imports numba; :mod:`stz_core.integrators` catches its absence.
"""

from __future__ import annotations

import functools
import hashlib
import os
import sys
from pathlib import Path

import numba
from numba.core import caching
from numba.core.runtime import rtsys

#: The modules whose functions are compiled, relative to this package.
COMPILED_MODULES = ("kernels.py", "bdf.py", "detmath.py", "numba_cache.py")

_HERE = Path(__file__).resolve().parent


def user_cache_dir() -> Path:
    """Base directory of the cache (``NUMBA_CACHE_DIR`` or the per-user cache)."""
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return Path(env) / "stz-gouge"
    if sys.platform == "win32":
        root = Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local"))
    elif sys.platform == "darwin":
        root = Path.home() / "Library" / "Caches"
    else:
        root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return root / "stz-gouge" / "numba"


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """Digest of the compiled modules' contents, of the numba version and of the
    package's import name.

    The name is part of the key because numba's cached code refers to the other
    compiled functions it calls by their module's import name: a copy vendored
    into an FMU under another name, loading entries written by ``stz_core``,
    would import ``stz_core`` (absent from the host, or another one).  Each copy
    therefore compiles once on a machine and is served from its cache after."""
    h = hashlib.sha256(numba.__version__.encode())
    h.update(str(__package__).encode())
    for name in COMPILED_MODULES:
        h.update((_HERE / name).read_bytes())
    return h.hexdigest()[:20]


def cache_path() -> Path:
    """Where the compiled functions of this copy of the code are cached."""
    return user_cache_dir() / source_digest()


class ContentCacheLocator(caching._CacheLocator):
    """numba cache locator for this package's compiled modules: a per-user
    directory keyed by the contents of the code, not by its path."""

    def __init__(self, py_func, py_file: str) -> None:
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._path = str(cache_path())

    def get_cache_path(self) -> str:
        return self._path

    def get_source_stamp(self) -> str:
        return source_digest()

    def get_disambiguator(self) -> str:
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        p = Path(py_file)
        if p.name not in COMPILED_MODULES or p.resolve().parent != _HERE:
            return None
        self = cls(py_func, py_file)
        try:
            self.ensure_cache_path()
        except OSError:
            return None  # numba's own locators take over (next to the source, or none)
        return self


if ContentCacheLocator not in caching.CacheImpl._locator_classes:
    caching.CacheImpl._locator_classes.insert(0, ContentCacheLocator)

class QuickLoadCache(caching.FunctionCache):
    """numba's function cache, loading a cached overload without refreshing the
    compiler's registries: the loaded machine code needs only the runtime
    (``rtsys``), which is initialised; a miss compiles as usual (numba's
    compiler refreshes the registries itself)."""

    def load_overload(self, sig, target_context):
        rtsys.initialize(target_context)
        with self._guard_against_spurious_io_errors():
            return self._load_overload(sig, target_context)


#: numba's internals that :class:`QuickLoadCache` relies on; without them
#: (another numba version) the functions keep numba's own cache.
_QUICK_LOAD = all(hasattr(caching.FunctionCache, a) for a in ("_guard_against_spurious_io_errors",
                                                            "_load_overload"))


def njit(func=None, **options):
    """``numba.njit`` with the cache on and :class:`QuickLoadCache` (every
    compiled function of the package uses it); ``@njit`` or ``@njit(**options)``."""
    options = {"cache": True, "nogil": True, "error_model": "numpy", **options}

    def decorate(f):
        dispatcher = numba.njit(**options)(f)
        if _QUICK_LOAD and isinstance(getattr(dispatcher, "_cache", None), caching.FunctionCache):
            dispatcher._cache = QuickLoadCache(dispatcher.py_func)
        return dispatcher

    return decorate if func is None else decorate(func)
