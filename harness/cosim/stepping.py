"""The master's stepping loop in Python, and the choice between it and the compiled one.

From communication point k on, at every point t_k: the input signals' values f(t_k) are set;
the exchange runs (:class:`harness.cosim.exchange.ExchangePlan`, stage by stage); the stop flags are
read up to the first true one; if the point is recorded (every ``every``-th, the last, or a
stop), the unconnected outputs are read and the row is recorded; the run ends there after a
stop or at the last point, else every FMU steps from t_k to t_{k+1}. :class:`PythonLoop` does
it in Python; :class:`harness.cosim.compiled_loop.CompiledLoop` makes the same calls from C, with the
same results bit for bit; :func:`make_loop` picks one for ``RunOptions.loop``.
"""
from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from typing import ClassVar

import numpy as np

from .exchange import ExchangePlan
from .instance import FmuInstance, Port
from .recorder import Recorder

log = logging.getLogger("harness.cosim.master")

class PythonLoop:
    """The communication points of one run, stepped in Python.

    :attr:`NAME` (``"python"``) is what ``Result.info["loop"]`` records.

    Parameters
    ----------
    plan
        The exchange.
    instances
        Every instance, in the order they step.
    drive
        ``(port, signals)``: input signals, one per variable of a Real input port.
    stops
        One-variable Boolean ports; the run stops at the first point where one is true.
    recorder
        Where the recorded rows go.
    row
        The row buffer (one value per recorded column), filled by the initialisation's exchange.
    times
        The communication points t_0 ... t_n.

    Attributes
    ----------
    k
        The next point to handle; once :attr:`done`, the point where the run ended (the last,
        a stop, or the point where an FMU failed).
    done
        True once the run ended.
    """

    NAME: ClassVar[str] = "python"

    def __init__(self, plan: ExchangePlan, instances: Sequence[FmuInstance],
                 drive: Sequence[tuple[Port, Sequence[Callable[[float], float]]]],
                 stops: Sequence[Port], recorder: Recorder, row: np.ndarray, times: np.ndarray) -> None:
        self.plan, self.instances, self.drive, self.stops = plan, list(instances), list(drive), list(stops)
        self.recorder, self.row = recorder, row
        self.times = times.tolist()
        self.n = len(self.times) - 1
        self.k = 0
        self.done = False

    def run(self, k_end: int) -> int | None:
        """Handle the communication points ``k`` ... ``k_end - 1``.

        Returns
        -------
        int or None
            The index in ``stops`` of the flag that ended the run, or None.

        Raises
        ------
        FmuStatusError
            At the first Discard, Error or Fatal (:attr:`k` is the point where it happened).
        """
        plan, row, recorder, times, n = self.plan, self.row, self.recorder, self.times, self.n
        for k in range(self.k, k_end):
            self.k = k
            t = times[k]
            if self.drive:
                drive_signals(self.drive, t)
            plan.exchange(row)
            last = k == n
            stop = next((i for i, port in enumerate(self.stops) if port.read()[0]), None)
            if recorder.due(k, last) or stop is not None:
                plan.read_unconnected(row)
                recorder.record(t, row)
            if stop is not None or last:
                self.done = True
                return stop
            h = times[k + 1] - t
            for inst in self.instances:
                inst.do_step(t, h)
        self.k = k_end
        return None


def drive_signals(drive: Sequence[tuple[Port, Sequence[Callable[[float], float]]]], t: float) -> None:
    """Set every input signal's value at ``t``."""
    for port, fs in drive:
        port.write([float(f(t)) for f in fs])


def make_loop(choice: str, *args) -> PythonLoop:
    """The loop ``RunOptions.loop`` asks for, built from :class:`PythonLoop`'s parameters.

    ``auto``: the compiled loop if its library can be built here, else the Python loop;
    ``compiled``: the compiled loop (RuntimeError if it cannot be built); ``python``: the Python loop.
    """
    if choice != "python":
        from . import compiled_loop

        if choice == "compiled" or compiled_loop.available():
            return compiled_loop.CompiledLoop(*args)
        log.debug("the compiled loop is not available: stepping in Python")
    return PythonLoop(*args)
