"""Table-driven PythonFMU slave: one table of variables that the slave and the build both read.

A slave declares its variables once, as a tuple of :class:`Var` (name, causality, type, unit,
description, start, dependencies). :class:`TableSlave` registers them with PythonFMU, stores
parameter and input values, checks every value set, keeps the internal state in get/set FMU
state, and turns every failure into an error log message naming the culprit (the FMU's status
shim, ``fmu_src/shim``, returns fmi2Error for a call that logged an error). It enforces the FMI
2.0 calling sequence (:class:`Phase`) and checks every value reference, type and FMU state
before PythonFMU could raise on it (PythonFMU turns an exception into fmi2Fatal and destroys
the slave): the same rules and messages as the native FMUs' C layer
(``fmu_src/native/fmi2_slave.c`` over ``slave_core.c``). The build writes causality,
variability, initial, units, descriptions and dependencies into modelDescription.xml from the
same table.

Nothing here knows the vehicle: the model lives in the library, the adapters in
:mod:`.plant`, :mod:`.controller` and :mod:`.reference`.
"""
from __future__ import annotations

import enum
import json
import math
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real

from . import library

#: Marker for :attr:`Var.initial_from`: the output's initial value depends on every parameter.
ALL_PARAMETERS: tuple[str, ...] = ("*",)

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
_TYPE_NAMES = {"Real": "a Real", "Integer": "an Integer", "Boolean": "a Boolean"}
_PLACEHOLDER: dict[str, Any] = {"Real": math.nan, "Integer": 0, "Boolean": False}  # returned with fmi2Error

#: Two communication points are the same time when they differ by at most this, relative to
#: max(1 s, |time|) (generated into the native FMUs' model_table.h as SLAVE_TIME_TOLERANCE).
TIME_TOLERANCE = 1e-9
#: Characters of the instance name kept in a message's prefix (generated into model_table.h as NAME_LIMIT).
NAME_LIMIT = 128


class Phase(enum.IntEnum):
    """FMI 2.0 co-simulation states (fmi2_slave.c Phase). A call that fails with fmi2Error leaves
    the phase as it was: every check comes before any change."""

    INSTANTIATED = 0
    INITIALIZATION = 1
    STEP = 2
    TERMINATED = 3

    @property
    def label(self) -> str:
        """The name messages give the state."""
        return ("instantiated", "initialization mode", "step mode", "terminated")[self]


ALLOWED_TO_GET = (Phase.INITIALIZATION, Phase.STEP, Phase.TERMINATED)
ALLOWED_TO_SET = (Phase.INSTANTIATED, Phase.INITIALIZATION, Phase.STEP)


@dataclass(frozen=True)
class Var:
    """One FMI scalar variable.

    Parameters
    ----------
    name
        FMI name (array style ``f[1]``).
    causality
        ``"parameter"``, ``"input"``, ``"output"`` or ``"local"`` (the native plants' state
        derivatives, for Model Exchange; the PythonFMU slaves have none).
    description
        Text for modelDescription.xml.
    start
        Start value (parameters and inputs; outputs declared ``initial="exact"``).
    unit
        SI unit (FMI syntax, e.g. ``"m/s2"``), empty for dimensionless.
    type
        ``"Real"``, ``"Integer"`` or ``"Boolean"``.
    depends_on
        Outputs: the inputs the output depends on directly (empty: none, it is a state). State
        derivatives: the states and inputs the derivative depends on (``<Derivatives>``).
    initial_from
        Outputs and locals: None for ``initial="exact"`` (value = ``start``), else the
        parameters (and inputs) its initial value is calculated from (``initial="calculated"``;
        :data:`ALL_PARAMETERS`: every parameter).
    derivative
        State derivatives only: the name of the continuous state whose time derivative this is.
    """

    name: str
    causality: str
    description: str
    start: float | int | bool = 0.0
    unit: str = ""
    type: str = "Real"
    depends_on: tuple[str, ...] = ()
    initial_from: tuple[str, ...] | None = None
    derivative: str | None = None

    @property
    def variability(self) -> str:
        """FMI variability: parameters are fixed, Real signals continuous, others discrete."""
        if self.causality == "parameter":
            return "fixed"
        return "continuous" if self.type == "Real" else "discrete"

    @property
    def initial(self) -> str | None:
        """FMI initial attribute (outputs and locals)."""
        if self.causality not in ("output", "local"):
            return None
        return "exact" if self.initial_from is None else "calculated"


class ModelFailure(Exception):
    """A model's failure with its own complete message (logged as it is, without a traceback)."""


def is_finite_number(value: Any) -> bool:
    """True for a finite real number."""
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):
        return False


class TableSlave(Fmi2Slave):
    """PythonFMU slave whose variables come from :meth:`variables`.

    Subclasses implement :meth:`variables`, :meth:`output`, :meth:`initialize`, :meth:`step`
    and, for internal state, :meth:`internal_state` / :meth:`restore_internal_state`.
    Errors are reported by :meth:`error`, which logs with status fmi2Error; a slave never lets
    an exception escape (PythonFMU would turn it into fmi2Fatal and destroy the instance): every
    FMI call PythonFMU forwards to Python is overridden here to check its arguments first.
    """

    description: ClassVar[str] = ""

    # ------------------------------------------------------------------ declaration
    @classmethod
    def variables(cls) -> tuple[Var, ...]:
        """The FMU's variables, in value-reference order."""
        raise NotImplementedError

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        library.refresh(self.resources)
        self.table: dict[str, Var] = {v.name: v for v in self.variables()}
        self.values: dict[str, Any] = {v.name: v.start for v in self.table.values() if v.causality != "output"}
        self.time = 0.0
        self.stop_time: float | None = None
        self.phase = Phase.INSTANTIATED
        self.errors_logged = 0  # count of error() calls, to tell whether a call has logged one
        self.by_reference: dict[int, Var] = dict(enumerate(self.variables()))
        self.built_from: dict[str, Any] | None = None  # the parameters the model was built from
        for var in self.table.values():
            self._register(var)

    def _register(self, var: Var) -> None:
        kind = _TYPES[var.type]
        getter: Callable[[], Any]
        setter: Callable[[Any], None]
        if var.causality == "output":
            getter = self._safe_reader(var.name, self.output_reader(var.name))
            setter = lambda value, n=var.name: self.error(f"{n} is an output and cannot be set")  # noqa: E731
        else:
            getter = lambda n=var.name: self.values[n]  # noqa: E731
            setter = self._input_setter(var) if var.causality == "input" and var.type == "Real" else (
                lambda value, n=var.name: self._write(n, value))
        initial = None if var.initial is None else Fmi2Initial[var.initial]
        start = var.start if var.causality != "output" or var.initial == "exact" else None
        self.register_variable(kind(
            var.name, start=start, causality=Fmi2Causality[var.causality], description=var.description,
            variability=Fmi2Variability[var.variability], initial=initial, getter=getter, setter=setter,
        ))

    # ------------------------------------------------------------------ logging
    def error(self, message: str) -> None:
        """Log ``message`` with status fmi2Error: the current FMI call returns fmi2Error."""
        self.errors_logged += 1
        self.log(self._prefix(message), Fmi2Status.error)

    def report(self, warnings: Sequence[str], error: str) -> bool:
        """Log a model's ``warnings`` and its ``error`` (if not ""); True when there is no error."""
        for warning in warnings:
            self.warning(warning)
        if error:
            self.error(error)
        return not error

    def warning(self, message: str) -> None:
        """Log ``message`` with status fmi2Warning."""
        self.log(self._prefix(message), Fmi2Status.warning)

    def _prefix(self, message: str) -> str:
        name = self.instance_name if len(self.instance_name) <= NAME_LIMIT else self.instance_name[:NAME_LIMIT] + "..."
        return f"{self.modelName} '{name}': {message}".replace("%", " percent")

    # ------------------------------------------------------------------ values
    def parameter(self, name: str) -> Any:
        """Current value of a parameter or input."""
        return self.values[name]

    def _write(self, name: str, value: Any) -> None:
        var = self.table[name]
        if var.causality == "parameter" and self.initialized:
            self.error(f"parameter {name} is fixed: set it before initialisation (ignored {value!r})")
            return
        if var.type == "Real":
            if not is_finite_number(value):
                kind = "input" if var.causality == "input" else "parameter"
                self.error(f"{kind} {name} = {value!r} is not finite; keeping {self.values[name]!r}")
                return
            value = float(value)
        elif var.type == "Integer":
            value = int(value)
        else:
            value = bool(value)
        self.values[name] = value
        self.changed(name)

    def _input_setter(self, var: Var) -> Callable[[Any], None]:
        """Setter of a Real input: the hot path of every exchange (finite values stored at once)."""
        name, values, changed = var.name, self.values, self.changed

        def set_input(value: Any) -> None:
            try:
                finite = value - value == 0.0  # False for NaN and +-inf
            except TypeError:
                finite = False
            if finite:
                values[name] = float(value)
                changed(name)
            else:
                self._write(name, value)  # reports the error

        return set_input

    def _safe_reader(self, name: str, reader: Callable[[], Any]) -> Callable[[], Any]:
        """``reader`` that reports an exception as an error log instead of raising into PythonFMU."""

        def read() -> Any:
            try:
                return reader()
            except ModelFailure as exc:
                self.error(f"cannot compute output {name}: {exc}")
            except Exception as exc:  # noqa: BLE001  (reported to the host, never raised into PythonFMU)
                self.error(f"cannot compute output {name}: {exc!r}\n{traceback.format_exc().rstrip()}")
            var = self.table[name]
            return math.nan if var.type == "Real" else var.start

        return read

    def output_reader(self, name: str) -> Callable[[], Any]:
        """A function returning output ``name`` now (override for a faster one than :meth:`output`)."""
        return lambda: self.output(name)

    def changed(self, name: str) -> None:
        """Hook: parameter or input ``name`` was set (e.g. to drop cached algebraic outputs)."""

    def output(self, name: str) -> Any:
        """Value of output ``name`` now."""
        raise NotImplementedError

    # ------------------------------------------------------------------ FMI calling sequence
    @property
    def initialized(self) -> bool:
        """The model is built (exitInitializationMode succeeded): parameters are fixed."""
        return self.phase >= Phase.STEP

    def allowed(self, function: str, phases: Sequence[Phase]) -> bool:
        """True if ``function`` may be called now; else log why (the call must then change nothing)."""
        if self.phase in phases:
            return True
        where = ", ".join(p.label for p in sorted(phases))
        self.error(f"{function} is not allowed in state {self.phase.label} (only in {where})")
        return False

    def setup_experiment(self, start_time: float, stop_time: float | None = None, tolerance: float | None = None) -> None:
        if not self.allowed("fmi2SetupExperiment", (Phase.INSTANTIATED,)):
            return
        if not is_finite_number(start_time):
            self.error(f"start time {start_time!r} must be finite")
            return
        if stop_time is not None and not stop_time >= start_time:
            self.error(f"stop time {stop_time!r} is before the start time {float(start_time)!r}")
            return
        self.time = float(start_time)
        self.stop_time = stop_time

    def enter_initialization_mode(self) -> None:
        if self.allowed("fmi2EnterInitializationMode", (Phase.INSTANTIATED,)):
            self.phase = Phase.INITIALIZATION

    def exit_initialization_mode(self) -> None:
        """Build the model; a failure (invalid parameters) leaves the FMU in initialization mode."""
        if not self.allowed("fmi2ExitInitializationMode", (Phase.INITIALIZATION,)):
            return
        try:
            library.refresh(self.resources)
            self.initialize()
            self.phase = Phase.STEP
            self.built_from = self.parameter_values()
        except ValueError as exc:
            self.error(f"invalid parameter: {exc}")
        except ModelFailure as exc:
            self.error(str(exc))
        except Exception as exc:  # noqa: BLE001
            self.error(f"initialisation failed: {exc!r}\n{traceback.format_exc().rstrip()}")

    def terminate(self) -> None:
        if self.allowed("fmi2Terminate", (Phase.STEP,)):
            self.phase = Phase.TERMINATED

    # ------------------------------------------------------------------ value access by reference
    def _checked_reference(self, vr: int, kind: str) -> int | None:
        """``vr`` if it is the value reference of a variable of type ``kind``; else None after logging."""
        vr %= 2**32  # PythonFMU passes an fmi2ValueReference (unsigned) as a C int
        var = self.by_reference.get(vr)
        if var is None:
            self.error(f"no variable has value reference {vr}")
            return None
        if var.type != kind:
            self.error(f"{var.name} (value reference {vr}) is {_TYPE_NAMES[var.type]}, not {_TYPE_NAMES[kind]}")
            return None
        return vr

    def _get(self, function: str, vrs: Sequence[int], kind: str) -> list[Any]:
        """Values of ``vrs`` (each of type ``kind``), or placeholders after logging an error."""
        failed = [_PLACEHOLDER[kind]] * len(vrs)
        if not self.allowed(function, ALLOWED_TO_GET):
            return failed
        references = [self._checked_reference(vr, kind) for vr in vrs]
        if None in references:
            return failed
        convert = {"Real": float, "Integer": int, "Boolean": bool}[kind]
        before = self.errors_logged
        out = []
        for vr in references:
            var = self.by_reference[vr]
            value = convert(self.vars[vr].getter())
            if self.errors_logged != before:
                return failed
            if kind == "Real" and var.causality == "output" and not math.isfinite(value):
                self.error(f"cannot compute output {var.name}: it is {value!r} at t = {self.time!r} s (the inputs or "
                           f"parameters now set are too large for the model: its arithmetic overflows)")
                return failed
            out.append(value)
        return out

    def _set(self, function: str, vrs: Sequence[int], values: Sequence[Any], kind: str) -> None:
        """Set every good reference of ``vrs``; log an error for each bad one."""
        if not self.allowed(function, ALLOWED_TO_SET):
            return
        for vr, value in zip(vrs, values):
            checked = self._checked_reference(vr, kind)
            if checked is not None:
                self.vars[checked].setter(value)

    def get_real(self, vrs: list[int]) -> list[float]:
        return self._get("fmi2GetReal", vrs, "Real")

    def get_integer(self, vrs: list[int]) -> list[int]:
        return self._get("fmi2GetInteger", vrs, "Integer")

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return self._get("fmi2GetBoolean", vrs, "Boolean")

    def get_string(self, vrs: list[int]) -> list[str]:
        if self.allowed("fmi2GetString", ALLOWED_TO_GET) and vrs:
            self.error("this FMU has no String variables")
        return [""] * len(vrs)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        self._set("fmi2SetReal", vrs, values, "Real")

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._set("fmi2SetInteger", vrs, values, "Integer")

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._set("fmi2SetBoolean", vrs, values, "Boolean")

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        if self.allowed("fmi2SetString", ALLOWED_TO_SET) and vrs:
            self.error("this FMU has no String variables")

    def parameter_values(self) -> dict[str, Any]:
        """Current values of the parameters."""
        return {n: v for n, v in self.values.items() if self.table[n].causality == "parameter"}

    def initialize(self) -> None:
        """Build the model from the parameters; raise ValueError naming an invalid parameter."""
        raise NotImplementedError

    def do_step(self, current_time: float, step_size: float) -> bool:
        if not self.allowed("fmi2DoStep", (Phase.STEP,)):
            return False
        if not (is_finite_number(step_size) and step_size > 0.0):
            self.error(f"communication step size {step_size!r} must be finite and > 0")
            return False
        if not is_finite_number(current_time):
            self.error(f"communication point {current_time!r} must be finite")
            return False
        if abs(current_time - self.time) > TIME_TOLERANCE * max(1.0, abs(self.time)):
            self.error(f"doStep: communication point {current_time!r} is not this FMU's current time "
                       f"{self.time!r} (steps must follow each other; roll back with the FMU state)")
            return False
        end = current_time + step_size
        if self.stop_time is not None and end > self.stop_time + TIME_TOLERANCE * max(1.0, abs(self.stop_time)):
            self.error(f"doStep: the step ends at {end!r}, after the stop time {self.stop_time!r}")
            return False
        try:
            ok = self.step(float(current_time), float(step_size))
        except Exception as exc:  # noqa: BLE001
            self.error(f"doStep({current_time!r}, {step_size!r}) failed: {exc!r}\n{traceback.format_exc().rstrip()}")
            return False
        if ok:
            self.time = current_time + step_size
        return ok

    def step(self, t: float, h: float) -> bool:
        """Advance from ``t`` to ``t + h``; return False after logging an error."""
        raise NotImplementedError

    # ------------------------------------------------------------------ FMU state
    def internal_state(self) -> dict[str, Any]:
        """JSON-serialisable internal state beyond parameters and inputs."""
        return {}

    def restore_internal_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`internal_state` returned."""

    def _get_fmu_state(self) -> dict[str, Any]:
        return {
            "values": dict(self.values),
            "time": self.time,
            "stop_time": self.stop_time,
            "phase": int(self.phase),
            "internal": self.internal_state(),
        }

    def _set_fmu_state(self, state: Any) -> None:
        """Restore a state of :meth:`_get_fmu_state`; a damaged or foreign one is refused and a
        failed restore rolled back, so the instance is left as it was."""
        problem = self._state_problem(state)
        if problem:
            self.error(f"fmi2SetFMUstate: the FMU state is damaged or not one of this FMU's ({problem})")
            return
        kept = self._get_fmu_state()
        try:
            self._restore(state)
        except Exception as exc:  # noqa: BLE001
            self._restore(kept)
            self.error(f"fmi2SetFMUstate: cannot restore the FMU state, the instance is left as it was: {exc!r}\n"
                       f"{traceback.format_exc().rstrip()}")

    def _state_problem(self, state: Any) -> str:
        """Why ``state`` cannot be this FMU's (empty if it can)."""
        if not isinstance(state, dict):
            return f"a {type(state).__name__}, not a dict"
        if "damaged" in state:
            return str(state["damaged"])
        if set(state) != {"values", "time", "stop_time", "phase", "internal"}:
            return f"keys {sorted(state)}"
        values = state["values"]
        if not isinstance(values, dict) or set(values) != set(self.values):
            return "not this FMU's variables"
        for name, value in values.items():
            kind = self.table[name].type
            if kind == "Real" and not is_finite_number(value) or kind != "Real" and not isinstance(value, (int, bool)):
                return f"{name} = {value!r}"
        if not is_finite_number(state["time"]) or not (state["stop_time"] is None or is_finite_number(state["stop_time"])):
            return f"time {state['time']!r}, stop time {state['stop_time']!r}"
        if state["phase"] not in tuple(Phase) or not isinstance(state["internal"], dict):
            return f"state {state['phase']!r}"
        return ""

    def _restore(self, state: dict[str, Any]) -> None:
        self.values.clear()  # in place: the input setters hold this dict
        self.values.update(state["values"])
        self.time = float(state["time"])
        self.stop_time = state["stop_time"]
        self.phase = Phase(state["phase"])
        if self.initialized and self.parameter_values() != self.built_from:
            # a state saved by an instance with other parameters: rebuild the model from them
            self.initialize()
            self.built_from = self.parameter_values()
        self.restore_internal_state(state["internal"])
        for name in self.values:
            self.changed(name)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        """The state in serialized bytes; a marker that :meth:`_set_fmu_state` refuses when they
        are not JSON (the status shim already refused bytes it did not write)."""
        try:
            return json.loads(state.decode("utf-8"))
        except (UnicodeDecodeError, ValueError) as exc:
            return {"damaged": f"not the bytes of a serialized state: {exc}"}
