"""Collects one row of values per output interval."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .results import Result


class Recorder:
    """Rows of recorded values, one per recording time.

    Parameters
    ----------
    columns
        ``component.variable`` names, in the order of the rows passed to :meth:`record`.
    every
        Record every ``every``-th communication point (and always the last).
    """

    def __init__(self, columns: Sequence[str], every: int = 1) -> None:
        self.columns = list(columns)
        self.every = every
        self._times: list[float] = []
        self._rows: list[np.ndarray] = []

    def due(self, k: int, last: bool) -> bool:
        """True if communication point ``k`` is recorded."""
        return last or k % self.every == 0

    def record(self, t: float, row: np.ndarray) -> None:
        """Store a copy of ``row`` at time ``t``."""
        self._times.append(t)
        self._rows.append(np.array(row, dtype=float))

    def result(self, **info) -> Result:
        """The rows so far as a :class:`~harness.results.Result` (``info`` fills its other fields)."""
        values = np.array(self._rows).reshape(len(self._rows), len(self.columns))
        return Result(self.columns, np.array(self._times), values, **info)
