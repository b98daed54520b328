"""The master's extraction of FMUs: once per FMU file version and process, only what running it here needs.

Every instance of an FMU runs from one directory, kept until the process exits; a PythonFMU FMU's
slave module is thus imported once per process. (Each slave script takes back, at every
``fmi2Instantiate``, the reference to its namespace that PythonFMU 0.7 drops, PythonFMU issue
#228: ``fmu_src/build/pythonfmu.py``; a host needs no work-around.)
"""
from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

from fmpy import extract, platform, platform_tuple

_extracted: dict[tuple[str, int, int], str] = {}

#: Folders of ``binaries/`` that this process can load (FMI 2.0 and FMI 3.0 names).
_OWN_BINARIES = (f"binaries/{platform}/", f"binaries/{platform_tuple}/")


def _needed(name: str) -> bool:
    """A member of the FMU that running it here needs: everything but its ``sources/`` and the other
    platforms' binaries (a native FMU holds four platforms' libraries; extracting them all cost a
    third of loading it)."""
    if name.startswith("sources/"):
        return False
    return not name.startswith("binaries/") or name.startswith(_OWN_BINARIES)


def extracted(path: Path) -> str:
    """Directory holding the FMU ``path`` extracted (what :func:`_needed` keeps), once per process
    and file version."""
    stat = path.stat()
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    if key not in _extracted:
        target = tempfile.mkdtemp(prefix=f"omnimav-{path.stem}-")
        extract(str(path), target, include=_needed)
        atexit.register(shutil.rmtree, target, True)
        _extracted[key] = target
    return _extracted[key]
