"""Work-around for a reference-count bug of PythonFMU 0.7 FMUs instantiated repeatedly in one process.

PythonFMU 0.7's ``findClass`` (``PySlaveInstance.cpp``) calls ``Py_DECREF`` on the slave module's
``__dict__``, a *borrowed* reference from ``PyModule_GetDict``, once per ``fmi2Instantiate``. The
dict of a slave script that defines no functions is owned by its module alone, so the first
instantiation frees it: the second instantiation in the same process fails with
``AttributeError("module has no attribute '<Class>'")`` and may crash the interpreter
(PythonFMU issue #228). A master that runs several simulations in one process (tests, studies)
hits it at once.

:func:`prepare` balances the count: before each instantiation of a PythonFMU FMU it imports the
slave module itself (from the FMU's ``resources/``, exactly as PythonFMU would) and adds the one
reference PythonFMU will take away. Extraction is cached per FMU file and process, so every
instance of an FMU runs the module imported from one directory, kept until the process exits.
"""
from __future__ import annotations

import atexit
import ctypes
import importlib
import shutil
import sys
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


def slave_module_name(unzipdir: str) -> str | None:
    """The PythonFMU slave module named in ``resources/slavemodule.txt``, or None for other FMUs."""
    marker = Path(unzipdir, "resources", "slavemodule.txt")
    if not marker.is_file():
        return None
    name = marker.read_text().strip()
    return name or None


def prepare(unzipdir: str) -> None:
    """Call right before ``fmi2Instantiate`` of the FMU extracted in ``unzipdir`` (no-op if it is
    not a PythonFMU FMU)."""
    name = slave_module_name(unzipdir)
    if name is None:
        return
    module = sys.modules.get(name)
    if module is None:
        resources = str(Path(unzipdir, "resources"))
        if resources not in sys.path:
            sys.path.insert(0, resources)
        module = importlib.import_module(name)
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(vars(module)))
