"""Fixed-order integration of the plant over one communication step.

The plant FMU and the in-process sampled-data loop both call :func:`advance`, so that the two
agree to round-off: classical 4th-order Runge–Kutta with ``ceil(h / max_step)`` equal
sub-steps and the inputs held constant over the step (FMI's piecewise-constant inputs).
"""
from __future__ import annotations

import math

import numpy as np

from .limits import MAX_SUBSTEPS, SUBSTEP_TOLERANCE
from .vehicle import ArrayLike, Vehicle


def substeps(h: float, max_step: float) -> int:
    """Number of equal RK4 sub-steps for a step ``h`` with sub-steps no longer than ``max_step``."""
    if not (math.isfinite(h) and h > 0):
        raise ValueError(f"communication step h must be finite and > 0, got {h!r}")
    if not (math.isfinite(max_step) and max_step > 0):
        raise ValueError(f"max_step must be finite and > 0, got {max_step!r}")
    n = max(1, math.ceil(h / max_step - SUBSTEP_TOLERANCE))
    if n > MAX_SUBSTEPS:
        raise ValueError(f"a step h = {h!r} s with max_step = {max_step!r} s needs {n} RK4 sub-steps; "
                         f"at most {MAX_SUBSTEPS} are allowed (raise max_step or shorten the step)")
    return n


def advance(vehicle: Vehicle, x: ArrayLike, u: ArrayLike, d: ArrayLike, h: float, max_step: float) -> np.ndarray:
    """State after a step ``h`` from ``x`` with inputs ``u`` and disturbance ``d`` held.

    Parameters
    ----------
    vehicle
        The plant model.
    x
        State (q, q') at the start of the step.
    u, d
        Plant inputs and pose acceleration disturbance, constant over the step.
    h
        Step length [s].
    max_step
        Longest RK4 sub-step [s].
    """
    n = substeps(h, max_step)
    if vehicle.compiled is not None:
        return vehicle.compiled.advance(x, u, d, h, n)
    return python_advance(vehicle, x, u, d, h, n)


def python_advance(vehicle: Vehicle, x: ArrayLike, u: ArrayLike, d: ArrayLike, h: float, n: int) -> np.ndarray:
    """:func:`advance` with ``n`` sub-steps on the pure-Python path (the reference for the C one)."""
    dt = h / n
    f = vehicle.state_derivative
    x = np.array(x, dtype=float)
    for _ in range(n):
        k1 = f(x, u, d)
        k2 = f(x + 0.5 * dt * k1, u, d)
        k3 = f(x + 0.5 * dt * k2, u, d)
        k4 = f(x + dt * k3, u, d)
        x = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x
