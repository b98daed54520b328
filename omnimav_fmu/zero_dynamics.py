"""Zero dynamics ZD1 and ZD2 of the Type 2, N = 2 vehicle (paper section IV, eqs. ZD1/ZD2).

On the zero-dynamics manifold of a pose y_d the body rests at y_d and the 2-D internal state is
eta = (theta_1, theta_1'). Its vector field is :func:`omnimav_fmu.analysis.zero_dynamics_field`;
:func:`simulate` integrates it. :func:`simulate_closed_loop` obtains the same motion as the
feedback-linearised closed loop started on the manifold (zero pose error and error derivatives),
which is what the zero dynamics mean for the controlled vehicle; the tests check the two agree.

The two cases:

* **ZD2** — the nominal vehicle (Table I).
* **ZD1** — the paper's "no friction at the passive joint and link 1's CoM on its joint":
  b_f = 0 and c = :data:`ZD1_COM_OFFSET`. :class:`~omnimav_fmu.params.VehicleParams` requires
  c > 0 (c is also the mass-distribution length of the model), so c is a tiny positive
  length rather than 0: the remaining pendulum stiffness w^2 = m_p g c / (I_p + m_p c^2)
  ~ 1e-8 s^-2 departs from the double integrator by (w t)^2 / 6 ~ 2e-8 of the drift over the
  plotted 3 s.

What this model gives (thrust along the link, through the joint, so it has no moment about the
joint): with the body at rest, link 1 is a pendulum about a fixed point,
theta_1'' = -(m_p g c sin(phi_d + theta_1) + b_f theta_1') / (I_p + m_p c^2). ZD2 is a damped
pendulum converging to (-phi_d, 0); ZD1 is a double integrator, theta_1'' = 0 (every
(theta_1, 0) is an equilibrium, and any theta_1'(0) != 0 drifts away linearly) — not the
paper's theta_1'' = l (cos theta_1 - cos phi_d).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .analysis import zero_dynamics_field, zero_dynamics_point
from .closed_loop import simulate_continuous
from .controller import FeedbackLinearizingController
from .params import VehicleParams
from .reference import SET_POINT, Reference
from .vehicle import ArrayLike, Vehicle

#: Link-1 CoM offset of ZD1 [m]: "on the joint" (see the module docstring for why not 0).
ZD1_COM_OFFSET = 1e-12

#: The held pose of the phase portraits: Sim 1's target (10 m, 8 m, 60 deg).
DEFAULT_POSE: tuple[float, float, float] = (10.0, 8.0, np.pi / 3)


def zd1_params(base: VehicleParams | None = None) -> VehicleParams:
    """ZD1's vehicle: ``base`` (default nominal) without joint friction, link-1 CoM on its joint."""
    return (base if base is not None else VehicleParams()).with_values(b_f=0.0, c=ZD1_COM_OFFSET)


def zd2_params(base: VehicleParams | None = None) -> VehicleParams:
    """ZD2's vehicle: ``base`` (default nominal)."""
    return base if base is not None else VehicleParams()


def equilibrium(pose: ArrayLike, vehicle: Vehicle) -> np.ndarray:
    """The zero dynamics' equilibrium (-phi_d - theta_l,1, 0): link 1 vertical."""
    return np.array([-pose[2] - vehicle.params.theta_l[0], 0.0])


def initial_states(pose: ArrayLike, vehicle: Vehicle, angle: float, rate: float, count: int = 8) -> np.ndarray:
    """``count`` initial states on the ellipse (angle, rate) about the equilibrium, shape (count, 2)."""
    centre = equilibrium(pose, vehicle)
    alpha = 2 * np.pi * np.arange(count) / count
    return centre + np.column_stack((angle * np.cos(alpha), rate * np.sin(alpha)))


@dataclass(frozen=True)
class Trajectory:
    """One zero-dynamics solution.

    Attributes
    ----------
    t
        Times [s], shape (K,).
    eta
        (theta_1, theta_1') at those times, shape (K, 2).
    """

    t: np.ndarray
    eta: np.ndarray


def simulate(vehicle: Vehicle, eta0: ArrayLike, stop_time: float, pose: ArrayLike = DEFAULT_POSE,
             samples: int = 401, rtol: float = 1e-9, atol: float = 1e-11) -> Trajectory:
    """Integrate eta' = zero_dynamics_field(vehicle, eta, pose) from ``eta0`` (scipy DOP853).

    Raises
    ------
    ValueError
        If the solution reaches a point without a manifold (cos(theta_1) = 0).
    """
    pose = np.asarray(pose, dtype=float)
    t_eval = np.linspace(0.0, stop_time, samples)
    sol = solve_ivp(lambda t, eta: zero_dynamics_field(vehicle, eta, pose), (0.0, stop_time),
                    np.asarray(eta0, dtype=float), method="DOP853", t_eval=t_eval, rtol=rtol, atol=atol)
    if sol.status != 0:
        raise ValueError(f"zero dynamics from {eta0!r}: {sol.message}")
    return Trajectory(sol.t, sol.y.T)


def simulate_closed_loop(params: VehicleParams, eta0: ArrayLike, stop_time: float,
                         pose: ArrayLike = DEFAULT_POSE, samples: int = 401) -> tuple[Trajectory, np.ndarray]:
    """The feedback-linearised closed loop started on the manifold above ``eta0``.

    Plant and controller both use ``params``; the reference is the set-point ``pose``.

    Returns
    -------
    trajectory
        (theta_1, theta_1') of the closed loop.
    pose_error
        Largest |y_ref - y| over the run (zero on the manifold; round-off grows it only through
        the stable error dynamics).
    """
    pose = np.asarray(pose, dtype=float)
    plant, controller = Vehicle(params), FeedbackLinearizingController(params)
    point = zero_dynamics_point(plant, eta0, pose)
    reference = Reference(mode=SET_POINT, x_target=pose[0], y_target=pose[1], phi_target=pose[2])
    t_eval = np.linspace(0.0, stop_time, samples)
    result = simulate_continuous(plant, controller, reference, point.x, stop_time, t_eval, z0=point.z)
    if result.failure:
        raise ValueError(f"closed loop on the zero-dynamics manifold from {eta0!r}: {result.failure}")
    error = float(np.abs(result.pose_error(reference)).max())
    return Trajectory(result.t, result.x[:, [3, 8]]), error


def portrait(vehicle: Vehicle, starts: Sequence[ArrayLike], stop_time: float,
             pose: ArrayLike = DEFAULT_POSE) -> list[Trajectory]:
    """One :func:`simulate` trajectory per initial state."""
    return [simulate(vehicle, eta0, stop_time, pose) for eta0 in starts]


@dataclass(frozen=True)
class Case:
    """One zero-dynamics case as the phase portraits show it.

    Attributes
    ----------
    name
        ``zd1`` or ``zd2``.
    description
        One line for titles.
    params
        The vehicle.
    starts
        The plotted initial states (theta_1, theta_1'), shape (K, 2).
    stop_time
        The plotted horizon [s].
    """

    name: str
    description: str
    params: VehicleParams
    starts: np.ndarray
    stop_time: float


#: ZD2's plotted initial states: 8 on the ellipse (+-0.4 rad, +-1.5 rad/s) about the equilibrium,
#: inside the manifold (cos(theta_1) != 0 all along), and its horizon (the damping b_f / (2 I_1)
#: ~ 0.9/s leaves ~ 1e-4 of the start after 12 s).
ZD2_SPREAD, ZD2_STOP = (0.4, 1.5), 12.0

#: ZD1's plotted initial states (the double integrator drifts: small rates, short horizon so
#: theta_1 stays 0.5 rad away from the singular -90 deg) and its horizon.
ZD1_SPREAD, ZD1_STOP = (0.2, 0.1), 3.0

#: Offset of the single initial state of Fig. 2 g from ZD2's equilibrium (theta_1, theta_1').
SINGLE_OFFSET = (0.4, 0.0)


def cases(pose: ArrayLike = DEFAULT_POSE) -> dict[str, Case]:
    """ZD1 and ZD2 with the initial states and horizons of the phase portraits."""
    result = {}
    for name, params, spread, stop, text in (
        ("zd1", zd1_params(), ZD1_SPREAD, ZD1_STOP, "ZD1: b_f = 0, link-1 CoM on its joint"),
        ("zd2", zd2_params(), ZD2_SPREAD, ZD2_STOP, "ZD2: nominal vehicle"),
    ):
        starts = initial_states(pose, Vehicle(params), *spread)
        result[name] = Case(name, text, params, starts, stop)
    return result
