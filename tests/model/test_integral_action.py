"""Integral action in the controller (beyond the paper): the library's law, both FMU sets, the
closed loop, and the paper's law left unchanged bit for bit.

References that do not share the code under test: python-control's ``place`` for the gains, the
analytic solution of the fifth-order error chain (a matrix exponential of the poles' companion
matrix) for the closed loop, the PythonFMU twin for the native FMU, and the floats the FMUs built
before integral action existed (main at 59c4b6e) gave for the paper's law (tests/data).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from fmu_support import DIST, Instance
from harness.cosim.master import Session, run
from harness.cosim.options import RunOptions
from omnimav_fmu.closed_loop import simulate_continuous
from omnimav_fmu.controller import (
    DEFAULT_INTEGRAL_POLE,
    DEFAULT_POLES,
    FeedbackLinearizingController,
    design_gains,
    gains_from_poles,
)
from omnimav_fmu.reference import Reference
from omnimav_fmu.vehicle import Vehicle

#: The closed loops: option 2 and the servo, PythonFMU and native.
LOOPS = ("ClosedLoop", "ClosedLoopNative", "ClosedLoopServo", "ClosedLoopServoNative")
#: Sim 1's target pose.
TARGET = (10.0, 8.0, math.pi / 3)
#: Final values of every plant and controller output of a short Sim 1 (m_b 6 % off), recorded with
#: the FMUs built before integral action (the file says how), as float.hex.
GOLDEN = Path(__file__).parents[1] / "data" / "paper_law_sim1.json"
ON = {"controller.integral_action": True}


def loop(name: str) -> Path:
    path = DIST / f"{name}.ssp"
    if not path.is_file():
        pytest.skip(f"{path} not built (run ./build.sh)")
    return path


def pose_error(result) -> float:
    """max |pose - Sim 1 target| at the last communication point."""
    return max(abs(result[f"plant.{n}"][-1] - t) for n, t in zip(("x", "y", "phi"), TARGET))


# ----------------------------------------------------------------------------- the law
@pytest.mark.parametrize("poles", [(*DEFAULT_POLES, DEFAULT_INTEGRAL_POLE), (-0.5, -3.0, -7.0, -12.0, -0.1)])
def test_gains_are_place_on_the_five_integrator_chain(poles: tuple[float, ...]) -> None:
    controller = FeedbackLinearizingController(poles=poles[:4], integral_pole=poles[4])
    np.testing.assert_allclose(controller.law_gains, design_gains(poles), rtol=1e-9)
    np.testing.assert_allclose(controller.gains, design_gains(poles[:4]), rtol=1e-9)  # the paper's, kept


@pytest.mark.parametrize("pole", [0.0, 0.3, math.nan])
def test_integral_pole_must_be_negative(pole: float) -> None:
    with pytest.raises(ValueError, match="integral_pole must be a real number < 0"):
        FeedbackLinearizingController(integral_pole=pole)


def test_bumpless_start_gives_the_papers_first_law() -> None:
    """At random states the consistent integrator state makes w equal the paper's w."""
    paper = FeedbackLinearizingController()
    integral = FeedbackLinearizingController(integral_pole=DEFAULT_INTEGRAL_POLE)
    rng = np.random.default_rng(3)
    for _ in range(10):
        x = np.concatenate((rng.standard_normal(3) * 0.3, [0.1, -0.1], rng.standard_normal(5) * 0.3))
        z = paper.initial_state() + rng.standard_normal(4)
        ref = rng.standard_normal((3, 5))
        sigma = integral.consistent_integral(x, z, ref)
        np.testing.assert_allclose(integral.evaluate(x, z, ref, integral=sigma).w, paper.evaluate(x, z, ref).w,
                                   rtol=1e-10, atol=1e-10)
    q, qd, _ = paper.vehicle.equilibrium(1.0, 2.0, 0.3)
    at_rest = Reference(x_target=1.0, y_target=2.0, phi_target=0.3).evaluate(0.0)
    np.testing.assert_allclose(integral.consistent_integral(np.concatenate((q, qd)), paper.initial_state(), at_rest),
                               0.0, atol=1e-12)


def chain_solution(poles: tuple[float, ...], start: np.ndarray, t: np.ndarray) -> np.ndarray:
    """e(t) of sigma^(5) + ... = 0 (characteristic polynomial prod (s - p_i)) from
    start = (sigma, e, e', e'', e''') at t = 0, one column per output: exp(A t) start, A the
    companion matrix of the poles."""
    coefficients = gains_from_poles(poles, order=5)
    A = np.diag(np.ones(4), 1)
    A[-1] = -coefficients
    return np.array([(expm(A * ti) @ start)[1] for ti in t])


@pytest.mark.parametrize("start", ["zero", "bumpless"])
def test_closed_loop_error_obeys_the_fifth_order_chain(start: str) -> None:
    """Exact model, continuous loop: e(t) is the chain's analytic solution. From sigma = 0 the
    integral mode is excited (the error overshoots: its integral returns to 0); from the bumpless
    sigma it is not, and e(t) is the paper's fourth-order transient."""
    vehicle, reference = Vehicle(), Reference(x_target=1.0, y_target=0.5, phi_target=0.2)
    controller = FeedbackLinearizingController(integral_pole=DEFAULT_INTEGRAL_POLE)
    q, qd, _ = vehicle.equilibrium(0.0, 0.0, 0.0)
    x0 = np.concatenate((q, qd))
    t = np.linspace(0.0, 20.0, 201)
    result = simulate_continuous(vehicle, controller, reference, x0, 20.0, t, rtol=1e-11, atol=1e-11,
                                 integral0=np.zeros(3) if start == "zero" else None)
    assert result.failure == ""
    e0 = reference.evaluate(0.0)[:, 0] - x0[:3]
    sigma0 = np.zeros(3) if start == "zero" else -(controller.gains[1] / controller.gains[0]) * e0
    np.testing.assert_allclose(result.integral[0], sigma0, atol=1e-12)
    analytic = np.column_stack([chain_solution((*DEFAULT_POLES, DEFAULT_INTEGRAL_POLE),
                                               np.array([sigma0[i], e0[i], 0.0, 0.0, 0.0]), t) for i in range(3)])
    deviation = np.abs(result.pose_error(reference) - analytic).max()
    print(f"{start}: max |e - e_chain| = {deviation:.3g}")
    assert deviation < 1e-6
    if start == "zero":
        assert (result.pose_error(reference)[:, 0] < -0.1).any()  # the overshoot of the integral mode


# ----------------------------------------------------------------------------- the FMUs
def test_sim1_with_a_heavier_body_ends_at_the_target_only_with_integral_action() -> None:
    """omnimav simulate sim1 --set plant.m_b=5.5 [--set controller.integral_action=1] --stop 40
    (the native loop at the SSP's default step, 1 ms)."""
    options = dict(stop_time=40.0, output_interval=1.0, logging_on=False)
    with_integral = run(loop("ClosedLoopNative"), RunOptions(parameters={"plant.m_b": 5.5, **ON}, **options))
    paper = run(loop("ClosedLoopNative"), RunOptions(parameters={"plant.m_b": 5.5}, **options))
    assert with_integral.ok and paper.ok
    print(f"final pose error: {pose_error(with_integral):.3g} with integral action, {pose_error(paper):.3g} without")
    assert pose_error(with_integral) <= 1e-5
    assert pose_error(paper) > 1e-2


def test_constant_disturbance_is_rejected() -> None:
    """Holding the hover pose at the origin under d = 0.5 (m/s^2, rad/s^2) in each pose acceleration:
    the paper's law leaves a steady offset, integral action none."""
    hold = {"reference.x_target": 0.0, "reference.y_target": 0.0, "reference.phi_target": 0.0}
    inputs = {f"plant.d_{axis}": (lambda t: 0.5) for axis in ("x", "y", "phi")}
    errors = {}
    with Session(loop("ClosedLoopNative"), logging_on=False) as session:
        for label, parameters in (("integral", {**hold, **ON}), ("paper", hold)):
            result = session.run(RunOptions(stop_time=40.0, step_size=0.01, parameters=parameters), inputs=inputs)
            assert result.ok, result.message
            errors[label] = max(abs(result[f"plant.{n}"][-1]) for n in ("x", "y", "phi"))
    print(f"final pose error under d = 0.5: {errors}")
    assert errors["integral"] <= 1e-5
    assert errors["paper"] > 1e-2


@pytest.mark.parametrize("option", [2, 1], ids=["option2", "servo"])
def test_both_fmu_sets_agree_with_integral_action(option: int) -> None:
    names = ("ClosedLoop", "ClosedLoopNative") if option == 2 else ("ClosedLoopServo", "ClosedLoopServoNative")
    options = RunOptions(stop_time=5.0, step_size=0.01, parameters={"plant.m_b": 5.5, **ON}, logging_on=False)
    python, native = (run(loop(name), options) for name in names)
    assert python.ok and native.ok
    assert python.columns == native.columns
    difference = float(np.abs(python.values - native.values).max())
    print(f"option {option}: max |PythonFMU - native| = {difference:.3g}")
    assert difference <= 1e-9


@pytest.mark.parametrize("name", ["OmniMavController", "OmniMavControllerNative"])
def test_integral_state_is_part_of_the_fmu_state(name: str) -> None:
    """With a constant pose error the integrator ramps f[1]; a saved state (in memory and
    serialised) replays the same outputs bit for bit."""
    inst = Instance(name)
    try:
        inst.initialize({"integral_action": True, "x_ref": 0.5, "y_ref": 0.2})
        for _ in range(5):
            inst.step(0.01)
        saved = inst.slave.getFMUstate()
        blob = inst.slave.serializeFMUstate(saved)
        first = []
        for _ in range(5):
            inst.step(0.01)
            first.append(inst.get(["f[1]", "u_Ns", "u_Nd"]))
        for restore in ("memory", "serialised"):
            state = saved if restore == "memory" else inst.slave.deSerializeFMUstate(blob)
            inst.slave.setFMUstate(state)
            inst.time = 0.05
            again = []
            for _ in range(5):
                inst.step(0.01)
                again.append(inst.get(["f[1]", "u_Ns", "u_Nd"]))
            assert again == first, restore
        inst.slave.freeFMUstate(saved)
    finally:
        inst.free()


@pytest.mark.parametrize("name", ["OmniMavController", "OmniMavControllerNative"])
@pytest.mark.parametrize("pole", [0.0, 1.5])
def test_integral_pole_is_validated_by_the_fmus(name: str, pole: float) -> None:
    inst = Instance(name)
    try:
        inst.slave.setupExperiment(startTime=0.0)
        inst.set({"integral_pole": pole})
        inst.slave.enterInitializationMode()
        with pytest.raises(Exception):
            inst.slave.exitInitializationMode()
        assert any(f"parameter integral_pole must be < 0 (a stable integral mode), got {pole!r}" in m
                   for m in inst.errors()), inst.messages
    finally:
        inst.free()


@pytest.mark.parametrize("name", LOOPS)
def test_paper_law_is_unchanged_bit_for_bit(name: str) -> None:
    """integral_action = false (the default) gives the floats of the native FMUs before integral
    action, in both FMU sets (they run the same C law)."""
    golden = json.loads(GOLDEN.read_text())
    spec = golden["options"]
    result = run(loop(name), RunOptions(stop_time=spec["stop_time"], step_size=spec["step_size"],
                                        parameters={**spec["parameters"], "controller.integral_action": False},
                                        logging_on=False))
    assert result.ok
    native = name if name.endswith("Native") else f"{name}Native"
    for variable, expected in golden["loops"][native].items():
        assert float(result[variable][-1]).hex() == expected, variable
