"""Append-only JSON-lines files of study records: written as each record arrives, read to resume.

One JSON object a line, appended, flushed and fsync'ed one at a time, so a study killed at any
moment loses at most the line being written. Reading skips (and :meth:`JsonLines.repair` cuts
off) a last line left incomplete by such a kill. NaN and infinity are written as JSON's
``NaN``/``Infinity`` extensions (Python's json reads them back).
"""
from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any


class JsonLines:
    """A JSON-lines file of records.

    Parameters
    ----------
    path
        The file (created with its directory on the first :meth:`append`).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def __iter__(self) -> Iterator[dict[str, Any]]:
        """The complete records, in file order."""
        if not self.path.is_file():
            return
        with self.path.open("rb") as f:
            for raw in f:
                if not raw.endswith(b"\n"):
                    break  # a line cut off by a kill: not a record
                line = raw.strip()
                if line:
                    yield json.loads(line)

    def repair(self) -> int:
        """Cut off an incomplete last line; return the bytes removed."""
        if not self.path.is_file():
            return 0
        data = self.path.read_bytes()
        end = data.rfind(b"\n") + 1
        if end == len(data):
            return 0
        with self.path.open("r+b") as f:
            f.truncate(end)
        return len(data) - end

    def append(self, record: dict[str, Any]) -> None:
        """Write one record and make it durable before returning."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        line = json.dumps(record, sort_keys=True) + "\n"
        with self.path.open("a", encoding="utf-8") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())
