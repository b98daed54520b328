"""The plant FMUs, loaded from dist/ with FMPy: hover, open-loop accuracy, errors, FMU state."""
from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from omnimav_fmu import Vehicle, VehicleParams
from omnimav_fmu.integrate import advance

from fmu_support import Instance, fmu_path, status_of

STATES = ("x", "y", "phi", "theta[1]", "theta[2]", "vx", "vy", "omega", "theta_dot[1]", "theta_dot[2]")
STARTS = ("x0", "y0", "phi0", "theta0[1]", "theta0[2]", "vx0", "vy0", "omega0", "theta_dot0[1]", "theta_dot0[2]")
#: A non-equilibrium start and constant non-hover inputs (f[1], u_Ns, u_Nd) for the open-loop check.
X0 = np.array([0.3, -0.2, 0.25, -0.4, 0.3, 0.5, -0.3, 0.2, -0.1, 0.4])
U = np.array([46.0, 41.0, 0.8])


@pytest.fixture
def plant():
    inst = Instance("OmniMavPlant")
    yield inst
    inst.free()


def test_fmpy_simulate_hovers(tmp_path):
    """`fmpy simulate dist/OmniMavPlant.fmu --stop-time 10`: every output constant within 1e-9."""
    out = tmp_path / "hover.csv"
    fmpy_cli = Path(sys.executable).parent / "fmpy"
    subprocess.run([str(fmpy_cli), "simulate", str(fmu_path("OmniMavPlant")),
                    "--stop-time", "10", "--output-file", str(out)], check=True, capture_output=True)
    with out.open() as handle:
        rows = list(csv.reader(handle))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    assert data[-1, 0] == pytest.approx(10.0)
    assert len(data) > 100
    for j, name in enumerate(header[1:], start=1):
        assert np.ptp(data[:, j]) <= 1e-9, name


def test_open_loop_matches_scipy(plant):
    """Constant non-hover inputs from a non-equilibrium state: |x_FMU - x_scipy| < 1e-6 after 2 s."""
    plant.initialize({**dict(zip(STARTS, X0)), "f[1]": U[0], "u_Ns": U[1], "u_Nd": U[2]})
    for _ in range(200):
        plant.step(0.01)
    x_fmu = np.array(plant.get(STATES))
    vehicle = Vehicle(VehicleParams())
    sol = solve_ivp(lambda t, x: vehicle.state_derivative(x, U), (0.0, 2.0), X0, method="DOP853",
                    rtol=1e-12, atol=1e-12)
    error = np.abs(x_fmu - sol.y[:, -1]).max()
    assert np.abs(x_fmu - X0).max() > 0.1  # it moved
    assert error < 1e-6, error


def test_variable_steps_match_library_advance(plant):
    """Variable communication steps are honoured: same numbers as the library's advance, bit for bit."""
    plant.initialize({**dict(zip(STARTS, X0)), "f[1]": U[0], "u_Ns": U[1], "u_Nd": U[2]})
    vehicle = Vehicle(VehicleParams())
    x = X0.copy()
    for h in (0.01, 0.0037, 0.02, 0.00049, 0.015):
        plant.step(h)
        x = advance(vehicle, x, U, (0.0, 0.0, 0.0), h, 1e-3)
    assert np.array_equal(np.array(plant.get(STATES)), x)


def test_disturbance_input_enters_pose_accelerations(plant):
    d = np.array([0.5, -0.2, 0.1])
    plant.initialize(dict(zip(("d_x", "d_y", "d_phi"), d)))
    for _ in range(50):
        plant.step(0.01)
    vehicle = Vehicle(VehicleParams())
    hover = vehicle.hover_inputs()
    sol = solve_ivp(lambda t, x: vehicle.state_derivative(x, hover, d), (0.0, 0.5), np.zeros(10), method="DOP853",
                    rtol=1e-12, atol=1e-12)
    x = np.array(plant.get(STATES))
    assert 0.2 < x[5] < 0.26  # v_x ~ d_x * t (the links swing a little)
    assert np.abs(x - sol.y[:, -1]).max() < 1e-8


@pytest.mark.parametrize("name, value", [("m_b", -1.0), ("a", 0.0), ("max_step", 0.0), ("I_p", -2e-3)])
def test_invalid_parameter_is_error_at_initialisation(name, value):
    inst = Instance("OmniMavPlant")
    try:
        inst.slave.setupExperiment(startTime=0.0)
        inst.set({name: value})
        inst.slave.enterInitializationMode()
        assert status_of(inst.slave.exitInitializationMode) == 3
        assert any(name in m for m in inst.errors()), inst.messages
    finally:
        inst.free()


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_error_naming_it(plant, value):
    plant.initialize()
    assert status_of(lambda: plant.slave.setReal([plant.vr("u_Ns")], [value])) == 3
    assert any("u_Ns" in m for m in plant.errors()), plant.messages
    assert plant.get(["u_Ns"])[0] == pytest.approx(9.0 * 9.81 / 2)  # the last finite value is kept


def test_non_finite_initial_state_is_error_naming_it():
    inst = Instance("OmniMavPlant")
    try:
        inst.slave.setupExperiment(startTime=0.0)
        assert status_of(lambda: inst.slave.setReal([inst.vr("theta0[2]")], [math.nan])) == 3
        assert any("theta0[2]" in m for m in inst.errors())
    finally:
        inst.free()


@pytest.mark.parametrize("h", [0.0, -0.01, math.nan, math.inf])
def test_bad_communication_step_is_error(plant, h):
    plant.initialize()
    assert status_of(lambda: plant.slave.doStep(0.0, h)) == 3
    assert any("step size" in m for m in plant.errors())


def test_too_many_substeps_is_error_naming_max_step(plant):
    """A tiny max_step would need 1e8 RK4 sub-steps in one doStep: refused, not a hang."""
    plant.initialize({"max_step": 1e-11})
    assert status_of(lambda: plant.slave.doStep(0.0, 1e-3)) == 3
    assert any("max_step" in m and "sub-steps" in m for m in plant.errors()), plant.messages


def test_negative_thrust_is_clamped_counted_and_warned(plant):
    plant.initialize({"f[1]": -5.0})
    for _ in range(3):
        plant.step(0.01)
    assert plant.get(["clamp_count"]) == [3]
    warnings = plant.warnings()
    assert len(warnings) == 1 and "f[1]" in warnings[0]
    # The clamped plant is the one driven with f[1] = 0.
    other = Instance("OmniMavPlant", "reference")
    try:
        other.initialize({"f[1]": 0.0})
        for _ in range(3):
            other.step(0.01)
        assert plant.get(STATES) == other.get(STATES)
        assert other.get(["clamp_count"]) == [0]
    finally:
        other.free()


def _trajectory(inst: Instance, steps: int = 20) -> list:
    """States and clamp count after each of ``steps`` steps of 10 ms."""
    out = []
    for _ in range(steps):
        inst.step(0.01)
        out.append(inst.get((*STATES, "clamp_count")))
    return out


def test_fmu_state_round_trip_is_bit_for_bit(plant):
    plant.initialize({**dict(zip(STARTS, X0)), "f[1]": -1.0, "u_Ns": U[1], "u_Nd": U[2]})
    for _ in range(10):
        plant.step(0.01)
    state = plant.slave.getFMUstate()
    t_saved = plant.time
    first = _trajectory(plant)
    plant.slave.setFMUstate(state)
    plant.time = t_saved
    second = _trajectory(plant)
    assert first == second
    assert first[-1][-1] == 30
    # Serialised state restored into a second instance continues identically.
    blob = plant.slave.serializeFMUstate(state)
    other = Instance("OmniMavPlant", "restored")
    try:
        other.initialize()
        other.slave.setFMUstate(other.slave.deSerializeFMUstate(blob))
        other.time = t_saved
        third = _trajectory(other)
        assert third == first
    finally:
        other.free()
    plant.slave.freeFMUstate(state)


@pytest.mark.parametrize("name, inputs, n_states", [
    ("OmniMavPlantServo", {"f[1]": 44.0, "u_Ns": 44.0, "tau_a": 0.5}, 10),
    ("OmniMavPlantType1", {"f[1]": 40.0, "f[2]": 45.0, "f[3]": 43.0}, 12),
])
def test_other_plants_match_scipy(name, inputs, n_states):
    inst = Instance(name)
    try:
        starts = [v.name for v in inst.model_description.modelVariables
                  if v.causality == "parameter" and ("0[" in v.name or v.name.endswith("0"))]
        outputs = [v.name for v in inst.model_description.modelVariables if v.causality == "output"][:n_states]
        assert len(starts) == n_states
        x0 = 0.1 * np.sin(np.arange(1, n_states + 1))
        inst.initialize({**dict(zip(starts, x0)), **inputs})
        for _ in range(100):
            inst.step(0.01)
        n_links = n_states // 2 - 3
        params = VehicleParams(2, 2, 1) if name.endswith("Servo") else VehicleParams(1, n_links)
        vehicle = Vehicle(params)
        u = np.array(list(inputs.values()))
        sol = solve_ivp(lambda t, x: vehicle.state_derivative(x, u), (0.0, 1.0), x0, method="DOP853",
                        rtol=1e-12, atol=1e-12)
        assert np.abs(np.array(inst.get(outputs)) - sol.y[:, -1]).max() < 1e-6
        hover = vehicle.hover_inputs()
        assert inst.get(list(inputs)) == pytest.approx(list(u))
        assert [float(v.start) for v in inst.model_description.modelVariables if v.name in inputs] == list(hover)
    finally:
        inst.free()


def test_error_vs_substep_is_fourth_order():
    """The table of fmu_src/README.md: open-loop error after 2 s vs max_step (run with -s to print)."""
    vehicle = Vehicle(VehicleParams())
    ref = solve_ivp(lambda t, x: vehicle.state_derivative(x, U), (0.0, 2.0), X0, method="DOP853",
                    rtol=1e-13, atol=1e-13).y[:, -1]
    errors = {}
    for max_step in (1e-2, 5e-3, 2e-3, 1e-3, 5e-4):
        inst = Instance("OmniMavPlant", f"max_step={max_step}")
        try:
            inst.initialize({**dict(zip(STARTS, X0)), "f[1]": U[0], "u_Ns": U[1], "u_Nd": U[2], "max_step": max_step})
            for _ in range(200):
                inst.step(0.01)
            errors[max_step] = np.abs(np.array(inst.get(STATES)) - ref).max()
        finally:
            inst.free()
        print(f"max_step {max_step:g} s: max state error after 2 s {errors[max_step]:.2e}")
    assert errors[1e-3] < 1e-6
    assert 10 < errors[1e-3] / errors[5e-4] < 25  # fourth order: 16
