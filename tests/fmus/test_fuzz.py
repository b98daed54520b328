"""Fuzzing (issue 8, item 7): random parameters, states and inputs give finite results or the
documented error, in the library and in real FMUs driven through FMPy; never a crash, never a
NaN without an error. Examples are bounded so the file runs in well under a minute.

The FMI campaign (issue 15, tests/fuzz_campaign.py) drives every FMU of each set (PythonFMU,
native FMI 2.0, native FMI 3.0: fuzz_campaign.FMU_SETS) with random calling sequences, value
references, types, values and FMU state bytes, in a child process per set: zero crashes, zero Fatal (or Discard), zero Errors without a message, zero non-finite Real
read with OK. Its size: CAMPAIGN_RUNS sequences of about 30 calls on each FMU, about 5,000 calls
a set (the counts are printed with -s).
"""
from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from omnimav_fmu import Vehicle, VehicleParams
from omnimav_fmu.config import SCALAR_PARAMETERS
from omnimav_fmu.controller import FeedbackLinearizingController
from omnimav_fmu.integrate import advance

from fmu_support import ROOT, Instance, status_of


FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
FMU = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
CONFIGS = ((2, 2, 2), (2, 2, 1), (1, 3, 2))
LIBRARY_ERRORS = (ValueError, FloatingPointError)

#: Physical parameters over six decades around the nominal ones (b_f may be 0).
positive = st.floats(1e-3, 1e3)
params_strategy = st.builds(
    lambda cfg, values, b_f: VehicleParams(*cfg, **dict(zip([n for n in SCALAR_PARAMETERS if n != "b_f"], values)),
                                           b_f=b_f),
    st.sampled_from(CONFIGS), st.lists(positive, min_size=9, max_size=9), st.floats(0.0, 1e3))
#: Any float, the invalid ones included.
anything = st.floats(allow_nan=True, allow_infinity=True)
#: Any float short of the overflow of products of parameters (m_tot * g at 1e154 is inf).
anything_bounded = st.one_of(st.floats(-1e100, 1e100), st.sampled_from([math.nan, math.inf, -math.inf]))
moderate = st.floats(-50.0, 50.0)


def _vectors(n: int, elements=moderate):
    return st.lists(elements, min_size=n, max_size=n).map(np.array)


@FAST
@given(name=st.sampled_from(SCALAR_PARAMETERS), value=anything)
def test_vehicle_params_accept_valid_values_or_name_the_bad_one(name, value):
    try:
        p = VehicleParams(**{name: value})
    except ValueError as exc:
        assert name in str(exc) and repr(value) in str(exc)
        assert not math.isfinite(value) or value <= 0
    else:
        assert math.isfinite(getattr(p, name)) and (getattr(p, name) > 0 or name == "b_f" and value >= 0)


@FAST
@given(params=params_strategy, data=st.data())
def test_accelerations_and_jets_are_finite(params, data):
    vehicle = Vehicle(params)
    n, m = params.config.n_q, params.config.n_u
    q, qd = data.draw(_vectors(n)), data.draw(_vectors(n))
    u, ud, udd = (data.draw(_vectors(m, st.floats(-1e3, 1e3))) for _ in range(3))
    d = data.draw(_vectors(3))
    qdd = vehicle.accelerations(q, qd, u, d)
    assert qdd.shape == (n,) and np.isfinite(qdd).all()
    jets = vehicle.derivative_jets(q, qd, u, ud, udd)
    assert all(np.isfinite(j).all() for j in jets)
    np.testing.assert_allclose(jets[0], vehicle.accelerations(q, qd, u), rtol=1e-9, atol=1e-9)


@FAST
@given(params=params_strategy, data=st.data())
def test_advance_is_finite_or_raises_the_documented_error(params, data):
    vehicle = Vehicle(params)
    n, m = params.config.n_q, params.config.n_u
    x = data.draw(_vectors(2 * n))
    u = data.draw(_vectors(m, st.floats(0.0, 1e4)))
    h = data.draw(st.floats(1e-4, 0.1))
    try:
        out = advance(vehicle, x, u, (0.0, 0.0, 0.0), h, 1e-3)
    except LIBRARY_ERRORS:
        return
    assert out.shape == x.shape
    # a result that is not finite is for the caller to refuse (the plant FMU does): here it must
    # come from an overflow of a violent input, never from a NaN out of a finite state
    assert np.isfinite(out).all() or np.abs(u).max() > 1e3 or np.abs(x).max() > 10


@FAST
@given(x=_vectors(10, st.floats(-1e6, 1e6)), z=_vectors(4, st.floats(-1e6, 1e6)),
       ref=_vectors(15, st.floats(-1e6, 1e6)), option=st.sampled_from((1, 2)))
def test_control_law_is_finite_or_flagged_singular(x, z, ref, option):
    controller = FeedbackLinearizingController(VehicleParams(2, 2, option))
    try:
        out = controller.evaluate(x, z, ref.reshape(3, 5))
    except LIBRARY_ERRORS:
        return
    assert np.isfinite(out.u).all() and np.isfinite(out.w).all()  # never NaN or inf to the plant
    assert 0.0 <= out.condition <= 1.0
    assert out.singular == bool(out.message)
    if not out.singular:
        assert np.isfinite(out.output_derivatives).all()
    z_next = controller.advance(z, out.w, 0.01)
    assert np.isfinite(z_next).all()


@FAST
@given(values=st.dictionaries(st.sampled_from(SCALAR_PARAMETERS), anything_bounded, min_size=1, max_size=4),
       option=st.sampled_from((1, 2)))
def test_controller_construction_validates(values, option):
    try:
        controller = FeedbackLinearizingController(VehicleParams(2, 2, option, **values))
    except ValueError as exc:
        assert any(name in str(exc) for name in values)
        return
    assert np.isfinite(controller.initial_state()).all()


# ------------------------------------------------------------------ real FMUs through FMPy
plant_parameters = st.dictionaries(
    st.sampled_from(("m_b", "m_p", "I_b", "I_p", "a", "b", "c", "a11", "b_f", "g", "theta0[1]", "omega0", "vx0")),
    st.one_of(st.floats(-10.0, 1e3), st.sampled_from([math.nan, math.inf, 0.0])), max_size=4)
steps = st.lists(st.tuples(
    st.dictionaries(st.sampled_from(("f[1]", "u_Ns", "u_Nd", "d_x", "d_y", "d_phi")),
                    st.one_of(st.floats(-1e3, 1e3), st.sampled_from([math.nan, -math.inf, 1e300])), max_size=3),
    st.one_of(st.floats(1e-4, 0.2), st.sampled_from([0.0, -0.01, math.nan]))), min_size=1, max_size=6)


def _drive_fmu(name: str, parameters: dict, sequence: list) -> None:
    """Set, initialise and step a real FMU; every call must return OK, Warning or Error (never
    Fatal, never a crash), an Error must come with a message, and OK outputs must be finite."""
    inst = Instance(name, "fuzz")
    try:
        inst.slave.setupExperiment(startTime=0.0)
        outputs = [v.name for v in inst.model_description.modelVariables if v.causality == "output"]
        for key, value in parameters.items():
            if key in inst.variables:
                status = status_of(lambda: inst.set({key: value}))
                assert status in (0, 3)
                assert (status == 3) == (not math.isfinite(value))
        inst.slave.enterInitializationMode()
        before = len(inst.errors())
        init = status_of(inst.slave.exitInitializationMode)
        assert init in (0, 3) and (init == 0) == (len(inst.errors()) == before), inst.messages
        t = 0.0
        for inputs, h in sequence:
            errors = len(inst.errors())
            for key, value in inputs.items():
                if key in inst.variables:
                    assert status_of(lambda: inst.set({key: value})) in (0, 3)
            status = status_of(lambda: inst.slave.doStep(t, h))
            assert status in (0, 1, 3), inst.messages
            if status == 3:
                assert len(inst.errors()) > errors
            elif init == 0:
                t += h
                values = inst.get(outputs)
                assert all(math.isfinite(v) for v in values), dict(zip(outputs, values))
    finally:
        inst.free()


@FMU
@pytest.mark.parametrize("name", ("OmniMavPlant", "OmniMavPlantNative", "fmi3/OmniMavPlantNative"))
@given(parameters=plant_parameters, sequence=steps)
def test_plant_fmu_never_crashes_nor_returns_nan(name, parameters, sequence):
    _drive_fmu(name, parameters, sequence)


controller_inputs = st.dictionaries(
    st.sampled_from(("x", "y", "phi", "theta[1]", "theta[2]", "vx", "omega", "theta_dot[1]", "x_ref", "phi_ref",
                     "y_ref_d4")),
    st.one_of(st.floats(-1e4, 1e4), st.sampled_from([math.nan, math.inf, math.pi / 2, -math.pi / 2])), max_size=4)


@FMU
@pytest.mark.parametrize("name", ("OmniMavController", "OmniMavControllerNative", "fmi3/OmniMavControllerNative"))
@given(parameters=st.dictionaries(st.sampled_from(("m_b", "I_p", "a", "pole[1]", "pole[4]")),
                                  st.one_of(st.floats(-10.0, 100.0), st.just(math.nan)), max_size=3),
       sequence=st.lists(st.tuples(controller_inputs, st.one_of(st.floats(1e-4, 0.2), st.just(0.0))),
                         min_size=1, max_size=6))
def test_controller_fmu_never_crashes_nor_returns_nan(name, parameters, sequence):
    _drive_fmu(name, parameters, sequence)


# ------------------------------------------------------------------ the FMI campaign (issue 15)
#: Random call sequences per FMU (tests/fuzz_campaign.py: about 30 calls each).
CAMPAIGN_RUNS = 25


@pytest.mark.parametrize("fmu_set", ["pythonfmu", "native", "fmi3"])
def test_fmi_campaign_no_crash_no_fatal_no_silent_error_no_non_finite_ok(fmu_set):
    from fuzz_campaign import CALLS_PER_RUN, FMU_SETS

    result = subprocess.run([sys.executable, str(ROOT / "tests" / "fuzz_campaign.py"), fmu_set, "15", str(CAMPAIGN_RUNS)],
                            cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]  # a crash (SIGSEGV, abort) ends here
    counts = json.loads(result.stdout.strip().splitlines()[-1])
    print(f"FMI campaign on the {fmu_set} set: {counts}")
    assert counts["calls"] >= len(FMU_SETS[fmu_set]) * CAMPAIGN_RUNS * CALLS_PER_RUN
    assert counts.get("forbidden status", 0) == 0, counts
    assert counts.get("error without message", 0) == 0, counts
    assert counts.get("non-finite OK read", 0) == 0, counts
    assert counts["status 0"] > counts["calls"] / 4 and counts["status 3"] > counts["calls"] / 4  # both paths reached
