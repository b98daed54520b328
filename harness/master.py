"""The co-simulation master: fixed-step Gauss–Seidel or Jacobi over FMPy's ``FMU2Slave``.

Usage::

    from harness.master import run
    from harness.options import RunOptions
    result = run("dist/ClosedLoop.ssp", RunOptions(stop_time=20, step_size=1e-3, parameter_set="sim1"))
    result["plant.x"][-1]

Sequence of one run: read the model descriptions; refuse bad connections and bad start-value
names; compute the exchange order; instantiate every FMU; set up the experiment; set start
values and parameters; enter initialisation mode, exchange the initial values, exit it; then at
every communication point t_k exchange (by stages), record, and step every FMU from t_k to
t_{k+1}. A Warning status is logged; Discard, Error or Fatal stop the run, the result keeps
the rows so far and says which FMU failed, when and how. The instances are always freed.
"""
from __future__ import annotations

import logging
import time as _time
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
from .system import System

log = logging.getLogger("harness.master")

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

    def __init__(self, system: System, options: RunOptions) -> None:
        self.system = system
        self.options = options
        self.fmus: dict[str, FmuInfo] = {name: FmuInfo.read(path) for name, path in system.components.items()}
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

    def connection_table(self) -> str:
        """The wiring, one connection a line."""
        return connection_table(self.system.connections, self.fmus)

    def describe(self) -> str:
        """Connection table and exchange stages."""
        return f"{self.connection_table()}\n\n{self.options.method} exchange:\n{describe_stages(self.stages)}"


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
        A :class:`~harness.system.System` or the path of an SSP file.
    options
        Stop time, step, method, start values... (see :class:`~harness.options.RunOptions`).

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


def run_prepared(prepared: PreparedSystem) -> Result:
    """Run a :class:`PreparedSystem` (see :func:`run`)."""
    opts = prepared.options
    recorder = Recorder(prepared.columns, opts.record_every)
    row = np.zeros(len(prepared.columns))
    instances: dict[str, FmuInstance] = {}
    ok, message = True, ""
    n = opts.n_steps
    progress = _progress_bar(n, opts.progress)
    t = opts.start_time
    start = _time.perf_counter()
    try:
        for name, info in prepared.fmus.items():
            instances[name] = FmuInstance(name, info, logging_on=opts.logging_on)
        plan = ExchangePlan(prepared.stages, instances, prepared.columns)
        for name, inst in instances.items():
            inst.setup(opts.start_time, opts.stop_time)
            inst.set_values(prepared.start_values[name])
        for inst in instances.values():
            inst.enter_initialization()
        plan.exchange(row)
        for inst in instances.values():
            inst.exit_initialization()
        steppers = list(instances.values())
        for k in range(n + 1):
            t = opts.time(k)
            plan.exchange(row)
            last = k == n
            if recorder.due(k, last):
                plan.read_unconnected(row)
                recorder.record(t, row)
            if last:
                break
            h = opts.time(k + 1) - t
            for inst in steppers:
                inst.do_step(t, h)
            if progress is not None and (k + 1) % progress.chunk == 0:
                progress.update(progress.chunk)
    except FmuStatusError as exc:
        ok, message = False, str(exc)
        log.error("run stopped: %s", message)
    finally:
        for inst in instances.values():
            inst.free()
        if progress is not None:
            progress.close()
    wall = _time.perf_counter() - start
    result = recorder.result(ok=ok, message=message, wall_time=wall, method=opts.method, step_size=opts.step_size,
                             info={"stop_time": opts.stop_time, "failed_at": None if ok else t})
    if opts.result_file is not None:
        result.to_csv(opts.result_file)
    return result


def _progress_bar(n_steps: int, enabled: bool):
    """A tqdm bar advanced in chunks of about 1 % (or None)."""
    if not enabled:
        return None
    from tqdm import tqdm

    bar = tqdm(total=n_steps, unit="step", desc="simulate", leave=False, mininterval=0.5)
    bar.chunk = max(1, n_steps // 100)
    return bar

