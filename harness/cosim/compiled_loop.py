"""The master's stepping loop in C: the exchange plan handed to ``compiled_loop.c``.

FMPy loads, instantiates and initialises the FMUs as before; :class:`CompiledLoop` then takes
the FMI functions FMPy holds (ctypes function objects, as addresses), the exchange plan
(:class:`harness.cosim.exchange.ExchangePlan`: stages of batched reads and writes), the input
signals' ports, the stop flags and the record buffer, and steps the communication points in C.
It makes the FMI calls the Python loop (:class:`harness.cosim.stepping.PythonLoop`) makes, in the
same order with the same values, so both give the same result bit for bit (the tests compare
them on every scenario); a Warning goes back to Python (through a callback) to be logged as the
Python loop logs it, and the first Discard/Error/Fatal ends the loop with the same
:class:`~harness.cosim.instance.FmuStatusError`.

Every FMU called through FMPy's ``FMU2Slave`` or ``FMU3Slave`` can be driven this way (each FMU
gets the functions of its FMI version: ``fmi2GetReal`` or ``fmi3GetFloat64``...), the PythonFMU
FMUs too: their FMI functions take the interpreter's lock themselves (``PyGILState_Ensure``), as
they do when FMPy calls them; ctypes releases the lock while ``cl_run`` runs.

The library is compiled at first use, with the machine's C compiler, into the kernel cache
(``$OMNIMAV_KERNEL_CACHE`` or ``~/.cache/omnimav_fmu``) under a name carrying the source's hash,
and ``./build.sh`` compiles it once so no run pays for it. Why at first use rather than only in
``build.sh``: the loop is part of the master, which an editable install runs straight from the
sources; a stale library can never be loaded (its name changes with the source), and a machine
without a compiler runs the Python loop (``RunOptions.loop="auto"``). ``python -m
harness.cosim.compiled_loop`` compiles it and prints its path.
"""
from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import ClassVar

import numpy as np

from .exchange import ExchangePlan
from .instance import FmuInstance, Port
from .recorder import Recorder

log = logging.getLogger("harness.cosim.master")

SOURCE = Path(__file__).resolve().with_name("compiled_loop.c")

#: The calls, numbered as ``compiled_loop.c`` numbers them: (verb, master type), or DoStep.
CALLS: tuple[tuple[str, str], ...] = (("Get", "Real"), ("Get", "Integer"), ("Get", "Boolean"),
                                      ("Set", "Real"), ("Set", "Integer"), ("Set", "Boolean"), ("DoStep", ""))
_KIND = {"Real": 0, "Integer": 1, "Boolean": 2}
_SET = 3
#: FMI versions the loop calls (``FmuInfo.fmi_version`` -> the number ``compiled_loop.c`` takes).
VERSIONS = {"2.0": 2, "3.0": 3}


def call_names(instance: FmuInstance) -> list[str]:
    """The C names of :data:`CALLS` for ``instance``'s FMI version (``fmi2GetReal``, ``fmi3GetFloat64``...)."""
    api = instance.api
    return [api.function(verb, kind) if kind else f"{api.prefix}{verb}" for verb, kind in CALLS]


#: What ``cl_run`` returns.
RC_PAUSED, RC_DONE, RC_STOPPED, RC_FAILED, RC_FULL = range(5)

_i32 = ctypes.c_int32
_WARN = ctypes.CFUNCTYPE(None, _i32, _i32, _i32)


class _Fmu(ctypes.Structure):
    _fields_ = [("version", _i32), ("component", ctypes.c_void_p), ("functions", ctypes.c_void_p * len(CALLS))]


class _Op(ctypes.Structure):
    _fields_ = [("fmu", _i32), ("call", _i32), ("n", _i32), ("vr", _i32), ("index", _i32)]


_OpP = ctypes.POINTER(_Op)
_DoubleP = ctypes.POINTER(ctypes.c_double)


class _Plan(ctypes.Structure):
    _fields_ = [("n_fmus", _i32), ("fmus", ctypes.POINTER(_Fmu)), ("vrs", ctypes.POINTER(ctypes.c_uint32)),
                ("index", ctypes.POINTER(_i32)),
                ("n_drive", _i32), ("drive", _OpP), ("n_exchange", _i32), ("exchange", _OpP),
                ("n_stop", _i32), ("stop", _OpP), ("n_extra", _i32), ("extra", _OpP),
                ("n_steppers", _i32), ("steppers", ctypes.POINTER(_i32)),
                ("real_buffer", _DoubleP), ("int_buffer", ctypes.POINTER(_i32)),
                ("bool_buffer", ctypes.POINTER(ctypes.c_bool))]


class _State(ctypes.Structure):
    _fields_ = [("k", _i32), ("n", _i32), ("every", _i32), ("times", _DoubleP), ("row", _DoubleP),
                ("fmu_time", _DoubleP), ("signals", _DoubleP), ("signal_k0", _i32), ("n_signals", _i32),
                ("rec_times", _DoubleP), ("rec_values", _DoubleP), ("n_columns", _i32), ("n_rec", _i32),
                ("capacity", _i32), ("warn", _WARN), ("fail_fmu", _i32), ("fail_call", _i32),
                ("fail_status", _i32), ("stop", _i32)]


def library_path() -> Path:
    """Where the library of the current ``compiled_loop.c`` is (or will be) cached."""
    from omnimav_fmu.kernels.cache import cache_dir

    digest = hashlib.sha256(SOURCE.read_bytes()).hexdigest()[:12]
    return cache_dir() / f"compiled_loop_{digest}.so"


def build() -> Path | None:
    """The compiled library, compiling it into the cache if it is not there; None without a compiler."""
    from omnimav_fmu.kernels.compiler import compile_library

    target = library_path()
    if target.is_file():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, suffix=".c.tmp")
    with os.fdopen(fd, "wb") as f:
        f.write(SOURCE.read_bytes())
    c_path = target.with_suffix(".c")
    os.replace(tmp, c_path)  # atomic: two processes compiling at once each write a whole file
    built = compile_library(c_path)
    if built is None:
        log.debug("no C compiler: the master steps in Python")
    return built


_LIBRARY: list[ctypes.CDLL | None] = []


def library() -> ctypes.CDLL | None:
    """The loaded library (built on first use), or None where it cannot be built or loaded."""
    if not _LIBRARY:
        try:
            path = build()
        except OSError as exc:  # e.g. a cache directory that cannot be written
            log.debug("cannot build the compiled loop (%s): the master steps in Python", exc)
            path = None
        lib = None
        if path is not None:
            try:
                lib = ctypes.CDLL(str(path))
            except OSError as exc:
                log.debug("cannot load %s (%s): the master steps in Python", path, exc)
        if lib is not None:
            lib.cl_run.argtypes = [ctypes.POINTER(_Plan), ctypes.POINTER(_State), _i32]
            lib.cl_run.restype = ctypes.c_int
        _LIBRARY.append(lib)
    return _LIBRARY[0]


def available() -> bool:
    """True if the compiled loop can run here."""
    return library() is not None


class _Program:
    """The ops of a plan as ctypes arrays, their value references and positions in two flat arrays."""

    def __init__(self, instances: Sequence[FmuInstance]) -> None:
        self._fmu_of = {id(inst): i for i, inst in enumerate(instances)}
        self.vrs: list[int] = []
        self.index: list[int] = []
        self.widest = 1

    def ops(self, ports: Sequence[tuple[Port, Sequence[int]]], setting: bool) -> ctypes.Array:
        """ctypes ops of ``(port, positions)`` pairs (positions: row columns, or signal numbers)."""
        ops = (_Op * max(1, len(ports)))()
        for op, (port, positions) in zip(ops, ports):
            op.fmu = self._fmu_of[id(port.instance)]
            op.call = _KIND[port.kind] + (_SET if setting else 0)
            op.n, op.vr, op.index = port.n, len(self.vrs), len(self.index)
            self.vrs.extend(port._vr)
            self.index.extend(int(i) for i in positions)
            self.widest = max(self.widest, port.n)
        return ops


class CompiledLoop:
    """The communication points of one run, stepped by ``compiled_loop.c``.

    Same interface, same FMI calls and same results as :class:`harness.cosim.stepping.PythonLoop`
    (see there for the parameters).

    Raises
    ------
    RuntimeError
        If the library is not available (see :func:`available`).
    """

    NAME: ClassVar[str] = "compiled"

    def __init__(self, plan: ExchangePlan, instances: Sequence[FmuInstance],
                 drive: Sequence[tuple[Port, Sequence[Callable[[float], float]]]],
                 stops: Sequence[Port], recorder: Recorder, row: np.ndarray, times: np.ndarray) -> None:
        lib = library()
        if lib is None:
            raise RuntimeError("the compiled stepping loop is not available (no working C compiler)")
        self._lib = lib
        self.instances = list(instances)
        self.times = times
        self.n = len(times) - 1
        self.k = 0
        self.done = False
        self._recorder = recorder
        self._signals = [f for _, fs in drive for f in fs]
        self._signal_values = np.zeros(0)
        fmus = (_Fmu * len(self.instances))()
        self._labels = [call_names(inst) for inst in self.instances]
        for f, inst, names in zip(fmus, self.instances, self._labels):
            f.version = VERSIONS[inst.info.fmi_version]
            f.component = inst.fmu.component
            for j, name in enumerate(names):
                f.functions[j] = ctypes.cast(inst.raw_function(name), ctypes.c_void_p).value
        program = _Program(self.instances)
        first = np.cumsum([0] + [port.n for port, _ in drive])
        drive_ops = program.ops([(port, range(a, a + port.n)) for (port, _), a in zip(drive, first)], True)
        exchange = [(ports, setting) for reads, writes in plan.stages for ports, setting in ((reads, False), (writes, True))]
        exchange_ops = [op for ports, setting in exchange for op in program.ops(ports, setting)[:len(ports)]]
        stop_ops = program.ops([(port, [0]) for port in stops], False)
        extra_ops = program.ops(plan.extra, False)
        exchange_array = (_Op * max(1, len(exchange_ops)))(*exchange_ops)
        self._vrs = np.array(program.vrs or [0], dtype=np.uint32)
        self._index = np.array(program.index or [0], dtype=np.int32)
        self._steppers = np.arange(len(self.instances), dtype=np.int32)
        self._real = np.zeros(program.widest)
        self._int = np.zeros(program.widest, dtype=np.int32)
        self._bool = np.zeros(program.widest, dtype=np.bool_)
        self._fmu_time = np.array([inst.time for inst in self.instances])
        self._row = row
        self._warn = _WARN(self._warning)  # kept: C holds the thunk
        self._keep = (fmus, drive_ops, exchange_array, stop_ops, extra_ops)
        self._plan = _Plan(
            n_fmus=len(self.instances), fmus=fmus, vrs=_ptr(self._vrs, ctypes.c_uint32), index=_ptr(self._index, _i32),
            n_drive=len(drive), drive=drive_ops, n_exchange=len(exchange_ops), exchange=exchange_array,
            n_stop=len(stops), stop=stop_ops, n_extra=len(plan.extra), extra=extra_ops,
            n_steppers=len(self.instances), steppers=_ptr(self._steppers, _i32),
            real_buffer=_ptr(self._real, ctypes.c_double), int_buffer=_ptr(self._int, _i32),
            bool_buffer=_ptr(self._bool, ctypes.c_bool))
        self._state = _State(n=self.n, every=recorder.every, times=_ptr(times, ctypes.c_double),
                             row=_ptr(row, ctypes.c_double), fmu_time=_ptr(self._fmu_time, ctypes.c_double),
                             n_signals=len(self._signals), n_columns=len(recorder.columns), warn=self._warn)

    def run(self, k_end: int) -> int | None:
        """Handle the communication points ``k`` ... ``k_end - 1`` (see :meth:`harness.cosim.stepping.PythonLoop.run`)."""
        s = self._state
        if self._signals:  # the signals' values at these points, as the Python loop evaluates them
            self._signal_values = np.array([[float(f(t)) for f in self._signals] for t in self.times[self.k:k_end].tolist()])
            s.signals, s.signal_k0 = _ptr(self._signal_values, ctypes.c_double), self.k
        rec = self._recorder
        rec.reserve(rec.count + (k_end - self.k) // rec.every + 2)
        s.k, s.n_rec, s.capacity = self.k, rec.count, len(rec.times)
        s.rec_times, s.rec_values = _ptr(rec.times, ctypes.c_double), _ptr(rec.values, ctypes.c_double)
        rc = self._lib.cl_run(ctypes.byref(self._plan), ctypes.byref(s), k_end)
        rec.count = s.n_rec
        self.k = s.k
        self._sync_times()
        if rc == RC_PAUSED:
            return None
        self.done = True
        if rc == RC_DONE:
            return None
        if rc == RC_STOPPED:
            return int(s.stop)
        if rc == RC_FAILED:
            self.instances[s.fail_fmu].status(self._labels[s.fail_fmu][s.fail_call], s.fail_status)  # raises
        raise RuntimeError(f"compiled loop: return code {rc} at communication point {s.k}")

    def _sync_times(self) -> None:
        for inst, t in zip(self.instances, self._fmu_time.tolist()):
            inst.time = t

    def _warning(self, fmu: int, call: int, status: int) -> None:
        """The C loop's callback on a Warning: logged as the Python loop logs it."""
        self._sync_times()
        self.instances[fmu].status(self._labels[fmu][call], status)


def _ptr(array: np.ndarray, ctype):
    return array.ctypes.data_as(ctypes.POINTER(ctype))


if __name__ == "__main__":
    built = build()
    print(built if built is not None else "no C compiler: the master steps in Python")
