"""Controller slave: an adapter over the library's sampled controller (Type 2, N = 2;
:func:`omnimav_fmu.sampled.sampled_controller`: the C of the compiled kernels, the native
controller's code, or the library's Python where none is compiled).

Exchange semantics (fmu_src/README.md): at ``doStep(t, h)`` the controller uses its inputs as
set (plant state and reference at t), computes w = (v_1, v_2, u_Nd | tau_a) and advances its
compensator state z = (u_1, u_Ns, u_1', u_Ns') over h with w held. ``f[1] = z_1`` and
``u_Ns = z_2`` are state outputs (no input dependency); the third output (u_Nd or tau_a),
``condition`` and ``singular`` are algebraic: computed from the inputs currently set and the
current z, whenever an input changes.

With ``integral_action`` the law also integrates the pose errors (omnimav_fmu.controller): the
integrator state sigma starts bumpless at initialisation, advances with z at each doStep (frozen
while the law is singular or a thrust command is negative) and is part of the FMU state.
"""
from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
from typing import Any, ClassVar

import numpy as np

from . import library
from .library import (
    DEFAULT_INTEGRAL_POLE, DEFAULT_POLES, DESCRIPTIONS, SCALAR_PARAMETERS, UNITS, ModelConfig,
    VehicleParams, names,
)
from .plant import plant_variables
from .signals import reference_signals
from .runtime import ALL_PARAMETERS, ModelFailure, TableSlave, Var

#: Where D is singular, for the ``singular`` output's description. Option 1's D (the servo's
#: reaction torque treated like u_Nd's, see omnimav_fmu.controller) is regular where cos(theta_1)
#: or u_Ns vanishes alone (1/cond 0.006 and 0.004 measured at hover) and singular e.g. with both
#: links horizontal.
_SINGULAR_SET = {2: "cos(theta_1) -> 0 or u_Ns -> 0",
                 1: "for the servo option not where cos(theta_1) or u_Ns vanishes alone; e.g. both links horizontal"}

@lru_cache(maxsize=None)
def controller_variables(option: int) -> tuple[Var, ...]:
    """Variable table of the controller FMU for plant option ``option`` (DESIGN.md section 6)."""
    config = ModelConfig(2, 2, option)
    defaults = VehicleParams(2, 2, option)
    plant = {v.name: v for v in plant_variables(config)}
    table = [Var(name, "parameter", f"Controller's nominal model: {DESCRIPTIONS[name][0].lower()}{DESCRIPTIONS[name][1:]}",
                 getattr(defaults, name), UNITS[name]) for name in SCALAR_PARAMETERS]
    table += [Var(name, "parameter", f"Pole {i} of each pose error's 4th-order dynamics (real, < 0)",
                  float(p), "1/s") for i, (name, p) in enumerate(zip(names.pole_names(), DEFAULT_POLES), start=1)]
    table += [
        Var(names.INTEGRAL_ACTION, "parameter", "Integral action (beyond the paper): add the integral of each pose "
            "error to its error dynamics (5th-order chains with pole[1..4] and integral_pole); false: the paper's law",
            False, type="Boolean"),
        Var(names.INTEGRAL_POLE, "parameter", "Pole of each pose error's integral mode with integral action (real, < 0)",
            float(DEFAULT_INTEGRAL_POLE), "1/s"),
    ]
    states = config.state_names()
    for name in states:
        table.append(Var(name, "input", f"Plant output {name}: {plant[name].description[0].lower()}"
                         f"{plant[name].description[1:]}", plant[names.start_parameter(name)].start, plant[name].unit))
    refs = reference_signals()
    for name, unit, text in refs:
        table.append(Var(name, "input", text, 0.0, unit))
    all_inputs = (*states, *(r[0] for r in refs))
    inputs = config.input_names()
    # z starts consistent with the plant state and reference set during initialisation
    start = (*SCALAR_PARAMETERS, *all_inputs)
    table += [
        Var(inputs[0], "output", "Thrust command of propeller 1: compensator state z_1 (starts consistent with the "
            "plant state and reference set during initialisation: the hover thrust at an equilibrium)", unit="N",
            initial_from=start),
        Var(inputs[1], "output", "Thrust command of link 2's module: compensator state z_2 (starts like f[1])",
            unit="N", initial_from=start),
    ]
    if option == 2:
        table.append(Var("u_Nd", "output", "Rotor thrust difference command of link 2 (algebraic: from the inputs now)",
                         unit="N", depends_on=all_inputs, initial_from=ALL_PARAMETERS))
    else:
        table.append(Var("tau_a", "output", "Servo acceleration command of joint 2 (algebraic: from the inputs now)",
                         unit="rad/s2", depends_on=all_inputs, initial_from=ALL_PARAMETERS))
    table += [
        Var("condition", "output", "Reciprocal condition number of the decoupling matrix D, columns scaled by "
            "their norms at the nominal hover (0.18 at hover, 0 singular; below 1e-3: singular)", depends_on=states, initial_from=ALL_PARAMETERS),
        Var("singular", "output", f"True when D is (numerically) singular ({_SINGULAR_SET[option]}), or the "
            "state crossed that set since the last step (det D changed sign); the controller then logs a warning "
            "(and, when D is singular, applies a bounded least-squares law)", False, type="Boolean",
            depends_on=states, initial_from=ALL_PARAMETERS),
    ]
    return tuple(table)


class ControllerSlave(TableSlave):
    """Controller FMU for the plant option OPTION set by the slave script."""

    OPTION: ClassVar[int] = 2

    @classmethod
    def variables(cls) -> tuple[Var, ...]:
        return controller_variables(cls.OPTION)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        config = ModelConfig(2, 2, self.OPTION)
        self.state_names = config.state_names()
        self.reference_names = names.reference_names()
        self.output_names = config.input_names()
        self.controller = None  # the sampled controller, once initialised
        self._provisional = None  # before initialisation: the one of the parameters and inputs as set

    def _build(self):
        """The sampled controller of the parameters as set (ValueError naming an invalid one)."""
        return library.sampled_controller(self.OPTION, {n: self.values[n] for n in SCALAR_PARAMETERS},
                                          [self.values[n] for n in names.pole_names()],
                                          bool(self.values[names.INTEGRAL_ACTION]), self.values[names.INTEGRAL_POLE])

    def initialize(self) -> None:
        """Build the controller; start it consistent with the inputs set during initialisation (plant
        state and reference at the start time): a bumpless start, the hover thrusts at an equilibrium."""
        controller = self._build()
        error = controller.start(self._plant_state(), self._reference())
        if error:
            raise ModelFailure(error)
        self.controller, self._provisional = controller, None

    def changed(self, name: str) -> None:
        if self.controller is not None:
            self.controller.invalidate()
        else:
            self._provisional = None

    def _current(self):
        """The controller once initialised; before, a provisional one of the parameters as set
        (built at the first read, kept until a value is set)."""
        if self.controller is not None:
            return self.controller
        if self._provisional is None:
            self._provisional = self._build()
        return self._provisional

    def _plant_state(self) -> np.ndarray:
        return np.array([self.values[n] for n in self.state_names])

    def _reference(self) -> np.ndarray:
        return np.array([self.values[n] for n in self.reference_names]).reshape(3, 5)

    def evaluation(self):
        """The law's output at the inputs now set and the current z (evaluated once per change;
        before initialisation, of a provisional controller of the parameters as set)."""
        controller = self._current()
        warning, error = controller.evaluate(self._plant_state(), self._reference(), self.time)
        if warning:
            # logged when first computed, so a master that reads `singular` can quote it
            self.warning(warning)
        if error:
            raise ModelFailure(error)
        return controller.out

    def output(self, name: str) -> Any:
        return self.output_reader(name)()

    def output_reader(self, name: str) -> Callable[[], Any]:
        outputs = ModelConfig(2, 2, self.OPTION).input_names()  # called while the table is registered
        if name in outputs[:2]:
            index = outputs.index(name)
            return lambda: float(self._current().z[index])
        if name == "condition":
            return lambda: float(self.evaluation().condition)
        if name == "singular":
            return lambda: bool(self.evaluation().singular)
        return lambda: float(self.evaluation().u[2])

    def step(self, t: float, h: float) -> bool:
        warning, error = self.controller.step(self._plant_state(), self._reference(), t, h)
        return self.report([warning] if warning else [], error)

    def internal_state(self) -> dict[str, Any]:
        return {"z": None} if self.controller is None else self.controller.snapshot()

    def restore_internal_state(self, state: dict[str, Any]) -> None:
        if state["z"] is None:
            self.controller = self._provisional = None
            return
        for key, size in (("z", 4), ("integral", 3)):
            values = np.array(state[key], dtype=float)
            if values.shape != (size,) or not np.all(np.isfinite(values)):
                raise ValueError(f"the {'compensator state z' if key == 'z' else 'integrator state'} in the FMU state "
                                 f"is {state[key]!r}, not {size} finite numbers")
        if self.controller is None:
            self.controller = self._build()
        self.controller.restore(state)
