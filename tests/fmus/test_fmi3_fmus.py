"""The FMI 3.0 native FMUs (``dist/fmi3/``: the native models behind fmu_src/native/fmi3_slave.c)
against their FMI 2.0 twins (the same models behind fmi2_slave.c), loaded by FMPy as a host would:

1. FMPy validates each; each declares its twin's variables (FMI 3.0 types), units, dependencies
   and default experiment, plus the independent variable ``time``; its binary exports exactly
   the FMI 3.0 functions; ``sources/buildDescription.xml`` lists shipped files.
2. The master runs the FMI 3.0 SSPs: every scenario of both loops, Gauss-Seidel and Jacobi, equals
   the FMI 2.0 run bit for bit (the issue asks <= 1e-12), Sim 1 at the default step too; an FMU
   error is reported as for the FMI 2.0 FMUs (FMU, call, time, status, message).
3. The FMI 3.0 state machine refuses calls out of sequence naming the call and the state; a
   failed call leaves the instance usable; reset, FMU state and its serialisation.
4. A bad call gets the FMI 2.0 layer's error with the same message (FMI 3.0's names for the calls
   and types).
"""
from __future__ import annotations

import re
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import extract
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from fmu_support import FMI3_NAMES, Instance, STATUS, fmi2_twin, fmu_path, status_of
from harness.cosim.master import run
from harness.cosim.options import RunOptions
from harness.systems.scenarios import SCENARIO_NAMES
from test_native_fmus import (VARIABLE_FIELDS, closed_loop, column_differences, model_description, model_structure,
                              units, variable_fields)

LOOPS = ("ClosedLoopNative", "ClosedLoopServoNative")
#: FMI 3.0 type of each FMI 2.0 type.
FMI3_TYPE = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
#: The FMU of the call-sequence checks.
PLANT = "fmi3/OmniMavPlantNative"


def fmi3_functions() -> set[str]:
    """Every function of the FMI 3.0 API (FMPy's fmi3Functions.h)."""
    header = (Path(fmpy.__file__).parent / "c-code" / "fmi3Functions.h").read_text()
    return set(re.findall(r"#define (fmi3\w+)\s+fmi3FullName\(\1\)", header))


# ====================================================================== 1. interface
@pytest.mark.parametrize("name", FMI3_NAMES)
def test_fmpy_validates_the_fmi3_fmu(name: str) -> None:
    assert validate_fmu(str(fmu_path(name))) == []


@pytest.mark.parametrize("name", FMI3_NAMES)
def test_fmi3_twin_declares_the_fmi2_variables_units_and_structure(name: str) -> None:
    three, two = model_description(name), model_description(fmi2_twin(name))
    assert (three.fmiVersion, two.fmiVersion) == ("3.0", "2.0")
    *table, time = three.modelVariables
    assert (time.name, time.causality, time.type, time.valueReference, getattr(time.unit, "name", time.unit)) == \
           ("time", "independent", "Float64", len(table), "s")
    assert len(table) == len(two.modelVariables) > 10
    type_index = VARIABLE_FIELDS.index("type")
    for ours, theirs in zip(table, two.modelVariables):
        expected = list(variable_fields(theirs))
        expected[type_index] = FMI3_TYPE[theirs.type]
        assert list(variable_fields(ours)) == expected, ours.name
    assert model_structure(three) == model_structure(two)
    n = len(units(two))  # time's unit "s" comes last if the table has none
    assert units(three)[:n] == units(two) and [u[0] for u in units(three)[n:]] in ([], ["s"])
    for field in ("startTime", "stopTime", "tolerance", "stepSize"):
        assert getattr(three.defaultExperiment, field) == getattr(two.defaultExperiment, field), field
    assert (three.modelName, three.description, three.variableNamingConvention) == \
           (two.modelName, two.description, two.variableNamingConvention)
    assert three.coSimulation.modelIdentifier == two.coSimulation.modelIdentifier
    cs = three.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and cs.canHandleVariableCommunicationStepSize
    assert three.guid != two.guid  # another layer, another instantiation token


@pytest.mark.parametrize("name", FMI3_NAMES)
def test_fmi3_binary_exports_the_fmi3_api_and_the_listed_sources_are_shipped(name: str, tmp_path: Path) -> None:
    md = model_description(name)
    identifier = md.coSimulation.modelIdentifier
    with zipfile.ZipFile(fmu_path(name)) as archive:
        members = set(archive.namelist())
        binary = tmp_path / f"{identifier}.so"
        binary.write_bytes(archive.read(f"binaries/x86_64-linux/{identifier}.so"))
    assert not any(m.startswith("binaries/linux64/") for m in members)
    symbols = subprocess.run(["nm", "-D", "--defined-only", "--format=posix", str(binary)], check=True,
                             capture_output=True, text=True).stdout.split("\n")
    exported = {line.split()[0] for line in symbols if line.split()[1:2] in (["T"], ["D"], ["B"], ["R"])}
    assert exported == fmi3_functions()
    (build,) = md.buildConfigurations  # from sources/buildDescription.xml
    assert build.modelIdentifier == identifier
    listed = {f for files in build.sourceFileSets for f in files.sourceFiles}
    assert {"fmi3_slave.c", "slave_core.c", "kernels.c"} <= listed and "fmi2_slave.c" not in listed
    assert {f"sources/{f}" for f in listed} <= members


# ====================================================================== 2. the master, bit for bit
@pytest.mark.parametrize("method", ("gauss-seidel", "jacobi"))
@pytest.mark.parametrize("scenario", SCENARIO_NAMES)
@pytest.mark.parametrize("loop", LOOPS)
def test_fmi3_closed_loop_equals_the_fmi2_loop_bit_for_bit(ssp_dir: Path, loop: str, scenario: str,
                                                          method: str) -> None:
    two = closed_loop(ssp_dir / f"{loop}.ssp", scenario, method=method)
    three = closed_loop(ssp_dir / "fmi3" / f"{loop}.ssp", scenario, method=method)
    assert two.ok and three.ok, (two.message, three.message)
    differences = column_differences(three, two)
    assert max(differences.values()) == 0.0, {k: d for k, d in differences.items() if d}
    assert np.ptp(three["plant.x"]) + np.ptp(three["plant.phi"]) > 0.0  # the loop ran


def test_sim1_at_the_default_step_equals_the_fmi2_run(ssp_dir: Path) -> None:
    """``omnimav simulate sim1 --ssp dist/fmi3/ClosedLoopNative.ssp``'s run (default options)."""
    options = RunOptions(parameter_set="sim1", logging_on=False)
    two, three = (run(ssp_dir / where / "ClosedLoopNative.ssp", options) for where in ("", "fmi3"))
    assert two.ok and three.ok
    assert len(three.time) == 20001
    assert max(column_differences(three, two).values()) == 0.0


@pytest.mark.parametrize("parameters, stop_time", [
    ({"plant.d_y": 30.0}, 5.0),  # an upward push the controller does not know: the plant fails in doStep
    ({"plant.m_b": -1.0}, 1.0),  # refused at initialisation
])
def test_an_fmu_error_is_reported_as_for_the_fmi2_fmus(ssp_dir: Path, parameters: dict, stop_time: float) -> None:
    """The master's report (FMU, call, time, status, the FMU's message) and the rows before it."""
    options = RunOptions(stop_time=stop_time, step_size=0.01, parameters=parameters, logging_on=False)
    two, three = (run(ssp_dir / where / "ClosedLoopNative.ssp", options) for where in ("", "fmi3"))
    assert not two.ok and not three.ok
    assert "FMU 'plant' returned Error from fmi3" in three.message
    assert three.message == two.message.replace("fmi2", "fmi3")
    assert three.info["failed_at"] == two.info["failed_at"] and np.array_equal(three.values, two.values)


# ====================================================================== 3. state machine, FMU state
def errors_of(inst: Instance, call) -> tuple[int, list[str]]:
    """FMI status of ``call()`` and the Error messages logged during it."""
    before = len(inst.messages)
    status = status_of(call)
    return status, [m for s, m in inst.messages[before:] if s == "Error"]


def test_calls_out_of_sequence_are_refused_naming_the_call_and_the_state() -> None:
    inst = Instance(PLANT)
    slave, vr = inst.slave, inst.vr("x")
    prefix = "OmniMavPlantNative 'instance': "
    try:
        assert errors_of(inst, lambda: slave.doStep(0.0, 0.01)) == (3, [
            prefix + "fmi3DoStep is not allowed in state Instantiated (only in StepMode)"])
        assert errors_of(inst, lambda: slave.getFloat64([vr])) == (3, [
            prefix + "fmi3GetFloat64 is not allowed in state Instantiated "
                     "(only in InitializationMode, StepMode, Terminated)"])
        assert errors_of(inst, slave.exitInitializationMode)[0] == 3
        slave.enterInitializationMode()
        assert errors_of(inst, slave.enterInitializationMode) == (3, [
            prefix + "fmi3EnterInitializationMode is not allowed in state InitializationMode (only in Instantiated)"])
        # a failed exitInitializationMode stays in InitializationMode: set the parameter again, retry
        inst.set({"m_b": -1.0})
        status, errors = errors_of(inst, slave.exitInitializationMode)
        assert status == 3 and errors == [prefix + "invalid parameter: parameter m_b must be > 0, got -1.0"]
        inst.set({"m_b": 5.0})
        slave.exitInitializationMode()
        assert errors_of(inst, lambda: inst.set({"m_b": 4.0})) == (3, [
            prefix + "parameter m_b is fixed: set it before initialisation (ignored 4.0)"])
        inst.set({"f[1]": 60.0})
        inst.step(0.01)
        moved = inst.get(["y", "time"])
        assert moved[0] > 0.0 and moved[1] == 0.01
        slave.terminate()
        assert errors_of(inst, lambda: inst.step(0.01))[0] == 3
        assert inst.get(["y"]) == moved[:1]  # outputs are readable when terminated
        slave.reset()  # back to Instantiated: the same run again
        inst.time = 0.0
        inst.initialize({"f[1]": 60.0})
        inst.step(0.01)
        assert inst.get(["y", "time"]) == moved
    finally:
        inst.free()


def test_fmu_state_and_its_serialisation_restore_the_trajectory_bit_for_bit() -> None:
    first, other = Instance(PLANT, "first"), Instance(PLANT, "other")
    outputs = [v.name for v in first.model_description.modelVariables if v.causality == "output"]
    try:
        first.initialize({"f[1]": 55.0, "u_Ns": 45.0})
        for _ in range(3):
            first.step(0.01)
        state = first.slave.getFMUState()
        blob = first.slave.serializeFMUState(state)
        for _ in range(5):
            first.step(0.01)
        reference = first.get(outputs)
        first.slave.setFMUState(state)
        first.time -= 0.05
        for _ in range(5):
            first.step(0.01)
        assert first.get(outputs) == reference
        # another instance, still Instantiated, takes the state (its life-cycle state too) and goes on
        other.slave.setFMUState(other.slave.deserializeFMUState(blob))
        other.time = 0.03
        for _ in range(5):
            other.step(0.01)
        assert other.get(outputs) == reference
        assert status_of(lambda: other.slave.deserializeFMUState(blob[:-1])) == 3
        assert other.errors()[-1].endswith(f"serialized FMU state has {len(blob) - 1} bytes, "
                                           f"this FMU's have {len(blob)}")
        first.slave.freeFMUState(state)
    finally:
        first.free()
        other.free()


@pytest.mark.parametrize("token", ("{00000000-0000-0000-0000-000000000000}", None))
def test_instantiate_with_a_wrong_token_fails_naming_both(token: str | None, tmp_path: Path) -> None:
    md = model_description(PLANT)
    right = md.guid
    slave = FMU3Slave(guid=token or right, unzipDirectory=extract(str(fmu_path(PLANT)), unzipdir=str(tmp_path)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plant")
    messages: list[tuple[int, str]] = []
    log = lambda env, status, category, message: messages.append((status, message.decode()))  # noqa: E731
    if token is None:  # the control: the right token
        slave.instantiate(logMessage=log)
        assert messages == []
        slave.freeInstance()
        return
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate(logMessage=log)
    assert messages == [(3, f"OmniMavPlantNative 'plant': instantiation token {token} does not match this FMU's {right}")]
    slave.freeLibrary()


# ====================================================================== 4. the FMI 2.0 messages
def _fmi2_names(message: str) -> str:
    """An FMI 3.0 layer's message in the FMI 2.0 layer's type names."""
    return message.replace("Float64", "Real").replace("Int32", "Integer")


BAD_CALLS = {
    "non-finite input": lambda inst: inst.set({"f[1]": float("nan")}),
    "output set": lambda inst: inst.set({"x": 1.0}),
    "parameter after initialisation": lambda inst: inst.set({"max_step": 0.1}),
    "zero step": lambda inst: inst.slave.doStep(0.0, 0.0),
    "non-finite time": lambda inst: inst.slave.doStep(float("inf"), 0.01),
    "unknown value reference": lambda inst: inst._method("get", "x")([999]),
    "wrong type": lambda inst: inst.slave.getInteger([inst.vr("x")]),  # fmi3GetInt32 in FMI 3.0
    "string access": lambda inst: inst.slave.getString([0]),
    "a huge step": lambda inst: inst.slave.doStep(0.0, 1e9),
    "a step past the stop time": lambda inst: inst.slave.doStep(0.0, 20.0),
}


@pytest.mark.parametrize("call", BAD_CALLS)
def test_a_bad_call_gets_the_fmi2_error_and_message(call: str) -> None:
    results = []
    for name in (fmi2_twin(PLANT), PLANT):
        inst = Instance(name)
        try:
            inst.slave.setupExperiment(startTime=0.0, stopTime=10.0)  # FMI 3.0: at fmi3EnterInitializationMode
            inst.slave.enterInitializationMode()
            inst.slave.exitInitializationMode()
            status, errors = errors_of(inst, lambda: BAD_CALLS[call](inst))
            inst.step(0.01)  # and the instance goes on
            results.append((STATUS[status], [_fmi2_names(m) for m in errors], inst.errors() == errors))
        finally:
            inst.free()
    assert results[0] == results[1]
    assert results[0][0] == "Error" and len(results[0][1]) == 1 and results[0][2]
