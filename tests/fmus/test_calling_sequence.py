"""The FMI 2.0 calling sequence, bounded messages and finite outputs (issue 15) on every FMU of
both sets: each call out of order is fmi2Error naming the call and the state, changes nothing,
and the PythonFMU FMU and its native twin give the same messages word for word.

The states and the calls allowed in each (FMI 2.0 section 4.2.4) are in fmu_src/README.md,
Errors; fmu_src/native/fmi2_slave.c (ALLOWED_*) and fmu_src/pythonfmu/runtime.py (Phase) implement them.
"""
from __future__ import annotations

import math
import re
from collections.abc import Callable

import pytest

from fmu_support import NATIVE_NAMES, PYTHONFMU_NAMES, Instance, python_twin, status_of

TWINS = tuple(zip(PYTHONFMU_NAMES, NATIVE_NAMES))
ERROR = 3


def _text(message: str) -> str:
    """A message without its "<model> '<instance>': " prefix (the twins' model names differ)."""
    return message.split("': ", 1)[1]


def _outputs(inst: Instance) -> list[str]:
    return [v.name for v in inst.model_description.modelVariables if v.causality == "output"]


def _settable(inst: Instance) -> str:
    """An input if the FMU has one, else a parameter (the reference has no inputs)."""
    names = [v.name for v in inst.model_description.modelVariables if v.type == "Real"]
    inputs = [n for n in names if inst.variables[n].causality == "input"]
    return (inputs or [n for n in names if inst.variables[n].causality == "parameter"])[0]


def calling_sequence(fmu: str) -> list[str]:
    """Drive ``fmu`` through every state with calls out of order; assert each of them is an
    Error that changes nothing, and return their messages (without the prefix)."""
    inst = Instance(fmu)
    messages: list[str] = []

    def refused(call: Callable[[], object], *expected: str) -> None:
        before = len(inst.errors())
        assert status_of(call) == ERROR, call
        new = inst.errors()[before:]
        assert len(new) == 1, new
        assert all(text in new[0] for text in expected), (new[0], expected)
        messages.append(_text(new[0]))

    try:
        outputs, settable = _outputs(inst), _settable(inst)
        vr = inst.vr(outputs[0])
        # instantiated
        refused(lambda: inst.slave.getReal([vr]),
                "fmi2GetReal is not allowed in state instantiated (only in initialization mode, step mode, terminated)")
        refused(lambda: inst.slave.doStep(0.0, 0.01), "fmi2DoStep is not allowed in state instantiated")
        refused(inst.slave.exitInitializationMode, "fmi2ExitInitializationMode is not allowed in state instantiated")
        refused(inst.slave.terminate, "fmi2Terminate is not allowed in state instantiated (only in step mode)")
        refused(lambda: inst.slave.setupExperiment(startTime=math.nan), "start time nan must be finite")
        refused(lambda: inst.slave.setupExperiment(startTime=1.0, stopTime=0.5),
                "stop time 0.5 is before the start time 1.0")
        assert status_of(lambda: inst.slave.setupExperiment(startTime=0.0, stopTime=1.0)) == 0
        # initialization mode
        assert status_of(inst.slave.enterInitializationMode) == 0
        refused(inst.slave.enterInitializationMode, "fmi2EnterInitializationMode is not allowed in state initialization mode")
        refused(lambda: inst.slave.setupExperiment(startTime=0.0), "fmi2SetupExperiment is not allowed in state initialization mode")
        refused(lambda: inst.slave.doStep(0.0, 0.01), "fmi2DoStep is not allowed in state initialization mode")
        assert status_of(inst.slave.exitInitializationMode) == 0
        # step mode
        assert status_of(lambda: inst.slave.doStep(0.0, 0.01)) == 0
        after_step = inst.get(outputs)
        refused(inst.slave.enterInitializationMode, "fmi2EnterInitializationMode is not allowed in state step mode")
        refused(inst.slave.exitInitializationMode, "fmi2ExitInitializationMode is not allowed in state step mode")
        refused(lambda: inst.slave.setupExperiment(startTime=0.0), "fmi2SetupExperiment is not allowed in state step mode")
        assert inst.get(outputs) == after_step  # nothing was reset
        refused(lambda: inst.slave.doStep(0.5, 0.01), "communication point 0.5 is not this FMU's current time 0.01")
        refused(lambda: inst.slave.doStep(0.0, 0.01), "communication point 0.0 is not this FMU's current time 0.01")
        assert inst.get(outputs) == after_step
        # within the tolerance (1e-9 relative to max(1 s, |t|)) the host's time is taken
        assert status_of(lambda: inst.slave.doStep(0.01 + 1e-12, 0.01)) == 0
        refused(lambda: inst.slave.doStep(0.02 + 1e-12, 2.0), "the step ends at 2.020000000001, after the stop time 1.0")
        assert status_of(lambda: inst.slave.doStep(0.02 + 1e-12, 0.98 - 1e-12)) == 0  # ends at the stop time
        final = inst.get(outputs)
        # terminated
        assert status_of(inst.slave.terminate) == 0
        refused(lambda: inst.slave.doStep(1.0, 0.01), "fmi2DoStep is not allowed in state terminated")
        refused(lambda: inst.slave.setReal([inst.vr(settable)], [1.0]), "fmi2SetReal is not allowed in state terminated")
        refused(inst.slave.terminate, "fmi2Terminate is not allowed in state terminated")
        assert inst.get(outputs) == final  # outputs stay readable
        # reset: back to instantiated, a new run from the start values
        assert status_of(inst.slave.reset) == 0
        refused(lambda: inst.slave.getReal([vr]), "fmi2GetReal is not allowed in state instantiated")
        inst.initialize()
        inst.step(0.01)
        assert inst.get(outputs) == after_step
        return messages
    finally:
        inst.free()


@pytest.mark.parametrize("python, native", TWINS)
def test_every_call_out_of_order_is_an_error_and_the_twins_agree(python, native):
    messages = calling_sequence(python)
    assert calling_sequence(native) == messages


@pytest.mark.parametrize("python, native", TWINS)
def test_a_failed_initialisation_stays_in_initialization_mode(python, native):
    """Invalid parameters: exitInitializationMode is an Error, the FMU stays in initialization
    mode, where the parameter can be corrected and the exit tried again."""
    texts = []
    for fmu in (python, native):
        inst = Instance(fmu)
        try:
            name = "mode" if "Reference" in fmu else "m_b"
            inst.slave.setupExperiment(startTime=0.0)
            inst.slave.enterInitializationMode()
            inst.set({name: -1})
            assert status_of(inst.slave.exitInitializationMode) == ERROR
            texts.append(_text(inst.errors()[-1]))
            assert status_of(lambda: inst.slave.doStep(0.0, 0.01)) == ERROR
            assert "fmi2DoStep is not allowed in state initialization mode" in inst.errors()[-1]
            inst.set({name: 1})
            assert status_of(inst.slave.exitInitializationMode) == 0
            assert status_of(lambda: inst.slave.doStep(0.0, 0.01)) == 0
        finally:
            inst.free()
    assert texts[0] == texts[1]


@pytest.mark.parametrize("fmu", PYTHONFMU_NAMES + NATIVE_NAMES)
def test_a_very_long_instance_name_is_cut_and_the_message_kept(fmu):
    """100,000 characters, '%' among them: the native FMUs crashed (slave_log's buffer
    arithmetic) and shorter names lost the message text."""
    name = "%s%n" * 25_000
    inst = Instance(fmu, instance_name=name)
    try:
        assert status_of(lambda: inst.slave.doStep(0.0, 0.01)) == ERROR
        message = inst.errors()[-1]
        cut = name[:128].replace("%", " percent")
        assert message == (f"{python_twin(fmu)}{'Native' if fmu in NATIVE_NAMES else ''} '{cut}...': fmi2DoStep is "
                           f"not allowed in state instantiated (only in step mode)")
    finally:
        inst.free()


def _refused_output(fmu: str, parameters: dict, inputs: dict, output: str) -> str:
    """The message of reading ``output`` after setting ``parameters`` then ``inputs`` (an Error)."""
    inst = Instance(fmu)
    try:
        inst.initialize(parameters)
        inst.set(inputs)
        assert status_of(lambda: inst.get([output])) == ERROR
        return _text(inst.errors()[-1])
    finally:
        inst.free()


@pytest.mark.parametrize("model, parameters, inputs, output", [
    # a reference whose 4th derivative overflows: radius * rate^4 = inf
    ("OmniMavReference", {"mode": 1, "radius": 1e308, "rate": 10.0}, {}, "x_ref_d4"),
    # a controller read before doStep after a huge reference: the law's arithmetic overflows (nan
    # or -inf: the twins' round-off differs there)
    ("OmniMavController", {}, {"x_ref": 1e308, "y_ref": -1e308}, "u_Nd"),
    ("OmniMavControllerServo", {}, {"x_ref": 1e308, "y_ref": -1e308}, "tau_a"),
])
def test_an_output_that_cannot_be_finite_is_an_error_naming_it(model, parameters, inputs, output):
    texts = [_refused_output(fmu, parameters, inputs, output) for fmu in (model, f"{model}Native")]
    for text in texts:
        assert re.fullmatch(rf"cannot compute output {re.escape(output)}: it is (nan|inf|-inf) at t = 0.0 s \(the "
                            r"inputs or parameters now set are too large for the model: its arithmetic overflows\)",
                            text), text


@pytest.mark.parametrize("fmu", ["OmniMavController", "OmniMavControllerNative"])
def test_condition_at_extreme_finite_parameters_is_an_error_naming_them(fmu):
    """a = 1.1e168 (finite): the nominal model has no usable decoupling matrix; reading
    `condition` in initialization mode is an Error naming the parameter on both sets (was a
    non-finite value with OK on one of them)."""
    inst = Instance(fmu)
    try:
        inst.slave.setupExperiment(startTime=0.0)
        inst.slave.enterInitializationMode()
        inst.set({"a": 1.111459008327098e168})
        assert status_of(lambda: inst.get(["condition"])) == ERROR
        assert "'a': 1.111459008327098e+168" in inst.errors()[-1]
        assert "no usable decoupling matrix at hover" in inst.errors()[-1]
    finally:
        inst.free()
