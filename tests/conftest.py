"""Fixtures and hooks shared by several test modules."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from harness.systems.ssp_build import CLOSED_LOOPS, build

DIST = Path(__file__).resolve().parents[1] / "dist"

_exit_status: list[int] = []


@pytest.fixture(scope="module")
def ssp_dir(tmp_path_factory) -> Path:
    """The closed-loop SSP archives built afresh from the FMUs in dist/."""
    out = tmp_path_factory.mktemp("ssp")
    for spec in CLOSED_LOOPS:
        build(spec, DIST, out)
    return out


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Remember the session's exit status for :func:`pytest_unconfigure`."""
    _exit_status.append(int(exitstatus))


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    """Leave with the session's status once pytest is done, skipping the interpreter's teardown.

    A process that instantiated PythonFMU 0.7 FMUs many times sometimes aborts in that teardown
    ("corrupted double-linked list", glibc's heap check; about 1 run in 5 of the whole suite),
    after every test passed and the summary was printed: PythonFMU issue #228 ("After
    simulation is finished I get free(): corrupted unsorted chunks"), not fixed in 0.7. Without
    this the exit status of a green run would be 134 at random. What is skipped is only the
    freeing of this process's memory and its atexit handlers (the removal of extracted FMUs in
    /tmp). The native FMUs' own exit is tested in a child process
    (tests/fmus/test_native_fmus.py::test_a_process_using_every_native_fmu_exits_cleanly).
    """
    if _exit_status:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_exit_status[0])
