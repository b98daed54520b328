"""Reference slave: an adapter over the library's pose reference with derivatives up to order 4
(:func:`omnimav_fmu.sampled.sampled_reference`: the C of the compiled kernels, the native
reference's code, or the library's Python where none is compiled).

Outputs depend on time only: after ``doStep(t, h)`` they are the reference at t + h (before the
first step, at the start time).
"""
from __future__ import annotations

import math
from dataclasses import fields
from collections.abc import Callable
from functools import lru_cache
from typing import Any


from .signals import reference_signals
from . import library
from .library import Reference
from .runtime import ALL_PARAMETERS, TableSlave, Var

_PARAMETERS: dict[str, tuple[str, str]] = {
    "mode": ("", "Reference: 0 set-point, 1 circle (phi_ref = 0), 2 circle with phi_ref = phi_amplitude*sin(phi_rate*t)"),
    "x_target": ("m", "Set-point x (mode 0)"),
    "y_target": ("m", "Set-point y (mode 0)"),
    "phi_target": ("rad", "Set-point body angle (mode 0)"),
    "radius": ("m", "Circle radius (modes 1, 2)"),
    "x_center": ("m", "Circle centre x (modes 1, 2)"),
    "y_center": ("m", "Circle centre y (modes 1, 2)"),
    "rate": ("rad/s", "Angular rate of the point on the circle, theta(t) = rate*t (modes 1, 2)"),
    "phi_amplitude": ("rad", "Amplitude of the sinusoidal body-angle reference (mode 2)"),
    "phi_rate": ("rad/s", "Angular frequency of the sinusoidal body-angle reference (mode 2)"),
}


@lru_cache(maxsize=None)
def reference_variables() -> tuple[Var, ...]:
    """Variable table of the reference FMU (DESIGN.md section 6)."""
    defaults = Reference()
    table = []
    for f in fields(Reference):
        unit, text = _PARAMETERS[f.name]
        value = getattr(defaults, f.name)
        table.append(Var(f.name, "parameter", text, value, unit, type="Integer" if f.name == "mode" else "Real"))
    table += [Var(name, "output", text, unit=unit, initial_from=ALL_PARAMETERS) for name, unit, text in reference_signals()]
    return tuple(table)


class ReferenceSlave(TableSlave):
    """Reference FMU."""

    @classmethod
    def variables(cls) -> tuple[Var, ...]:
        return reference_variables()

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.reference = None  # the sampled reference, once initialised
        self.cached: tuple[float, list[float]] | None = None

    def _build(self):
        return library.sampled_reference(self.values)

    def initialize(self) -> None:
        self.reference = self._build()
        self.cached = None

    def changed(self, name: str) -> None:
        self.cached = None

    def output(self, name: str) -> Any:
        return self.output_reader(name)()

    def output_reader(self, name: str) -> Callable[[], Any]:
        index = [v.name for v in self.variables() if v.causality == "output"].index(name)

        def read() -> float:
            if self.cached is None or self.cached[0] != self.time:
                reference = self.reference if self.reference is not None else self._build()
                self.cached = (self.time, reference.evaluate(self.time).ravel().tolist())
            return self.cached[1][index]

        return read

    def step(self, t: float, h: float) -> bool:
        if not math.isfinite(t + h):
            self.error(f"time {t + h!r} is not finite")
            return False
        return True
