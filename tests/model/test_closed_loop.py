"""The in-process closed loops: exact linearisation, the paper's scenarios, sampled data."""
from __future__ import annotations

import functools
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from omnimav_fmu.closed_loop import ClosedLoopResult, simulate_continuous, simulate_sampled
from omnimav_fmu.controller import FeedbackLinearizingController
from omnimav_fmu.extension import input_coefficients
from omnimav_fmu.params import VehicleParams
from omnimav_fmu.scenarios import Scenario, scenarios
from omnimav_fmu.vehicle import Vehicle

_spec = importlib.util.spec_from_file_location("sampled_order", Path(__file__).parents[2] / "benchmarks" / "sampled_order.py")
sampled_order = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sampled_order)

#: Start of "after the transient" [s]: the slowest default pole (-1/s) has decayed by e^-10.
TRANSIENT = 10.0


def modal_error(poles: tuple[complex, ...], initial: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Solution of prod (d/dt - p_i) e = 0 with e^(k)(0) = initial[k], k = 0..3, from the poles alone.

    Parameters
    ----------
    poles
        Four distinct poles.
    initial
        (e, e', e'', e''') at t = 0 of each output, shape (4, n_outputs).
    t
        Times, shape (K,).

    Returns
    -------
    ndarray (K, n_outputs)
    """
    p = np.asarray(poles, dtype=complex)
    vandermonde = p[np.newaxis, :] ** np.arange(4)[:, np.newaxis]
    amplitudes = np.linalg.solve(vandermonde, initial.astype(complex))  # (4 modes, outputs)
    return (np.exp(np.outer(t, p)) @ amplitudes).real


def initial_error_derivatives(plant: Vehicle, scenario: Scenario, z0: np.ndarray) -> np.ndarray:
    """(e, e', e'', e''') at t = 0 from the reference and the plant model's output derivatives."""
    x0 = scenario.x0
    drift, _ = input_coefficients(plant, x0, z0)  # y', y'', y''' do not depend on w (option 2)
    y = np.vstack((x0[:3], drift[:3]))
    return scenario.reference.evaluate(0.0)[:, :4].T - y


def run(option: int, name: str, stop_time: float, consistent: bool = False) -> tuple[Scenario, ClosedLoopResult, np.ndarray]:
    """Continuous closed loop of one scenario; returns the scenario, the result and z0."""
    params = VehicleParams(option=option)
    plant, controller = Vehicle(params), FeedbackLinearizingController(params)
    scenario = scenarios(plant)[name]
    z0 = (controller.consistent_state(scenario.x0, scenario.reference.evaluate(0.0)) if consistent
          else controller.initial_state())
    t_eval = np.linspace(0.0, stop_time, int(round(50 * stop_time)) + 1)
    return scenario, simulate_continuous(plant, controller, scenario.reference, scenario.x0, stop_time, t_eval, z0=z0), z0


@functools.cache
def sim1(option: int) -> tuple[Scenario, ClosedLoopResult]:
    """Continuous Sim 1 for one option, shared by the tests (under 1 s each)."""
    scenario, result, _ = run(option, "sim1", 20.0)
    assert result.failure == ""
    return scenario, result


def sim1_linear_deviation(option: int) -> float:
    """max |e - e_lin| over Sim 1; e_lin from the poles and e(0), the vehicle starting at rest."""
    scenario, result = sim1(option)
    initial = np.zeros((4, 3))
    initial[0] = scenario.reference.evaluate(0.0)[:, 0] - scenario.x0[:3]
    linear = modal_error(FeedbackLinearizingController().poles, initial, result.t)
    return float(np.abs(result.pose_error(scenario.reference) - linear).max())


@pytest.fixture(scope="module")
def sim2() -> tuple[Scenario, ClosedLoopResult, np.ndarray]:
    scenario, result, z0 = run(2, "sim2", 15.0, consistent=True)
    assert result.failure == ""
    return scenario, result, z0


def test_sim1_follows_the_designed_linear_error_dynamics() -> None:
    deviation = sim1_linear_deviation(2)
    print(f"Sim 1 option 2: max |e - e_lin| = {deviation:.3e}")
    assert deviation < 1e-6


def test_sim1_option1_deviation_from_the_linear_dynamics_is_small() -> None:
    """Option 1 treats tau_a as unextended although y'' sees it: close to, not exactly, linear."""
    deviation = sim1_linear_deviation(1)
    print(f"Sim 1 option 1: max |e - e_lin| = {deviation:.3e}")
    assert 1e-6 < deviation < 1e-2


def test_sim2_follows_the_designed_linear_error_dynamics(sim2: tuple[Scenario, ClosedLoopResult, np.ndarray]) -> None:
    """Sim 2 starts off equilibrium: e', e'', e''' at t = 0 come from the model's output derivatives."""
    scenario, result, z0 = sim2
    initial = initial_error_derivatives(Vehicle(), scenario, z0)
    assert np.abs(initial[1:]).max() > 0.05  # a genuinely non-zero start
    deviation = np.abs(result.pose_error(scenario.reference) - modal_error(FeedbackLinearizingController().poles, initial, result.t))
    print(f"Sim 2: max |e - e_lin| = {deviation.max():.3e}")
    assert deviation.max() < 1e-6


@pytest.mark.parametrize("option", [1, 2])
def test_sim1_reaches_the_target_equilibrium(option: int) -> None:
    _, result = sim1(option)
    params = VehicleParams(option=option)
    assert result.t[-1] == pytest.approx(20.0)
    np.testing.assert_allclose(result.x[-1, :3], (10.0, 8.0, math.radians(60.0)), atol=1e-4)
    assert result.x[-1, 3] == pytest.approx(-math.radians(60.0), abs=1e-4)
    np.testing.assert_allclose(result.u[-1, :2], params.m_tot * params.g / 2, atol=1e-3)
    assert result.u[:, :2].min() > 0.0


@pytest.mark.parametrize("name", ["circle", "circle-attitude"])
def test_circles_track_after_the_transient(name: str) -> None:
    scenario, result, _ = run(2, name, 15.0)
    assert result.failure == ""
    error = result.pose_error(scenario.reference)[result.t >= TRANSIENT]
    assert np.hypot(error[:, 0], error[:, 1]).max() < 1e-3
    assert np.abs(error[:, 2]).max() < 1e-3


def test_sim2_regulates_after_the_transient(sim2: tuple[Scenario, ClosedLoopResult, np.ndarray]) -> None:
    scenario, result, _ = sim2
    error = result.pose_error(scenario.reference)[result.t >= TRANSIENT]
    assert np.hypot(error[:, 0], error[:, 1]).max() < 1e-3
    assert np.abs(error[:, 2]).max() < 1e-3


def test_sim2_from_hover_thrusts_goes_singular() -> None:
    """Why Sim 2 starts from consistent_state: from the hover compensator state (seed 2) the
    body swings into cos(theta_1) = 0 within a second (sampled at 5 ms: the continuous solver
    crawls there instead of stopping)."""
    plant, controller = Vehicle(), FeedbackLinearizingController()
    scenario = scenarios(plant)["sim2"]
    result = simulate_sampled(plant, controller, scenario.reference, scenario.x0, 0.005, 3.0,
                              z0=controller.initial_state())
    assert "singular" in result.failure


def test_sampled_data_error_is_first_order_in_h() -> None:
    vehicle, controller = Vehicle(), FeedbackLinearizingController()
    errors = sampled_order.sampling_errors(vehicle, controller, scenarios(vehicle)["sim1"])
    orders = sampled_order.observed_orders(errors)
    print(f"sampled vs continuous, h = {sampled_order.ORDER_STEPS}: errors {errors}, orders {orders}")
    assert np.all((orders > 0.8) & (orders < 1.2))


def test_largest_converging_step_lies_between_71_and_80_ms() -> None:
    """benchmarks/sampled_order.py bisects it: 40 s / 551 = 72.6 ms (linear stability limit 74.3 ms)."""
    vehicle, controller = Vehicle(), FeedbackLinearizingController()
    scenario = scenarios(vehicle)["sim1"]
    below, above = 40.0 / 560, 40.0 / 500
    assert sampled_order.converges(vehicle, controller, scenario, below)
    assert not sampled_order.converges(vehicle, controller, scenario, above)
    radius_below = sampled_order.spectral_radius(vehicle, controller, scenario, below)
    radius_above = sampled_order.spectral_radius(vehicle, controller, scenario, above)
    assert radius_below < 1.0 < radius_above
