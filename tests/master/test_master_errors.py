"""The master refuses bad systems before stepping, stops on FMU errors, and always frees."""
from __future__ import annotations

import logging
import re
from pathlib import Path

import numpy as np
import pytest

import harness.cosim.instance as instance
from harness.cosim.connections import Connection, ConnectionError, connection_table
from harness.cosim.master import PreparedSystem, run
from harness.cosim.options import RunOptions
from harness.cosim.ordering import AlgebraicLoopError, exchange_stages, jacobi_stages
from harness.cosim.parameters import ParameterError
from harness.cosim.results import read_csv
from harness.cosim.ssp import read_ssp
from harness.systems.ssp_build import CLOSED_LOOPS, build

from fmu_support import DIST


@pytest.fixture(scope="module")
def ssp(tmp_path_factory) -> Path:
    return build(CLOSED_LOOPS[0], DIST, tmp_path_factory.mktemp("ssp"))


def _with(ssp: Path, *extra: Connection):
    system = read_ssp(ssp)
    system.connections = [*system.connections, *extra]
    return system


@pytest.mark.parametrize("bad, words", [
    (Connection("plant", "x_typo", "controller", "x_ref"), ["plant.x_typo", "no variable 'x_typo'"]),
    (Connection("robot", "x", "controller", "x_ref"), ["no component 'robot'"]),
    (Connection("controller", "singular", "plant", "d_x"), ["type mismatch", "Boolean", "Real"]),
    (Connection("plant", "d_x", "controller", "x_ref"), ["plant.d_x has causality input", "must be an output"]),
    (Connection("reference", "x_ref", "plant", "u_Nd"), ["already driven by controller.u_Nd"]),
])
def test_bad_connections_are_refused_before_anything_runs(ssp: Path, bad: Connection, words: list[str]) -> None:
    created = instance._next_key
    with pytest.raises(ConnectionError) as info:
        run(_with(ssp, bad), RunOptions(stop_time=1.0, step_size=0.1))
    for word in words:
        assert word in str(info.value)
    assert instance._next_key == created  # no FMU was instantiated


def test_bad_start_value_names_are_refused(ssp: Path) -> None:
    with pytest.raises(ParameterError, match="plant.m_bb"):
        run(ssp, RunOptions(stop_time=1.0, step_size=0.1, parameters={"plant.m_bb": 5.0}))
    with pytest.raises(ParameterError, match="calculated"):
        run(ssp, RunOptions(stop_time=1.0, step_size=0.1, parameters={"plant.x": 5.0}))


def test_exchange_order_follows_the_declared_dependencies(ssp: Path) -> None:
    prepared = PreparedSystem(read_ssp(ssp), RunOptions())
    first, second = prepared.stages
    assert [str(c) for c in second] == ["controller.u_Nd -> plant.u_Nd"]
    assert {c.start_component for c in first} == {"reference", "plant", "controller"}
    assert {c.start for c in first if c.start_component == "controller"} == {"controller.f[1]", "controller.u_Ns"}
    table = prepared.connection_table()
    assert len(table.splitlines()) == 2 + len(prepared.system.connections)
    assert "plant.theta[1]" in table and "controller.theta[1]" in table
    jacobi = PreparedSystem(read_ssp(ssp), RunOptions(method="jacobi")).stages
    assert len(jacobi) == 1 and len(jacobi[0]) == len(prepared.system.connections)


def test_algebraic_loop_is_reported() -> None:
    wires = [Connection("a", "y", "b", "u"), Connection("b", "y", "a", "u")]
    deps = {"a": {"y": {"u"}}, "b": {"y": {"u"}}}
    with pytest.raises(AlgebraicLoopError, match="a.y -> b.u"):
        exchange_stages(wires, deps)
    assert len(jacobi_stages(wires)) == 1
    deps["b"]["y"] = set()  # b's output is a state: a sees it first, then b sees a
    assert [[str(c) for c in s] for s in exchange_stages(wires, deps)] == [["b.y -> a.u"], ["a.y -> b.u"]]


def test_fmu_error_stops_the_run_keeps_rows_and_frees(ssp: Path, tmp_path: Path, caplog) -> None:
    """An upward disturbance the controller does not know drives the loop into a singular state."""
    csv = tmp_path / "failed.csv"
    caplog.set_level(logging.WARNING)
    result = run(ssp, RunOptions(stop_time=5.0, step_size=0.01, parameters={"plant.d_y": 30.0}, result_file=csv))
    assert not result.ok
    # after the singular episode (from t = 1.22 s) the motion diverges and the plant refuses a step
    failed = re.search(r"FMU 'plant' returned Error from fmi2DoStep at t = ([\d.]+) s", result.message)
    assert failed and "mass matrix could not be factored" in result.message, result.message
    assert result.final_time == pytest.approx(float(failed.group(1)))
    assert 1.22 < result.final_time < 5.0
    assert any("clamped to 0" in r.getMessage() for r in caplog.records if r.name == "harness.fmu")
    written = read_csv(csv)
    assert written.columns == result.columns
    np.testing.assert_array_equal(written.time, result.time)
    assert instance._instances == {}  # every instance was freed
    again = run(ssp, RunOptions(stop_time=1.0, step_size=0.01))  # and the process is still sound
    assert again.ok


def test_error_at_initialisation_names_the_parameter(ssp: Path) -> None:
    result = run(ssp, RunOptions(stop_time=1.0, step_size=0.01, parameters={"plant.m_b": -1.0}))
    assert not result.ok
    assert "FMU 'plant' returned Error from fmi2ExitInitializationMode at t = 0 s" in result.message
    assert "m_b" in result.message
    assert len(result.time) == 0
    assert instance._instances == {}


def test_connection_table_without_fmus() -> None:
    text = connection_table([Connection.parse("plant.x", "controller.x")])
    assert text.splitlines()[2].split() == ["x", "plant.x", "controller.x"]
