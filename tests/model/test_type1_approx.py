"""Type 1 (N = 3) under the explicitly approximate pseudo-inverse linearisation: what it does
and where it fails (omnimav_fmu.approximate)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from omnimav_fmu import approximate as ap
from omnimav_fmu.reference import Reference
from omnimav_fmu.vehicle import Vehicle

STOP = 15.0


@pytest.fixture(scope="module")
def vehicle() -> Vehicle:
    return Vehicle(ap.type1_params())


def hover(vehicle: Vehicle, phi: float = 0.0) -> np.ndarray:
    q, qd, _ = vehicle.equilibrium(0.0, 0.0, phi)
    return np.concatenate((q, qd))


def near(vehicle: Vehicle) -> np.ndarray:
    x = hover(vehicle)
    x[3:6] += (0.01, -0.02, 0.03)
    return x


def set_point(x: float, y: float, phi: float) -> Reference:
    return Reference(x_target=x, y_target=y, phi_target=phi)


def test_pd_gains_from_python_control_place_the_poles() -> None:
    k_p, k_d = ap.pd_gains((-1.5, -4.0))
    np.testing.assert_allclose(np.roots([1.0, k_d, k_p]), [-4.0, -1.5])


@pytest.mark.parametrize("phi", [0.0, 0.3, -1.0])
def test_decoupling_matrix_has_rank_2_at_equilibria_and_3_nearby(vehicle: Vehicle, phi: float) -> None:
    controller = ap.ApproximateLinearizingController()
    at = controller.evaluate(hover(vehicle, phi), set_point(0, 0, phi).evaluate(0.0)).singular_values
    x = hover(vehicle, phi)
    x[3:6] += (0.01, -0.02, 0.03)
    nearby = controller.evaluate(x, set_point(0, 0, phi).evaluate(0.0)).singular_values
    assert at[2] < 1e-12 * at[0] and at[1] > 0.1 * at[0]
    assert nearby[2] > 1e-3 * nearby[0]


def test_vertical_set_point_follows_the_designed_dynamics(vehicle: Vehicle) -> None:
    controller = ap.ApproximateLinearizingController()
    reference = set_point(0.0, 1.0, 0.0)
    result = ap.simulate(controller, vehicle, reference, hover(vehicle), STOP, samples=151)
    error = result.pose_error(reference)
    p1, p2 = controller.poles
    linear = (p2 * np.exp(p1 * result.t) - p1 * np.exp(p2 * result.t)) / (p2 - p1)  # e(0) = 1, e'(0) = 0
    deviation = np.abs(error[:, 1] - linear).max()
    print(f"Type 1 vertical 1 m: max |e_y - e_lin| = {deviation:.2e}, max |e_x|, |e_phi| = "
          f"{np.abs(error[:, 0]).max():.1e}, {np.abs(error[:, 2]).max():.1e}; min thrust {result.u_demanded.min():.2f} N")
    assert deviation < 1e-6
    assert np.abs(error[:, [0, 2]]).max() < 1e-8
    assert result.u_demanded.min() > 0.0


def test_attitude_converges_but_the_vehicle_runs_away_laterally(vehicle: Vehicle) -> None:
    """phi is regulated, but the friction drags the links along with the body: their thrusts tilt,
    the lateral force it makes is not controlled (the dropped direction), and x diverges."""
    controller = ap.ApproximateLinearizingController()
    phi_d = 0.3
    reference = set_point(0.0, 0.0, phi_d)
    result = ap.simulate(controller, vehicle, reference, hover(vehicle), STOP, samples=151)
    error = result.pose_error(reference)
    beta = result.x[-1, 2] + result.x[-1, 3:6]  # absolute link angles
    print(f"Type 1 attitude 0.3 rad: |e_phi(15 s)| = {abs(error[-1, 2]):.1e}, |e_x(15 s)| = {abs(error[-1, 0]):.1f} m, "
          f"|e_y(15 s)| = {abs(error[-1, 1]):.1f} m, link tilt {beta}")
    assert abs(error[-1, 2]) < 1e-4
    assert abs(error[-1, 0]) > 10.0
    np.testing.assert_allclose(beta, phi_d, atol=0.01)  # links turned with the body, not vertical


def test_lateral_set_point_is_not_reached(vehicle: Vehicle) -> None:
    controller = ap.ApproximateLinearizingController()
    reference = set_point(1.0, 0.0, 0.0)
    result = ap.simulate(controller, vehicle, reference, hover(vehicle), STOP, samples=31)
    error = result.pose_error(reference)
    print(f"Type 1 lateral 1 m: e_x(15 s) = {error[-1, 0]:.6f} m; the x demand is the residual, "
          f"{result.residual[-1, 0]:.3f} m/s^2")
    np.testing.assert_allclose(error[:, 0], 1.0, atol=1e-9)
    np.testing.assert_allclose(result.residual[:, 0], controller.gains[0] * 1.0, atol=1e-9)
    np.testing.assert_allclose(result.u_demanded, np.broadcast_to(vehicle.hover_inputs(), result.u_demanded.shape), atol=1e-6)


def test_full_rank_inversion_near_an_equilibrium_demands_negative_thrusts(vehicle: Vehicle) -> None:
    """Inverting B's small third singular value for the lateral demand: why the law keeps rank 2."""
    reference = set_point(1.0, 0.0, 0.0).evaluate(0.0)
    rank2 = ap.ApproximateLinearizingController(rank=2).evaluate(near(vehicle), reference).u
    rank3 = ap.ApproximateLinearizingController(rank=3).evaluate(near(vehicle), reference).u
    print(f"Type 1 lateral demand near hover: rank-2 thrusts {rank2}, rank-3 thrusts {rank3}")
    assert rank2.min() > 0.0
    assert rank3.min() < 0.0 and np.abs(rank3).max() > 100.0
    assert math.isfinite(np.abs(rank3).max())
