"""The co-simulation master: fixed-step Gauss–Seidel or Jacobi over FMPy's ``FMU2Slave``.

Usage::

    from harness.cosim.master import run
    from harness.cosim.options import RunOptions
    result = run("dist/ClosedLoop.ssp", RunOptions(stop_time=20, step_size=1e-3, parameter_set="sim1"))
    result["plant.x"][-1]

Sequence of one run: read the model descriptions; refuse bad connections and bad start-value
names; compute the exchange order; instantiate every FMU; set up the experiment; set start
values and parameters; enter initialisation mode, exchange the initial values, exit it; then at
every communication point t_k exchange (by stages), record, and step every FMU from t_k to
t_{k+1}, in C (:mod:`harness.cosim.compiled_loop`) or in Python (:mod:`harness.cosim.stepping`), with the
same calls and the same results (``RunOptions.loop``). A Warning status is logged; Discard, Error or Fatal stop the run, the result keeps
the rows so far and says which FMU failed, when and how. So does a stop condition
(``RunOptions.stop_when``, e.g. the controller's ``singular`` flag) found true after an exchange. The instances are always freed
(terminated first unless they failed with Error; after Fatal FMI 2.0 allows no call at all).

What is recorded: every output of every FMU (``component.variable``), which includes every
connected variable: a connected input holds its source's value, which is recorded under the
source's name exactly as it was handed on (so with Jacobi ``controller.u_Nd`` is the value the
plant received, computed from the previous step's inputs).
"""
from __future__ import annotations

import logging
import time as _time
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from .connections import check_connections, connection_table
from .exchange import ExchangePlan
from .fmu_info import FmuInfo
from .instance import FmuInstance, FmuStatusError
from .options import RunOptions
from .ordering import describe_stages, exchange_stages, jacobi_stages
from .parameters import split_parameters
from .recorder import Recorder
from .results import Result
from .stepping import drive_signals, make_loop
from .system import System

log = logging.getLogger("harness.cosim.master")

#: Communication points a loop handles per call at most: between calls the progress bar moves and
#: Python sees a Ctrl-C (the compiled loop runs without the interpreter).
POINTS_PER_CALL = 10_000

#: Variable types that are recorded (strings are not).
RECORDED_TYPES = ("Real", "Integer", "Enumeration", "Boolean")


class PreparedSystem:
    """A system checked and ordered for one method, before any FMU is instantiated.

    Parameters
    ----------
    system
        The FMUs and their wiring.
    options
        Run options (method, parameter set, start-value overrides).

    Raises
    ------
    ConnectionError, ParameterError, AlgebraicLoopError
        Before anything is instantiated.
    """

    def __init__(self, system: System, options: RunOptions, fmus: Mapping[str, FmuInfo] | None = None) -> None:
        self.system = system
        self.options = options
        self.fmus: dict[str, FmuInfo] = (dict(fmus) if fmus is not None else
                                         {name: FmuInfo.read(path) for name, path in system.components.items()})
        check_connections(system.connections, self.fmus)
        values = system.start_values(options.parameter_set)
        values.update(options.parameters)
        self.start_values = split_parameters(values, self.fmus)
        if options.method == "jacobi":
            self.stages = jacobi_stages(system.connections)
        else:
            deps = {name: info.output_dependencies() for name, info in self.fmus.items()}
            self.stages = exchange_stages(system.connections, deps)
        self.columns = [
            f"{name}.{v.name}"
            for name, info in self.fmus.items()
            for v in info.model_description.modelVariables
            if v.causality == "output" and v.type in RECORDED_TYPES
        ]
        self.stop_when = _check_stop_when(options.stop_when, self.fmus)

    def open_inputs(self) -> list[str]:
        """``component.variable`` of every input that no connection drives and no start value sets
        (it stays at the FMU's start value: a connection missing from the SSP?)."""
        connected = {(c.end_component, c.end_variable) for c in self.system.connections}
        return [f"{name}.{v}" for name, info in self.fmus.items() for v in info.names("input")
                if (name, v) not in connected and v not in self.start_values[name]]

    def connection_table(self) -> str:
        """The wiring, one connection a line."""
        return connection_table(self.system.connections, self.fmus)

    def describe(self) -> str:
        """Connection table and exchange stages."""
        return f"{self.connection_table()}\n\n{self.options.method} exchange:\n{describe_stages(self.stages)}"


def _check_stop_when(names, fmus: Mapping[str, FmuInfo]) -> list[tuple[str, str]]:
    """``[(component, variable)]`` of the stop conditions, refusing names that are not Boolean outputs."""
    out, problems = [], []
    for qualified in names:
        comp, _, var = qualified.partition(".")
        v = fmus[comp].variables.get(var) if comp in fmus else None
        if v is None or v.causality != "output" or v.type != "Boolean":
            problems.append(f"{qualified!r} is not a Boolean output of a component")
        else:
            out.append((comp, var))
    if problems:
        raise ValueError("invalid stop_when:\n  " + "\n  ".join(problems))
    return out


def load_system(system: System | str | Path) -> System:
    """A :class:`System`, or one read from an ``.ssp`` file."""
    if isinstance(system, System):
        return system
    from .ssp import read_ssp

    return read_ssp(system)


def run(system: System | str | Path, options: RunOptions | None = None) -> Result:
    """Run a system of co-simulation FMUs with a fixed communication step.

    Parameters
    ----------
    system
        A :class:`~harness.cosim.system.System` or the path of an SSP file.
    options
        Stop time, step, method, start values... (see :class:`~harness.cosim.options.RunOptions`).

    Returns
    -------
    Result
        Every output of every FMU at every output interval; ``ok`` False if an FMU failed.

    Raises
    ------
    ConnectionError, ParameterError, AlgebraicLoopError, FileNotFoundError
        For a system that cannot run, before any FMU is instantiated. FMU failures during the
        run do not raise: they end the run and are reported in the result.
    """
    options = options if options is not None else RunOptions()
    prepared = PreparedSystem(load_system(system), options)
    return run_prepared(prepared)


#: An input signal: its value at a communication point t [s].
InputSignal = Callable[[float], float]


def run_prepared(prepared: PreparedSystem, instances: Mapping[str, FmuInstance] | None = None,
                 inputs: Mapping[str, InputSignal] | None = None) -> Result:
    """Run a :class:`PreparedSystem` (see :func:`run`).

    Parameters
    ----------
    prepared
        The checked system and its options.
    instances
        FMUs already instantiated, by component name, freshly instantiated or reset (see
        :class:`Session`); they are used as they are and not freed. Default: instantiate every
        FMU here and free it at the end.
    inputs
        Signals driving unconnected Real inputs, ``{"component.variable": f}``: ``f(t_k)`` is set
        at every communication point t_k (and at the start time during initialisation) and held
        over the step, e.g. the plant's disturbance ``plant.d_x``.

    Raises
    ------
    ValueError
        If an input signal names no unconnected Real input (before any FMU is instantiated).
    """
    opts = prepared.options
    signals = _check_input_signals(prepared, inputs or {})
    n = opts.n_steps
    times = opts.times()
    recorder = Recorder(prepared.columns, opts.record_every, capacity=n // opts.record_every + 2)
    row = np.zeros(len(prepared.columns))
    owned = instances is None
    instances = {} if owned else dict(instances)
    ok, message = True, ""
    progress = _progress_bar(n, opts.progress)
    loop = None
    start = _time.perf_counter()
    try:
        if owned:
            for name, info in prepared.fmus.items():
                instances[name] = FmuInstance(name, info, logging_on=opts.logging_on)
        plan = ExchangePlan(prepared.stages, instances, prepared.columns)
        drive = [(instances[comp].port(names), fs) for comp, names, fs in signals]
        stops = [instances[comp].port([var]) for comp, var in prepared.stop_when]
        for name, inst in instances.items():
            inst.setup(opts.start_time, opts.stop_time)
            inst.set_values(prepared.start_values[name])
        for inst in instances.values():
            inst.enter_initialization()
        drive_signals(drive, opts.start_time)
        plan.exchange(row)
        for inst in instances.values():
            inst.exit_initialization()
        loop = make_loop(opts.loop, plan, list(instances.values()), drive, stops, recorder, row, times)
        chunk = min(progress.chunk, POINTS_PER_CALL) if progress is not None else POINTS_PER_CALL
        while not loop.done:
            k = loop.k
            stopped = loop.run(min(k + chunk, n + 1))
            if progress is not None:
                progress.update(min(loop.k, n) - k)
            if stopped is not None:
                comp, var = prepared.stop_when[stopped]
                inst = instances[comp]
                detail = f" ({inst.last_message})" if inst.last_message else ""
                ok, message = False, f"stopped at t = {times[loop.k]:.6g} s: {inst.name}.{var} is true{detail}"
                log.error("run stopped: %s", message)
    except FmuStatusError as exc:
        ok, message = False, str(exc)
        log.error("run stopped: %s", message)
    finally:
        if owned:
            for inst in instances.values():
                inst.free()
        if progress is not None:
            progress.close()
    wall = _time.perf_counter() - start
    t = float(times[loop.k]) if loop is not None else opts.start_time
    result = recorder.result(ok=ok, message=message, wall_time=wall, method=opts.method, step_size=opts.step_size,
                             info={"stop_time": opts.stop_time, "failed_at": None if ok else t,
                                   "loop": loop.NAME if loop is not None else None})
    if opts.result_file is not None:
        result.to_csv(opts.result_file)
    return result


def _check_input_signals(prepared: PreparedSystem, inputs: Mapping[str, InputSignal]
                         ) -> list[tuple[str, list[str], list[InputSignal]]]:
    """Group input signals by component, refusing names that are not unconnected Real inputs."""
    connected = {c.end for c in prepared.system.connections}
    grouped: dict[str, tuple[list[str], list[InputSignal]]] = {}
    problems = []
    for qualified, f in inputs.items():
        comp, _, var = qualified.partition(".")
        info = prepared.fmus.get(comp)
        v = info.variables.get(var) if info is not None else None
        if v is None or v.causality != "input" or v.type != "Real":
            problems.append(f"{qualified!r} is not a Real input of a component")
        elif qualified in connected:
            problems.append(f"{qualified!r} is connected; an input signal may drive only unconnected inputs")
        elif not callable(f):
            problems.append(f"{qualified!r}: the signal must be callable f(t), got {f!r}")
        else:
            names, fs = grouped.setdefault(comp, ([], []))
            names.append(var)
            fs.append(f)
    if problems:
        raise ValueError("invalid input signals:\n  " + "\n  ".join(problems))
    return [(comp, names, fs) for comp, (names, fs) in grouped.items()]


class Session:
    """A system whose FMUs are instantiated once and reset (``fmi2Reset``) between runs.

    For studies that run the same system many times in one process: instantiation (and, for
    PythonFMU FMUs, importing the slave's modules) is paid once, and every run after the first
    starts from ``fmi2Reset``. Each :meth:`run` gives the same result as :func:`run` with the
    same options.

    Parameters
    ----------
    system
        A :class:`~harness.cosim.system.System` or the path of an SSP file.
    logging_on
        Passed to ``fmi2Instantiate`` (the FMUs' messages go to the ``harness.fmu`` logger).

    Examples
    --------
    >>> with Session("dist/ClosedLoop.ssp") as session:               # doctest: +SKIP
    ...     for m_b in (4.9, 5.0, 5.1):
    ...         r = session.run(RunOptions(stop_time=10, step_size=0.01, parameter_set="circle",
    ...                                    parameters={"plant.m_b": m_b}))
    """

    def __init__(self, system: System | str | Path, logging_on: bool = True) -> None:
        self.system = load_system(system)
        self.logging_on = logging_on
        self.fmus: dict[str, FmuInfo] = {name: FmuInfo.read(path) for name, path in self.system.components.items()}
        self.instances: dict[str, FmuInstance] = {}
        self.runs = 0

    def prepare(self, options: RunOptions) -> PreparedSystem:
        """Check the system for ``options`` (see :class:`PreparedSystem`), reusing the parsed FMUs."""
        return PreparedSystem(self.system, options, fmus=self.fmus)

    def run(self, options: RunOptions | None = None, inputs: Mapping[str, InputSignal] | None = None) -> Result:
        """One run (see :func:`run_prepared`); the FMUs are reset first if they have run before.

        Raises
        ------
        FmuStatusError
            If an FMU cannot be instantiated or reset.
        """
        prepared = self.prepare(options if options is not None else RunOptions())
        _check_input_signals(prepared, inputs or {})
        self._ready(prepared.options.logging_on)
        self.runs += 1
        return run_prepared(prepared, instances=self.instances, inputs=inputs)

    def _ready(self, logging_on: bool) -> None:
        if self.instances and self.runs:
            try:
                for inst in self.instances.values():
                    inst.reset()
                return
            except FmuStatusError as exc:
                log.warning("reset failed (%s): instantiating again", exc)
                self.close()
        if not self.instances:
            for name, info in self.fmus.items():
                self.instances[name] = FmuInstance(name, info, logging_on=self.logging_on and logging_on)
            self.runs = 0

    def close(self) -> None:
        """Free every instance (a later :meth:`run` instantiates them again)."""
        for inst in self.instances.values():
            inst.free()
        self.instances.clear()

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _progress_bar(n_steps: int, enabled: bool):
    """A tqdm bar advanced in chunks of about 1 % (or None)."""
    if not enabled:
        return None
    from tqdm import tqdm

    bar = tqdm(total=n_steps, unit="step", desc="simulate", leave=False, mininterval=0.5)
    bar.chunk = max(1, n_steps // 100)
    return bar

