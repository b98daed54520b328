"""The feedback-linearising controller's pieces: gains, the extension's affine structure,
the singular flag, and the references' derivatives."""
from __future__ import annotations

import math

import numpy as np
import pytest

from omnimav_fmu.controller import (
    DEFAULT_POLES,
    FeedbackLinearizingController,
    design_gains,
    gains_from_poles,
    lqr_poles,
)
from omnimav_fmu.extension import input_coefficients, output_derivatives, relative_degrees
from omnimav_fmu.params import VehicleParams
from omnimav_fmu.reference import CIRCLE, CIRCLE_ATTITUDE, SET_POINT, Reference
from omnimav_fmu.vehicle import Vehicle


def random_state(vehicle: Vehicle, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A state near the equilibrium at 60 deg and a compensator state near hover."""
    q, qd, u = vehicle.equilibrium(1.0, 2.0, math.pi / 3)
    x = np.concatenate((q, qd)) + 0.2 * rng.standard_normal(2 * vehicle.n_q)
    z = np.array([u[0], u[1], 0.0, 0.0]) + np.array([3.0, 3.0, 1.0, 1.0]) * rng.standard_normal(4)
    return x, z


def test_gains_from_poles_equal_python_control_place_for_defaults() -> None:
    np.testing.assert_allclose(gains_from_poles(DEFAULT_POLES), design_gains(DEFAULT_POLES), rtol=1e-10)


def test_gains_from_poles_equal_python_control_place_for_random_real_poles() -> None:
    rng = np.random.default_rng(3)
    for _ in range(10):
        poles = -np.sort(rng.uniform(0.2, 8.0, 4))
        poles[1:] -= np.arange(1, 4) * 0.05  # keep them distinct for place
        np.testing.assert_allclose(gains_from_poles(poles), design_gains(poles), rtol=1e-9)


def test_gains_place_the_poles_of_the_companion_matrix() -> None:
    poles = np.array([-0.5 + 1.0j, -0.5 - 1.0j, -2.0, -3.0])
    k = gains_from_poles(poles)
    companion = np.diag(np.ones(3), 1)
    companion[3] = -k
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(companion)), np.sort_complex(poles), atol=1e-10)


def test_lqr_poles_are_stable_and_placeable() -> None:
    poles = lqr_poles([1.0, 1.0, 1.0, 1.0])
    assert np.all(poles.real < 0)
    np.testing.assert_allclose(gains_from_poles(poles), design_gains(poles), rtol=1e-8)


@pytest.mark.parametrize("poles", [(-1.0, -2.0, -3.0, 0.5), (-1.0, -2.0, -3.0), (-1.0, -2.0, -3.0 + 1j, -4.0)])
def test_gains_from_poles_rejects_bad_poles(poles: tuple[complex, ...]) -> None:
    with pytest.raises(ValueError):
        gains_from_poles(poles)


def test_output_derivatives_are_affine_in_w() -> None:
    """Option 2: drift + D w reproduces y^(k) at random w; y', y'', y''' do not depend on w.

    Option 1 is not affine in tau_a (the servo's theta_N'' = tau_a enters y'' and so y''''
    nonlinearly, as controller.py documents): ``test_option1_is_not_affine_in_tau_a``.
    """
    vehicle = Vehicle()
    rng = np.random.default_rng(2)
    for _ in range(5):
        x, z = random_state(vehicle, rng)
        drift, coefficients = input_coefficients(vehicle, x, z)
        for _ in range(3):
            w = 50.0 * rng.standard_normal(3)
            np.testing.assert_allclose(output_derivatives(vehicle, x, z, w), drift + coefficients @ w,
                                       rtol=1e-9, atol=1e-9 * np.abs(drift).max())
        assert relative_degrees(coefficients) == (4, 4, 4)
        assert np.linalg.matrix_rank(coefficients[3]) == 3


def test_option1_is_not_affine_in_tau_a() -> None:
    vehicle = Vehicle(VehicleParams(option=1))
    x, z = random_state(vehicle, np.random.default_rng(1))
    drift, coefficients = input_coefficients(vehicle, x, z)
    w = np.array([0.0, 0.0, 50.0])
    assert np.abs(coefficients[1]).max() > 1e-6  # y'' sees tau_a: relative degree 2 somewhere
    assert np.abs(output_derivatives(vehicle, x, z, w)[3] - drift[3] - coefficients[3] @ w).max() > 1e-8


@pytest.mark.parametrize("where", ["cos_theta1_zero", "cos_theta1_tiny", "u_Ns_zero"])
def test_singular_flag_without_nan(where: str) -> None:
    controller = FeedbackLinearizingController()
    vehicle = controller.vehicle
    if where == "u_Ns_zero":
        q, qd, _ = vehicle.equilibrium(0.0, 0.0, 0.3)
        z = np.array([vehicle.hover_inputs()[0], 0.0, 0.0, 0.0])
    else:  # theta_1 = -phi: phi = 90 deg puts link 1 at cos(theta_1) = 0
        q, qd, _ = vehicle.equilibrium(0.0, 0.0, math.pi / 2)
        q[3] = -math.pi / 2 + (0.0 if where == "cos_theta1_zero" else 1e-12)
        z = controller.initial_state()
    out = controller.evaluate(np.concatenate((q, qd)), z, Reference().evaluate(0.0))
    assert out.singular
    assert out.message
    assert out.condition < 1e-6
    assert np.all(np.isfinite(out.u)) and np.all(np.isfinite(out.w))


def test_regular_state_is_not_flagged() -> None:
    controller = FeedbackLinearizingController()
    q, qd, _ = controller.vehicle.equilibrium(0.0, 0.0, math.pi / 3)
    out = controller.evaluate(np.concatenate((q, qd)), controller.initial_state(), Reference().evaluate(0.0))
    assert not out.singular and out.message == ""
    assert out.condition > 1e-2


def test_consistent_state_is_hover_at_an_equilibrium() -> None:
    controller = FeedbackLinearizingController()
    q, qd, _ = controller.vehicle.equilibrium(10.0, 8.0, math.pi / 3)
    z = controller.consistent_state(np.concatenate((q, qd)), Reference().evaluate(0.0))
    np.testing.assert_allclose(z, controller.initial_state(), atol=1e-9)


@pytest.mark.parametrize("mode", [SET_POINT, CIRCLE, CIRCLE_ATTITUDE])
def test_reference_derivatives_match_finite_differences(mode: int) -> None:
    reference = Reference(mode=mode)
    dt = 1e-4
    for t in (0.0, 1.3, 7.9, 25.0):
        Y = reference.evaluate(t)
        central = (reference.evaluate(t + dt) - reference.evaluate(t - dt)) / (2 * dt)
        np.testing.assert_allclose(central[:, :4], Y[:, 1:], atol=1e-7 * max(1.0, np.abs(Y).max()))


def test_reference_values() -> None:
    """Set-point at the default target; the circle of radius 1 about (5, 5) starts at (6, 5)."""
    np.testing.assert_allclose(Reference().evaluate(3.0)[:, 0], (10.0, 8.0, math.pi / 3))
    circle = Reference(mode=CIRCLE)
    np.testing.assert_allclose(circle.evaluate(0.0)[:, 0], (6.0, 5.0, 0.0), atol=1e-15)
    for t in np.linspace(0.0, 20.0, 7):
        Y = circle.evaluate(t)
        assert math.hypot(Y[0, 0] - 5.0, Y[1, 0] - 5.0) == pytest.approx(1.0, abs=1e-12)
        assert math.hypot(Y[0, 1], Y[1, 1]) == pytest.approx(0.5, abs=1e-12)
    attitude = Reference(mode=CIRCLE_ATTITUDE)
    assert max(abs(attitude.evaluate(t)[2, 0]) for t in np.linspace(0, 12, 1201)) == pytest.approx(math.radians(80), rel=1e-6)
