"""Draw figures in a detached process: the command that made their data does not wait for them.

Importing matplotlib and drawing three or four PNGs costs more than the rest of ``omnimav
simulate`` together (about twice a 20 s Sim 1 at h = 1 ms with the native FMUs). Once the run has
ended, :func:`draw_detached` forks a process (the result reaches it copy-on-write, nothing is
sent) that leaves the command's session and, at the lowest priority (the command's own work goes
first when the cores are busy), draws the figures into a temporary folder beside them
and renames each into place when it is complete: a figure file is never seen half-written. The
command writes its CSV and prints its summary meanwhile and exits; the figures follow a second or
two later.

No race: the drawing process holds an exclusive lock (``flock``) on ``OUT/.STEM.figures.lock``
until its last figure is in place. The next ``omnimav simulate`` of the same scenario into the
same folder takes that lock before it starts its own drawing (so an earlier run's figures never
overwrite a later run's), and :func:`wait_for_figures` returns once they are done (tests, scripts
that read the PNGs). A drawing that fails leaves its traceback in ``OUT/STEM_figures.error``
(removed by the next drawing that succeeds). Where ``fork`` is not available, the figures are
drawn in the process before :func:`draw_detached` returns. ``omnimav robustness montecarlo``
draws its Fig. 4 the same way (stem ``fig4_worst``).
"""
from __future__ import annotations

import os
import sys
import tempfile
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from .figure_files import figure_files

if TYPE_CHECKING:
    from ..cosim.results import Result

__all__ = ["draw_detached", "error_file", "figure_files", "run_figures", "wait_for_figures"]

def error_file(out_dir: str | Path, stem: str) -> Path:
    """Where a failed drawing leaves its traceback."""
    return Path(out_dir) / f"{stem}_figures.error"


def _lock_file(out_dir: str | Path, stem: str) -> Path:
    return Path(out_dir) / f".{stem}.figures.lock"


def wait_for_figures(out_dir: str | Path, stem: str) -> None:
    """Return once no process is drawing ``stem``'s figures into ``out_dir`` (at once if none is)."""
    import fcntl

    try:
        fd = os.open(_lock_file(out_dir, stem), os.O_RDONLY)
    except FileNotFoundError:
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_SH)
    finally:
        os.close(fd)


def run_figures(result: Result, stem: str, tracking: bool, title: str = "") -> Callable[[Path], list[Path]]:
    """The drawing of a run's figures (:func:`harness.report.plots.plot_all`) for :func:`draw_detached`;
    matplotlib is imported when it draws."""
    def draw(folder: Path) -> list[Path]:
        from . import plots

        return plots.plot_all(result, folder, stem, tracking, title=title)

    return draw


def _draw(draw: Callable[[Path], list[Path]], out_dir: Path, stem: str) -> list[Path]:
    """Draw into a temporary folder in ``out_dir``, then move each complete file into place."""
    placed = []
    with tempfile.TemporaryDirectory(dir=out_dir, prefix=f".{stem}.figures-") as tmp:
        for drawn in draw(Path(tmp)):
            placed.append(out_dir / drawn.name)
            os.replace(drawn, placed[-1])
    error_file(out_dir, stem).unlink(missing_ok=True)
    return placed


def draw_detached(draw: Callable[[Path], list[Path]], out_dir: str | Path, stem: str) -> int | None:
    """Start ``draw(folder)`` in a detached process; every file it writes into ``folder`` and returns
    is moved into ``out_dir`` when it is complete (e.g. :func:`run_figures`).

    Waits first for a drawing of the same ``stem`` into ``out_dir`` that is still going on.

    Returns
    -------
    int or None
        The drawing process's id; None if the figures were drawn here (no ``fork``).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if not hasattr(os, "fork"):  # pragma: no cover - not POSIX
        _draw(draw, out_dir, stem)
        return None
    import fcntl

    fd = os.open(_lock_file(out_dir, stem), os.O_RDWR | os.O_CREAT, 0o644)
    fcntl.flock(fd, fcntl.LOCK_EX)  # an earlier run's figures of this stem first
    sys.stdout.flush()
    sys.stderr.flush()
    read, write = os.pipe()
    first = os.fork()
    if first == 0:  # the first child forks the drawing process and ends at once: no zombie is left
        os.close(read)
        code = 0
        try:
            os.setsid()  # out of the command's session: a Ctrl-C there does not cut a figure
            drawer = os.fork()
            if drawer == 0:
                os.close(write)
                _detached_child(draw, out_dir, stem, keep=fd)
            os.write(write, str(drawer).encode())
        except BaseException:  # noqa: BLE001 - the parent reads no pid and reports it
            code = 1
        finally:
            os._exit(code)
    os.close(write)
    os.close(fd)  # the drawing process holds the lock now (the same open file)
    with os.fdopen(read, "rb") as pipe:
        pid = pipe.read()
    os.waitpid(first, 0)
    if not pid:
        raise RuntimeError("could not start the process that draws the figures")
    return int(pid)


def _detached_child(draw: Callable[[Path], list[Path]], out_dir: Path, stem: str, keep: int) -> None:
    """The drawing process: no terminal and no file of the command's but its lock ``keep``, draw,
    record a failure, end without Python's exit handlers."""
    code = 1
    try:
        devnull = os.open(os.devnull, os.O_RDWR)
        for std in (0, 1, 2):  # a caller that reads the command's output is not kept waiting for it
            os.dup2(devnull, std)
        # nor are the command's other locks (a study's folder lock) and sockets held on by this process
        os.closerange(3, keep)
        os.closerange(keep + 1, os.sysconf("SC_OPEN_MAX"))
        os.nice(19)  # on a busy machine the command (its CSV, its exit) goes first
        _draw(draw, out_dir, stem)
        code = 0
    except BaseException:  # noqa: BLE001 - reported in the error file
        try:
            error_file(out_dir, stem).write_text(traceback.format_exc())
        except OSError:
            pass
    finally:
        os._exit(code)
