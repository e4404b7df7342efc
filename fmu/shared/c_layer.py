"""The compiled engine's layer in C, for the pythonfmu FMUs: the native layer library
(``fmu/native/src``: the stepper of ``stz_layer.c`` on the integrator of ``stz_bdf.c``)
loaded with ctypes, behind the interface of :class:`stz_core.layer.GougeLayer`.

Why.  A fresh host that steps a pythonfmu FMU on the numba engine spends most of its
start on numba: importing it (about 0.2 s) and loading the compiled engine's cached code
at the first step (about 0.13 s).  The C stepper is a transcription of the compiled
engine (the same steps, the same bits: ``tests/fmu/test_c_layer.py``), so the FMU gives
the same results whichever of the two runs it, and its states, history included, can be
restored by the other.  ``stz fmu build`` compiles the library into each gouge FMU when
the build machine has a C compiler (``docs/fmu.md``, *Which implementation runs*); the
FMU uses it for ``engine = compiled`` on a host of the platform it was compiled for,
and the numba engine otherwise.

Inputs and step sizes are checked here as :meth:`GougeLayer.advance` checks them (the
same messages); a failed solve raises the core's :class:`SolverError` with the
parameters that differ from the defaults, as the core's does.  A step is integrated in
slices of about 0.05 s of C steps, as the numba engine's (:func:`stz_core.bdf_state.next_chunk`),
so that a host's Ctrl-C or SIGTERM acts within a fraction of a second; an interrupted step
leaves the state as it was.
"""

from __future__ import annotations

import ctypes
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from . import _core

#: numpy's integer type of a C ``long`` (the C integrator's integer arrays).
LONG = np.dtype(f"i{ctypes.sizeof(ctypes.c_long)}")

#: The scalar outputs in the order of the C layer's ``out`` (``stz_layer.h``).
OUTPUT_NAMES = ("shear_stress", "slip", "localization_fraction", "mu", "band_width", "chi_max", "chi_mean",
                "mean_plastic_strain_rate", "strain")

_MESSAGE = 512
#: Results of the C stepper's calls (stz_layer.h): done, bad input, solver error, not done yet.
_OK, _BAD_INPUT, _SOLVER_ERROR, _RUNNING = 0, 1, 2, 3
_D = ctypes.POINTER(ctypes.c_double)
_L = ctypes.POINTER(ctypes.c_long)


class LibraryMismatchError(RuntimeError):
    """The library was not generated from this registry (another build's)."""


class _ParamName(ctypes.Structure):
    _fields_ = [("name", ctypes.c_char_p)]  # the first field of stz_param (stz_params.h)


def as_pointer(a: np.ndarray) -> Any:
    """A ctypes pointer to the data of ``a``: ``double *`` for float64, else ``long *``."""
    return a.ctypes.data_as(_D if a.dtype == np.float64 else _L)


def _dtype(key: str) -> Any:
    """The type of a history array in C (``long`` for the integer ones)."""
    return LONG if key in ("iv", "ipiv") else np.float64


def param_vector(params: Mapping[str, Any]) -> np.ndarray:
    """A resolved parameter set as the C layer takes it: registry order, choices by index."""
    reg = _core.registry.REGISTRY
    out = np.empty(len(reg))
    for i, (name, p) in enumerate(reg.items()):
        v = params[name]
        out[i] = p.choices.index(v) if p.kind == "choice" else float(v)
    return out


class LayerLibrary:
    """The layer functions of the native library at ``path`` (``OSError`` if it cannot be
    loaded, :class:`LibraryMismatchError` if its parameter table is not this registry's)."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        lib = ctypes.CDLL(str(self.path))
        d, i, p = ctypes.c_double, ctypes.c_int, ctypes.c_void_p
        lib.stzx_param_count.restype = i
        lib.stzx_param.argtypes, lib.stzx_param.restype = [i], ctypes.POINTER(_ParamName)
        names = [lib.stzx_param(k).contents.name.decode() for k in range(lib.stzx_param_count())]
        if names != list(_core.registry.REGISTRY):
            raise LibraryMismatchError(f"{self.path.name} holds another parameter table than this registry")
        lib.stzx_layer_new.argtypes, lib.stzx_layer_new.restype = [_D], p
        lib.stzx_layer_free.argtypes = [p]
        lib.stzx_layer_advance.argtypes = [p, d, d, d, ctypes.c_char_p, ctypes.c_size_t]
        lib.stzx_layer_advance.restype = i
        lib.stzx_layer_begin.argtypes = [p, d, d, d, ctypes.c_char_p, ctypes.c_size_t]
        lib.stzx_layer_begin.restype = i
        lib.stzx_layer_run.argtypes = [p, ctypes.c_long, ctypes.c_char_p, ctypes.c_size_t]
        lib.stzx_layer_run.restype = i
        lib.stzx_layer_commit.argtypes = [p]
        lib.stzx_layer_read.argtypes = [p, _D, _D, _D, _L, _D]
        lib.stzx_layer_history.argtypes = [p, _D, _D, _L, _D, _D, _L, _D]
        lib.stzx_layer_history.restype = i
        lib.stzx_layer_install.argtypes = [p, d, d, _D, d, d, i, _D, _D, _L, _D, _D, _L, d]
        self.lib = lib


class CLayer:
    """The gouge layer stepped by the C library: :class:`stz_core.layer.GougeLayer`'s
    ``advance``, ``outputs``, ``get_state``, ``set_state``, ``params``, ``n`` and ``grid``,
    on the compiled engine."""

    engine = "compiled"

    def __init__(self, library: LayerLibrary, params: Mapping[str, Any]) -> None:
        """``params`` is a resolved parameter set (:func:`stz_core.registry.resolve`)."""
        if params["engine"] != "compiled":
            raise ValueError(f"the C layer is the compiled engine, not engine = {params['engine']!r}")
        self._f = library.lib
        self.params = dict(params)
        self.n = n = int(params["n_cells"])
        self.grid = _core.grid.Grid(float(params["thickness"]), n)
        self._rtol, self._atol = float(params["rtol"]), float(params["atol"])
        self._h = self._f.stzx_layer_new(as_pointer(param_vector(params)))
        if not self._h:
            raise MemoryError("the native layer could not be allocated")
        self._msg = ctypes.create_string_buffer(_MESSAGE)
        self._tn, self._x, self._out = np.empty(2), np.empty(n + 3), np.empty(len(OUTPUT_NAMES))
        self._counters, self._gpl = np.zeros(4, dtype=LONG), np.empty(n)
        self._read_args = [as_pointer(a) for a in (self._tn, self._x, self._out, self._counters, self._gpl)]
        #: The last inputs that passed validation (advance skips checking them again).
        self._validated: tuple[float, float] | None = None
        #: The inputs last held (strain_rate, rho): those of the state.
        self._held = (0.0, 0.0)

    def __del__(self) -> None:
        h, self._h = getattr(self, "_h", None), None
        if h:
            self._f.stzx_layer_free(h)

    def advance(self, dt: float, strain_rate: float, rho: float) -> Any:
        """Advance by ``dt`` seconds with the inputs held (:meth:`GougeLayer.advance`):
        ``ParameterError`` for bad inputs, ``SolverError`` for a failed solve, the state
        unchanged in both cases."""
        layer = _core.layer
        layer.check_step_size(dt)
        ok = self._validated
        if type(strain_rate) is float and type(rho) is float and ok is not None \
                and strain_rate == ok[0] and rho == ok[1]:
            g, r = ok
        else:
            g, r = layer.check_input("strain_rate", strain_rate), layer.check_input("rho", rho)
            self._validated = (g, r)
        f, bs = self._f, _core.bdf_state
        status = f.stzx_layer_begin(self._h, float(dt), g, r, self._msg, _MESSAGE)
        chunk = bs.FIRST_CHUNK
        while status == _OK:  # in slices of steps, as the numba engine: signals act between them
            start = time.perf_counter()
            status = f.stzx_layer_run(self._h, chunk, self._msg, _MESSAGE)
            if status != _RUNNING:
                break
            status = _OK
            chunk = bs.next_chunk(chunk, time.perf_counter() - start, chunk)
        if status:
            text = self._msg.value.decode(errors="replace")
            if status == _BAD_INPUT:  # (the inputs passed the same checks above)
                raise _core.registry.ParameterError(text)
            raise layer.SolverError(f"{text} ({_core.integrators.describe(self.params)})")
        f.stzx_layer_commit(self._h)
        self._held = (g, r)
        return self.outputs()

    def _read(self) -> None:
        self._f.stzx_layer_read(self._h, *self._read_args)

    def outputs(self) -> Any:
        """The :class:`stz_core.layer.LayerOutputs` at the current state."""
        self._read()
        o = dict(zip(OUTPUT_NAMES, self._out.tolist(), strict=True))
        return _core.layer.LayerOutputs(time=float(self._tn[0]), chi=self._x[:self.n].copy(),
                                        plastic_strain_rate=self._gpl.copy(), **o)

    @property
    def counters(self) -> Any:
        """The work of every advance so far (:attr:`GougeLayer.counters`)."""
        self._read()
        return _core.integrators.WorkCounters(*(int(c) for c in self._counters))

    @property
    def time(self) -> float:
        """Current time, s."""
        self._read()
        return float(self._tn[0])

    def get_state(self) -> Any:
        """A copy of the full state (:meth:`GougeLayer.get_state`, the integrator's history
        in the compiled engine's layout when the next advance would continue it)."""
        self._read()
        bs = _core.bdf_state
        h = {k: np.empty(s, dtype=_dtype(k)) for k, s in bs.history_shapes(self.n).items()}
        continues = self._f.stzx_layer_history(self._h, *(as_pointer(h[k]) for k in (*bs.ARRAYS, "target")))
        history = h if continues else None
        t, next_step = float(self._tn[0]), float(self._tn[1])
        return _core.layer.LayerState(t, self._x.copy(), next_step or None, *self._held, history)

    def set_state(self, state: Any) -> None:
        """Restore a state of a layer of the same grid (:meth:`GougeLayer.set_state`): its
        history is continued if :func:`stz_core.bdf_state.plausible_history` accepts it."""
        x = np.ascontiguousarray(state.x, dtype=float)
        if x.shape != (self.n + 3,):
            raise ValueError(f"state has {x.size} entries; this layer needs {self.n + 3}")
        g, r = float(state.strain_rate), float(state.rho)
        h = state.history
        bs = _core.bdf_state
        ok = h is not None and bs.plausible_history(h, self.n, self._rtol, self._atol, g, r)
        if ok:  # (copies in the C layout)
            arrays = [np.ascontiguousarray(h[k], dtype=_dtype(k)) for k in bs.ARRAYS]
            pointers = [as_pointer(a) for a in arrays]
            target = float(np.asarray(h["target"], dtype=float)[0])
        else:
            pointers, target = [None] * len(bs.ARRAYS), 0.0
        self._f.stzx_layer_install(self._h, float(state.time), float(state.next_step or 0.0), as_pointer(x),
                                   g, r, int(ok), *pointers, target)
        self._held = (g, r)
