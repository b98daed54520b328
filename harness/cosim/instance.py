"""One running FMU: FMPy's :class:`fmpy.fmi2.FMU2Slave` or :class:`fmpy.fmi3.FMU3Slave` with status
checks and typed access by name.

The master calls the same operations on an FMI 2.0 and an FMI 3.0 FMU; :class:`FmiApi` names the
C functions and value types of each version (``fmi2GetReal`` / ``fmi3GetFloat64``...), and a
failed call is reported the same way for both (:class:`FmuStatusError`: FMU, call, time, status).
"""
from __future__ import annotations

import ctypes
import logging
import os
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Real,
    fmi2ValueReference,
    fmi2Integer,
    fmi2Boolean,
)
from fmpy.fmi3 import (
    FMU3Slave,
    fmi3Boolean,
    fmi3Float64,
    fmi3Int32,
    fmi3IntermediateUpdateCallback,
    fmi3LogMessageCallback,
    fmi3ValueReference,
)

from . import extraction
from .fmu_info import FmuInfo

STATUS_LABELS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")

log = logging.getLogger("harness.cosim.master")
fmu_log = logging.getLogger("harness.fmu")


_instances: dict[int, "weakref.ref[FmuInstance]"] = {}
_next_key = 0


def _route_message(env, instance_name, status, category, message) -> None:
    """The one logger callback handed to every FMU: finds the instance by componentEnvironment
    (FMI 3.0: instanceEnvironment)."""
    text = message.decode("utf-8", "replace").replace("%%", "%") if message else ""
    cat = category.decode("utf-8", "replace") if category else ""
    ref = _instances.get(env or 0)
    inst = ref() if ref is not None else None
    if inst is not None:
        inst._log(status, cat, text)
    else:
        name = instance_name.decode("utf-8", "replace") if instance_name else "?"
        fmu_log.log(logging.WARNING if status else logging.DEBUG, "[%s] %s %s: %s", name, status_label(status), cat, text)


_LOGGER = fmi2CallbackLoggerTYPE(_route_message)
_LOG_MESSAGE = fmi3LogMessageCallback(lambda env, status, category, message: _route_message(env, None, status,
                                                                                            category, message))
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(free)


@dataclass(frozen=True)
class FmiApi:
    """What differs between FMI versions in the calls the master makes.

    Attributes
    ----------
    prefix
        Of the C function names (``fmi2``, ``fmi3``).
    slave
        FMPy's co-simulation class.
    value_reference
        The ctypes value reference type.
    types
        Master type name (:mod:`harness.cosim.fmu_info`'s, FMI 2.0 style) -> (ctypes type, the type's
        name in the C function names).
    """

    prefix: str
    slave: type
    value_reference: type
    types: Mapping[str, tuple[type, str]]

    def function(self, verb: str, kind: str) -> str:
        """``function("Get", "Real")`` -> ``"fmi2GetReal"`` (FMI 3.0: ``"fmi3GetFloat64"``)."""
        return f"{self.prefix}{verb}{self.types[kind][1]}"

    def method(self, verb: str, kind: str) -> str:
        """FMPy's method for it: ``method("Get", "Real")`` -> ``"getReal"`` (FMI 3.0: ``"getFloat64"``)."""
        return f"{verb.lower()}{self.types[kind][1]}"


FMI_APIS: dict[str, FmiApi] = {
    "2.0": FmiApi("fmi2", FMU2Slave, fmi2ValueReference,
                  {"Real": (fmi2Real, "Real"), "Integer": (fmi2Integer, "Integer"), "Boolean": (fmi2Boolean, "Boolean"),
                   "String": (ctypes.c_char_p, "String")}),
    "3.0": FmiApi("fmi3", FMU3Slave, fmi3ValueReference,
                  {"Real": (fmi3Float64, "Float64"), "Integer": (fmi3Int32, "Int32"), "Boolean": (fmi3Boolean, "Boolean"),
                   "String": (ctypes.c_char_p, "String")}),
}


class FmuStatusError(RuntimeError):
    """An FMU returned Discard, Error or Fatal.

    Attributes
    ----------
    component, function, time, status
        Which instance, which FMI call, at which simulation time, which status (2, 3 or 4).
    """

    def __init__(self, component: str, function: str, time: float, status: int, detail: str = "") -> None:
        label = STATUS_LABELS[status] if 0 <= status < len(STATUS_LABELS) else f"status {status}"
        message = f"FMU {component!r} returned {label} from {function} at t = {time:.6g} s"
        if detail:
            message += f": {detail}"
        super().__init__(message)
        self.component, self.function, self.time, self.status = component, function, time, status


def status_label(status: int) -> str:
    """``1`` -> ``"Warning"``."""
    return STATUS_LABELS[status] if 0 <= status < len(STATUS_LABELS) else f"status {status}"


class FmuInstance:
    """An instantiated co-simulation FMU.

    Parameters
    ----------
    name
        Instance name (the component name in the system).
    info
        Its interface (FMI 2.0 or 3.0).
    logging_on
        Passed to ``fmi2Instantiate`` (``fmi3InstantiateCoSimulation``); the FMU's messages go to
        the ``harness.fmu`` logger and the last Warning/Error message is quoted when a call fails.

    Notes
    -----
    Every FMI call goes through :meth:`_check`, which logs Warning and raises
    :class:`FmuStatusError` on Discard, Error or Fatal. :meth:`free` is safe to call in any state.
    """

    def __init__(self, name: str, info: FmuInfo, logging_on: bool = True) -> None:
        self.name = name
        self.info = info
        self.api = FMI_APIS[info.fmi_version]
        self.time = 0.0
        self._start_time, self._stop_time = 0.0, None
        self.last_message = ""
        self._unzipdir = extraction.extracted(info.path)
        md = info.model_description
        self.fmu = self.api.slave(
            guid=md.guid,
            unzipDirectory=self._unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self._callbacks = self._make_callbacks()
        self._instantiated = False
        self._initialised = False
        self.failed_status = 0
        instantiate = self._instantiate_fmi3 if self.api.prefix == "fmi3" else self._instantiate_fmi2
        try:
            instantiate(logging_on)
        except Exception as exc:
            self.free()
            function = "fmi3InstantiateCoSimulation" if self.api.prefix == "fmi3" else "fmi2Instantiate"
            raise FmuStatusError(name, function, 0.0, 3, str(exc) or self.last_message) from exc
        self._instantiated = True
        self._do_step = self.raw_function(f"{self.api.prefix}DoStep")
        # FMI 3.0's doStep also reports events, a requested stop, an early return and the time reached
        self._step_results = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
        self._step_tail = tuple(map(ctypes.byref, self._step_results)) if self.api.prefix == "fmi3" else ()

    def _instantiate_fmi2(self, logging_on: bool) -> None:
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)

    def _instantiate_fmi3(self, logging_on: bool) -> None:
        """``fmi3InstantiateCoSimulation`` with this instance's key as instanceEnvironment (FMPy's
        ``instantiate`` passes NULL, so the messages could not be routed to the instance)."""
        resources = os.path.join(self._unzipdir, "resources") + os.path.sep
        self.fmu.component = self.fmu.fmi3InstantiateCoSimulation(
            self.name.encode("utf-8"), self.info.model_description.guid.encode("utf-8"), resources.encode("utf-8"),
            False, logging_on, False, False, None, 0, self._key, _LOG_MESSAGE, fmi3IntermediateUpdateCallback())
        if not self.fmu.component:
            raise RuntimeError(self.last_message or "fmi3InstantiateCoSimulation returned NULL")

    # ------------------------------------------------------------------ logging
    def _make_callbacks(self) -> fmi2CallbackFunctions:
        """Callbacks whose logger routes this instance's messages to :meth:`_log`.

        The logger is one process-wide ctypes thunk (never freed, so an FMU that logs late cannot
        call freed memory); the instance is found through ``componentEnvironment``. FMPy's
        printf-formatting proxy is not used: it keeps the logger in one C global shared by every
        FMU in the process. Messages are taken as they come (the project's FMUs format them).
        """
        global _next_key
        _next_key += 1
        self._key = _next_key
        _instances[self._key] = weakref.ref(self)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _LOGGER
        callbacks.allocateMemory = _ALLOCATE
        callbacks.freeMemory = _FREE
        callbacks.componentEnvironment = self._key
        return callbacks

    def _log(self, status: int, category: str, text: str) -> None:
        if status >= 1:
            self.last_message = text
        level = logging.DEBUG if status == 0 else logging.WARNING if status == 1 else logging.ERROR
        fmu_log.log(level, "[%s] %s %s: %s", self.name, status_label(status), category, text)

    def _check(self, function: str, call) -> int:
        """Run one FMI call; log a Warning, raise :class:`FmuStatusError` above it."""
        try:
            status = call() or 0  # FMPy's high-level setters return None
        except FMICallException as exc:
            status = exc.status
        return self.status(function, status)

    def status(self, function: str, status: int) -> int:
        """Handle the status an FMI call returned: log a Warning, raise :class:`FmuStatusError` above it."""
        if status > 1:
            self.failed_status = status
            raise FmuStatusError(self.name, function, self.time, status, self.last_message)
        if status == 1:
            log.warning("FMU %r returned Warning from %s at t = %.6g s%s", self.name, function, self.time,
                        f": {self.last_message}" if self.last_message else "")
        return status

    def raw_function(self, name: str):
        """The bare ctypes function ``name`` of the FMU, for the hot loop: FMPy's wrapper around it
        (call logging and status check, about 3 us a call) is skipped; call :meth:`status` on a
        non-zero result."""
        return self.fmu._functions[name]

    # ------------------------------------------------------------------ life cycle
    def setup(self, start_time: float, stop_time: float | None) -> None:
        """``fmi2SetupExperiment`` (no tolerance); FMI 3.0 has none: the times go to
        :meth:`enter_initialization`."""
        self.time = start_time
        self._start_time, self._stop_time = start_time, stop_time
        if self.api.prefix == "fmi2":
            self._check("fmi2SetupExperiment",
                        lambda: self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time))

    def enter_initialization(self) -> None:
        """``fmi2EnterInitializationMode`` (FMI 3.0: with the start and stop time of :meth:`setup`)."""
        if self.api.prefix == "fmi2":
            self._check("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)
        else:
            self._check("fmi3EnterInitializationMode", lambda: self.fmu.enterInitializationMode(
                startTime=self._start_time, stopTime=self._stop_time))

    def exit_initialization(self) -> None:
        """``fmi2ExitInitializationMode`` (then the instance is in step mode, terminated when freed)."""
        self._check(f"{self.api.prefix}ExitInitializationMode", self.fmu.exitInitializationMode)
        self._initialised = True

    def do_step(self, t: float, h: float) -> None:
        """``fmi2DoStep(t, h)``; afterwards :attr:`time` is t + h."""
        self.time = t
        status = self._do_step(self.fmu.component, t, h, True, *self._step_tail)
        if status:
            self.status(f"{self.api.prefix}DoStep", status)
        self.time = t + h

    def reset(self) -> None:
        """``fmi2Reset``: back to the state right after instantiation."""
        self._check(f"{self.api.prefix}Reset", self.fmu.reset)
        self.time = 0.0
        self._initialised = False  # instantiated again: no terminate until the next initialisation

    def free(self) -> None:
        """Terminate (if initialised), free the instance and unload the library (the extracted FMU
        is kept for the next instance, see :mod:`harness.cosim.extraction`)."""
        try:
            if self._instantiated:
                if self._initialised and self.failed_status < 3:  # FMI 2.0: terminate in step mode, not after Error
                    try:
                        self.fmu.terminate()
                    except Exception as exc:  # a failed FMU may refuse to terminate; free it anyway
                        log.debug("terminate of %r failed: %s", self.name, exc)
                if self.failed_status >= 4:  # Fatal: the instance must not be touched any more
                    return
                try:
                    self.fmu.freeInstance()
                except Exception as exc:
                    log.debug("freeInstance of %r failed: %s", self.name, exc)
            else:
                try:
                    self.fmu.freeLibrary()
                except Exception:
                    pass
        finally:
            self._instantiated = self._initialised = False
            _instances.pop(getattr(self, "_key", 0), None)

    # ------------------------------------------------------------------ values by name
    def set_values(self, values: Mapping[str, object]) -> None:
        """Set variables by name, converting each value to the variable's type."""
        for name, value in values.items():
            v = self.info.variable(name)
            vr = [v.valueReference]
            kind = "Integer" if v.type == "Enumeration" else v.type
            convert = {"Real": float, "Integer": lambda x: _to_int(name, x), "Boolean": lambda x: _to_bool(name, x),
                       "String": str}.get(kind)
            if convert is None or kind not in self.api.types:
                raise TypeError(f"{self.name}.{name}: cannot set a {v.type}")
            setter = getattr(self.fmu, self.api.method("Set", kind))
            self._check(f"{self.api.function('Set', kind)}({name})", lambda: setter(vr, [convert(value)]))

    def get_values(self, names: Sequence[str]) -> list[object]:
        """Read variables by name (one FMI call per variable; for the hot loop use :class:`Port`)."""
        out = []
        for name in names:
            v = self.info.variable(name)
            getter = getattr(self.fmu, self.api.method("Get", "Integer" if v.type == "Enumeration" else v.type))
            box: list = []
            self._check(f"get({name})", lambda: box.extend(getter([v.valueReference])))
            out.append(box[0])
        return out

    def port(self, names: Sequence[str]) -> "Port":
        """A preallocated reader/writer of these variables (all of one kind: Real, Integer or Boolean)."""
        return Port(self, names)


class Port:
    """Fast get/set of a fixed list of variables of one FMU (one FMI call for all of them)."""

    KINDS = ("Real", "Integer", "Boolean")  #: what a port carries (Enumeration travels as Integer)

    def __init__(self, instance: FmuInstance, names: Sequence[str]) -> None:
        kinds = {instance.info.variable(n).type for n in names}
        kinds = {"Integer" if k == "Enumeration" else k for k in kinds}
        if len(kinds) != 1 or next(iter(kinds)) not in self.KINDS:
            raise TypeError(f"{instance.name}: a port needs variables of one of {list(self.KINDS)}, got {kinds}")
        self.kind = next(iter(kinds))
        api = instance.api
        get_name, set_name = api.function("Get", self.kind), api.function("Set", self.kind)
        self.instance = instance
        self.names = list(names)
        n = len(self.names)
        self.n = n
        self._vr = (api.value_reference * n)(*[instance.info.variable(x).valueReference for x in self.names])
        self._buf = (api.types[self.kind][0] * n)()
        self._tail = (n,) if api.prefix == "fmi3" else ()  # FMI 3.0 also passes nValues
        self._get = instance.raw_function(get_name)
        self._set = instance.raw_function(set_name)
        self._get_label, self._set_label = get_name, set_name

    def read(self) -> list:
        """Current values (floats for Real, ints for Integer/Boolean)."""
        inst = self.instance
        status = self._get(inst.fmu.component, self._vr, self.n, self._buf, *self._tail)
        if status:
            inst.status(self._get_label, status)
        return self._buf[:]

    def write(self, values: Sequence) -> None:
        """Set the values, in the order of :attr:`names`."""
        inst = self.instance
        self._buf[:] = values
        status = self._set(inst.fmu.component, self._vr, self.n, self._buf, *self._tail)
        if status:
            inst.status(self._set_label, status)


def _to_int(name: str, value: object) -> int:
    if isinstance(value, str):
        value = float(value)
    if isinstance(value, float) and not value.is_integer():
        raise ValueError(f"{name} is an Integer, got {value!r}")
    return int(value)


def _to_bool(name: str, value: object) -> int:
    if isinstance(value, str):
        low = value.strip().lower()
        if low in ("true", "1"):
            return 1
        if low in ("false", "0"):
            return 0
        raise ValueError(f"{name} is a Boolean, got {value!r}")
    return 1 if value else 0
