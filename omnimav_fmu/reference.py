"""Pose references with derivatives up to the 4th order (DESIGN.md sections 6 and 7).

A reference returns, for a time t, the array ``Y`` of shape (3, 5): rows x, y, phi; column k
is the k-th time derivative (the controller needs y_ref'''' for exact tracking).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SET_POINT, CIRCLE, CIRCLE_ATTITUDE = 0, 1, 2


def _harmonic(amplitude: float, rate: float, t: float, phase: float) -> np.ndarray:
    """amplitude * sin(rate*t + phase) and its derivatives of order 0..4."""
    return np.array([amplitude * rate**k * math.sin(rate * t + phase + k * math.pi / 2) for k in range(5)])


@dataclass(frozen=True)
class Reference:
    """The reference generator's parameters (names as the Reference FMU's).

    Parameters
    ----------
    mode
        0 set-point (x_target, y_target, phi_target); 1 circle of ``radius`` about
        (x_center, y_center) at angular rate ``rate`` (theta(t) = rate*t) with phi_ref = 0;
        2 the same circle with phi_ref(t) = phi_amplitude * sin(phi_rate * t).
    """

    mode: int = SET_POINT
    x_target: float = 10.0
    y_target: float = 8.0
    phi_target: float = math.pi / 3
    radius: float = 1.0
    x_center: float = 5.0
    y_center: float = 5.0
    rate: float = 0.5
    phi_amplitude: float = math.radians(80.0)
    phi_rate: float = math.radians(30.0)

    def __post_init__(self) -> None:
        if self.mode not in (SET_POINT, CIRCLE, CIRCLE_ATTITUDE):
            raise ValueError(f"reference mode must be 0, 1 or 2, got {self.mode!r}")
        for name in ("x_target", "y_target", "phi_target", "radius", "x_center", "y_center", "rate",
                     "phi_amplitude", "phi_rate"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"reference parameter {name} must be finite, got {value!r}")
        if not self.radius > 0:
            raise ValueError(f"reference parameter radius must be > 0, got {self.radius!r}")

    def evaluate(self, t: float) -> np.ndarray:
        """Reference pose and its derivatives at time ``t``, shape (3, 5)."""
        Y = np.zeros((3, 5))
        if self.mode == SET_POINT:
            Y[:, 0] = (self.x_target, self.y_target, self.phi_target)
            return Y
        Y[0] = _harmonic(self.radius, self.rate, t, math.pi / 2)
        Y[1] = _harmonic(self.radius, self.rate, t, 0.0)
        Y[0, 0] += self.x_center
        Y[1, 0] += self.y_center
        if self.mode == CIRCLE_ATTITUDE:
            Y[2] = _harmonic(self.phi_amplitude, self.phi_rate, t, 0.0)
        return Y
