"""The dynamic extension of the Type 2, N = 2 vehicle (paper section IV, DESIGN.md section 4).

The thrusts u_1 and u_Ns are each double-integrated: compensator state
z = (u_1, u_Ns, u_1', u_Ns') and new inputs w = (v_1, v_2, u_Nd) (option 2) or
(v_1, v_2, tau_a) (option 1), with z' = (z_3, z_4, v_1, v_2). The extended state is
x_E = (q, q', z), 14 numbers. With the output y = (x, y, phi), the extended system has
y'''' = b(x_E) + D(x_E) w.

Everything here is exact: the output derivatives come from the generated total time
derivatives of M and r (:meth:`Vehicle.derivative_jets`), not from differentiating signals.
"""
from __future__ import annotations

import numpy as np

from .vehicle import ArrayLike, Vehicle

N_Z = 4
N_W = 3


def check_extendable(vehicle: Vehicle) -> None:
    """Raise ValueError unless ``vehicle`` is Type 2 with N = 2 (the square case the paper treats)."""
    config = vehicle.config
    if config.vehicle_type != 2 or config.n_links != 2:
        raise ValueError(
            f"the dynamic extension needs a Type 2 vehicle with N = 2, got Type {config.vehicle_type}, N = {config.n_links}"
        )


def output_derivatives(vehicle: Vehicle, x: ArrayLike, z: ArrayLike, w: ArrayLike) -> np.ndarray:
    """y', y'', y''', y'''' of the extended system at (x, z) under inputs w, shape (4, 3).

    The plant sees u = (z_1, z_2, w_3), u' = (z_3, z_4, 0), u'' = (w_1, w_2, 0): the third input
    enters undifferentiated (it is not extended).
    """
    n = vehicle.n_q
    q, qd = x[:n], x[n:]
    u = (z[0], z[1], w[2])
    ud = (z[2], z[3], 0.0)
    udd = (w[0], w[1], 0.0)
    qdd, qddd, qdddd = vehicle.derivative_jets(q, qd, u, ud, udd)
    return np.array([qd[:3], qdd[:3], qddd[:3], qdddd[:3]])


def input_coefficients(vehicle: Vehicle, x: ArrayLike, z: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Drift and input coefficients of every output derivative.

    Returns
    -------
    drift : ndarray (4, 3)
        y^(k), k = 1..4, at w = 0 (the last row is b(x_E)).
    coefficients : ndarray (4, 3, 3)
        d y^(k) / d w, exact because y^(k) is affine in w (checked by the tests); the last one
        is the decoupling matrix D(x_E), the earlier ones vanish where the vector relative
        degree is (4, 4, 4).
    """
    zero = np.zeros(N_W)
    drift = output_derivatives(vehicle, x, z, zero)
    coefficients = np.stack([output_derivatives(vehicle, x, z, e) - drift for e in np.eye(N_W)], axis=-1)
    return drift, coefficients


def relative_degrees(coefficients: np.ndarray, tol: float = 1e-9) -> tuple[int, ...]:
    """Relative degree of each output: the first derivative order whose input row is non-zero.

    Parameters
    ----------
    coefficients
        Shape (K, n_y, n_w): d y^(k)/d w for k = 1..K (as from :func:`input_coefficients`).
    tol
        Entries below ``tol`` times the largest entry of ``coefficients`` count as zero.

    Returns
    -------
    tuple of int
        One per output; K + 1 where no derivative up to K depends on the input.
    """
    scale = tol * max(np.abs(coefficients).max(), 1.0)
    degrees = []
    for i in range(coefficients.shape[1]):
        orders = [k + 1 for k in range(coefficients.shape[0]) if np.abs(coefficients[k, i]).max() > scale]
        degrees.append(orders[0] if orders else coefficients.shape[0] + 1)
    return tuple(degrees)


def hover_compensator_state(vehicle: Vehicle) -> np.ndarray:
    """z at hover: the hover thrusts with zero rates."""
    u = vehicle.hover_inputs()
    return np.array([u[0], u[1], 0.0, 0.0])


def advance_compensator(z: ArrayLike, w: ArrayLike, h: float) -> np.ndarray:
    """z after a step ``h`` with (v_1, v_2) = w[:2] held: exact for the double integrators."""
    v1, v2 = w[0], w[1]
    return np.array([
        z[0] + h * z[2] + 0.5 * h * h * v1,
        z[1] + h * z[3] + 0.5 * h * h * v2,
        z[2] + h * v1,
        z[3] + h * v2,
    ])
