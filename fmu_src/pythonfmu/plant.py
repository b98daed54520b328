"""Plant slave: an adapter over the library's sampled plant (:func:`omnimav_fmu.sampled.sampled_plant`).

Outputs are the state (q, q') and depend on no input. At ``doStep(t, h)`` the inputs as set
are held over [t, t + h] (negative thrusts clamped at 0, counted in ``clamp_count``) and the
state is advanced with ``ceil(h / max_step)`` equal RK4 sub-steps: the C of the compiled kernels
(the native plant's code), or the library's Python where none is compiled.
"""
from __future__ import annotations

from functools import lru_cache
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from . import library
from .library import DESCRIPTIONS, SCALAR_PARAMETERS, UNITS, ModelConfig, Vehicle, VehicleParams, names
from .runtime import TableSlave, Var

#: Default longest RK4 sub-step [s] (error vs sub-step: fmu_src/README.md).
DEFAULT_MAX_STEP = 1e-3

def _input_description(name: str, config: ModelConfig) -> tuple[str, str]:
    if name.startswith("f["):
        return f"Thrust of propeller {name[2:-1]} (negative commands are clamped at 0)", "N"
    if name == "u_Ns":
        return ("Thrust of link N's coupled-rotor module, the sum of its two rotors (negative commands are clamped at 0)"
                if config.option == 2 else "Thrust of link N's propeller (negative commands are clamped at 0)"), "N"
    if name == "u_Nd":
        return "Thrust difference of link N's two rotors, giving the torque a11*u_Nd on link N", "N"
    return "Commanded acceleration of the servo joint N (ideal servo: theta_N'' = tau_a)", "rad/s2"


_STATE_TEXT = {
    "x": ("Horizontal position of the body's centre of mass", "m"),
    "y": ("Vertical position of the body's centre of mass (y up)", "m"),
    "phi": ("Body angle, counter-clockwise", "rad"),
    "vx": ("Horizontal velocity of the body's centre of mass", "m/s"),
    "vy": ("Vertical velocity of the body's centre of mass", "m/s"),
    "omega": ("Body angular velocity", "rad/s"),
}


def _state_text(name: str) -> tuple[str, str]:
    if name in _STATE_TEXT:
        return _STATE_TEXT[name]
    index = name[name.index("[") + 1:-1]
    if name.startswith("theta_dot["):
        return f"Angular velocity of joint {index} relative to the body", "rad/s"
    return f"Angle of joint {index} relative to the body, counter-clockwise", "rad"


@lru_cache(maxsize=None)
def plant_variables(config: ModelConfig) -> tuple[Var, ...]:
    """Variable table of the plant FMU of ``config`` (DESIGN.md section 6)."""
    defaults = VehicleParams(config.vehicle_type, config.n_links, config.option)
    vehicle_start = Vehicle(defaults).hover_inputs()
    table: list[Var] = []
    for name in SCALAR_PARAMETERS:
        table.append(Var(name, "parameter", DESCRIPTIONS[name], getattr(defaults, name), UNITS[name]))
    table.append(Var("max_step", "parameter", "Longest internal RK4 sub-step; a communication step h is split "
                     "into ceil(h/max_step) equal sub-steps", DEFAULT_MAX_STEP, "s"))
    q0, _, _ = Vehicle(defaults).equilibrium(0.0, 0.0, 0.0)
    for name, value in zip(config.state_names(), [*q0, *np.zeros(config.n_q)]):
        text, unit = _state_text(name)
        table.append(Var(names.start_parameter(name), "parameter", f"Initial value of {name}: {text[0].lower()}{text[1:]}",
                         float(value), unit))
    for name, value in zip(config.input_names(), vehicle_start):
        text, unit = _input_description(name, config)
        table.append(Var(name, "input", text, float(value), unit))
    table += [
        Var(name, "input", f"Disturbance added to the {text} acceleration of the body", 0.0, unit)
        for name, text, unit in zip(names.DISTURBANCES, ("horizontal", "vertical", "angular"), ("m/s2", "m/s2", "rad/s2"))
    ]
    for name in config.state_names():
        text, unit = _state_text(name)
        table.append(Var(name, "output", text, unit=unit, initial_from=(names.start_parameter(name),)))
    table.append(Var("clamp_count", "output", "Number of (communication step, thrust input) pairs whose negative "
                     "thrust command was clamped to 0", 0, type="Integer"))
    return tuple(table)


_DERIVATIVE_UNITS = {"m": "m/s", "m/s": "m/s2", "rad": "rad/s", "rad/s": "rad/s2"}


@lru_cache(maxsize=None)
def derivative_variables(config: ModelConfig) -> tuple[Var, ...]:
    """The state derivatives ``der(x)`` ... ``der(theta_dot[N])`` the native plant FMUs add after
    :func:`plant_variables` for Model Exchange, in state order x = (q, q').

    ``der(q_i)`` is ``q'_i``; ``der(q'_i)`` is the acceleration from the compiled kernels at the
    state and inputs now (negative thrusts clamped at 0, disturbances added). The PythonFMU plant
    FMUs are co-simulation only and do not have them.
    """
    states = config.state_names()
    inputs = (*config.input_names(), *names.DISTURBANCES)
    # the dynamics do not depend on the position (x, y) of the vehicle: gravity is uniform
    acceleration_knowns = (*(n for n in states if n not in names.POSE[:2]), *inputs)
    acceleration_start = (*SCALAR_PARAMETERS,
                          *(names.start_parameter(n) for n in acceleration_knowns if n in states))
    table: list[Var] = []
    for i, name in enumerate(states):
        unit = _state_text(name)[1]
        if i < config.n_q:
            velocity = states[config.n_q + i]
            table.append(Var(names.derivative(name), "local", f"Time derivative of {name} (equals {velocity})",
                             unit=_DERIVATIVE_UNITS[unit], depends_on=(velocity,),
                             initial_from=(names.start_parameter(velocity),), derivative=name))
        else:
            table.append(Var(names.derivative(name), "local", f"Time derivative of {name}: the vehicle model's "
                             "acceleration at the state and inputs now (negative thrusts clamped at 0)",
                             unit=_DERIVATIVE_UNITS[unit], depends_on=acceleration_knowns,
                             initial_from=(*acceleration_start, *inputs), derivative=name))
    return tuple(table)


class PlantSlave(TableSlave):
    """Plant FMU of the configuration (VEHICLE_TYPE, N_LINKS, OPTION) set by the slave script."""

    VEHICLE_TYPE: ClassVar[int] = 2
    N_LINKS: ClassVar[int] = 2
    OPTION: ClassVar[int] = 2

    @classmethod
    def config(cls) -> ModelConfig:
        """This FMU's model structure."""
        return ModelConfig(cls.VEHICLE_TYPE, cls.N_LINKS, cls.OPTION)

    @classmethod
    def variables(cls) -> tuple[Var, ...]:
        return plant_variables(cls.config())

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        config = self.config()
        self.state_names = config.state_names()
        self.input_names = config.input_names()
        self.plant = None  # the sampled plant, once initialised

    def initialize(self) -> None:
        self.plant = library.sampled_plant(self.config(), {name: self.values[name] for name in SCALAR_PARAMETERS},
                                           self.values["max_step"],
                                           [self.values[names.start_parameter(n)] for n in self.state_names])

    def output(self, name: str) -> Any:
        return self.output_reader(name)()

    def output_reader(self, name: str) -> Callable[[], Any]:
        if name == "clamp_count":
            return lambda: 0 if self.plant is None else self.plant.clamp_count
        index, start = self.config().state_names().index(name), names.start_parameter(name)
        return lambda: self.values[start] if self.plant is None else float(self.plant.x[index])

    def step(self, t: float, h: float) -> bool:
        return self.report(*self.plant.step([self.values[n] for n in self.input_names],
                                             [self.values[n] for n in names.DISTURBANCES], t, h))

    def internal_state(self) -> dict[str, Any]:
        return {"x": None, "clamp_count": 0, "clamped": 0} if self.plant is None else self.plant.snapshot()

    def restore_internal_state(self, state: dict[str, Any]) -> None:
        if self.initialized and self.plant is None:  # a state restored into a fresh instance
            self.initialize()
        if state["x"] is None:
            self.plant = None
            return
        x = np.array(state["x"], dtype=float)
        if x.shape != (len(self.state_names),) or not np.all(np.isfinite(x)):
            raise ValueError(f"the plant state in the FMU state is {state['x']!r}, not {len(self.state_names)} finite numbers")
        if self.plant is None:
            self.initialize()
        self.plant.restore(x, int(state["clamp_count"]), int(state["clamped"]))
