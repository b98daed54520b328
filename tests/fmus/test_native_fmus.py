"""The native FMUs (``<name>Native.fmu``: FMI layer and model in C, fmu_src/native) against
independent references: their PythonFMU twins, a second master (libcosim), a fresh build, and a
compiler run on the archive's own sources.

1. Twin interface: the modelDescription variables and model structure equal the twin's field by
   field; only the identity differs. The native capabilities and ``<SourceFiles>`` hold.
2. Open loop bit for bit: every plant and the reference in its three modes give the twin's
   floats exactly (the same compiled kernels), with variable steps, disturbances and clamping.
3. Closed loop: the master on ClosedLoopNative.ssp / ClosedLoopServoNative.ssp reproduces the
   PythonFMU SSPs in every scenario to 1e-9.
4. libcosim runs ClosedLoopNative.ssp like our master in Jacobi mode.
5. The native build is reproducible byte for byte.
6. ``sources/`` in the archive compile on their own into a binary that behaves like the shipped one.
7. Error paths of the C layer (FMU state blobs, GUID, strings, types, causality, reset, divergence).
8. The controller's singular flag stops the native loop where it stops the PythonFMU loop.

test_reliability_fmus.py already covers, on both sets, bad parameters, inputs and steps,
clamping and FMU state rollback; none of that is repeated here.
"""
from __future__ import annotations

import dataclasses
import functools
import importlib.util
import json
import math
import os
import re
import subprocess
import sys
import textwrap
import zipfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.model_description import ModelDescription, ModelVariable

from fmu_support import NATIVE_NAMES, PYTHONFMU_NAMES, ROOT, STATUS, Instance, fmu_path, status_of
from harness.cosim.master import run
from harness.cosim.options import RunOptions
from harness.cosim.results import Result
from harness.systems.scenarios import SCENARIO_NAMES, get_scenario
from harness.cosim.ssp import read_ssp
from harness.cosim.system import System

PLANTS = ("OmniMavPlant", "OmniMavPlantServo", "OmniMavPlantType1")
#: Closed loops: PythonFMU SSP -> its native twin.
LOOPS = {"ClosedLoop": "ClosedLoopNative", "ClosedLoopServo": "ClosedLoopServoNative"}
#: Communication step of the closed-loop comparisons [s] (10 ms keeps the PythonFMU runs short).
H = 0.01
#: Open-loop drive: 200 steps around 10 ms of varying length (below, at and above max_step
#: multiples, so the number of RK4 sub-steps varies too).
STEPS: tuple[float, ...] = tuple((0.01, 0.002, 0.013, 0.0075, 0.01)[k % 5] for k in range(200))
#: Variable attributes that must agree between twins (everything a host reads about a variable).
VARIABLE_FIELDS = ("name", "valueReference", "causality", "variability", "initial", "type", "unit", "start",
                   "description", "declaredType", "min", "max", "nominal", "quantity", "displayUnit")
SIM1_TARGET = (10.0, 8.0, math.pi / 3)


# ====================================================================== helpers
@functools.cache
def model_description(name: str) -> ModelDescription:
    """The parsed modelDescription.xml of a built FMU (cached).

    Parameters
    ----------
    name
        FMU name, e.g. ``OmniMavPlantNative``.
    """
    return read_model_description(str(fmu_path(name)))


def variable_fields(variable: ModelVariable) -> tuple:
    """The attributes of :data:`VARIABLE_FIELDS` of one variable (unit by name)."""
    values = []
    for field in VARIABLE_FIELDS:
        value = getattr(variable, field, None)
        values.append(getattr(value, "name", value) if field in ("unit", "declaredType", "displayUnit") else value)
    return tuple(values)


def model_structure(md: ModelDescription) -> dict[str, list[tuple[str, tuple[str, ...], tuple | None]]]:
    """Outputs, initial unknowns and derivatives: ``(variable, dependencies, dependenciesKind)``."""
    def unknowns(items) -> list[tuple[str, tuple[str, ...], tuple | None]]:
        return [(u.variable.name, tuple(d.name for d in u.dependencies or ()),
                 None if u.dependenciesKind is None else tuple(u.dependenciesKind)) for u in items]

    return {"outputs": unknowns(md.outputs), "initialUnknowns": unknowns(md.initialUnknowns),
            "derivatives": unknowns(md.derivatives)}


def units(md: ModelDescription) -> list[tuple[str, str, list[str]]]:
    """The unit definitions: name, base unit and display units, as text."""
    return [(u.name, repr(u.baseUnit), [repr(d) for d in u.displayUnits]) for u in md.unitDefinitions]


def names_of(inst: Instance, causality: str) -> list[str]:
    """Names of the variables of one causality, in value-reference order."""
    return [v.name for v in inst.model_description.modelVariables if v.causality == causality]


def same_text(message: str) -> str:
    """A log message with the native model names replaced by their twins' (``...Native '`` -> ``... '``)."""
    return re.sub(r"\b(OmniMav\w+?)Native\b", r"\1", message)


def plant_inputs(inst: Instance) -> Callable[[int, float], dict[str, float]]:
    """A non-trivial, changing plant drive: thrusts about hover, the first thrust negative over
    steps 40-49 and the second over 120-124 (clamped), u_Nd or tau_a swinging about 0, and the
    three disturbances d_x, d_y, d_phi.

    Parameters
    ----------
    inst
        A plant instance (its input names fix which thrusts there are).

    Returns
    -------
    callable
        ``inputs(k, t)``: the inputs of step k at time t.
    """
    commands = [n for n in names_of(inst, "input") if not n.startswith("d_")]
    hover = dict(zip(commands, inst.get(commands)))

    def inputs(k: int, t: float) -> dict[str, float]:
        values = {}
        for i, name in enumerate(commands):
            if name in ("u_Nd", "tau_a"):
                values[name] = 0.4 * math.sin(2.0 * t + i)
            else:
                values[name] = hover[name] * (1.0 + 0.15 * math.sin(1.5 * t + i))
        if 40 <= k < 50:
            values[commands[0]] = -3.0 - 0.01 * k
        if 120 <= k < 125:
            values[commands[1]] = -0.5
        values.update({"d_x": 0.5 * math.cos(t), "d_y": -0.3 + 0.2 * math.sin(3.0 * t), "d_phi": 0.05 * math.sin(t)})
        return values

    return inputs


def controller_inputs(k: int, t: float) -> dict[str, float]:
    """A controller drive whose body swings theta_1 through -pi/2 around k = 7-8 (the singular
    flag and the memory of the side of det D take part)."""
    return {"x": 0.1 * k, "y": -0.05 * k, "phi": 0.02 * k, "theta[1]": -1.2 - 0.05 * k, "theta[2]": 0.1,
            "vx": 0.3, "omega": -0.1, "theta_dot[1]": 0.2 * math.sin(k), "x_ref": 1.0, "y_ref_d2": 0.5,
            "phi_ref": 0.3}


def drive(inst: Instance, steps: Sequence[float], inputs: Callable[[int, float], Mapping[str, float]] | None = None
          ) -> list[list[float]]:
    """Step an initialised instance, setting ``inputs(k, t)`` before step k; the outputs before
    the first step and after every step.

    Returns
    -------
    list of list of float
        One row of every output (value-reference order) per communication point.
    """
    outputs = names_of(inst, "output")
    rows = [inst.get(outputs)]
    for k, h in enumerate(steps):
        if inputs is not None:
            inst.set(inputs(k, inst.time))
        inst.step(h)
        rows.append(inst.get(outputs))
    return rows


def closed_loop(ssp: Path | System, scenario: str, **options) -> Result:
    """A master run of ``scenario`` on an SSP at step :data:`H` over the scenario's stop time.

    Parameters
    ----------
    ssp
        The SSP file (or a system read from one).
    scenario
        Parameter set (``sim1``...).
    **options
        Further :class:`RunOptions` fields (they win over the defaults here).
    """
    settings = {"stop_time": get_scenario(scenario).stop_time, "step_size": H, "parameter_set": scenario,
                "logging_on": False, **options}
    return run(ssp, RunOptions(**settings))


def column_differences(a: Result, b: Result) -> dict[str, float]:
    """Largest absolute difference of every recorded column of two runs on the same time grid."""
    assert a.columns == b.columns
    np.testing.assert_array_equal(a.time, b.time)
    return dict(zip(a.columns, np.abs(a.values - b.values).max(axis=0).tolist()))


class RawSlave:
    """An FMPy FMU2Slave of an extracted FMU instantiated with a GUID of the caller's choice,
    its log messages kept in :attr:`messages` as (status label, text)."""

    def __init__(self, name: str, directory: Path, guid: str) -> None:
        md = model_description(name)
        self.messages: list[tuple[str, str]] = []
        self._logger = fmi2CallbackLoggerTYPE(
            lambda env, instance, status, category, message: self.messages.append(
                (STATUS[status], message.decode("utf-8", "replace"))))
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.slave = FMU2Slave(guid=guid, unzipDirectory=str(directory),
                               modelIdentifier=md.coSimulation.modelIdentifier, instanceName="raw")

    def instantiate(self) -> bool:
        """fmi2Instantiate; False if it returned NULL."""
        try:
            self.slave.instantiate(callbacks=self.callbacks)
        except Exception:  # noqa: BLE001  (FMPy raises a bare Exception for a NULL instance)
            return False
        return True


def fresh_build(destination: Path, names: Sequence[str], environment: Mapping[str, str]) -> subprocess.Popen:
    """Start ``python -m fmu_src.build.native DESTINATION --only NAMES...`` (not waited for).

    Parameters
    ----------
    destination
        Output directory.
    names
        Native FMU names.
    environment
        Variables added to this process's environment (a build must not depend on them).
    """
    return subprocess.Popen([sys.executable, "-m", "fmu_src.build.native", str(destination), "--only", *names],
                            cwd=ROOT, env={**os.environ, **environment}, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def archive_members(path: Path) -> dict[str, bytes]:
    """Every member of a zip archive by name."""
    with zipfile.ZipFile(path) as archive:
        return {name: archive.read(name) for name in archive.namelist()}


# ====================================================================== 1. twin interface
@pytest.mark.parametrize("twin", PYTHONFMU_NAMES)
def test_twin_variables_and_structure_are_equal(twin: str) -> None:
    python, native = model_description(twin), model_description(f"{twin}Native")
    assert len(native.modelVariables) >= len(python.modelVariables) > 10
    for ours, theirs in zip(native.modelVariables, python.modelVariables):
        assert variable_fields(ours) == variable_fields(theirs), (ours.name, theirs.name)
    # the native plants add their state derivatives for Model Exchange (test_model_exchange.py), after the twin's
    added = [v.name for v in native.modelVariables[len(python.modelVariables):]]
    states = [u.variable.derivative.name for u in native.derivatives]
    state_outputs = [v.name for v in python.modelVariables if v.causality == "output" and v.type == "Real"]
    assert states == (state_outputs if twin.startswith("OmniMavPlant") else [])
    assert added == [f"der({name})" for name in states]
    structure, twin_structure = model_structure(native), model_structure(python)
    assert structure["outputs"] == twin_structure["outputs"] and not twin_structure["derivatives"]
    assert [name for name, _, _ in structure["derivatives"]] == added
    assert structure["initialUnknowns"][: len(twin_structure["initialUnknowns"])] == twin_structure["initialUnknowns"]
    assert [name for name, _, _ in structure["initialUnknowns"][len(twin_structure["initialUnknowns"]):]] == added
    assert any(deps for _, deps, _ in model_structure(python)["outputs"]) == twin.startswith("OmniMavController")
    assert units(native) == units(python)
    for field in ("startTime", "stopTime", "tolerance", "stepSize"):
        assert getattr(native.defaultExperiment, field) == getattr(python.defaultExperiment, field), field
    assert native.description == python.description
    assert native.variableNamingConvention == python.variableNamingConvention
    # only the identity differs
    assert native.modelName == f"{python.modelName}Native"
    assert native.coSimulation.modelIdentifier == f"{python.coSimulation.modelIdentifier}Native"
    assert native.guid != python.guid
    assert native.generationTool != python.generationTool


@pytest.mark.parametrize("name", NATIVE_NAMES)
def test_native_capabilities_and_listed_sources(name: str) -> None:
    md = model_description(name)
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and cs.canHandleVariableCommunicationStepSize
    assert not cs.needsExecutionTool
    (build,) = md.buildConfigurations
    assert build.modelIdentifier == cs.modelIdentifier
    listed = [f for files in build.sourceFileSets for f in files.sourceFiles]
    assert "fmi2_slave.c" in listed and "kernels.c" in listed
    members = set(zipfile.ZipFile(fmu_path(name)).namelist())
    missing = [f for f in listed if f"sources/{f}" not in members]
    assert not missing, missing
    # every file a listed source includes with "" is shipped too (test 6 compiles them), but the
    # standard's own headers, which a tool has
    with zipfile.ZipFile(fmu_path(name)) as archive:
        included = {h for f in listed for h in re.findall(r'#include "([^"]+)"', archive.read(f"sources/{f}").decode())}
    assert {f"sources/{h}" for h in included - {"fmi2Functions.h"}} <= members, included


# ====================================================================== 2. open loop, bit for bit
@pytest.mark.parametrize("plant", PLANTS)
def test_plant_open_loop_equals_the_twin_bit_for_bit(plant: str) -> None:
    parameters = {"phi0": 0.2, "vx0": 0.5, "theta0[1]": 0.1, "omega0": -0.3, "max_step": 3e-3, "m_b": 4.5}
    python, native = Instance(plant), Instance(f"{plant}Native")
    try:
        for inst in (python, native):
            inst.initialize(parameters)
        ours, theirs = drive(native, STEPS, plant_inputs(native)), drive(python, STEPS, plant_inputs(python))
        for k, (a, b) in enumerate(zip(ours, theirs)):
            assert a == b, (k, a, b)  # floats compared with ==
        outputs = names_of(native, "output")
        assert ours[-1][outputs.index("clamp_count")] == 15  # both clamping episodes were counted
        assert len({tuple(r) for r in ours}) == len(ours)  # every step moved the state
        assert [(s, same_text(m)) for s, m in native.messages] == python.messages  # the clamping warnings
        assert len(native.warnings()) == 2 and native.errors() == []
    finally:
        python.free()
        native.free()


@pytest.mark.parametrize("mode", [0, 1, 2])
def test_reference_equals_the_twin_bit_for_bit(mode: int) -> None:
    parameters = {"mode": mode, "x_target": -2.5, "y_target": 3.25, "phi_target": 0.7, "radius": 1.7,
                  "x_center": 0.4, "y_center": -1.1, "rate": 0.83, "phi_amplitude": 0.45, "phi_rate": 1.9}
    python, native = Instance("OmniMavReference"), Instance("OmniMavReferenceNative")
    try:
        for inst in (python, native):
            inst.initialize(parameters, start_time=0.35)
        ours, theirs = drive(native, STEPS), drive(python, STEPS)
        assert ours == theirs
        moving = len({tuple(r) for r in ours})
        assert moving == (1 if mode == 0 else len(ours))
        if mode == 0:
            assert ours[0][0] == -2.5 and ours[0][5] == 3.25 and ours[0][10] == 0.7
        assert native.messages == [] and python.messages == []
    finally:
        python.free()
        native.free()


# ====================================================================== 3. closed loop
@pytest.mark.parametrize("loop, scenario", [(loop, sc) for loop in LOOPS for sc in SCENARIO_NAMES])
def test_native_closed_loop_reproduces_the_pythonfmu_loop(ssp_dir: Path, loop: str, scenario: str) -> None:
    python = closed_loop(ssp_dir / f"{loop}.ssp", scenario)
    native = closed_loop(ssp_dir / f"{LOOPS[loop]}.ssp", scenario)
    assert python.ok and native.ok, (python.message, native.message)
    assert native.final_time == get_scenario(scenario).stop_time
    differences = column_differences(native, python)
    worst = max(differences, key=differences.get)
    print(f"\n{LOOPS[loop]} vs {loop}, {scenario}, h = {H}: max |difference| {differences[worst]:.3g} ({worst}); "
          f"wall {native.wall_time:.2f} s vs {python.wall_time:.2f} s")
    assert differences[worst] < 1e-9, differences
    assert np.ptp(native["plant.vx"]) + np.ptp(native["plant.omega"]) > 0.05  # the vehicle moved
    if scenario == "sim1":
        pose = [native[f"plant.{n}"][-1] for n in ("x", "y", "phi")]
        assert np.abs(np.subtract(pose, SIM1_TARGET)).max() < 1e-3, pose


# ====================================================================== 4. libcosim
LIBCOSIM_SCRIPT = textwrap.dedent("""
    import json, sys
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.WARNING)
    ssp, step, stop = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    execution = CosimExecution.from_ssp_file(ssp, step_size=step)
    observer = CosimObserver.create_time_series()
    execution.add_observer(observer)
    series = []
    for component in ("plant", "controller"):
        index = execution.slave_index_from_instance_name(component)
        for v in execution.slave_variables(index):
            if v.causality == 2 and v.type == 0:  # Real outputs
                series.append((f"{component}.{v.name.decode()}", index, v.reference))
                observer.start_time_series(index, v.reference, CosimVariableType.REAL)
    assert execution.simulate_until(target_time=stop)
    out = {}
    for name, index, reference in series:
        times, steps, values = observer.time_series_real_samples(index, reference, from_step=0,
                                                                 sample_count=stop // step + 2)
        out[name] = {"step": list(steps), "time": list(times), "value": list(values)}
    del execution
    print("RESULT " + json.dumps(out))
""")


def run_libcosim(ssp: Path, h: float, stop: float) -> dict[str, dict[str, np.ndarray]]:
    """Run an SSP in libcosim (fixed-step Jacobi) in a child process, so that its FMU instances
    cannot disturb this one.

    Returns
    -------
    dict
        ``{"plant.x": {"step": ..., "time": ... [s], "value": ...}}`` for every Real output of
        the plant and the controller, one sample per step.
    """
    command = [sys.executable, "-c", LIBCOSIM_SCRIPT, str(ssp), str(round(h * 1e9)), str(round(stop * 1e9))]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    (line,) = [ln for ln in done.stdout.splitlines() if ln.startswith("RESULT ")]
    series = json.loads(line.removeprefix("RESULT "))
    return {name: {"step": np.array(s["step"]), "time": np.array(s["time"]) * 1e-9, "value": np.array(s["value"])}
            for name, s in series.items()}


@pytest.mark.skipif(importlib.util.find_spec("libcosimpy") is None, reason="libcosimpy is not installed")
def test_libcosim_runs_the_native_ssp_like_the_master_in_jacobi(ssp_dir: Path) -> None:
    ssp, stop = ssp_dir / "ClosedLoopNative.ssp", 20.0
    theirs = run_libcosim(ssp, H, stop)
    jacobi = closed_loop(ssp, "sim1", method="jacobi")
    seidel = closed_loop(ssp, "sim1")
    assert jacobi.ok and seidel.ok
    # controller.condition is an unconnected algebraic output: libcosim samples it after the
    # step, before the new inputs arrive, the master after the exchange; it is not compared
    compared = [n for n in theirs if n != "controller.condition"]
    assert len(compared) == 10 + 3
    differences, gauss_seidel = {}, {}
    for name in compared:
        series = theirs[name]
        assert len(series["step"]) == round(stop / H)  # steps 0 ... N-1 (the last one ends at stop)
        rows = series["step"]
        np.testing.assert_allclose(jacobi.time[rows], series["time"], rtol=0, atol=1e-12)
        differences[name] = float(np.abs(jacobi[name][rows] - series["value"]).max())
        gauss_seidel[name] = float(np.abs(seidel[name][rows] - series["value"]).max())
    worst = max(differences, key=differences.get)
    print(f"\nlibcosim vs master (Jacobi) on ClosedLoopNative.ssp, sim1, h = {H}: max |difference| "
          f"{differences[worst]:.3g} ({worst}); vs Gauss-Seidel {max(gauss_seidel.values()):.3g}")
    assert differences[worst] < 1e-9, differences
    assert max(gauss_seidel.values()) > 1e-3  # the comparison tells the two exchange orders apart
    final = [theirs[f"plant.{n}"]["value"][-1] for n in ("x", "y", "phi")]
    assert np.abs(np.subtract(final, SIM1_TARGET)).max() < 2e-3, final


# ====================================================================== 5. reproducible build
def test_native_build_is_reproducible(tmp_path: Path) -> None:
    """Two builds at once into two directories, with other hash seeds and time zones (so other
    staging directories, set orders and local times): the same bytes."""
    names = ("OmniMavReferenceNative", "OmniMavPlantNative")
    environments = {"one": {"PYTHONHASHSEED": "1", "TZ": "UTC"}, "two": {"PYTHONHASHSEED": "2", "TZ": "Asia/Kolkata"}}
    builds = {d: fresh_build(tmp_path / d, names, env) for d, env in environments.items()}
    for process in builds.values():
        _, err = process.communicate(timeout=300)  # every platform's binaries (zig's cache warm)
        assert process.returncode == 0, err
    for name in (*names, *(f"fmi3/{n}" for n in names)):  # a name builds its FMI 2.0 and 3.0 FMUs
        one, two = (tmp_path / d / f"{name}.fmu" for d in builds)
        assert one.read_bytes() == two.read_bytes(), name
        members = archive_members(one)
        assert any(m.startswith("binaries/") for m in members) and "modelDescription.xml" in members
        # and it is the FMU of dist/'s variable table
        fresh = read_model_description(str(one))
        assert [variable_fields(v) for v in fresh.modelVariables] == \
               [variable_fields(v) for v in model_description(name).modelVariables]


# ====================================================================== 6. sources compile on their own
@pytest.mark.parametrize("name, component", [("OmniMavControllerNative", "controller"), ("OmniMavPlantNative", "plant")])
def test_shipped_sources_compile_into_an_equivalent_binary(tmp_path: Path, ssp_dir: Path, name: str,
                                                           component: str) -> None:
    """Compiled with plain flags (no -fvisibility=hidden: the sources hide their internals, else
    the plant's `advance` binds to glibc's regexp `advance` and doStep crashes)."""
    members = archive_members(fmu_path(name))
    binary = f"binaries/linux64/{name}.so"  # this machine's, among every platform's
    assert binary in members
    sources = tmp_path / "sources"
    sources.mkdir()
    for member, data in members.items():
        if member.startswith("sources/"):
            (sources / member.removeprefix("sources/")).write_bytes(data)
    listed = [f for files in model_description(name).buildConfigurations[0].sourceFileSets for f in files.sourceFiles]
    assert sorted(p.name for p in sources.glob("*.c")) == sorted(listed)
    library = tmp_path / Path(binary).name
    compiler = os.environ.get("CC", "cc")
    command = [compiler, "-shared", "-fPIC", "-O2", f"-I{sources}", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
               "-o", str(library), *map(str, sorted(sources.glob("*.c"))), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert library.read_bytes() != members[binary]  # another binary (other flags), the same sources
    rebuilt = tmp_path / f"{name}.fmu"
    with zipfile.ZipFile(rebuilt, "w", zipfile.ZIP_DEFLATED) as archive:
        for member, data in members.items():
            archive.writestr(member, library.read_bytes() if member == binary else data)
    system = read_ssp(ssp_dir / "ClosedLoopNative.ssp")
    swapped = dataclasses.replace(system, components={**system.components, component: rebuilt})
    shipped = closed_loop(system, "circle-attitude")
    ours = closed_loop(swapped, "circle-attitude")
    assert shipped.ok and ours.ok, (shipped.message, ours.message)
    assert column_differences(ours, shipped) == {c: 0.0 for c in shipped.columns}


# ====================================================================== 7. error paths of the C layer
@pytest.fixture(params=("OmniMavPlantNative", "fmi3/OmniMavPlantNative"))
def plant(request) -> Iterator[Instance]:
    """The native Type 2 plant (FMI 2.0, then FMI 3.0: the same checks and messages), initialised,
    after 5 steps with a thrust off hover."""
    inst = Instance(request.param, "plant")
    inst.initialize({"theta0[1]": 0.2})
    inst.set({"f[1]": 50.0, "u_Ns": 41.0, "u_Nd": 0.3})
    for _ in range(5):
        inst.step(0.01)
    yield inst
    inst.free()


def deserialize_status(inst: Instance, blob: bytes) -> int:
    """FMI status of ``fmi2DeSerializeFMUstate(blob)`` into ``inst`` (a state made is freed)."""
    made = []
    status = status_of(lambda: made.append(inst.slave.deSerializeFMUstate(blob)))
    for state in made:
        inst.slave.freeFMUstate(state)
    return status


def test_deserialize_refuses_truncated_and_foreign_states(plant: Instance) -> None:
    state = plant.slave.getFMUstate()
    blob = bytes(plant.slave.serializeFMUstate(state))
    plant.slave.freeFMUstate(state)
    assert deserialize_status(plant, blob) == 0  # the intact blob is accepted
    assert deserialize_status(plant, blob[:-1]) == 3
    assert f"serialized FMU state has {len(blob) - 1} bytes, this FMU's have {len(blob)}" in plant.errors()[-1]
    assert deserialize_status(plant, blob + b"\0") == 3
    folder = "fmi3/" if plant.fmi3 else ""  # the other FMUs of the plant's FMI version
    reference = Instance(f"{folder}OmniMavReferenceNative", "reference")
    servo = Instance(f"{folder}OmniMavPlantServoNative", "servo")
    try:
        # another FMU's state: a reference is smaller, a servo plant the same size but another GUID
        assert deserialize_status(reference, blob) == 3
        assert f"serialized FMU state has {len(blob)} bytes" in reference.errors()[-1]
        servo.initialize()
        state = servo.slave.getFMUstate()
        foreign = bytes(servo.slave.serializeFMUstate(state))
        servo.slave.freeFMUstate(state)
        assert len(foreign) == len(blob)
        assert deserialize_status(plant, foreign) == 3
        message = plant.errors()[-1]
        assert "from another FMU" in message and model_description(f"{folder}OmniMavPlantServoNative").guid in message
        assert model_description(f"{folder}OmniMavPlantNative").guid in message
        # a corrupted header byte is refused the same way
        assert deserialize_status(plant, bytes([blob[0] ^ 1]) + blob[1:]) == 3
        assert "from another FMU" in plant.errors()[-1]
    finally:
        reference.free()
        servo.free()
    errors = len(plant.errors())
    assert status_of(lambda: plant.step(0.01)) == 0 and len(plant.errors()) == errors  # the instance is unharmed


@pytest.mark.parametrize("name", NATIVE_NAMES)
def test_instantiate_with_a_wrong_guid_fails_naming_both(name: str, tmp_path: Path) -> None:
    directory = Path(extract(str(fmu_path(name)), unzipdir=str(tmp_path)))
    wrong = "{00000000-0000-0000-0000-000000000000}"
    raw = RawSlave(name, directory, wrong)
    assert not raw.instantiate()
    ((status, message),) = raw.messages
    assert status == "Error"
    assert f"GUID {wrong} does not match this FMU's {model_description(name).guid}" in message
    right = RawSlave(name, directory, model_description(name).guid)  # the control: the right GUID
    assert right.instantiate() and right.messages == []
    right.slave.freeInstance()


def test_string_access_is_refused(plant: Instance) -> None:
    calls = (lambda: plant.slave.getString([plant.vr("x")]), lambda: plant.slave.setString([plant.vr("m_b")], ["1"]))
    for call in calls:
        before = len(plant.errors())
        assert status_of(call) == 3
        assert plant.errors()[before:] == ["OmniMavPlantNative 'plant': this FMU has no String variables"]


def test_unknown_value_reference_is_refused_naming_it(plant: Instance) -> None:
    vr = len(plant.variables)
    assert status_of(lambda: plant.slave.getReal([vr])) == 3
    assert plant.errors()[-1] == f"OmniMavPlantNative 'plant': no variable has value reference {vr}"
    before = plant.get(["f[1]"])
    assert status_of(lambda: plant.slave.setReal([plant.vr("f[1]"), vr], [12.0, 1.0])) == 3
    assert plant.errors()[-1].endswith(f"no variable has value reference {vr}")
    assert before != [12.0] and plant.get(["f[1]"]) == [12.0]  # the valid one of the call is set


@pytest.mark.parametrize("fmu, variable, access", [
    ("OmniMavPlantNative", "clamp_count", "Real"),
    ("OmniMavPlantNative", "x", "Integer"),
    ("OmniMavControllerNative", "singular", "Real"),
    ("OmniMavControllerNative", "u_Nd", "Boolean"),
    ("OmniMavReferenceNative", "mode", "Real"),
])
def test_access_with_the_wrong_type_names_the_variable(fmu: str, variable: str, access: str) -> None:
    inst = Instance(fmu)
    try:
        inst.initialize()
        getter = getattr(inst.slave, f"get{access}")
        vr, kind = inst.vr(variable), inst.variables[variable].type
        assert status_of(lambda: getter([vr])) == 3
        (error,) = inst.errors()
        assert re.fullmatch(rf"{fmu} 'instance': {re.escape(variable)} \(value reference {vr}\) is an? {kind}, "
                            rf"not an? {access}", error), error
        assert status_of(lambda: inst.get([variable])) == 0  # with its own type it reads
    finally:
        inst.free()


def test_outputs_and_fixed_parameters_cannot_be_set(plant: Instance) -> None:
    x = plant.get(["x"])
    assert status_of(lambda: plant.slave.setReal([plant.vr("x")], [1.0])) == 3
    assert plant.errors()[-1] == "OmniMavPlantNative 'plant': x is an output and cannot be set"
    assert status_of(lambda: plant.slave.setInteger([plant.vr("clamp_count")], [7])) == 3
    assert plant.errors()[-1].endswith("clamp_count is an output and cannot be set")
    assert plant.get(["x", "clamp_count"]) == [*x, 0]
    assert status_of(lambda: plant.slave.setReal([plant.vr("m_b")], [6.5])) == 3
    assert plant.errors()[-1].endswith("parameter m_b is fixed: set it before initialisation (ignored 6.5)")
    assert plant.get(["m_b"]) == [5.0]
    reference = Instance("OmniMavReferenceNative")
    try:
        reference.initialize()
        assert status_of(lambda: reference.slave.setInteger([reference.vr("mode")], [1])) == 3
        assert reference.errors()[-1].endswith("parameter mode is fixed: set it before initialisation (ignored 1.0)")
        assert reference.get(["mode"]) == [0]
    finally:
        reference.free()


@pytest.mark.parametrize("name, parameters", [
    ("OmniMavPlantNative", {"theta0[1]": 0.3, "omega0": 0.2, "m_b": 5.4, "max_step": 2e-3}),
    ("OmniMavPlantType1Native", {"phi0": -0.4, "vy0": 1.0}),
    ("OmniMavControllerNative", {"m_b": 5.3, "pole[1]": -0.8}),
    ("OmniMavReferenceNative", {"mode": 2, "phi_rate": 1.3, "radius": 2.0}),
])
def test_reset_then_reinitialise_repeats_the_trajectory(name: str, parameters: dict[str, float]) -> None:
    inst = Instance(name)
    try:
        steps = STEPS[:60]
        inst.initialize(parameters)
        inputs = (plant_inputs(inst) if "Plant" in name else controller_inputs if "Controller" in name else None)
        first = drive(inst, steps, inputs)
        assert len({tuple(r) for r in first}) > 30
        assert inst.slave.reset() == 0
        # back to the start values: the parameters set before are forgotten (read in initialization mode)
        starts = [float(model_description(name).modelVariables[inst.vr(n)].start) for n in parameters]
        inst.slave.setupExperiment(startTime=0.0)
        inst.slave.enterInitializationMode()
        assert inst.get(list(parameters)) == starts
        inst.set(parameters)
        inst.slave.exitInitializationMode()
        inst.time = 0.0
        assert drive(inst, steps, inputs) == first  # bit for bit, clamp counters and flags included
        assert inst.errors() == []
    finally:
        inst.free()


@pytest.mark.parametrize("name", [f"{p}Native" for p in PLANTS])
def test_diverging_thrust_is_an_error_and_keeps_the_last_finite_state(name: str) -> None:
    inst = Instance(name)
    try:
        inst.initialize()
        thrust = names_of(inst, "input")[0]
        inst.set({thrust: 60.0})
        for _ in range(10):
            inst.step(0.01)
        outputs = names_of(inst, "output")
        last = inst.get(outputs)
        assert max(abs(v) for v in last[:-1]) > 1e-3  # not the start state
        inst.set({thrust: 1e300})
        assert status_of(lambda: inst.slave.doStep(inst.time, 0.01)) == 3
        (error,) = inst.errors()
        assert f"{name} 'instance': doStep({inst.time!r}, 0.01) failed" in error and "the motion diverged" in error
        after = inst.get(outputs)
        assert all(math.isfinite(v) for v in after) and after == last
        # the instance goes on from that state with a sane thrust
        inst.set({thrust: 60.0})
        inst.step(0.01)
        assert all(math.isfinite(v) for v in inst.get(outputs)) and inst.get(outputs) != last
    finally:
        inst.free()


def test_get_integer_with_many_references_returns_them(plant: Instance) -> None:
    vrs = [plant.vr("clamp_count")] * (len(plant.variables) + 1)
    assert status_of(lambda: plant.slave.getInteger(vrs)) == 0, plant.messages


# ====================================================================== 8. the singular flag
@pytest.mark.parametrize("loop", LOOPS)
def test_singular_flag_stops_the_native_loop_like_the_pythonfmu_loop(ssp_dir: Path, loop: str) -> None:
    options = {"stop_time": 10.0, "parameters": {"reference.phi_target": 2.0}, "stop_when": ("controller.singular",)}
    python = closed_loop(ssp_dir / f"{loop}.ssp", "sim1", **options)
    native = closed_loop(ssp_dir / f"{LOOPS[loop]}.ssp", "sim1", **options)
    assert not python.ok and not native.ok
    assert python.message.startswith("stopped at t = 3.7")  # before the stop time, on the flag
    assert "controller.singular is true" in python.message and "decoupling matrix D is singular" in python.message
    assert native.final_time == python.final_time and native.info["failed_at"] == python.info["failed_at"]
    assert same_text(native.message) == python.message
    assert native["controller.singular"][-1] == 1 and not native["controller.singular"][:-1].any()
    differences = column_differences(native, python)
    assert max(differences.values()) < 1e-9, differences


# ====================================================================== 9. a clean exit
def test_a_process_using_every_native_fmu_exits_cleanly() -> None:
    """Every native FMU instantiated twice, stepped, its state saved, restored and freed, and the
    native closed loop run three times through the master: the process then exits with status 0
    under glibc's strict heap checks (MALLOC_CHECK_=3). The test session itself skips its
    teardown because of the PythonFMU FMUs (tests/conftest.py); the native FMUs must not need that."""
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(ROOT / "tests")!r})
        from fmu_support import NATIVE_NAMES, Instance
        from harness.cosim.master import run
        from harness.cosim.options import RunOptions
        for name in NATIVE_NAMES:
            instances = [Instance(name, f"{{name}}-{{k}}") for k in range(2)]
            for inst in instances:
                inst.initialize()
                inst.step(0.01)
                state = inst.slave.getFMUstate()
                inst.step(0.01)
                inst.slave.setFMUstate(state)
                inst.slave.freeFMUstate(state)
                inst.free()
        for scenario in ("sim1", "circle", "sim2"):
            result = run({str(ROOT / "dist" / "ClosedLoopNative.ssp")!r},
                         RunOptions(stop_time=2.0, step_size=0.01, parameter_set=scenario))
            assert result.ok, result.message
        print("done")
    """)
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "MALLOC_CHECK_": "3", "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0 and done.stdout.strip().endswith("done"), done.stderr[-3000:]
