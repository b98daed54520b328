"""The models' C (omnimav_fmu/kernels/c/: law.c, controller.c, plant.c, reference.c), which the
library's compiled path, the PythonFMU slaves and the native FMUs all run, against the readable
Python of the library (the oracle), for plant options 2 and 1.

Both sides run over the same compiled dynamics (the oracle is FeedbackLinearizingController with
``law_in_c=False``): the pure-Python kernels round D differently and fail a non-finite state in
another way. Numbers agree to round-off; a message is compared by its content: the quantity it
names and the value, not its bytes.
"""
from __future__ import annotations

import math
import re
from collections.abc import Sequence

import numpy as np
import pytest

from omnimav_fmu.config import SCALAR_PARAMETERS, ModelConfig
from omnimav_fmu.controller import (
    DEFAULT_INTEGRAL_POLE,
    DEFAULT_POLES,
    ControllerOutput,
    FeedbackLinearizingController,
    design_gains,
)
from omnimav_fmu.kernels.compiled import load_library
from omnimav_fmu.kernels.models import CompiledPlant
from omnimav_fmu.params import VehicleParams
from omnimav_fmu.reference import Reference
from omnimav_fmu.sampled import (
    REFERENCE_PARAMETERS,
    SampledController,
    SampledPlant,
    python_sampled_controller,
    sampled_controller,
    sampled_plant,
    sampled_reference,
)
from omnimav_fmu.vehicle import Vehicle

#: Relative agreement asked of every computed quantity (both sides round differently).
RTOL = 1e-10

pytestmark = pytest.mark.skipif(load_library(ModelConfig()) is None,
                                reason="no compiled backend here (no C compiler, or OMNIMAV_BACKEND=python)")


@pytest.fixture(params=[2, 1], ids=["option2", "option1"])
def option(request: pytest.FixtureRequest) -> int:
    return request.param


def pair(option: int, integral_pole: float | None = None, **changes: float
         ) -> tuple[FeedbackLinearizingController, FeedbackLinearizingController]:
    """(the C law, the Python law) of the same nominal model."""
    params = VehicleParams(option=option, **changes)
    c = FeedbackLinearizingController(params, integral_pole=integral_pole)
    assert c.compiled is not None
    return c, FeedbackLinearizingController(params, integral_pole=integral_pole, law_in_c=False)


def scalars_of(params: VehicleParams, **changes: float) -> dict[str, float]:
    return {name: changes.get(name, getattr(params, name)) for name in SCALAR_PARAMETERS}


def numbers_in(message: str) -> set[str]:
    """The numbers a message names, normalised ("-1" and "-1.0" alike; "nan", "inf")."""
    found = set()
    for token in re.findall(r"[-+]?(?:\d+\.?\d*(?:e[-+]?\d+)?|inf|nan)", message):
        try:
            found.add(repr(float(token)))
        except ValueError:
            pass
    return found


def assert_same_content(c_message: str, python_message: str, *names: str) -> None:
    """Both messages name each of ``names`` and the same numbers (what a reader needs from them)."""
    assert c_message and python_message
    for name in names:
        assert name in c_message and name in python_message, (c_message, python_message)
    assert numbers_in(c_message) == numbers_in(python_message), (c_message, python_message)


def assert_close(actual: Sequence[float], expected: Sequence[float], rtol: float = RTOL) -> None:
    """|actual - expected| <= rtol * max |expected|, elementwise (exact where expected is all zero)."""
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    np.testing.assert_allclose(actual, expected, rtol=0.0, atol=rtol * np.abs(expected).max())


def assert_same_output(actual: ControllerOutput, expected: ControllerOutput, condition_rtol: float = RTOL) -> None:
    """One evaluation of both laws agrees: numbers to round-off, the flag and side exactly, the message's content."""
    assert_close(actual.u, expected.u)
    assert_close(actual.w, expected.w)
    assert_close(actual.output_derivatives, expected.output_derivatives)
    np.testing.assert_array_equal(actual.errors, expected.errors)
    assert actual.condition == pytest.approx(expected.condition, rel=condition_rtol, abs=0.0)
    assert actual.singular == expected.singular and actual.side == expected.side
    if expected.message:
        assert_same_content(actual.message, expected.message,
                            *(n for n in ("u_Ns", "cos(theta_1)", "det D", "1/cond") if n in expected.message))
    else:
        assert actual.message == ""


def random_sample(controller: FeedbackLinearizingController,
                  rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, z, ref) near the operating envelope: O(1) positions and rates, |phi| < 1.2, links near
    vertical (theta_i = -phi + noise), thrusts around hover, a random reference (3, 5)."""
    phi = rng.uniform(-1.2, 1.2)
    q = np.concatenate((rng.standard_normal(2), [phi], -phi + 0.3 * rng.standard_normal(2)))
    x = np.concatenate((q, rng.standard_normal(5)))
    z = controller.initial_state() + np.array([3.0, 3.0, 1.0, 1.0]) * rng.standard_normal(4)
    return x, z, rng.standard_normal((3, 5))


def equilibrium_sample(controller: FeedbackLinearizingController, pose: Sequence[float],
                       thetas: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, z, ref) at the equilibrium at ``pose`` (joint angles optionally moved to ``thetas``),
    hover z, set-point ref."""
    q, qd, _ = controller.vehicle.equilibrium(*pose)
    if thetas is not None:
        q[3:] = thetas
    ref = np.zeros((3, 5))
    ref[:, 0] = pose
    return np.concatenate((q, qd)), controller.initial_state(), ref


# ------------------------------------------------------------------------------- the law
@pytest.mark.parametrize("poles", [DEFAULT_POLES, (-0.5, -3.0, -7.0, -12.0), (-0.3, -0.31, -4.7, -20.0)])
def test_the_fmus_law_has_the_gains_of_pole_placement(option: int, poles: tuple[float, ...]) -> None:
    """The controller FMUs' law (built from poles in C) has python-control's gains, and the law
    built from the library's gains gives the same w."""
    controller = sampled_controller(option, scalars_of(VehicleParams(option=option)), poles, False, -0.5)
    gains = np.frombuffer(controller.law.law.gains, dtype=float)
    np.testing.assert_allclose(gains, design_gains(poles), rtol=1e-9)
    c, _ = pair(option)
    np.testing.assert_allclose(np.frombuffer(c.compiled.law.column_scale), c.column_scale, rtol=RTOL)


def test_evaluate_matches_at_random_states(option: int) -> None:
    """50 samples, each passing the previous one's side (so a det D sign change is a crossing)."""
    c, python = pair(option)
    rng = np.random.default_rng(7)
    previous = None
    for _ in range(50):
        x, z, ref = random_sample(python, rng)
        expected = python.evaluate(x, z, ref, previous)
        assert_same_output(c.evaluate(x, z, ref, previous), expected)
        previous = expected.side


def test_evaluate_matches_with_perturbed_nominal_model(option: int) -> None:
    c, python = pair(option, m_b=5.3, I_p=3e-3)
    rng = np.random.default_rng(8)
    for _ in range(10):
        x, z, ref = random_sample(python, rng)
        assert_same_output(c.evaluate(x, z, ref), python.evaluate(x, z, ref))


@pytest.mark.parametrize("thetas, u_ns", [((math.acos(1e-6), math.acos(1e-6)), None), ((-0.3, math.pi / 2), 1e-9)],
                         ids=["cos-theta", "u_Ns"])
def test_evaluate_matches_at_singular_states(option: int, thetas: tuple[float, float], u_ns: float | None) -> None:
    """cos(theta_i) = 1e-6, or u_Ns = 1e-9 N (with link 2 horizontal, which option 1 also needs):
    flagged singular, the regularised w agrees."""
    c, python = pair(option)
    x, z, ref = equilibrium_sample(python, (0.5, 1.0, 0.3), thetas)
    if u_ns is not None:
        z[1] = u_ns
    ref[:, 1:] = 0.5
    expected = python.evaluate(x, z, ref)
    assert expected.singular
    # the condition number of a nearly singular D is ill-conditioned itself (rounding ~ eps / condition)
    assert_same_output(c.evaluate(x, z, ref), expected, condition_rtol=1e-4)


@pytest.mark.parametrize("flip", [(True, True, False), (True, False, False), (True, True, True)],
                         ids=["u_Ns", "det-only", "both"])
def test_evaluate_reports_a_crossing_like_python(option: int, flip: tuple[bool, bool, bool]) -> None:
    """A previous side across det D = 0: flagged with the quantities that changed sign, w of the regular D."""
    c, python = pair(option)
    x, z, ref = equilibrium_sample(python, (0.0, 0.0, 0.4))
    side = python.evaluate(x, z, ref).side
    previous = tuple(-s if f else s for s, f in zip(side, flip))
    expected = python.evaluate(x, z, ref, previous)
    assert expected.singular and expected.message.startswith("crossed the singular set")
    actual = c.evaluate(x, z, ref, previous)
    assert actual.message.startswith("crossed the singular set")
    assert_same_output(actual, expected)


def test_non_finite_state_fails_like_python(option: int) -> None:
    c, python = pair(option)
    x, z, ref = equilibrium_sample(python, (0.0, 0.0, 0.0), (math.nan, 0.0))
    with pytest.raises(FloatingPointError, match="mass matrix could not be factored"):
        python.evaluate(x, z, ref)
    with pytest.raises(FloatingPointError, match="mass matrix could not be factored"):
        c.evaluate(x, z, ref)
    with pytest.raises(FloatingPointError):
        c.consistent_state(x, ref)


def test_consistent_state_matches(option: int) -> None:
    """At an equilibrium (the hover thrusts) and at random states."""
    c, python = pair(option)
    x, _, ref = equilibrium_sample(python, (1.0, 2.0, 0.4))
    z = c.consistent_state(x, ref)
    assert_close(z, python.consistent_state(x, ref))
    assert_close(z, python.initial_state(), rtol=1e-9)
    rng = np.random.default_rng(9)
    for _ in range(10):
        x, _, ref = random_sample(python, rng)
        assert_close(c.consistent_state(x, ref), python.consistent_state(x, ref))


@pytest.mark.parametrize("pole", [DEFAULT_INTEGRAL_POLE, -0.05, -4.0])
def test_integral_law_matches_at_random_states(option: int, pole: float) -> None:
    """evaluate with a random sigma, and the bumpless sigma, agree."""
    c, python = pair(option, integral_pole=pole)
    rng = np.random.default_rng(11)
    for _ in range(10):
        x, z, ref = random_sample(python, rng)
        sigma = rng.standard_normal(3)
        assert_same_output(c.evaluate(x, z, ref, None, sigma), python.evaluate(x, z, ref, None, sigma))
        assert_close(c.consistent_integral(x, z, ref), python.consistent_integral(x, z, ref))


# ------------------------------------------------------------------ the controller's checks
def python_controller_error(option: int, scalars: dict[str, float], poles: Sequence[float],
                            integral_pole: float = DEFAULT_INTEGRAL_POLE) -> str:
    """The ValueError text of the Python reference building the controller FMU's law."""
    with pytest.raises(ValueError) as info:
        python_sampled_controller(option, scalars, poles, True, integral_pole)
    return str(info.value)


@pytest.mark.parametrize("changes, poles, pole, names", [
    ({"m_b": -1.0}, DEFAULT_POLES, -0.5, ("m_b",)),
    ({"g": math.nan}, DEFAULT_POLES, -0.5, ("g",)),
    ({}, (-1.0, -1.5, 0.5, -2.5), -0.5, ("pole[3]",)),
    ({}, (-1.0, -1.5, -2.0, math.nan), -0.5, ("pole[4]",)),
    ({}, (-1.0, -math.inf, -2.0, -2.5), -0.5, ("poles",)),
    ({}, DEFAULT_POLES, 0.5, ("integral_pole",)),
    ({"a11": 1e-300}, DEFAULT_POLES, -0.5, ("a11", "decoupling matrix")),
], ids=["negative-mass", "nan-parameter", "unstable-pole", "nan-pole", "infinite-pole", "integral-pole", "a11-underflow"])
def test_the_controllers_checks_name_the_parameter_and_value(option: int, changes: dict[str, float],
                                                             poles: tuple[float, ...], pole: float,
                                                             names: tuple[str, ...]) -> None:
    scalars = scalars_of(VehicleParams(option=option), **changes)
    if option == 1 and "a11" in changes:  # the servo's D has no a11 column: both accept it
        sampled_controller(option, scalars, poles, True, pole)
        python_sampled_controller(option, scalars, poles, True, pole)
        return
    with pytest.raises(ValueError) as info:
        sampled_controller(option, scalars, poles, True, pole)
    expected = python_controller_error(option, scalars, poles, pole)
    if names == ("poles",):  # Python names the poles as complex numbers
        assert "poles" in str(info.value) and "inf" in str(info.value) and "inf" in expected
    else:
        assert_same_content(str(info.value), expected, *names)


# ------------------------------------------------------------------------ sampled components
def test_sampled_controller_follows_its_python_reference_in_closed_loop(option: int) -> None:
    """Two seconds of a set-point change with integral action, each sampled controller driving its
    own plant: the C and the Python one give the same outputs, z and sigma to round-off; a
    snapshot of one restores into the other."""
    params = VehicleParams(option=option)
    scalars = scalars_of(params)
    c = sampled_controller(option, scalars, DEFAULT_POLES, True, DEFAULT_INTEGRAL_POLE)
    python = SampledController(FeedbackLinearizingController(params, DEFAULT_POLES, DEFAULT_INTEGRAL_POLE,
                                                             law_in_c=False))
    q, qd, _ = Vehicle(params).equilibrium(0.0, 0.0, 0.0)
    x0 = np.concatenate((q, qd))
    plants = (sampled_plant(params.config, scalars, 1e-3, x0), SampledPlant(params, 1e-3, x0))
    reference = Reference(mode=0, x_target=1.0, y_target=0.5, phi_target=0.3)
    assert c.start(x0, reference.evaluate(0.0)) == python.start(x0, reference.evaluate(0.0)) == ""
    h = 0.01
    for k in range(200):
        t, ref = k * h, reference.evaluate(k * h)
        commands = []
        for controller, plant in zip((c, python), plants):
            assert controller.evaluate(plant.x, ref, t) == ("", "")
            commands.append((controller.z[0], controller.z[1], controller.out.u[2]))
        assert_close(commands[0], commands[1], rtol=1e-8)
        for controller, plant, command in zip((c, python), plants, commands):
            assert controller.step(plant.x, ref, t, h) == ("", "")
            assert plant.step(command, (0.0, 0.0, 0.0), t, h) == ([], "")
        assert_close(c.integral, python.integral, rtol=1e-8)
    assert_close(plants[0].x, plants[1].x, rtol=1e-8)
    assert abs(plants[0].x[0] - 0.0) > 0.1  # it moved towards the set point
    snapshot = c.snapshot()
    python.restore(snapshot)
    assert python.snapshot() == snapshot


def test_sampled_plant_matches_its_python_reference() -> None:
    """Steps with a negative thrust (counted, warned once per episode), a divergence and too many
    sub-steps: the same state to round-off, the same counts, messages of the same content."""
    config = ModelConfig()
    params = VehicleParams()
    q, _, _ = Vehicle(params).equilibrium(0.0, 0.0, 0.0)
    x0 = np.concatenate((q, np.zeros(5)))
    c = sampled_plant(config, scalars_of(params), 1e-3, x0)
    python = SampledPlant(params, 1e-3, x0)
    assert isinstance(c, CompiledPlant)  # the C, not the Python fallback
    for k, command in enumerate([(-1.0, 44.0, 0.3), (-2.0, 44.0, 0.3), (44.0, 44.0, 0.0), (44.0, -3.0, 0.0)]):
        (cw, ce), (pw, pe) = c.step(command, (0.1, 0.0, 0.0), 0.01 * k, 0.01), python.step(command, (0.1, 0.0, 0.0),
                                                                                           0.01 * k, 0.01)
        assert ce == pe == "" and len(cw) == len(pw)
        for a, b in zip(cw, pw):
            assert_same_content(a, b, "clamped")
        assert_close(c.x, python.x, rtol=1e-12)
        assert (c.clamp_count, c.clamped) == (python.clamp_count, python.clamped)
    too_many = c.step((44.0, 44.0, 0.0), (0.0, 0.0, 0.0), 0.04, 1e4)[1]
    assert_same_content(too_many, python.step((44.0, 44.0, 0.0), (0.0, 0.0, 0.0), 0.04, 1e4)[1], "max_step",
                        "sub-steps")
    before = c.x.copy()
    diverged = c.step((1e300, 1e300, 1e300), (0.0, 0.0, 0.0), 0.04, 0.01)[1]
    assert "doStep(0.04, 0.01)" in diverged and np.array_equal(c.x, before)


@pytest.mark.parametrize("changes, name", [({"m_b": -1.0}, "m_b"), ({"b_f": -0.5}, "b_f"), ({"I_p": math.inf}, "I_p")])
def test_sampled_plant_checks_name_the_parameter(changes: dict[str, float], name: str) -> None:
    params = VehicleParams()
    with pytest.raises(ValueError) as c:
        sampled_plant(ModelConfig(), scalars_of(params, **changes), 1e-3, np.zeros(10))
    with pytest.raises(ValueError) as python:
        VehicleParams(**scalars_of(params, **changes))
    assert_same_content(str(c.value), str(python.value), name)
    with pytest.raises(ValueError, match="max_step"):
        sampled_plant(ModelConfig(), scalars_of(params), math.nan, np.zeros(10))


@pytest.mark.parametrize("mode", [0, 1, 2])
def test_reference_is_bit_for_bit_pythons(mode: int) -> None:
    python = Reference(mode=mode, radius=1.5, rate=0.7, phi_rate=0.2)
    c = sampled_reference({n: getattr(python, n) for n in REFERENCE_PARAMETERS})
    for t in np.linspace(0.0, 30.0, 31):
        np.testing.assert_array_equal(c.evaluate(t), python.evaluate(t))


@pytest.mark.parametrize("changes, name", [({"mode": 3}, "mode"), ({"radius": 0.0}, "radius"),
                                           ({"x_center": math.nan}, "x_center"), ({"phi_rate": -math.inf}, "phi_rate")])
def test_reference_checks_name_the_parameter(changes: dict[str, float], name: str) -> None:
    values = {**{n: getattr(Reference(), n) for n in REFERENCE_PARAMETERS}, **changes}
    with pytest.raises(ValueError) as c:
        sampled_reference(values)
    with pytest.raises(ValueError) as python:
        Reference(**values)
    assert_same_content(str(c.value), str(python.value), name)
