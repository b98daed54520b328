"""The built FMUs' interfaces: fmpy validate, names (DESIGN.md 6), units, descriptions, dependencies."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import read_model_description

from fmu_support import FMU_NAMES, fmu_path


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmpy_validate_passes(name):
    result = subprocess.run([str(Path(sys.executable).parent / "fmpy"), "validate", str(fmu_path(name))],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "No problems found" in result.stdout


@pytest.mark.parametrize("name", FMU_NAMES)
def test_every_variable_described_and_outputs_declare_dependencies(name):
    md = read_model_description(str(fmu_path(name)))
    assert all(v.description for v in md.modelVariables)
    assert {u.name for u in md.unitDefinitions} >= {v.unit for v in md.modelVariables if v.unit}
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [u.variable for u in md.outputs] == outputs
    for unknown in md.outputs:
        assert unknown.dependencies is not None  # declared (PythonFMU alone declares none)


def test_plant_interface_names_and_no_feedthrough():
    md = read_model_description(str(fmu_path("OmniMavPlant")))
    by = {v.causality: [] for v in md.modelVariables}
    for v in md.modelVariables:
        by[v.causality].append(v.name)
    assert by["output"] == ["x", "y", "phi", "theta[1]", "theta[2]", "vx", "vy", "omega", "theta_dot[1]",
                            "theta_dot[2]", "clamp_count"]
    assert by["input"] == ["f[1]", "u_Ns", "u_Nd", "d_x", "d_y", "d_phi"]
    assert set(by["parameter"]) >= {"m_b", "m_p", "I_b", "I_p", "a", "b", "c", "a11", "b_f", "g", "max_step",
                                    "x0", "y0", "phi0", "theta0[1]", "theta0[2]", "vx0", "vy0", "omega0",
                                    "theta_dot0[1]", "theta_dot0[2]"}
    assert all(u.dependencies == [] for u in md.outputs)
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["f[1]"] == "N" and units["omega"] == "rad/s" and units["I_b"] == "kg.m2"


@pytest.mark.parametrize("name, last", [("OmniMavController", "u_Nd"), ("OmniMavControllerServo", "tau_a")])
def test_controller_outputs_are_the_plant_inputs(name, last):
    md = read_model_description(str(fmu_path(name)))
    plant = read_model_description(str(fmu_path("OmniMavPlant" if last == "u_Nd" else "OmniMavPlantServo")))
    plant_out = [v.name for v in plant.modelVariables if v.causality == "output" and v.name != "clamp_count"]
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs[:10] == plant_out
    assert inputs[10:] == [f"{a}_ref" + (f"_d{k}" if k else "") for a in ("x", "y", "phi") for k in range(5)]
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    assert deps["f[1]"] == [] and deps["u_Ns"] == []  # compensator states
    assert deps[last] == inputs  # algebraic
    assert set(deps) == {"f[1]", "u_Ns", last, "condition", "singular"}
    assert {v.name for v in md.modelVariables if v.causality == "parameter"} >= {
        "m_b", "m_p", "I_b", "I_p", "a", "b", "c", "a11", "b_f", "g", "pole[1]", "pole[2]", "pole[3]", "pole[4]",
        "integral_action", "integral_pole"}


def test_reference_outputs_depend_on_time_only():
    md = read_model_description(str(fmu_path("OmniMavReference")))
    assert [v.name for v in md.modelVariables if v.causality == "input"] == []
    assert all(u.dependencies == [] for u in md.outputs)
    assert {v.name for v in md.modelVariables if v.causality == "parameter"} == {
        "mode", "x_target", "y_target", "phi_target", "radius", "x_center", "y_center", "rate",
        "phi_amplitude", "phi_rate"}
