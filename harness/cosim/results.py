"""Results of a run: the recorded time series, how the run ended, CSV in and out."""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import orjson

#: Rows a figure draws at most (a 1 ms run of 20 s has 20001; the eye sees no difference).
PLOT_ROWS = 2000


@dataclass
class Result:
    """Recorded values of one co-simulation run.

    Attributes
    ----------
    columns
        ``component.variable`` of every recorded variable, in column order.
    time
        Recording times, shape (K,).
    values
        Recorded values, shape (K, len(columns)).
    ok
        False if an FMU failed (then ``message`` says which, when and with what status, and the
        rows recorded up to the failure are kept).
    message
        Empty, or why the run stopped.
    wall_time
        Wall-clock seconds from instantiation to freeing.
    method, step_size
        Master algorithm and communication step.
    """

    columns: list[str]
    time: np.ndarray
    values: np.ndarray
    ok: bool = True
    message: str = ""
    wall_time: float = 0.0
    method: str = ""
    step_size: float = 0.0
    info: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        """Column by ``component.variable`` name, or ``"time"``."""
        if name == "time":
            return self.time
        try:
            return self.values[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"no recorded variable {name!r}") from None

    def __contains__(self, name: str) -> bool:
        return name == "time" or name in self.columns

    @property
    def final_time(self) -> float:
        """Last recorded time (the stop time for a run that finished)."""
        return float(self.time[-1]) if len(self.time) else float("nan")

    @property
    def simulated_time(self) -> float:
        """Recorded span, last minus first time [s]."""
        return float(self.time[-1] - self.time[0]) if len(self.time) > 1 else 0.0

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.simulated_time / self.wall_time if self.wall_time > 0 else float("inf")

    def to_csv(self, path: str | Path) -> Path:
        """Write ``time`` then one column per variable, every value exactly (:func:`csv_rows`)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        header = io.StringIO()
        csv.writer(header).writerow(["time", *self.columns])
        table = np.column_stack([self.time, self.values]) if len(self.time) else np.empty((0, 1 + len(self.columns)))
        with path.open("wb") as f:
            f.write(header.getvalue().encode())
            f.write(csv_rows(table))
        return path

    def thinned(self, max_rows: int) -> "Result":
        """Every k-th row (and the last) so that at most about ``max_rows`` remain: for plots."""
        k = max(1, -(-len(self.time) // max_rows))
        rows = np.unique(np.r_[np.arange(0, len(self.time), k), len(self.time) - 1]) if len(self.time) else []
        return Result(self.columns, self.time[rows], self.values[rows], self.ok, self.message, self.wall_time,
                      self.method, self.step_size, self.info)


def csv_rows(table: np.ndarray) -> bytes:
    """The CSV lines (``\\r\\n`` each) of ``table``'s rows, every float in the shortest digits that
    read back as the same double.

    orjson writes them (its shortest round-trip float printer is about ten times faster than
    ``repr``: a 20 s run at h = 1 ms has 640 000 values); a row that holds a NaN or an infinity,
    which JSON has no number for, is written with ``repr`` (``nan``, ``inf``), as ``float`` reads it.
    """
    table = np.ascontiguousarray(table, dtype=float)
    if not len(table):
        return b""
    finite = np.isfinite(table).all(axis=1)
    if finite.all():
        text = orjson.dumps(table, option=orjson.OPT_SERIALIZE_NUMPY)  # b"[[t,v,...],[t,v,...]]"
        return text[2:-2].replace(b"],[", b"\r\n") + b"\r\n"
    starts = np.r_[0, np.flatnonzero(np.diff(finite)) + 1, len(table)]  # runs of finite and of other rows
    return b"".join(csv_rows(table[a:b]) if finite[a] else
                    "".join(",".join(map(repr, row)) + "\r\n" for row in table[a:b].tolist()).encode()
                    for a, b in zip(starts[:-1], starts[1:]))


def read_csv(path: str | Path) -> Result:
    """Read a file written by :meth:`Result.to_csv` (``ok``/``message`` are not stored)."""
    with Path(path).open(newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    if not header or header[0] != "time":
        raise ValueError(f"{path}: first column must be 'time', got {header[:1]}")
    data = np.array(body, dtype=float).reshape(len(body), len(header))
    return Result(header[1:], data[:, 0], data[:, 1:])
