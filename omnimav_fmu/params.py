"""Vehicle parameters (DESIGN.md section 3: the paper's Table I) and their validation."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from .config import SCALAR_PARAMETERS, ModelConfig

#: Parameters the robustness study perturbs (paper section V-B); ``b_f`` is the table's "b_2".
PERTURBABLE: tuple[str, ...] = ("a", "c", "m_p", "m_b", "b_f", "I_p", "I_b")

#: SI unit of every scalar parameter, for documentation and the FMUs' modelDescription.xml.
UNITS: dict[str, str] = {
    "m_b": "kg", "m_p": "kg", "I_b": "kg.m2", "I_p": "kg.m2", "a": "m", "b": "m", "c": "m",
    "a11": "m", "b_f": "N.m.s/rad", "g": "m/s2",
}

DESCRIPTIONS: dict[str, str] = {
    "m_b": "Mass of the main body",
    "m_p": "Mass of each propeller link",
    "I_b": "Moment of inertia of the main body about its CoM",
    "I_p": "Moment of inertia of each propeller link about its CoM",
    "a": "Distance from the body CoM to each joint",
    "b": "Distance from each joint to its propeller",
    "c": "Distance from each passive joint to its link's CoM (opposite the propeller)",
    "a11": "Half the distance between the two rotors of the coupled-rotor module",
    "b_f": "Viscous friction coefficient of the passive joints",
    "g": "Gravitational acceleration",
}

_POSITIVE = ("m_b", "m_p", "I_b", "I_p", "a", "b", "c", "a11", "g")


@dataclass(frozen=True)
class VehicleParams:
    """Structure and physical parameters of one vehicle.

    Defaults: Type 2, N = 2, option 2 (coupled rotor), the paper's Table I
    (m_tot = m_b + N*m_p = 9 kg; the paper's text says 10 kg, Table I is used throughout).

    Parameters
    ----------
    vehicle_type, n_links, option
        See :class:`~omnimav_fmu.config.ModelConfig`.
    a, b, c
        Body-CoM-to-joint, joint-to-propeller and joint-to-link-CoM distances [m].
    m_b, m_p
        Body and link masses [kg].
    I_b, I_p
        Body and link inertias about their own CoM [kg m^2].
    b_f
        Viscous friction of the passive joints [N m s/rad].
    a11
        Half distance between the coupled rotors [m].
    g
        Gravity [m/s^2].
    gamma
        Joint placement angles gamma_i on the body [rad]; default 2*pi*(i-1)/N.
    theta_l
        Constant link offsets theta_l,i [rad]; default 0.
    """

    vehicle_type: int = 2
    n_links: int = 2
    option: int = 2
    a: float = 0.5
    b: float = 0.5
    c: float = 0.5
    m_b: float = 5.0
    m_p: float = 2.0
    I_b: float = 9.5e-3
    I_p: float = 1.86e-3
    b_f: float = 0.9
    a11: float = 0.1
    g: float = 9.81
    gamma: tuple[float, ...] | None = field(default=None)
    theta_l: tuple[float, ...] | None = field(default=None)

    def __post_init__(self) -> None:
        config = ModelConfig(self.vehicle_type, self.n_links, self.option)
        object.__setattr__(self, "option", config.option)
        for name in SCALAR_PARAMETERS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ValueError(f"parameter {name} must be a real number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"parameter {name} must be finite, got {value!r}")
            if name in _POSITIVE and value <= 0:
                raise ValueError(f"parameter {name} must be > 0, got {value!r}")
            if name == "b_f" and value < 0:
                raise ValueError(f"parameter b_f must be >= 0, got {value!r}")
            object.__setattr__(self, name, float(value))
        n = self.n_links
        default_gamma = tuple(2 * math.pi * i / n for i in range(n))
        for name, default in (("gamma", default_gamma), ("theta_l", (0.0,) * n)):
            value = getattr(self, name)
            value = default if value is None else tuple(float(v) for v in value)
            if len(value) != n:
                raise ValueError(f"parameter {name} must have N = {n} entries, got {len(value)}")
            if not all(math.isfinite(v) for v in value):
                raise ValueError(f"parameter {name} must be finite, got {value!r}")
            object.__setattr__(self, name, value)

    @property
    def config(self) -> ModelConfig:
        """The structural part of these parameters."""
        return ModelConfig(self.vehicle_type, self.n_links, self.option)

    @property
    def m_tot(self) -> float:
        """Total mass m_b + N*m_p [kg]."""
        return self.m_b + self.n_links * self.m_p

    def vector(self) -> np.ndarray:
        """Kernel parameter vector (SCALAR_PARAMETERS, gamma_i, theta_l_i)."""
        return np.array([getattr(self, n) for n in SCALAR_PARAMETERS] + list(self.gamma) + list(self.theta_l))

    def with_values(self, **values: float) -> "VehicleParams":
        """Copy with some fields replaced (validated like the constructor)."""
        unknown = set(values) - {f.name for f in fields(self)}
        if unknown:
            raise ValueError(f"unknown vehicle parameter(s): {', '.join(sorted(unknown))}")
        return replace(self, **values)

    def perturbed(self, **deltas: float) -> "VehicleParams":
        """Copy with delta_p = (1 + Delta_p) * p for each given parameter.

        Parameters
        ----------
        **deltas
            Relative perturbation Delta_p per parameter name, e.g. ``perturbed(m_b=-0.02)``.
        """
        for name, delta in deltas.items():
            if name not in SCALAR_PARAMETERS:
                raise ValueError(f"cannot perturb unknown parameter {name!r}")
            if not math.isfinite(delta):
                raise ValueError(f"perturbation of {name} must be finite, got {delta!r}")
        return self.with_values(**{name: (1.0 + d) * getattr(self, name) for name, d in deltas.items()})
