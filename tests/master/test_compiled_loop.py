"""The compiled stepping loop gives the Python loop's results bit for bit (the Python loop is the oracle).

Every scenario, both vehicle options (the coupled-rotor and the servo closed loops), both
methods, on the native FMUs (FMI 2.0 and FMI 3.0) and on the PythonFMU FMUs; and the paths that end a run early or
log: a stop flag, an FMU Error after Warnings, input signals, recording intervals and the chunks
a progress bar steps in.
"""
from __future__ import annotations

import logging
import math
import os
import shutil
import subprocess
import sys
import textwrap
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from harness.cosim import compiled_loop
from harness.cosim.master import PreparedSystem, Session, load_system, run, run_prepared
from harness.cosim.options import RunOptions
from harness.systems.scenarios import SCENARIO_NAMES

from fmu_support import DIST

#: (option, FMU set) -> SSP.
LOOPS = {("coupled", "native"): "ClosedLoopNative.ssp", ("servo", "native"): "ClosedLoopServoNative.ssp",
         ("coupled", "native-fmi3"): "fmi3/ClosedLoopNative.ssp", ("servo", "native-fmi3"): "fmi3/ClosedLoopServoNative.ssp",
         ("coupled", "PythonFMU"): "ClosedLoop.ssp", ("servo", "PythonFMU"): "ClosedLoopServo.ssp"}

pytestmark = pytest.mark.skipif(not compiled_loop.available(), reason="no C compiler for the compiled loop")


def _both(session_or_ssp, options: RunOptions, inputs=None):
    """(Python loop's result, compiled loop's result) of the same run (fresh FMUs, or a session's reset ones)."""
    def one(o):
        if isinstance(session_or_ssp, Session):
            return session_or_ssp.run(o, inputs=inputs)
        return run_prepared(PreparedSystem(load_system(session_or_ssp), o), inputs=inputs)

    return tuple(one(replace(options, loop=loop)) for loop in ("python", "compiled"))


def _identical(a, b) -> None:
    """``a`` from the Python loop and ``b`` from the compiled loop: the same result, bit for bit."""
    assert (a.info.pop("loop"), b.info.pop("loop")) == ("python", "compiled")  # each ran the loop asked for
    assert a.columns == b.columns
    assert (a.ok, a.message, a.info, a.method, a.step_size) == (b.ok, b.message, b.info, b.method, b.step_size)
    assert a.values.shape == b.values.shape and len(a.time) > 1
    np.testing.assert_array_equal(a.time, b.time)
    assert a.values.tobytes() == b.values.tobytes()  # bit for bit


@pytest.fixture(scope="module", params=sorted(LOOPS), ids=lambda key: "-".join(key))
def session(request):
    with Session(DIST / LOOPS[request.param], logging_on=False) as s:
        yield request.param, s


@pytest.mark.parametrize("method", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("scenario", SCENARIO_NAMES)
def test_compiled_loop_equals_python_loop(session, scenario: str, method: str) -> None:
    (option, fmus), s = session
    parameter_set = scenario if scenario in s.system.parameter_sets else None
    stop = 0.5 if fmus == "PythonFMU" else 3.0
    python, compiled = _both(s, RunOptions(stop_time=stop, step_size=0.01, method=method, parameter_set=parameter_set,
                                           stop_when=("controller.singular",), logging_on=False))
    assert python.ok, python.message
    _identical(python, compiled)


def test_rows_the_recorder_keeps_and_a_progress_bar_in_chunks() -> None:
    """A recording interval, a last step shorter than h, and a run stepped in 1 % chunks."""
    options = RunOptions(stop_time=2.005, step_size=0.001, output_interval=0.01, parameter_set="circle", progress=True)
    python, compiled = _both(DIST / "ClosedLoopNative.ssp", options)
    assert python.ok and len(python.time) == 202 and python.time[-1] == 2.005
    _identical(python, compiled)


@pytest.mark.parametrize("ssp", ["ClosedLoopNative.ssp", "fmi3/ClosedLoopNative.ssp"])
def test_a_stop_flag_ends_both_loops_at_the_same_point(ssp: str) -> None:
    """Through phi = 90 deg: the controller's singular flag (a Boolean: FMI 2.0 int, FMI 3.0 bool)
    stops the run (DESIGN.md section 5)."""
    options = RunOptions(stop_time=20.0, step_size=0.01, parameter_set="sim1", stop_when=("controller.singular",),
                         parameters={"reference.phi_target": 2.0}, logging_on=False)
    python, compiled = _both(DIST / ssp, options)
    assert not python.ok and "controller.singular is true" in python.message
    assert python.final_time < 20.0
    _identical(python, compiled)


@pytest.mark.parametrize("ssp, prefix", [("ClosedLoopNative.ssp", "fmi2"), ("fmi3/ClosedLoopNative.ssp", "fmi3")])
def test_warnings_and_an_error_are_logged_and_reported_alike(caplog, ssp: str, prefix: str) -> None:
    """An upward disturbance the controller does not know: the plant clamps thrusts (Warnings) and
    fails at last (Error from doStep); both loops log the same lines and keep the same rows."""
    options = RunOptions(stop_time=5.0, step_size=0.01, parameters={"plant.d_y": 30.0})
    caplog.set_level(logging.WARNING)
    records = []
    for loop in ("python", "compiled"):
        caplog.clear()
        records.append(run(DIST / ssp, replace(options, loop=loop)))
        records.append([(r.name, r.levelno, r.getMessage()) for r in caplog.records])
    python, python_log, compiled, compiled_log = records
    assert f"FMU 'plant' returned Error from {prefix}DoStep" in python.message
    assert any("returned Warning from" in m for name, _, m in python_log if name == "harness.cosim.master")
    assert python_log == compiled_log
    _identical(python, compiled)


def test_input_signals_drive_both_loops_alike() -> None:
    """The studies' pose disturbance d(t) = A sin(omega t + psi) on the plant's d inputs."""
    def d(t: float) -> float:
        return 2.0 * math.sin(3.0 * t + 0.5)

    inputs = {name: d for name in ("plant.d_x", "plant.d_y", "plant.d_phi")}
    options = RunOptions(stop_time=3.0, step_size=0.01, parameter_set="circle", progress=True)
    python, compiled = _both(DIST / "ClosedLoopNative.ssp", options, inputs=inputs)
    assert python.ok
    no_signal = run(DIST / "ClosedLoopNative.ssp", options)
    assert np.abs(no_signal["plant.x"] - python["plant.x"]).max() > 1e-4  # the signals do act
    _identical(python, compiled)


def test_the_library_is_cached_under_the_source_hash() -> None:
    path = compiled_loop.library_path()
    assert path.is_file() and compiled_loop.SOURCE.stem in path.name
    assert compiled_loop.build() == path


def test_without_a_compiler_auto_runs_the_python_loop(tmp_path: Path) -> None:
    """A kernel cache without the loop's library and no C compiler: ``auto`` steps in Python (same
    result), ``compiled`` says why it cannot."""
    from omnimav_fmu.kernels.cache import cache_dir

    for kernel in cache_dir().glob("kernels_*"):
        shutil.copy(kernel, tmp_path)
    script = textwrap.dedent(f"""
        from harness.cosim import compiled_loop
        from harness.cosim.master import run
        from harness.cosim.options import RunOptions
        assert not compiled_loop.available()
        ssp = {str(DIST / "ClosedLoopNative.ssp")!r}
        auto, python = (run(ssp, RunOptions(stop_time=0.5, step_size=0.01, parameter_set="circle", loop=loop))
                        for loop in ("auto", "python"))
        assert auto.ok and auto.values.tobytes() == python.values.tobytes()
        try:
            run(ssp, RunOptions(stop_time=0.5, step_size=0.01, loop="compiled"))
        except RuntimeError as exc:
            print(exc)
    """)
    env = {**os.environ, "OMNIMAV_KERNEL_CACHE": str(tmp_path), "CC": str(tmp_path / "no-compiler")}
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "no working C compiler" in done.stdout


@pytest.mark.parametrize("start, stop, step", [(0.0, 20.0, 1e-3), (0.3, 2.005, 1e-3), (-1.0, 37.69911184307752, 0.01)])
def test_both_loops_step_on_the_grid_of_run_options(start: float, stop: float, step: float) -> None:
    """The communication points both loops take, ``RunOptions.times()``, are ``time(k)`` to the bit."""
    options = RunOptions(start_time=start, stop_time=stop, step_size=step)
    assert options.times().tolist() == [options.time(k) for k in range(options.n_steps + 1)]
