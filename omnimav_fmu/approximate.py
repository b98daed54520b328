"""Approximate input/output linearisation of Type 1 (all joints passive; paper section IV).

The paper shows Type 1 is neither statically nor dynamically I/O linearisable at its equilibria
and suggests an *approximate* linearisation by a pseudo-inverse of its decoupling matrix. This
module provides exactly that, and nothing more:

    y'' = A(x) + B(x) u,   y = (x, y, phi),   u = (f_1 .. f_N),
    u = B(x)^+ (y_ref'' + k_d e' + k_p e - A(x)),   e = y_ref - y,

with B^+ the pseudo-inverse of rank :data:`PINV_RANK` = 2 (the SVD truncated to its two
largest singular values). At an equilibrium B has rank 2 (every thrust is vertical: no lateral
force); near one its third singular value is small but non-zero, and inverting it asks for
thrusts of 1e4 N (measured), so it is always dropped: the paper's pseudo-inverse of D(x_d),
evaluated at the current state. The law is therefore exact only in the range of B: vertical and attitude errors
obey e'' + k_d e' + k_p e = 0 as long as the x channel is not needed, while a lateral set-point
change cannot be achieved (the tests measure both). The gains come from python-control's pole
placement on the double integrator of each output.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .params import VehicleParams
from .reference import Reference
from .vehicle import ArrayLike, Vehicle

#: Default poles of each output's 2nd-order error dynamics [1/s]: real and distinct, slowest
#: time constant 1 s (as the Type 2 controller's slowest pole).
DEFAULT_POLES_2: tuple[float, float] = (-1.0, -2.0)

#: Rank of the truncated pseudo-inverse of B: B's rank at every equilibrium.
PINV_RANK = 2


def type1_params(n_links: int = 3) -> VehicleParams:
    """The nominal Type 1 vehicle (the paper draws N = 3)."""
    return VehicleParams(vehicle_type=1, n_links=n_links)


def pd_gains(poles: Sequence[float]) -> np.ndarray:
    """(k_p, k_d) of s^2 + k_d s + k_p with ``poles``, by python-control's ``place``."""
    import control

    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    return np.asarray(control.place(A, B, list(poles))).ravel()


@dataclass(frozen=True)
class ApproximateOutput:
    """One evaluation of the approximate law.

    Attributes
    ----------
    u
        Thrusts (f_1 .. f_N) as the law asks for them (may be negative).
    rank
        Rank of B kept by the truncated pseudo-inverse.
    singular_values
        Singular values of B (the third is the one dropped).
    residual
        y''_des - (A + B u): the part of the demanded acceleration the law does not produce.
    """

    u: np.ndarray
    singular_values: np.ndarray
    residual: np.ndarray


class ApproximateLinearizingController:
    """Pseudo-inverse I/O linearisation of a Type 1 vehicle (see the module docstring).

    Parameters
    ----------
    params
        The controller's model (default :func:`type1_params`).
    poles
        Two poles per output's error dynamics; default :data:`DEFAULT_POLES_2`.
    rank
        Rank of the pseudo-inverse (default :data:`PINV_RANK`).
    """

    def __init__(self, params: VehicleParams | None = None, poles: Sequence[float] = DEFAULT_POLES_2,
                 rank: int = PINV_RANK) -> None:
        params = params if params is not None else type1_params()
        if params.vehicle_type != 1:
            raise ValueError(f"the approximate controller is for Type 1, got Type {params.vehicle_type}")
        self.vehicle = Vehicle(params)
        self.poles = tuple(poles)
        self.gains = pd_gains(self.poles)
        self.rank = rank

    def evaluate(self, x: ArrayLike, ref: np.ndarray) -> ApproximateOutput:
        """The law at plant state ``x`` for reference ``ref`` (shape (3, 5), columns 0..2 used)."""
        x = np.asarray(x, dtype=float)
        n = self.vehicle.n_q
        F, G = self.vehicle.control_affine(x)
        A, B = F[n:n + 3], G[n:n + 3]
        e, e_dot = ref[:, 0] - x[:3], ref[:, 1] - x[n:n + 3]
        desired = ref[:, 2] + self.gains[1] * e_dot + self.gains[0] * e
        U, s, Vt = np.linalg.svd(B)
        k = self.rank
        u = Vt[:k].T @ ((U[:, :k].T @ (desired - A)) / s[:k])
        return ApproximateOutput(u, s, desired - A - B @ u)


@dataclass
class ApproximateResult:
    """Time histories of the Type 1 closed loop.

    Attributes
    ----------
    t, x
        Times (K,) and plant states (K, 2(N+3)).
    u_demanded
        Thrusts the law asked for (K, N), before clamping to >= 0.
    residual
        Demanded pose acceleration the law does not produce (K, 3).
    """

    t: np.ndarray
    x: np.ndarray
    u_demanded: np.ndarray
    residual: np.ndarray

    def pose_error(self, reference: Reference) -> np.ndarray:
        """y_ref(t) - (x, y, phi)(t), shape (K, 3)."""
        return np.array([reference.evaluate(t)[:, 0] for t in self.t]) - self.x[:, :3]


def simulate(controller: ApproximateLinearizingController, plant: Vehicle, reference: Reference,
             x0: ArrayLike, stop_time: float, samples: int = 401) -> ApproximateResult:
    """Continuous closed loop (scipy DOP853), negative thrusts clamped to 0 as the plant FMU does."""

    def inputs(t: float, x: np.ndarray) -> np.ndarray:
        return plant.clamp_thrusts(controller.evaluate(x, reference.evaluate(t)).u)[0]

    t_eval = np.linspace(0.0, stop_time, samples)
    sol = solve_ivp(lambda t, x: plant.state_derivative(x, inputs(t, x)), (0.0, stop_time),
                    np.asarray(x0, dtype=float), method="DOP853", t_eval=t_eval, rtol=1e-9, atol=1e-11)
    if sol.status != 0:
        raise RuntimeError(f"Type 1 closed loop stopped at t = {sol.t[-1]:.6g} s: {sol.message}")
    outs = [controller.evaluate(x, reference.evaluate(t)) for t, x in zip(sol.t, sol.y.T)]
    return ApproximateResult(sol.t, sol.y.T, np.array([o.u for o in outs]), np.array([o.residual for o in outs]))
