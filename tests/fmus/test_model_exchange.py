"""The native plant FMUs as Model Exchange FMUs (FMI 2.0 and 3.0), against independent references.

1. FMPy's ``simulate_fmu`` with CVode on the Model Exchange interface gives the co-simulation
   interface's open loop (RK4, small max_step) to <= 1e-6, at hover and after a thrust step, on
   every plant and both FMI versions; both equal an independent scipy solve of the library's
   pure-Python accelerations. A negative thrust is clamped at 0 in both interfaces. The FMI 3.0
   Model Exchange run equals the FMI 2.0 one bit for bit (the same C behind both layers).
2. ``fmi2GetDerivatives`` equals q' and the library's pure-Python accelerations (clamped
   thrusts, disturbances) at random states to round-off, and ``der(...)`` read by
   ``fmi2GetReal`` gives the same floats; the declared dependencies hold (no position dependence).
3. The Model Exchange calling sequence: a call out of order, a co-simulation call on a Model
   Exchange instance (and back), a wrong array length, a non-finite state or derivative are
   fmi2Error with a message naming the call and the mode, or the variable; the instance stays usable.
4. clamp_count counts (completed integrator step, negative thrust) pairs, with one warning per episode.
5. Only the native plants declare Model Exchange.
6. An FMU state taken in continuous-time mode rolls the states and clamp_count back.
"""
from __future__ import annotations

import ctypes
import math
import re
import tempfile

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from scipy.integrate import solve_ivp

from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2ModelExchange
from fmpy.fmi3 import FMU3Model

from fmu_support import DIST, FMU_NAMES, Instance, fmu_path, status_of
from omnimav_fmu import ModelConfig, Vehicle, VehicleParams, names

#: The plants with a Model Exchange interface, and their vehicle configurations.
PLANTS = {"OmniMavPlantNative": ModelConfig(2, 2, 2), "OmniMavPlantServoNative": ModelConfig(2, 2, 1),
          "OmniMavPlantType1Native": ModelConfig(1, 3)}
STOP = 2.0
#: Time of the thrust step [s] and its size [N] (on the first thrust input).
STEP_TIME, STEP = 0.5, 2.0
TOLERANCE = 1e-6


def fmu_file(name: str, fmi: int = 2) -> str:
    """Path of a built native FMU of FMI version ``fmi`` (3.0: in ``dist/fmi3/``)."""
    return str(fmu_path(name) if fmi == 2 else DIST / "fmi3" / f"{name}.fmu")


def states_of(name: str) -> list[str]:
    """The continuous states of an FMU in ``<Derivatives>`` order."""
    return [u.variable.derivative.name for u in read_model_description(str(fmu_path(name))).derivatives]


def input_table(name: str, drive: str) -> np.ndarray:
    """FMPy's input array for ``drive``: ``hover`` (the start values: the hover inputs),
    ``thrust step`` (the first thrust + STEP at STEP_TIME) or ``negative thrust`` (the first
    thrust -3 N from STEP_TIME: clamped at 0)."""
    md = read_model_description(str(fmu_path(name)))
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    start = [float(v.start) for v in inputs]
    after = list(start)
    after[0] = {"hover": start[0], "thrust step": start[0] + STEP, "negative thrust": -3.0}[drive]
    rows = [(0.0, *start), (STEP_TIME, *start), (STEP_TIME, *after), (STOP, *after)]
    return np.array(rows, dtype=[("time", np.float64)] + [(v.name, np.float64) for v in inputs])


def independent_solution(name: str, drive: str, times: np.ndarray) -> np.ndarray:
    """The states at ``times`` from scipy's DOP853 on the library's pure-Python accelerations
    (:meth:`Vehicle.python_accelerations`), the inputs of :func:`input_table` clamped as the FMU does."""
    config = PLANTS[name]
    vehicle = Vehicle(VehicleParams(config.vehicle_type, config.n_links, config.option))
    md = read_model_description(str(fmu_path(name)))
    start = {v.name: float(v.start) for v in md.modelVariables if v.start is not None}
    x = np.array([start[names.start_parameter(s)] for s in states_of(name)])
    table = input_table(name, drive)
    commands = [k for k in table.dtype.names[1:] if not k.startswith("d_")]
    n = config.n_q
    pieces = []
    for row, (t0, t1), inside in ((table[0], (0.0, STEP_TIME), times <= STEP_TIME),
                                  (table[2], (STEP_TIME, STOP), times > STEP_TIME)):
        u, _ = vehicle.clamp_thrusts([row[k] for k in commands])
        d = [row[k] for k in ("d_x", "d_y", "d_phi")]
        sol = solve_ivp(lambda t, y: np.concatenate([y[n:], vehicle.python_accelerations(y[:n], y[n:], u, d)]),
                        (t0, t1), x, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
        pieces.append(sol.sol(times[inside]).T)
        x = sol.y[:, -1]
    return np.concatenate(pieces)


def on_grid(result: np.ndarray) -> np.ndarray:
    """A result with one row per time (Model Exchange records an event time twice: the first kept)."""
    _, first = np.unique(result["time"], return_index=True)
    return result[first]


# ====================================================================== 1. open loop
def open_loop(name: str, drive: str, fmi: int, fmi_type: str) -> np.ndarray:
    """FMPy's simulate_fmu of ``drive`` (:func:`input_table`) on one interface: Model Exchange with
    CVode at relative tolerance 1e-11, or co-simulation with max_step 2.5e-4 s."""
    options = ({"solver": "CVode", "relative_tolerance": 1e-11} if fmi_type == "ModelExchange"
               else {"start_values": {"max_step": 2.5e-4}})
    result = simulate_fmu(fmu_file(name, fmi), fmi_type=fmi_type, stop_time=STOP, output_interval=0.01,
                          input=input_table(name, drive), output=states_of(name), **options)
    return on_grid(result)


@pytest.mark.parametrize("fmi", (2, 3))
@pytest.mark.parametrize("drive", ("hover", "thrust step", "negative thrust"))
@pytest.mark.parametrize("name", PLANTS)
def test_model_exchange_open_loop_equals_cosimulation_and_an_independent_solve(name: str, drive: str,
                                                                               fmi: int) -> None:
    states = states_of(name)
    me, cs = open_loop(name, drive, fmi, "ModelExchange"), open_loop(name, drive, fmi, "CoSimulation")
    np.testing.assert_array_equal(me["time"], cs["time"])
    me_x, cs_x = (np.column_stack([r[s] for s in states]) for r in (me, cs))
    reference = independent_solution(name, drive, cs["time"])
    differences = {"ME-CS": np.abs(me_x - cs_x).max(), "ME-scipy": np.abs(me_x - reference).max(),
                   "CS-scipy": np.abs(cs_x - reference).max()}
    print(f"FMI {fmi}.0 {name}, {drive}: largest state differences " + ", ".join(f"{k} {v:.1e}" for k, v in differences.items()))
    assert max(differences.values()) <= TOLERANCE
    moved = np.abs(cs_x - cs_x[0]).max()
    if drive == "hover":  # an equilibrium: the state stays where it started
        assert moved <= 1e-9
    else:
        assert moved > 0.1


@pytest.mark.parametrize("name", PLANTS)
def test_fmi3_model_exchange_equals_fmi2_bit_for_bit(name: str) -> None:
    fmi2, fmi3 = (open_loop(name, "negative thrust", fmi, "ModelExchange") for fmi in (2, 3))
    for state in states_of(name):
        np.testing.assert_array_equal(fmi3[state], fmi2[state])


# ====================================================================== 2. derivatives
def started(name: str, values: dict[str, float] | None = None) -> Instance:
    """A Model Exchange instance initialised (``values`` set first) and in continuous-time mode."""
    inst = Instance(name, model_exchange=True)
    inst.initialize(values)
    inst.slave.newDiscreteStates()
    inst.slave.enterContinuousTimeMode()
    return inst


def doubles(values) -> ctypes.Array:
    """A C array of doubles (what FMPy passes to the state functions)."""
    values = list(values)
    return (ctypes.c_double * len(values))(*values)


def derivatives(inst: Instance, x: np.ndarray) -> np.ndarray:
    """fmi2SetContinuousStates(x), then fmi2GetDerivatives."""
    inst.slave.setContinuousStates(doubles(x), len(x))
    dx = doubles([0.0] * len(x))
    inst.slave.getDerivatives(dx, len(x))
    return np.array(dx[:])


@pytest.mark.parametrize("name", PLANTS)
def test_derivatives_equal_the_library_accelerations_at_random_states(name: str) -> None:
    config = PLANTS[name]
    vehicle = Vehicle(VehicleParams(config.vehicle_type, config.n_links, config.option))
    inst = started(name)
    try:
        states = states_of(name)
        commands = [v.name for v in inst.model_description.modelVariables
                    if v.causality == "input" and not v.name.startswith("d_")]
        hover = np.array(inst.get(commands))
        n = config.n_q
        rng = np.random.default_rng(13)
        for k in range(25):
            x = np.concatenate([rng.uniform(-1.0, 1.0, n), rng.uniform(-2.0, 2.0, n)])
            u = hover * rng.uniform(0.5, 1.5, len(hover))
            if k % 3 == 0:
                u[k % config.n_links] = -rng.uniform(0.1, 5.0)  # a negative thrust: clamped at 0
            d = rng.uniform(-1.0, 1.0, 3)
            inst.set({**dict(zip(commands, u)), "d_x": d[0], "d_y": d[1], "d_phi": d[2]})
            dx = derivatives(inst, x)
            np.testing.assert_array_equal(dx[:n], x[n:])
            expected = vehicle.python_accelerations(x[:n], x[n:], vehicle.clamp_thrusts(u)[0], d)
            np.testing.assert_allclose(dx[n:], expected, rtol=1e-11, atol=1e-11)
            assert inst.get([names.derivative(s) for s in states]) == dx.tolist()  # fmi2GetReal: the same floats
            shifted = x.copy()
            shifted[:2] += rng.uniform(-100.0, 100.0, 2)  # x, y: declared as no dependency
            np.testing.assert_array_equal(derivatives(inst, shifted), dx)
    finally:
        inst.free()


@pytest.mark.parametrize("name", PLANTS)
def test_declared_derivative_dependencies_cover_the_finite_differences(name: str) -> None:
    md = read_model_description(str(fmu_path(name)))
    states = states_of(name)
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    inst = started(name)
    try:
        x = np.linspace(-0.4, 0.6, len(states))
        base = derivatives(inst, x)
        base_inputs = dict(zip(inputs, inst.get(inputs)))
        declared = {u.variable.name: {v.name for v in u.dependencies} for u in md.derivatives}
        for j, known in enumerate(states + inputs):
            if j < len(states):
                moved = x.copy()
                moved[j] += 1e-3
                change = derivatives(inst, moved) - base
            else:
                inst.set({known: base_inputs[known] + 1e-3})
                change = derivatives(inst, x) - base
                inst.set({known: base_inputs[known]})
            for i, state in enumerate(states):
                if change[i] != 0.0:
                    assert known in declared[names.derivative(state)], (state, known)
    finally:
        inst.free()


# ====================================================================== 3. calling sequence and errors
def error_of(inst: Instance, call) -> str:
    """The message of the Error ``call()`` logged (it must return fmi2Error)."""
    before = len(inst.errors())
    assert status_of(call) == 3
    errors = inst.errors()[before:]
    assert len(errors) == 1, errors
    return errors[0]


def test_calls_out_of_order_are_errors_naming_the_call_and_the_mode() -> None:
    inst = Instance("OmniMavPlantNative", model_exchange=True)
    try:
        nx = len(states_of("OmniMavPlantNative"))
        x, dx = doubles([0.0] * nx), doubles([0.0] * nx)
        slave = inst.slave
        assert "fmi2SetTime is not allowed in state instantiated" in error_of(inst, lambda: slave.setTime(0.1))
        assert "fmi2EnterContinuousTimeMode is not allowed in state instantiated" in error_of(
            inst, slave.enterContinuousTimeMode)
        assert "fmi2GetDerivatives is not allowed in state instantiated" in error_of(inst, lambda: slave.getDerivatives(dx, nx))
        inst.initialize()
        assert "fmi2SetContinuousStates is not allowed in state event mode" in error_of(
            inst, lambda: slave.setContinuousStates(x, nx))
        assert "fmi2CompletedIntegratorStep is not allowed in state event mode" in error_of(inst, slave.completedIntegratorStep)
        before = len(inst.errors())
        assert raw_call(inst, "fmi2DoStep", ctypes.c_double(0.0), ctypes.c_double(0.01), ctypes.c_int(1)) == 3
        assert inst.errors()[before:] == ["OmniMavPlantNative 'instance': fmi2DoStep is a co-simulation function; "
                                          "this instance was instantiated for Model Exchange"]
        slave.newDiscreteStates()
        slave.enterContinuousTimeMode()
        assert "fmi2NewDiscreteStates is not allowed in state continuous-time mode" in error_of(inst, slave.newDiscreteStates)
        assert "fmi2EnterContinuousTimeMode is not allowed in state continuous-time mode" in error_of(
            inst, slave.enterContinuousTimeMode)
        message = error_of(inst, lambda: slave.getDerivatives(dx, nx - 1))
        assert f"fmi2GetDerivatives: nx = {nx - 1}, but this FMU has {nx} continuous states" in message
        assert "ni = 2, but this FMU has 0 event indicators" in error_of(
            inst, lambda: slave.getEventIndicators(dx, 2))
        slave.getEventIndicators(dx, 0)
        slave.enterEventMode()
        slave.enterContinuousTimeMode()
        slave.setContinuousStates(x, nx)  # usable after the errors
        slave.terminate()
        assert "fmi2SetTime is not allowed in state terminated" in error_of(inst, lambda: slave.setTime(0.1))
        slave.getContinuousStates(x, nx)  # allowed after terminate
    finally:
        inst.slave.freeInstance()


def raw_call(inst: Instance, function: str, *arguments: ctypes.c_double | ctypes.c_int) -> int:
    """The status of an FMI function of the instance's binary called directly (FMPy loads only
    the functions of the interface it instantiated)."""
    entry = getattr(inst.slave.dll, function)
    entry.argtypes = [ctypes.c_void_p, *(type(a) for a in arguments)]
    entry.restype = ctypes.c_int
    return entry(inst.slave.component, *arguments)


def test_model_exchange_calls_on_a_cosimulation_instance_are_errors() -> None:
    inst = Instance("OmniMavPlantNative")
    try:
        inst.initialize()
        for call, arguments in (("fmi2SetTime", (ctypes.c_double(0.0),)), ("fmi2EnterEventMode", ())):
            before = len(inst.errors())
            assert raw_call(inst, call, *arguments) == 3
            assert inst.errors()[before:] == [
                f"OmniMavPlantNative 'instance': {call} is a Model Exchange function; "
                "this instance was instantiated for co-simulation"]
        inst.step(0.01)  # still usable
    finally:
        inst.free()


def test_non_finite_states_and_derivatives_are_errors_naming_the_variable() -> None:
    inst = started("OmniMavPlantNative")
    try:
        states = states_of("OmniMavPlantNative")
        nx = len(states)
        good = np.linspace(0.1, 1.0, nx)
        expected = derivatives(inst, good)
        bad = good.copy()
        bad[states.index("omega")] = math.nan
        message = error_of(inst, lambda: inst.slave.setContinuousStates(doubles(bad), nx))
        assert "continuous state omega = nan is not finite; keeping the states" in message
        kept = doubles([0.0] * nx)
        inst.slave.getContinuousStates(kept, nx)
        assert kept[:] == good.tolist()
        huge = good.copy()
        huge[states.index("omega")] = 1e200  # omega^2 overflows
        inst.slave.setContinuousStates(doubles(huge), nx)
        dx = doubles([0.0] * nx)
        message = error_of(inst, lambda: inst.slave.getDerivatives(dx, nx))
        assert re.search(r"state derivative der\([\w\[\]]+\)(, der\([\w\[\]]+\))* is not finite at t = 0.0", message), message
        np.testing.assert_array_equal(derivatives(inst, good), expected)  # usable again
    finally:
        inst.free()


def test_fmi3_calling_sequence_errors_and_derivatives_equal_fmi2() -> None:
    name = "OmniMavPlantNative"
    md = read_model_description(fmu_file(name, 3))
    messages: list[str] = []
    with tempfile.TemporaryDirectory(prefix="test_me_fmi3_") as directory:
        model = FMU3Model(guid=md.guid, unzipDirectory=extract(fmu_file(name, 3), unzipdir=directory),
                          modelIdentifier=md.modelExchange.modelIdentifier, instanceName="fmi3")
        model.instantiate(logMessage=lambda env, status, category, message: messages.append(message.decode()))
        try:
            nx = model.getNumberOfContinuousStates()
            assert nx == len(states_of(name)) and model.getNumberOfEventIndicators() == 0

            def error(call) -> str:
                before = len(messages)
                assert status_of(call) == 3
                assert len(messages) == before + 1, messages[before:]
                return messages[-1]

            x = np.linspace(0.1, 1.0, nx)
            assert "fmi3SetTime is not allowed in state Instantiated" in error(lambda: model.setTime(0.1))
            model.enterInitializationMode()
            model.exitInitializationMode()
            assert "fmi3SetContinuousStates is not allowed in state EventMode (only in ContinuousTimeMode)" in error(
                lambda: model.setContinuousStates(doubles(x), nx))
            assert "fmi3DoStep is a co-simulation function; this instance was instantiated for Model Exchange" in error(
                lambda: model.fmi3DoStep(model.component, 0.0, 0.01, True, None, None, None, None))
            model.updateDiscreteStates()
            model.enterContinuousTimeMode()
            dx = doubles([0.0] * nx)
            assert "fmi3GetContinuousStateDerivatives: nContinuousStates = 3, but this FMU has" in error(
                lambda: model.getContinuousStateDerivatives(dx, 3))
            model.setContinuousStates(doubles(x), nx)
            model.getContinuousStateDerivatives(dx, nx)
        finally:
            model.terminate()
            model.freeInstance()
    fmi2 = started(name)
    try:
        np.testing.assert_array_equal(np.array(dx[:]), derivatives(fmi2, x))  # the same C behind both layers
    finally:
        fmi2.free()


def test_cosimulation_only_fmus_refuse_model_exchange() -> None:
    for name in FMU_NAMES:
        md = read_model_description(str(fmu_path(name)))
        assert (md.modelExchange is not None) == (name in PLANTS), name
        if name in PLANTS:
            assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier
            assert md.numberOfEventIndicators == 0 and not md.modelExchange.completedIntegratorStepNotNeeded
    controller = read_model_description(str(fmu_path("OmniMavControllerNative")))
    messages: list[str] = []
    logger = fmi2CallbackLoggerTYPE(lambda env, instance, status, category, message: messages.append(message.decode()))
    callbacks = fmi2CallbackFunctions(logger=logger)
    with tempfile.TemporaryDirectory(prefix="test_me_controller_") as directory:
        slave = FMU2Slave(guid=controller.guid, unzipDirectory=extract(str(fmu_path("OmniMavControllerNative")),
                                                                      unzipdir=directory),
                          modelIdentifier=controller.coSimulation.modelIdentifier, instanceName="me")
        assert not slave.fmi2Instantiate(b"me", fmi2ModelExchange, controller.guid.encode(), b"", ctypes.byref(callbacks),
                                         False, False)  # NULL: no instance
        slave.freeLibrary()
    assert messages == ["OmniMavControllerNative 'me': this FMU is for co-simulation only (fmuType = 0)"]
    for path in sorted((DIST / "fmi3").glob("*.fmu")):
        md = read_model_description(str(path))
        assert (md.modelExchange is not None) == (path.stem in PLANTS), path.stem
        if path.stem in PLANTS:
            assert md.modelExchange.needsCompletedIntegratorStep
            assert [u.variable.derivative.name for u in md.derivatives] == states_of(path.stem)


# ====================================================================== 4. clamp_count
def test_clamp_count_counts_completed_steps_with_a_negative_thrust() -> None:
    inst = started("OmniMavPlantNative", {"f[1]": -2.0})
    try:
        for t in (0.1, 0.2, 0.3):
            inst.slave.setTime(t)
            inst.slave.completedIntegratorStep()
        assert inst.get(["clamp_count"]) == [3]
        inst.set({"f[1]": 40.0})
        inst.slave.setTime(0.4)
        inst.slave.completedIntegratorStep()
        inst.set({"f[1]": -1.0, "u_Ns": -1.0})
        inst.slave.setTime(0.5)
        inst.slave.completedIntegratorStep()
        assert inst.get(["clamp_count"]) == [5]
        assert inst.warnings() == [
            "OmniMavPlantNative 'instance': input f[1] = -2.0 N < 0 at t = 0.1 s: clamped to 0 (a propeller pushes "
            "one way; counted in clamp_count)",
            "OmniMavPlantNative 'instance': input f[1] = -1.0 N < 0 at t = 0.5 s: clamped to 0 (a propeller pushes "
            "one way; counted in clamp_count)",
            "OmniMavPlantNative 'instance': input u_Ns = -1.0 N < 0 at t = 0.5 s: clamped to 0 (a propeller pushes "
            "one way; counted in clamp_count)"]
    finally:
        inst.free()


def test_fmu_state_rolls_back_the_model_exchange_states_and_clamp_count() -> None:
    inst = started("OmniMavPlantNative", {"f[1]": -2.0})
    try:
        nx = len(states_of("OmniMavPlantNative"))
        x = np.linspace(0.1, 1.0, nx)
        inst.slave.setContinuousStates(doubles(x), nx)
        saved = inst.slave.getFMUstate()
        expected = derivatives(inst, x)
        inst.slave.setContinuousStates(doubles(2.0 * x), nx)
        inst.slave.setTime(0.5)
        inst.slave.completedIntegratorStep()
        assert inst.get(["clamp_count"]) == [1]
        inst.slave.setFMUstate(saved)
        kept = doubles([0.0] * nx)
        inst.slave.getContinuousStates(kept, nx)
        assert kept[:] == x.tolist() and inst.get(["clamp_count"]) == [0]
        dx = doubles([0.0] * nx)
        inst.slave.getDerivatives(dx, nx)
        np.testing.assert_array_equal(np.array(dx[:]), expected)
        inst.slave.freeFMUstate(saved)
    finally:
        inst.free()
