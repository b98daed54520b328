"""The FMUs' models as sampled-data components: the plant, the controller and the reference.

Each is what one FMU computes, without FMI: parameters checked once, a state, ``step(t, h)`` with
the inputs held, warnings and errors as messages that name the variable and the value. The
FMUs (``fmu_src/``) are adapters over these.

Each has two implementations with one interface, chosen by the factories :func:`sampled_plant`,
:func:`sampled_controller` and :func:`sampled_reference`:

* the C of the compiled kernels (``kernels/c/plant.c``, ``controller.c``, ``reference.c``, through
  :mod:`.kernels.models`): the one the PythonFMU slaves use wherever the kernels are compiled, and
  the one the native FMUs link;
* the Python classes of this module: the readable reference, used where no compiler exists, and
  the tests' oracle for the C.

Plant (:class:`SampledPlant`): at ``step(command, d, t, h)`` the commanded inputs are held over
[t, t + h], negative thrusts clamped at 0 and counted (a warning when a thrust's clamping episode
starts), and the state is advanced by :func:`.integrate.advance` (ceil(h / max_step) RK4 sub-steps);
a failed step keeps the state. Controller (:class:`SampledController`): at ``step(x, ref, t, h)``
it uses the plant state and reference at t, computes w and advances its compensator state z (and
with integral action sigma) over h with w held; the law at the inputs now set and z is evaluated
once per change (:meth:`~SampledController.invalidate` on a change), and a singular episode's
first evaluation gives a warning.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import fields
from typing import Any

import numpy as np

from .config import SCALAR_PARAMETERS, ModelConfig
from .controller import ControllerOutput, FeedbackLinearizingController
from .integrate import advance
from .kernels.compiled import load_library
from .limits import START_FAILURE
from .kernels.models import CompiledController, CompiledLaw, CompiledPlant, CompiledReference
from .params import VehicleParams
from .reference import Reference
from .vehicle import Vehicle


# ------------------------------------------------------------------------------------- plant
class SampledPlant:
    """The sampled plant in Python (the reference of ``kernels/c/plant.c``).

    Parameters
    ----------
    params
        The plant's parameters (checked by :class:`~.params.VehicleParams`).
    max_step
        Longest RK4 sub-step [s], finite and > 0.
    x0
        Initial state (q, q').
    """

    def __init__(self, params: VehicleParams, max_step: float, x0: Sequence[float]) -> None:
        if not (math.isfinite(max_step) and max_step > 0):
            raise ValueError(f"parameter max_step must be finite and > 0, got {max_step!r}")
        self.vehicle = Vehicle(params)
        self.max_step = max_step
        self.x = np.array(x0, dtype=float)
        self.clamp_count = 0
        #: Bit i set: thrust i was negative at the last step.
        self.clamped = 0
        config = params.config
        self._inputs = config.input_names()[: config.n_links]
        self._states = config.state_names()

    def restore(self, x: Sequence[float], clamp_count: int, clamped: int) -> None:
        """Set the state, the count and the clamp episode (an FMU state)."""
        self.x = np.array(x, dtype=float)
        self.clamp_count, self.clamped = int(clamp_count), int(clamped)

    def step(self, command: Sequence[float], d: Sequence[float], t: float, h: float) -> tuple[list[str], str]:
        """doStep(t, h): (warnings, error); error "" when the step succeeded (x then advanced)."""
        warnings, negative = [], 0
        for i, (name, value) in enumerate(zip(self._inputs, command)):
            if value < 0.0:
                negative |= 1 << i
                if not self.clamped & 1 << i:
                    warnings.append(f"input {name} = {value!r} N < 0 at t = {t!r} s: clamped to 0 "
                                    "(a propeller pushes one way; counted in clamp_count)")
        u, count = self.vehicle.clamp_thrusts(command)
        self.clamp_count += count
        self.clamped = negative
        try:
            x = advance(self.vehicle, self.x, u, d, h, self.max_step)
        except (ValueError, FloatingPointError, np.linalg.LinAlgError) as exc:
            return warnings, f"doStep({t!r}, {h!r}) failed: {exc}"
        if not np.all(np.isfinite(x)):
            bad = ", ".join(n for n, v in zip(self._states, x) if not math.isfinite(v))
            return warnings, f"state {bad} became non-finite in doStep({t!r}, {h!r}); state kept at t = {t!r}"
        self.x = x
        return warnings, ""

    def snapshot(self) -> dict[str, Any]:
        """The state as plain data (an FMU state): x, clamp_count, clamped."""
        return {"x": [float(v) for v in self.x], "clamp_count": self.clamp_count, "clamped": self.clamped}


def sampled_plant(config: ModelConfig, scalars: Mapping[str, float], max_step: float,
                  x0: Sequence[float]) -> SampledPlant | CompiledPlant:
    """The sampled plant of ``config`` (C where compiled); ValueError naming an invalid parameter."""
    library = load_library(config)
    if library is not None:
        return CompiledPlant(library, [scalars[n] for n in SCALAR_PARAMETERS], max_step, x0)
    params = VehicleParams(config.vehicle_type, config.n_links, config.option, **scalars)
    return SampledPlant(params, max_step, x0)


# -------------------------------------------------------------------------------- controller
class SampledController:
    """The sampled controller in Python (the reference of ``kernels/c/controller.c``).

    Parameters
    ----------
    law
        The control law (its Python methods are used, whatever its backend).
    """

    def __init__(self, law: FeedbackLinearizingController) -> None:
        self.law = law
        self.z = law.initial_state()
        self.integral = np.zeros(3)
        self.out: ControllerOutput | None = None  # the law at the inputs now set, None when not current
        self.was_singular = False
        self.previous: tuple[float, float, float] | None = None

    def start(self, x: Sequence[float], ref: np.ndarray) -> str:
        """Start at (x, ref): z consistent with them, sigma bumpless; the error, or ""."""
        try:
            self.z = self.law.consistent_state(x, ref)
            self.integral = (self.law.consistent_integral(x, self.z, ref) if self.law.integral_action
                             else np.zeros(3))
        except (FloatingPointError, np.linalg.LinAlgError):
            return START_FAILURE
        self.out, self.was_singular, self.previous = None, False, None
        return ""

    def invalidate(self) -> None:
        """An input changed: the next read evaluates the law again."""
        self.out = None

    def evaluate(self, x: Sequence[float], ref: np.ndarray, t: float) -> tuple[str, str]:
        """The law at (x, ref) and z into :attr:`out` unless current: (warning, error)."""
        if self.out is not None:
            return "", ""
        try:
            out = self.law.evaluate(x, self.z, ref, self.previous, self.integral)
        except FloatingPointError as exc:
            return "", str(exc)
        self.out, warning = out, ""
        if out.singular and not self.was_singular:
            warning = f"singular configuration at t = {t!r} s: {out.message}"
            self.was_singular = True
        return warning, ""

    def step(self, x: Sequence[float], ref: np.ndarray, t: float, h: float) -> tuple[str, str]:
        """doStep(t, h): evaluate, then advance z (and sigma) over h with w held: (warning, error)."""
        warning, error = self.evaluate(x, ref, t)
        if error:
            return warning, f"doStep({t!r}, {h!r}) failed: {error}"
        out = self.out
        self.was_singular, self.previous = out.singular, out.side
        if not np.all(np.isfinite(out.w)):
            return warning, f"control law gave non-finite w = [{', '.join(repr(float(v)) for v in out.w)}] at t = {t!r} s"
        self.z = self.law.advance(self.z, out.w, h)
        if self.law.integral_action:
            self.integral = self.law.advance_integral(self.integral, out, h)
        self.out = None
        return warning, ""

    def snapshot(self) -> dict[str, Any]:
        """The state as plain data (an FMU state): z, integral, was_singular, previous."""
        return {"z": [float(v) for v in self.z], "integral": [float(v) for v in self.integral],
                "was_singular": bool(self.was_singular),
                "previous": None if self.previous is None else [float(v) for v in self.previous]}

    def restore(self, state: Mapping[str, Any]) -> None:
        """Set the state of a :meth:`snapshot` (its values checked by the caller)."""
        self.z, self.integral = np.array(state["z"], dtype=float), np.array(state["integral"], dtype=float)
        self.was_singular = bool(state["was_singular"])
        self.previous = None if state["previous"] is None else tuple(float(v) for v in state["previous"])
        self.out = None


def sampled_controller(option: int, scalars: Mapping[str, float], poles: Sequence[float], integral_action: bool,
                       integral_pole: float) -> SampledController | CompiledController:
    """The controller FMU's sampled controller for plant ``option`` (C where compiled, else
    :func:`python_sampled_controller`).

    ValueError naming an invalid parameter: the vehicle's, a pole[i] >= 0, an integral_pole >= 0, a
    nominal model without a usable decoupling matrix at hover.
    """
    library = load_library(ModelConfig(2, 2, option))
    if library is not None:
        return CompiledController(CompiledLaw.from_poles(library, [scalars[n] for n in SCALAR_PARAMETERS], poles,
                                                         integral_action, integral_pole))
    return python_sampled_controller(option, scalars, poles, integral_action, integral_pole)


def python_sampled_controller(option: int, scalars: Mapping[str, float], poles: Sequence[float],
                              integral_action: bool, integral_pole: float) -> SampledController:
    """:func:`sampled_controller` in Python, with the same checks (the reference of ``law_setup``)."""
    params = VehicleParams(2, 2, option, **scalars)
    for i, pole in enumerate(poles, start=1):
        if not pole < 0:
            raise ValueError(f"parameter pole[{i}] must be < 0 (stable error dynamics), got {pole!r}")
    if not integral_pole < 0:
        raise ValueError(f"parameter integral_pole must be < 0 (a stable integral mode), got {integral_pole!r}")
    law = FeedbackLinearizingController(params, poles, integral_pole if integral_action else None, law_in_c=False)
    return SampledController(law)


# --------------------------------------------------------------------------------- reference
#: The reference's parameters in the order the C takes them.
REFERENCE_PARAMETERS: tuple[str, ...] = tuple(f.name for f in fields(Reference))


def sampled_reference(values: Mapping[str, Any]) -> Reference | CompiledReference:
    """The pose reference of ``values`` (C where compiled); ValueError naming an invalid parameter."""
    library = load_library(ModelConfig())
    if library is not None:
        return CompiledReference(library, [float(values[n]) for n in REFERENCE_PARAMETERS])
    return Reference(**{n: values[n] for n in REFERENCE_PARAMETERS})
