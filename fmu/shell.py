"""The FMI 2.0 co-simulation shell both slaves share: variables, the state
machine, refusals, the clock, the FMU state and its serialization.

Each slave (:mod:`fmu.gouge_slave`, :mod:`fmu.loader_slave`) registers its
variables through this class and implements only its model: build it from the
parameters (:meth:`FmuShell.initialize_model`), advance it over one step
(:meth:`FmuShell.step_model`), and save and restore it
(:meth:`FmuShell.model_state`, :meth:`FmuShell.prepare_model_state`).

Why every entry point catches everything.  pythonfmu 0.7's binary calls these
methods through the Python C API.  When one raises, its ``handle_py_exception``
releases the instance, its class and its log queue (``cleanPyObject``) without
forgetting the pointers, returns ``fmi2Fatal``, and releases them a second time
when the instance is freed; any later call uses the freed instance.  The host
then crashes.  So no method the binary calls lets an exception out: a caller
mistake is logged with status ``fmi2Error``, the call returns with the state
unchanged, and the binary reports ``fmi2OK`` (``fmi2Discard`` from ``doStep``),
the only statuses it can return without an exception.

The one deliberate exception is a refused initialization (parameters outside
their ranges): :meth:`FmuShell.exit_initialization_mode` raises after taking one
extra reference to each object the binary will release, so the binary's extra
release is balanced, the instance stays intact, ``fmi2ExitInitializationMode``
returns ``fmi2Fatal`` (an exception in fmpy) and ``fmi2FreeInstance`` remains
safe.  A master therefore cannot mistake refused parameters for a finished run.

Messages reach the master through its logger, which FMI defines as a printf
format; pythonfmu passes them unformatted, so every ``%`` is doubled here (a
``%s`` in a logged value would otherwise make fmpy's logger read arbitrary
memory).
"""

from __future__ import annotations

import _thread
import atexit
import ctypes
import enum
import json
import math
import os
import sys
from collections.abc import Callable, Iterable, Mapping
from typing import Any, ClassVar, TypeVar

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Causality, Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real, ScalarVariable, String

from . import _core
from .clock import time_matches
from .fmi_variables import input_variable, output_variable, parameter_variable, string_parameter

ParameterError = _core.registry.ParameterError

T = TypeVar("T")

#: ``format`` of a serialized state that could not be read (see
#: :meth:`FmuShell._fmu_state_from_bytes`).
UNREADABLE_STATE = "unreadable"

#: The FMI 2.0 value types: variable class, conversion and the value a getter
#: reports for a refused reference.
_TYPES: Mapping[str, tuple[type[ScalarVariable], Callable[[Any], Any], Any]] = {
    "Real": (Real, float, math.nan),
    "Integer": (Integer, int, 0),
    "Boolean": (Boolean, bool, False),
    "String": (String, str, ""),
}


class Phase(enum.Enum):
    """States of the FMI 2.0 co-simulation state machine the shell tracks."""

    INSTANTIATED = "instantiated"
    INITIALIZATION = "initialization mode"
    STEPPING = "step mode"
    TERMINATED = "terminated"
    #: exitInitializationMode refused the parameters (and returned fmi2Fatal).
    REFUSED = "refused"


class Refusal(Exception):  # noqa: N818  (a refusal, not an error of the shell)
    """A call the shell refuses; logged with ``status``, never raised into the binary."""

    def __init__(self, message: str, status: Fmi2Status = Fmi2Status.error) -> None:
        super().__init__(message)
        self.status = status


class InitializationRefused(Exception):  # noqa: N818
    """Raised out of ``exit_initialization_mode`` when the parameters are refused
    (the binary turns it into fmi2Fatal; see the module docstring)."""


def escape_percent(message: str) -> str:
    """``message`` as a printf format that prints ``message``."""
    return message.replace("%", "%%")


def unsigned(vr: Any) -> Any:
    """The FMI value reference (unsigned 32 bit) that the binary passed as ``vr``:
    pythonfmu 0.7 converts it with a signed format, so 2**31 and above arrive negative."""
    return vr & 0xFFFFFFFF if isinstance(vr, int) else vr


class FmuShell(Fmi2Slave):
    """Shared FMI 2.0 co-simulation behaviour of the slaves (see the module docstring)."""

    #: Tag of the slave's serialized state (the slave sets it).
    STATE_FORMAT: ClassVar[str] = ""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._phase = Phase.INSTANTIATED
        self._time = 0.0
        self._refusal: str | None = None
        self._values: dict[str, Any] = {}
        self._inputs: dict[str, float] = {}
        guard_process_exit(self.resources, self.__class__.__name__)

    # ---------------------------------------------------------------- model hooks
    def initialize_model(self) -> None:
        """Build the model from ``self._values`` and ``self._inputs``; raise
        :class:`ParameterError` to refuse them."""
        raise NotImplementedError

    def step_model(self, current_time: float, step_size: float) -> None:
        """Advance the model over one step with the inputs held; raise
        :class:`Refusal` (and change nothing) to refuse the step."""
        raise NotImplementedError

    def model_state(self) -> dict[str, Any]:
        """The model's part of the FMU state, JSON-serializable."""
        raise NotImplementedError

    def prepare_model_state(self, state: Mapping[str, Any], values: Mapping[str, Any]) -> Callable[[], None]:
        """Check the model's part of a state completely and return the function
        that installs it (which must not fail); raise anything to refuse it."""
        raise NotImplementedError

    # ---------------------------------------------------------------- registration
    def add_parameter(self, param: Any) -> None:
        """A fixed FMI parameter for a registry :class:`Parameter`, starting at its default."""
        self._values[param.name] = param.default
        self.register_variable(parameter_variable(
            param, (lambda n=param.name: self._values[n]), (lambda v, n=param.name: self._store_value(n, v)),
        ))

    def add_string_parameter(self, name: str, description: str, default: str) -> None:
        """A fixed String parameter that is not in a registry."""
        self._values[name] = default
        self.register_variable(string_parameter(
            name, description, (lambda: self._values[name]), (lambda v: self._store_value(name, v)),
        ))

    def add_input(self, name: str, description: str, default: float) -> None:
        """A continuous Real input, held over each step."""
        self._inputs[name] = float(default)
        self.register_variable(input_variable(
            name, description, (lambda: self._inputs[name]), (lambda v: self._store_input(name, v)),
        ))

    def add_output(self, name: str, description: str, getter: Callable[[], float]) -> None:
        """A continuous Real output."""
        self.register_variable(output_variable(name, description, getter))

    def _store_value(self, name: str, value: Any) -> None:
        self._values[name] = value

    def _store_input(self, name: str, value: Any) -> None:
        self._inputs[name] = float(value)

    # ---------------------------------------------------------------- logging and guards
    def log(self, msg: str, status: Fmi2Status = Fmi2Status.ok, category: str | None = None,
            debug: Any = None) -> None:
        """Queue a message for the master's logger (``%`` escaped, see the module docstring)."""
        super().log(escape_percent(str(msg)), status, category)

    def _guard(self, call: str, body: Callable[[], T], fallback: T) -> T:
        """``body()``, or ``fallback`` with a logged message if it raises:
        nothing may propagate into pythonfmu's binary."""
        try:
            return body()
        except BaseException as exc:  # a defect must not crash the host either
            try:
                self._report(call, exc)
            except BaseException:  # not even a failing report may escape
                pass
        return fallback

    def _report(self, call: str, exc: BaseException) -> None:
        if isinstance(exc, Refusal):
            self.log(str(exc), exc.status)
        elif isinstance(exc, KeyboardInterrupt):
            self.log(f"{call} interrupted; the state is unchanged", Fmi2Status.error)
            _thread.interrupt_main()  # deliver it to the host once this call has returned
        else:
            self.log(f"{call} failed with an internal error ({exc!r}); the state is unchanged",
                     Fmi2Status.error)

    def _require(self, call: str, *phases: Phase) -> None:
        if self._phase in phases:
            return
        if self._phase is Phase.REFUSED:
            raise Refusal(f"{call} refused: {self._refusal}; free or reset the instance")
        allowed = " or ".join(p.value for p in phases)
        raise Refusal(f"{call} refused: the FMU is in {self._phase.value}; "
                      f"{call} is allowed only in {allowed}")

    # ---------------------------------------------------------------- variables
    def _variable(self, call: str, vr: Any, kind: str) -> ScalarVariable:
        var = self.vars.get(vr) if isinstance(vr, int) and not isinstance(vr, bool) else None
        if var is None:
            raise Refusal(f"{call}: unknown value reference {unsigned(vr)!r} (this FMU has value references "
                          f"0 to {len(self.vars) - 1}, listed in modelDescription.xml)")
        if not isinstance(var, _TYPES[kind][0]):
            actual = next((k for k, (cls, _, _) in _TYPES.items() if isinstance(var, cls)),
                          type(var).__name__)
            raise Refusal(f"{call}: variable '{var.name}' (value reference {vr}) is of type {actual}, "
                          f"not {kind}; use fmi2Get{actual}/fmi2Set{actual}")
        return var

    def _get(self, kind: str, vrs: Iterable[Any]) -> list[Any]:
        call = f"fmi2Get{kind}"
        _, convert, placeholder = _TYPES[kind]
        cls = _TYPES[kind][0]
        refs = list(vrs)
        out = [placeholder] * len(refs)
        for i, vr in enumerate(refs):
            var = self.vars.get(vr) if type(vr) is int else None
            if isinstance(var, cls):  # the usual case, without the guard's closure
                try:
                    out[i] = convert(var.getter())
                    continue
                except Exception:  # reported by the guarded read below
                    pass

            def read(vr: Any = vr) -> Any:
                return convert(self._variable(call, vr, kind).getter())
            out[i] = self._guard(call, read, placeholder)
        return out

    def _check_settable(self, call: str, var: ScalarVariable) -> None:
        if var.causality == Fmi2Causality.input:
            self._require(f"{call} of input '{var.name}'", Phase.INSTANTIATED, Phase.INITIALIZATION,
                          Phase.STEPPING)
            return
        if var.causality == Fmi2Causality.parameter:
            if self._phase in (Phase.STEPPING, Phase.TERMINATED):
                raise Refusal(f"parameter '{var.name}' is fixed after initialization; {call} is ignored")
            self._require(f"{call} of parameter '{var.name}'", Phase.INSTANTIATED, Phase.INITIALIZATION)
            return
        raise Refusal(f"{call}: variable '{var.name}' (value reference {var.value_reference}) is an "
                      f"{var.causality.name}; the FMU computes it and it cannot be set")

    def _set(self, kind: str, vrs: Iterable[Any], values: Iterable[Any]) -> None:
        call = f"fmi2Set{kind}"

        def body() -> None:
            refs, new = list(vrs), list(values)
            problems: list[str] = []
            accepted: list[tuple[ScalarVariable, Any]] = []
            for vr, value in zip(refs, new, strict=False):
                try:
                    var = self._variable(call, vr, kind)
                    self._check_settable(call, var)
                    if value is None:
                        raise Refusal(f"{call}: variable '{var.name}' was given a NULL value")
                    accepted.append((var, _TYPES[kind][1](value)))
                except Refusal as refusal:
                    problems.append(str(refusal))
            if problems:  # all or nothing: a refused call changes no variable
                what = "; ".join(problems)
                raise Refusal(what if len(refs) == 1 else f"{what} (none of the {len(refs)} values was set)")
            for var, value in accepted:
                var.setter(value)

        self._guard(call, body, None)

    def get_real(self, vrs: list[int]) -> list[float]:
        """fmi2GetReal; a refused reference reads NaN and logs why."""
        return self._guard("fmi2GetReal", lambda: self._get("Real", vrs), [math.nan] * len(vrs))

    def get_integer(self, vrs: list[int]) -> list[int]:
        """fmi2GetInteger; a refused reference reads 0 and logs why."""
        return self._guard("fmi2GetInteger", lambda: self._get("Integer", vrs), [0] * len(vrs))

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        """fmi2GetBoolean (the slaves have no Boolean variables); logs why."""
        return self._guard("fmi2GetBoolean", lambda: self._get("Boolean", vrs), [False] * len(vrs))

    def get_string(self, vrs: list[int]) -> list[str]:
        """fmi2GetString; a refused reference reads "" and logs why."""
        return self._guard("fmi2GetString", lambda: self._get("String", vrs), [""] * len(vrs))

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """fmi2SetReal of inputs and (before initialization) parameters; refused as a whole otherwise."""
        self._set("Real", vrs, values)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        """fmi2SetInteger, as :meth:`set_real`."""
        self._set("Integer", vrs, values)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        """fmi2SetBoolean, as :meth:`set_real`."""
        self._set("Boolean", vrs, values)

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        """fmi2SetString, as :meth:`set_real`."""
        self._set("String", vrs, values)

    # ---------------------------------------------------------------- life cycle
    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """Start the FMU's clock at the master's start time (only before initialization)."""
        def body() -> None:
            self._require("fmi2SetupExperiment", Phase.INSTANTIATED)
            if not (isinstance(start_time, int | float) and math.isfinite(start_time)):
                raise Refusal(f"fmi2SetupExperiment refused: start time {start_time!r} s "
                              "is not a finite number")
            self._time = float(start_time)

        self._guard("fmi2SetupExperiment", body, None)

    def enter_initialization_mode(self) -> None:
        """Enter initialization mode (once, from the instantiated state)."""
        def body() -> None:
            self._require("fmi2EnterInitializationMode", Phase.INSTANTIATED)
            self._phase = Phase.INITIALIZATION

        self._guard("fmi2EnterInitializationMode", body, None)

    def exit_initialization_mode(self) -> None:
        """Build the model; refused parameters raise on purpose (see the module docstring)."""
        def body() -> str | None:
            self._require("fmi2ExitInitializationMode", Phase.INITIALIZATION)
            try:
                self.initialize_model()
            except ParameterError as exc:
                return f"initialization refused: {exc}"
            except Exception as exc:
                return f"initialization refused: the model could not be built ({exc!r})"
            self._phase = Phase.STEPPING
            return None

        refusal = self._guard("fmi2ExitInitializationMode", body, None)
        if refusal is not None:
            self._phase = Phase.REFUSED
            self._refusal = refusal
            self.log(refusal, Fmi2Status.error)
            self._raise_into_binary(refusal)

    def do_step(self, current_time: float, step_size: float) -> bool:
        """One communication step; False (fmi2Discard) with a logged message and
        the state unchanged when the step is refused."""
        def body() -> bool:
            if self._phase is Phase.REFUSED:
                raise Refusal(f"fmi2DoStep refused: {self._refusal}")
            self._require("fmi2DoStep", Phase.STEPPING)
            if not time_matches(current_time, self._time):
                raise Refusal(
                    f"fmi2DoStep refused: current_time = {current_time!r} s is not the FMU's time "
                    f"{self._time!r} s (a jump of {current_time - self._time!r} s); restore a state "
                    "with fmi2SetFMUstate to go back")
            if not (math.isfinite(step_size) and step_size > 0.0):
                raise Refusal(f"fmi2DoStep refused: step size {step_size!r} s must be positive and finite")
            self.step_model(current_time, step_size)
            self._time = current_time + step_size
            return True

        return self._guard("fmi2DoStep", body, False)

    def terminate(self) -> None:
        """End the run; afterwards only getters and the FMU state functions are allowed."""
        def body() -> None:
            self._require("fmi2Terminate", Phase.STEPPING)
            self._phase = Phase.TERMINATED

        self._guard("fmi2Terminate", body, None)

    def _raise_into_binary(self, message: str) -> None:
        """Raise :class:`InitializationRefused` so that the binary returns
        fmi2Fatal, after balancing the references it will release too often."""
        try:  # fmpy shows the FMU's log only with debug logging on; say why on stderr too
            print(f"{self.__class__.__name__} instance '{self.instance_name}': {message}", file=sys.stderr)
        except Exception:
            pass
        try:
            incref = ctypes.pythonapi.Py_IncRef
            incref.argtypes = [ctypes.py_object]
            incref.restype = None
        except Exception:
            return
        for obj in (self, self.log_queue, type(self)):  # what the binary's cleanPyObject releases
            incref(obj)
        raise InitializationRefused(escape_percent(message))

    # ---------------------------------------------------------------- FMU state
    def _get_fmu_state(self) -> dict[str, Any]:
        """fmi2GetFMUstate: the phase, clock, parameters, inputs and the model."""
        def body() -> dict[str, Any]:
            if self._phase is Phase.REFUSED:
                raise Refusal(f"fmi2GetFMUstate refused: {self._refusal}")
            return {
                "format": self.STATE_FORMAT,
                "phase": self._phase.value,
                "time": self._time,
                "values": dict(self._values),
                "inputs": dict(self._inputs),
                "model": self.model_state(),
            }

        fallback = {"format": UNREADABLE_STATE, "reason": "fmi2GetFMUstate was refused"}
        return self._guard("fmi2GetFMUstate", body, fallback)

    def _set_fmu_state(self, state: Any) -> None:
        """fmi2SetFMUstate: the whole state, or (if any part is wrong) nothing."""
        def body() -> None:
            self._require("fmi2SetFMUstate", Phase.INSTANTIATED, Phase.INITIALIZATION, Phase.STEPPING,
                          Phase.TERMINATED)
            commit = self._prepare_state(state)
            commit()

        self._guard("fmi2SetFMUstate", body, None)

    def _prepare_state(self, state: Any) -> Callable[[], None]:
        what = f"a {self.__class__.__name__} state ({self.STATE_FORMAT})"
        if not isinstance(state, dict):
            raise Refusal(f"fmi2SetFMUstate refused: the state is a {type(state).__name__}, not {what}")
        fmt = state.get("format")
        if fmt == UNREADABLE_STATE:
            raise Refusal(f"fmi2SetFMUstate refused: {state.get('reason', 'the state could not be read')}; "
                          "the state is unchanged")
        if fmt != self.STATE_FORMAT:
            raise Refusal(f"fmi2SetFMUstate refused: format {fmt!r} is not {what}; the state is unchanged")
        try:
            phase = Phase(state["phase"])
            if phase is Phase.REFUSED:
                raise ValueError("a refused instance has no state")
            time = state["time"]
            if isinstance(time, bool) or not isinstance(time, int | float) or not math.isfinite(time):
                raise ValueError(f"time {time!r} is not a finite number")
            values = _same_keys("values", state["values"], self._values)
            for name, value in values.items():
                _same_kind(name, value, self._values[name])
            inputs = _same_keys("inputs", state["inputs"], self._inputs)
            for name, value in inputs.items():
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise ValueError(f"input '{name}' = {value!r} is not a number")
            install = self.prepare_model_state(state["model"], values)
        except KeyError as exc:
            raise Refusal(f"fmi2SetFMUstate refused: the state has no entry {exc}; "
                          "the state is unchanged") from None
        except Exception as exc:
            raise Refusal(f"fmi2SetFMUstate refused: {exc}; the state is unchanged") from None

        def commit() -> None:
            install()
            self._phase = phase
            self._time = float(time)
            self._values = dict(values)
            self._inputs = {k: float(v) for k, v in inputs.items()}

        return commit

    @staticmethod
    def _fmu_state_to_bytes(state: Any) -> bytes:
        """fmi2SerializeFMUstate: JSON (floats round-trip exactly); never raises."""
        try:
            return json.dumps(state).encode("utf-8")
        except Exception as exc:
            return json.dumps({"format": UNREADABLE_STATE,
                               "reason": f"the state could not be serialized ({exc!r})"}).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> Any:
        """fmi2DeSerializeFMUstate; never raises.  The binary calls this on the
        class, with no instance to log to, so bytes that are not a state give an
        ``unreadable`` marker that fmi2SetFMUstate refuses with the reason."""
        try:
            state = json.loads(bytes(data).decode("utf-8"))
        except Exception as exc:
            return {"format": UNREADABLE_STATE,
                    "reason": f"the serialized state ({len(data)} bytes) is not one this FMU wrote ({exc})"}
        if not isinstance(state, dict):
            return {"format": UNREADABLE_STATE,
                    "reason": f"the serialized state is a JSON {type(state).__name__}, not an FMU state"}
        return state


def _same_keys(what: str, given: Any, expected: Mapping[str, Any]) -> dict[str, Any]:
    if not isinstance(given, dict):
        raise ValueError(f"'{what}' is a {type(given).__name__}, not a mapping")
    missing, extra = set(expected) - set(given), set(given) - set(expected)
    if missing or extra:
        raise ValueError(f"'{what}' lacks {sorted(missing)} and has unknown {sorted(extra)}")
    return dict(given)


def _same_kind(name: str, value: Any, current: Any) -> None:
    if isinstance(current, str):
        ok = isinstance(value, str)
    elif isinstance(current, bool):
        ok = isinstance(value, bool)
    else:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok:
        raise ValueError(f"parameter '{name}' = {value!r} is not of the kind of {current!r}")


# ---------------------------------------------------------------- process exit
#: finalizePythonInterpreter of every loaded binary this module has seen, by path.
_RELEASERS: dict[str, Any] = {}


def guard_process_exit(resources: str | None, model_identifier: str) -> None:
    """Make pythonfmu 0.7's exit-time clean-up safe in a Python host.

    The binary keeps its interpreter owner in a static ``shared_ptr`` and also
    resets it from a library destructor (``finalizePythonInterpreter``).  The
    library is never unloaded (it has GNU unique symbols), so at process exit
    the C++ static destructor runs first and frees the owner, and the library
    destructor then resets the freed pointer again: a write into freed heap,
    seen as "corrupted double-linked list" in later exit handlers.  Calling
    ``finalizePythonInterpreter`` from Python's own exit (which runs before the
    C exit handlers) empties the pointer first, so both later resets do
    nothing.  In a Python host the owner does nothing (the interpreter is the
    host's), so this changes no behaviour.  It is skipped where pythonfmu may
    have started the interpreter itself (``sys.orig_argv`` is empty there):
    there the owner must finalize it.
    """
    if not sys.platform.startswith("linux") or not getattr(sys, "orig_argv", None) or not resources:
        return
    path = os.path.join(os.path.dirname(os.path.normpath(resources)), "binaries", "linux64",
                        f"{model_identifier}.so")
    if path in _RELEASERS:
        return
    try:  # the binary that is running this code, already loaded by the host
        release = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_NOW).finalizePythonInterpreter
    except (OSError, AttributeError):
        return
    release.argtypes = []
    release.restype = None
    if not _RELEASERS:
        atexit.register(_release_interpreter_owners)
    _RELEASERS[path] = release


def _release_interpreter_owners() -> None:
    for release in _RELEASERS.values():
        release()
