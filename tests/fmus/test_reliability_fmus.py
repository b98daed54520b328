"""Reliability of every FMU (issue 8, items 1, 2, 4 and 5): bad parameters, inputs and steps give
fmi2Error naming the culprit, an exception inside doStep reaches the host with its traceback, and
getFMUstate/setFMUstate rolls every FMU back bit for bit. The checks that apply to the native
FMUs run on their FMI 3.0 versions too (fmi3Error, the same messages).

test_fmu_plant.py covers the main plant's basic cases (four bad parameters, u_Ns non-finite,
bad steps, f[1] clamped, its FMU state); here every FMU and every variable.
"""
from __future__ import annotations

import json
import math

import pytest

from fmu_support import (FMI3_NAMES, FMU_NAMES, Instance, python_twin, shim_payload, shim_signed, status_of,
                         with_fmi3, with_native)

PLANTS = with_fmi3(with_native(("OmniMavPlant", "OmniMavPlantServo", "OmniMavPlantType1")))
CONTROLLERS = with_fmi3(with_native(("OmniMavController", "OmniMavControllerServo")))
ALL_FMUS = FMU_NAMES + FMI3_NAMES
POSITIVE = ("m_b", "m_p", "I_b", "I_p", "a", "b", "c", "a11", "g")
NON_FINITE = (math.nan, math.inf, -math.inf)


def _variables(inst: Instance, causality: str, kind: str | None = "Real") -> list[str]:
    kinds = {kind, {"Real": "Float64", "Integer": "Int32"}.get(kind)}  # FMI 2.0 and 3.0 names
    return [v.name for v in inst.model_description.modelVariables
            if v.causality == causality and (kind is None or v.type in kinds)]


def _invalid_parameters():
    cases = []
    for fmu in PLANTS + CONTROLLERS:
        for i, name in enumerate(POSITIVE):
            cases.append((fmu, name, 0.0 if i % 2 else -1.5))
        cases.append((fmu, "b_f", -0.1))
    for fmu in PLANTS:
        cases += [(fmu, "max_step", 0.0), (fmu, "max_step", -1e-3)]
    for fmu in CONTROLLERS:
        cases += [(fmu, "pole[1]", 0.0), (fmu, "pole[3]", 0.5)]
    for fmu in with_fmi3(with_native(("OmniMavReference",))):
        cases += [(fmu, "mode", 3), (fmu, "mode", -1), (fmu, "radius", 0.0), (fmu, "radius", -1.0)]
    return cases


@pytest.mark.parametrize("fmu, name, value", _invalid_parameters())
def test_invalid_parameter_is_error_at_initialisation_naming_it(fmu, name, value):
    inst = Instance(fmu)
    try:
        inst.slave.setupExperiment(startTime=0.0)
        inst.set({name: value})
        inst.slave.enterInitializationMode()
        assert status_of(inst.slave.exitInitializationMode) == 3
        errors = inst.errors()
        assert len(errors) == 1, inst.messages
        assert name in errors[0] and repr(value) in errors[0], errors[0]
        # the instance refuses to step but stays alive (no Fatal, no crash)
        assert status_of(lambda: inst.slave.doStep(0.0, 0.01)) == 3
        expected = ("fmi3DoStep is not allowed in state InitializationMode" if inst.fmi3 else
                    "fmi2DoStep is not allowed in state initialization mode")
        assert expected in inst.errors()[-1]
    finally:
        inst.free()


@pytest.mark.parametrize("fmu", ALL_FMUS)
def test_every_non_finite_parameter_is_refused_naming_it(fmu):
    """Every Real parameter, NaN and +-inf: fmi2Error naming it, the start value kept, so the
    FMU then initialises with its defaults."""
    inst = Instance(fmu)
    try:
        inst.slave.setupExperiment(startTime=0.0)
        inst.slave.enterInitializationMode()  # values are read from initialization mode on
        names = _variables(inst, "parameter")
        assert len(names) >= 9
        starts = dict(zip(names, inst.get(names)))
        for name in names:
            for value in NON_FINITE:
                before = len(inst.errors())
                assert status_of(lambda: inst.slave.setReal([inst.vr(name)], [value])) == 3, name
                new = inst.errors()[before:]
                assert len(new) == 1 and f"parameter {name} = {value!r}" in new[0], (name, new)
        assert dict(zip(names, inst.get(names))) == starts
        assert status_of(inst.slave.exitInitializationMode) == 0
        assert status_of(lambda: inst.slave.doStep(0.0, 0.01)) == 0
    finally:
        inst.free()


@pytest.mark.parametrize("fmu", PLANTS + CONTROLLERS)
def test_every_non_finite_input_is_refused_naming_it(fmu):
    inst = Instance(fmu)
    try:
        inst.initialize()
        names = _variables(inst, "input")
        held = dict(zip(names, inst.get(names)))
        for name in names:
            for value in NON_FINITE:
                before = len(inst.errors())
                assert status_of(lambda: inst.slave.setReal([inst.vr(name)], [value])) == 3, name
                new = inst.errors()[before:]
                assert len(new) == 1 and f"input {name} = {value!r}" in new[0], (name, new)
        assert dict(zip(names, inst.get(names))) == held  # the last finite values are kept
        # several values in one call: the finite ones are set, the bad one named
        vrs = [inst.vr(n) for n in names[:3]]
        assert status_of(lambda: inst.slave.setReal(vrs, [1.0, math.nan, 2.0])) == 3
        assert names[1] in inst.errors()[-1]
        assert inst.get([names[0], names[1], names[2]]) == [1.0, held[names[1]], 2.0]
        assert status_of(lambda: inst.slave.doStep(0.0, 0.01)) == 0
        outputs = _variables(inst, "output")
        assert all(math.isfinite(v) for v in inst.get(outputs))
    finally:
        inst.free()


@pytest.mark.parametrize("fmu", ALL_FMUS)
@pytest.mark.parametrize("h", [0.0, -0.01, math.nan, math.inf, -math.inf])
def test_bad_communication_step_is_error_and_the_fmu_goes_on(fmu, h):
    inst = Instance(fmu)
    try:
        inst.initialize()
        outputs = _variables(inst, "output")
        before = inst.get(outputs)
        assert status_of(lambda: inst.slave.doStep(0.0, h)) == 3
        assert f"communication step size {h!r}" in inst.errors()[-1]
        assert inst.get(outputs) == before  # nothing moved
        assert status_of(lambda: inst.slave.doStep(0.0, 0.01)) == 0
    finally:
        inst.free()


@pytest.mark.parametrize("fmu, negative, zero", [
    (fmu, negative, zero) for twin, negative, zero in [
        ("OmniMavPlantServo", {"u_Ns": -3.0}, {"u_Ns": 0.0}),
        ("OmniMavPlantType1", {"f[2]": -1.0, "f[3]": -2.0}, {"f[2]": 0.0, "f[3]": 0.0}),
        ("OmniMavPlant", {"f[1]": -1.0, "u_Ns": -1e-12}, {"f[1]": 0.0, "u_Ns": 0.0}),
    ] for fmu in with_fmi3(with_native((twin,)))
])
def test_negative_thrust_is_clamped_counted_and_warned_on_every_plant(fmu, negative, zero):
    clamped, driven = Instance(fmu, "clamped"), Instance(fmu, "zero")
    try:
        clamped.initialize(negative)
        driven.initialize(zero)
        for _ in range(4):
            clamped.step(0.01)
            driven.step(0.01)
        assert clamped.get(["clamp_count"]) == [4 * len(negative)]
        assert driven.get(["clamp_count"]) == [0]
        states = _variables(clamped, "output")[:-1]
        assert clamped.get(states) == driven.get(states)  # clamped = driven with 0
        warnings = clamped.warnings()
        assert len(warnings) == len(negative)  # once per input and clamping episode
        for name, warning in zip(negative, warnings):
            assert f"input {name} = {negative[name]!r}" in warning and "clamped to 0" in warning
        assert clamped.errors() == []
    finally:
        clamped.free()
        driven.free()


# ------------------------------------------------------------------ exceptions inside doStep
@pytest.mark.parametrize("backend", ["c", "python"])
def test_an_overflowing_step_is_an_error_naming_the_step(backend: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """A finite but absurd thrust overflows the plant's RK4 (the kernels' C, or the library's Python
    where none is compiled): an Error naming the step, the input kept."""
    monkeypatch.setenv("OMNIMAV_BACKEND", backend)
    inst = Instance("OmniMavPlant")
    try:
        inst.initialize({"u_Ns": 1e300})
        assert status_of(lambda: inst.slave.doStep(0.0, 0.01)) == 3
        (error,) = inst.errors()
        assert "doStep(0.0, 0.01)" in error, error
        assert inst.get(["u_Ns"]) == [1e300]
    finally:
        inst.free()


def test_a_restore_that_fails_leaves_the_instance_as_it_was():
    """An FMU state whose internal plant state has the wrong length (a blob altered and signed
    again, so that the status shim's checksum passes): fmi2SetFMUstate is an Error with the
    traceback, and the instance keeps its own state and steps on."""
    inst = Instance("OmniMavPlant")
    try:
        inst.initialize()
        inst.step(0.01)
        state = inst.slave.getFMUstate()
        blob = json.loads(shim_payload(bytes(inst.slave.serializeFMUstate(state))))
        inst.slave.freeFMUstate(state)
        blob["internal"]["x"] = blob["internal"]["x"][:3]
        broken = inst.slave.deSerializeFMUstate(shim_signed(json.dumps(blob).encode()))
        outputs = _variables(inst, "output")
        before = inst.get(outputs)
        assert status_of(lambda: inst.slave.setFMUstate(broken)) == 3
        assert "left as it was" in inst.errors()[-1] and "Traceback (most recent call last):" in inst.errors()[-1]
        assert inst.get(outputs) == before
        assert status_of(lambda: inst.slave.doStep(0.01, 0.01)) == 0
        # a good state still restores and steps
        blob["internal"]["x"] = [0.0] * 10
        inst.slave.setFMUstate(inst.slave.deSerializeFMUstate(shim_signed(json.dumps(blob).encode())))
        assert inst.get(outputs[:10]) == [0.0] * 10
        assert status_of(lambda: inst.slave.doStep(0.01, 0.01)) == 0
    finally:
        inst.free()


# ------------------------------------------------------------------ FMU state on every FMU
def _drive(fmu: str):
    """Inputs of step k for ``fmu``: a deterministic, non-trivial sequence (None: no inputs)."""
    if fmu in CONTROLLERS:
        def inputs(k: int) -> dict[str, float]:
            # the body swings theta_1 through -pi/2 at k = 7-8: the singular flag and the
            # controller's memory of the side of det D must roll back too
            return {"x": 0.1 * k, "y": -0.05 * k, "phi": 0.02 * k, "theta[1]": -1.2 - 0.05 * k, "theta[2]": 0.1,
                    "vx": 0.3, "omega": -0.1, "theta_dot[1]": 0.2 * math.sin(k), "x_ref": 1.0, "y_ref_d2": 0.5,
                    "phi_ref": 0.3}
        return inputs
    if fmu in PLANTS:
        thrusts = {"OmniMavPlant": ("f[1]", "u_Ns", "u_Nd"), "OmniMavPlantServo": ("f[1]", "u_Ns", "tau_a"),
                   "OmniMavPlantType1": ("f[1]", "f[2]", "f[3]")}[python_twin(fmu)]

        def inputs(k: int) -> dict[str, float]:
            # one thrust negative every third step: the clamp counter rolls back too
            return {thrusts[0]: 46.0 - 60.0 * (k % 3 == 0), thrusts[1]: 41.0 + math.sin(k), thrusts[2]: 0.8,
                    "d_x": 0.1 * math.cos(k)}
        return inputs
    return lambda k: {}


def _parameters(fmu: str) -> dict[str, float]:
    """Non-default parameters: the state is then restored into an instance initialised with the
    defaults, whose model must be rebuilt from the restored parameters."""
    if python_twin(fmu) == "OmniMavReference":
        return {"mode": 2, "phi_rate": 1.3}
    if fmu in PLANTS:
        return {"theta0[1]": 0.3, "omega0": 0.2, "m_b": 5.4, "max_step": 2e-3}
    return {"m_b": 5.3, "pole[1]": -0.8}


@pytest.mark.parametrize("fmu", ALL_FMUS)
def test_fmu_state_rollback_is_bit_for_bit_on_every_fmu(fmu):
    inputs = _drive(fmu)
    first = Instance(fmu, "first")
    other = Instance(fmu, "restored")
    try:
        outputs = _variables(first, "output", None)
        first.initialize(_parameters(fmu))
        for k in range(5):
            first.set(inputs(k))
            first.step(0.01)
        state, t_saved = first.slave.getFMUstate(), first.time

        def run(inst: Instance) -> list[list[float]]:
            rows = []
            for k in range(5, 15):
                inst.set(inputs(k))
                rows.append(inst.get(outputs))
                inst.step(0.01)
                rows.append(inst.get(outputs))
            return rows

        before = run(first)
        first.slave.setFMUstate(state)
        first.time = t_saved
        after = run(first)
        assert after == before  # bit for bit, Booleans and Integers included
        assert len({tuple(r) for r in before}) > 5  # the outputs moved
        if fmu in CONTROLLERS:
            flags = [r[outputs.index("singular")] for r in before]
            assert any(flags) and not all(flags)  # the crossing was flagged, inside the rollback window
        # the serialised state continues identically in another instance
        other.initialize()
        other.slave.setFMUstate(other.slave.deSerializeFMUstate(first.slave.serializeFMUstate(state)))
        other.time = t_saved
        assert run(other) == before
        assert first.errors() == [] and other.errors() == []
        first.slave.freeFMUstate(state)
    finally:
        first.free()
        other.free()
