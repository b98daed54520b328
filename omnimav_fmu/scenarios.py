"""The paper's scenarios (section V; DESIGN.md section 7): one definition for every master.

A scenario is a reference, the plant's initial state and a stop time. The co-simulation
master turns them into FMU start values; the in-process loops use them directly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .reference import CIRCLE, CIRCLE_ATTITUDE, SET_POINT, Reference
from .vehicle import Vehicle

#: Seed of Sim 2's random initial state (reproducible).
SIM2_SEED = 2

#: Standard deviations of Sim 2's random offsets from the target equilibrium:
#: position [m], angles [rad], linear velocities [m/s], angular velocities [rad/s].
SIM2_SPREAD = {"position": 0.2, "angle": 0.1, "velocity": 0.1, "rate": 0.1}


@dataclass(frozen=True)
class Scenario:
    """One of the paper's simulations.

    Attributes
    ----------
    name
        CLI name (``sim1``, ``sim2``, ``circle``, ``circle-attitude``).
    description
        One line for summaries.
    reference
        The reference generator's parameters.
    x0
        The plant's initial state (q, q') for Type 2, N = 2.
    stop_time
        Default horizon [s].
    """

    name: str
    description: str
    reference: Reference
    x0: np.ndarray
    stop_time: float


def _hover_state(vehicle: Vehicle, x: float, y: float, phi: float) -> np.ndarray:
    q, qd, _ = vehicle.equilibrium(x, y, phi)
    return np.concatenate((q, qd))


def sim2_initial_state(vehicle: Vehicle, seed: int = SIM2_SEED) -> np.ndarray:
    """Sim 2's random state near the target equilibrium (10 m, 8 m, 60 deg), seeded."""
    rng = np.random.default_rng(seed)
    x = _hover_state(vehicle, 10.0, 8.0, math.pi / 3)
    n = vehicle.n_q
    spread = np.concatenate((
        [SIM2_SPREAD["position"]] * 2, [SIM2_SPREAD["angle"]] * (n - 2),
        [SIM2_SPREAD["velocity"]] * 2, [SIM2_SPREAD["rate"]] * (n - 2),
    ))
    return x + spread * rng.standard_normal(2 * n)


def scenarios(vehicle: Vehicle | None = None) -> dict[str, Scenario]:
    """All scenarios by name, with initial states for ``vehicle`` (default: nominal Type 2)."""
    vehicle = vehicle if vehicle is not None else Vehicle()
    circle_start = _hover_state(vehicle, 6.0, 5.0, 0.0)  # on the circle at theta = 0, hovering
    return {
        "sim1": Scenario("sim1", "Sim 1: hover at the origin to (10 m, 8 m, 60 deg)",
                         Reference(mode=SET_POINT), _hover_state(vehicle, 0.0, 0.0, 0.0), 20.0),
        "sim2": Scenario("sim2", "Sim 2: random state near (10 m, 8 m, 60 deg) to that pose",
                         Reference(mode=SET_POINT), sim2_initial_state(vehicle), 20.0),
        "circle": Scenario("circle", "Circle r = 1 m about (5, 5), theta = 0.5 t, phi_ref = 0",
                           Reference(mode=CIRCLE), circle_start, 30.0),
        "circle-attitude": Scenario("circle-attitude", "Circle with phi_ref = 80 deg sin(30 deg/s t)",
                                    Reference(mode=CIRCLE_ATTITUDE), circle_start, 30.0),
    }
