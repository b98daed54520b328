"""Build every FMU into a directory: ``python -m fmu_src.build.pythonfmu dist``.

Each FMU carries, under ``resources/``:

* ``<bundle>_slave.py``: the slave script PythonFMU loads (a few lines naming the class),
* ``<bundle>/lib/``: a private copy of the library modules it runs on (numpy/scipy only) with
  the generated kernels of its configuration in ``lib/_kernels/`` (no sympy at run time),
* ``<bundle>/fmu/``: the slave adapters of this directory (runtime, library, plant/controller/reference),

where ``<bundle>`` is unique per FMU (``omnimav_fmu_plant``, ``omnimav_fmu_controller_servo``,
...), so that every FMU loads in one Python process (DESIGN.md section 8). The build then
rewrites modelDescription.xml from the slaves' variable tables (units, descriptions, initial,
dependencies) and puts the status shim (``fmu_src/shim``, compiled here with the C compiler)
in front of PythonFMU's binary on Linux.
"""
from __future__ import annotations

import argparse
import importlib
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

from omnimav_fmu import ModelConfig
from omnimav_fmu.kernels import kernel_path

from ..pythonfmu.runtime import ALL_PARAMETERS, Var

HERE = Path(__file__).resolve().parent
SLAVES_PACKAGE = "fmu_src.pythonfmu"
SLAVES_DIR = HERE.parent / "pythonfmu"
LIBRARY_DIR = HERE.parents[1] / "omnimav_fmu"

#: Library files an FMU does not need at run time (the rest of the package's top level is
#: copied: the kernel source hash reads several of them, and none imports sympy or
#: python-control on the evaluation path, which the tests check).
LIBRARY_EXCLUDE: tuple[str, ...] = ("__pycache__", "_kernels")

#: Slave modules copied into every FMU (``library`` rewritten to import the private copy).
SLAVE_MODULES: tuple[str, ...] = ("runtime", "library", "signals", "plant", "controller", "reference")

#: SI base-unit exponents of every unit the FMUs use (FMI 2.0 UnitDefinitions).
UNIT_DEFINITIONS: dict[str, dict[str, int]] = {
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m/s3": {"m": 1, "s": -3},
    "m/s4": {"m": 1, "s": -4},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "rad/s3": {"rad": 1, "s": -3},
    "rad/s4": {"rad": 1, "s": -4},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
}


@dataclass(frozen=True)
class FmuSpec:
    """One FMU to build.

    Attributes
    ----------
    model
        modelIdentifier and file name (``OmniMavPlant`` -> ``OmniMavPlant.fmu``).
    bundle
        Unique Python package name of its private code.
    module, base
        Slave module (in this directory) and the class the script's slave derives from.
    attributes
        Class attributes the script sets (the configuration).
    kernels
        Configurations whose generated kernels the FMU carries.
    description
        Model description.
    stop_time, step_size
        DefaultExperiment.
    """

    model: str
    bundle: str
    module: str
    base: str
    attributes: tuple[tuple[str, int], ...]
    kernels: tuple[ModelConfig, ...]
    description: str
    stop_time: float = 20.0
    step_size: float = 0.01


_PLANT_TEXT = "Planar omnidirectional MAV (Ali, Gabellieri & Franchi), {}: state outputs, thrust inputs"
FMUS: tuple[FmuSpec, ...] = (
    FmuSpec("OmniMavPlant", "omnimav_fmu_plant", "plant", "PlantSlave",
            (("VEHICLE_TYPE", 2), ("N_LINKS", 2), ("OPTION", 2)), (ModelConfig(2, 2, 2),),
            _PLANT_TEXT.format("Type 2, N = 2, option 2 (coupled-rotor module)"), 10.0),
    FmuSpec("OmniMavPlantServo", "omnimav_fmu_plant_servo", "plant", "PlantSlave",
            (("VEHICLE_TYPE", 2), ("N_LINKS", 2), ("OPTION", 1)), (ModelConfig(2, 2, 1),),
            _PLANT_TEXT.format("Type 2, N = 2, option 1 (servo on joint 2)"), 10.0),
    FmuSpec("OmniMavPlantType1", "omnimav_fmu_plant_type1", "plant", "PlantSlave",
            (("VEHICLE_TYPE", 1), ("N_LINKS", 3), ("OPTION", 0)), (ModelConfig(1, 3),),
            _PLANT_TEXT.format("Type 1, N = 3 (all joints passive)"), 10.0),
    FmuSpec("OmniMavController", "omnimav_fmu_controller", "controller", "ControllerSlave",
            (("OPTION", 2),), (ModelConfig(2, 2, 2),),
            "Dynamic feedback-linearising pose controller for the Type 2, N = 2, option 2 plant "
            "(outputs f[1], u_Ns, u_Nd)"),
    FmuSpec("OmniMavControllerServo", "omnimav_fmu_controller_servo", "controller", "ControllerSlave",
            (("OPTION", 1),), (ModelConfig(2, 2, 1),),
            "Dynamic feedback-linearising pose controller for the Type 2, N = 2, option 1 (servo) plant "
            "(outputs f[1], u_Ns, tau_a)"),
    # the reference's C is in every configuration's kernels: it carries the nominal one's
    FmuSpec("OmniMavReference", "omnimav_fmu_reference", "reference", "ReferenceSlave", (), (ModelConfig(),),
            "Pose reference (set-point, circle, circle with sinusoidal attitude) with derivatives up to order 4"),
)


# ---------------------------------------------------------------------- staging
def kernel_files(config: ModelConfig) -> list[Path]:
    """The generated kernel files of ``config`` (Python module, C source and library if built).

    Generates them now if they are not cached.
    """
    module = kernel_path(config)
    return [module] + [module.with_suffix(s) for s in (".c", ".so") if module.with_suffix(s).is_file()]


def slave_script(spec: FmuSpec) -> str:
    """Source of the slave script PythonFMU loads (its class must read ``class X(Fmi2Slave):``)."""
    lines = [
        f'"""Slave script of {spec.model}.fmu, written by fmu_src.build.pythonfmu: the code is in {spec.bundle}/."""',
        "import ctypes",
        "",
        "# PythonFMU's loader looks for 'class <Name>(Fmi2Slave):', hence the alias.",
        f"from {spec.bundle}.fmu.{spec.module} import {spec.base} as Fmi2Slave",
        "",
        "",
        f"class {spec.model}(Fmi2Slave):",
        f'    """{spec.description}."""',
        "",
        f"    description = {spec.description!r}",
    ]
    lines += [f"    {name} = {value!r}" for name, value in spec.attributes]
    lines += [
        "",
        "    def __init__(self, **kwargs):",
        "        # Defined here on purpose: with an inherited __init__, PythonFMU 0.7 crashes (SIGSEGV)",
        "        # on the second fmi2Instantiate in a process (measured).",
        "        # PythonFMU 0.7 drops a reference to this module's namespace that it does not own at every",
        "        # fmi2Instantiate (issue #228): the second instance in a process freed it, and the heap was",
        "        # found corrupt when the process exited. Each instance takes that reference back.",
        "        ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))",
        "        super().__init__(**kwargs)",
    ]
    return "\n".join(lines) + "\n"


def stage(spec: FmuSpec, directory: Path) -> Path:
    """Write the slave script and its private package into ``directory``; return the script."""
    package = directory / spec.bundle
    lib = package / "lib"
    fmu = package / "fmu"
    (lib / "_kernels").mkdir(parents=True)
    fmu.mkdir()
    (package / "__init__.py").write_text(f'"""Private code of {spec.model}.fmu."""\n')
    for path in sorted(LIBRARY_DIR.iterdir()):
        if path.name in LIBRARY_EXCLUDE:
            continue
        if path.is_dir():
            shutil.copytree(path, lib / path.name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        elif not path.name.endswith(".pyc"):
            shutil.copy2(path, lib / path.name)
    for config in spec.kernels:
        for path in kernel_files(config):
            shutil.copy2(path, lib / "_kernels" / path.name)
    (fmu / "__init__.py").write_text(f'"""Slave adapters of {spec.model}.fmu."""\n')
    for name in SLAVE_MODULES:
        text = (SLAVES_DIR / f"{name}.py").read_text()
        if name == "library":
            text = text.replace("from omnimav_fmu", "from ..lib")
            if "omnimav_fmu" in text.replace("``omnimav_fmu``", ""):
                raise RuntimeError("fmu_src/pythonfmu/library.py names omnimav_fmu outside its imports")
        (fmu / f"{name}.py").write_text(text)
    script = directory / f"{spec.bundle}_slave.py"
    script.write_text(slave_script(spec))
    return script


# ---------------------------------------------------------------------- modelDescription.xml
def _indices(names: Sequence[str], index: dict[str, int]) -> str:
    return " ".join(str(i) for i in sorted(index[n] for n in names))


def start_text(var: Var) -> str | None:
    """The ``start`` attribute of a variable in modelDescription.xml (None: it has none, an output
    whose initial value is calculated)."""
    if var.initial == "calculated":
        return None
    if var.type == "Real":
        return repr(float(var.start))
    if var.type == "Integer":
        return str(int(var.start))
    return "true" if var.start else "false"


def unit_definitions(variables: Sequence[Var]) -> ET.Element:
    """``<UnitDefinitions>`` of the units the variables use, in order of first use (FMI 2.0 and 3.0
    write them alike)."""
    units = ET.Element("UnitDefinitions")
    for unit in dict.fromkeys(v.unit for v in variables if v.unit):
        if unit not in UNIT_DEFINITIONS:
            raise RuntimeError(f"unit {unit!r} of {next(v.name for v in variables if v.unit == unit)} has no definition")
        ET.SubElement(ET.SubElement(units, "Unit", name=unit), "BaseUnit",
                      {k: str(v) for k, v in UNIT_DEFINITIONS[unit].items()})
    return units


Unknowns = list[tuple[Var, list[str]]]


def dependencies(variables: Sequence[Var]) -> tuple[Unknowns, Unknowns, Unknowns]:
    """The ``<ModelStructure>`` of a variable table, by name.

    Returns
    -------
    outputs
        Every output with the inputs it depends on directly (empty: none, a state).
    derivatives
        Every state derivative (Model Exchange) with the states and inputs it depends on, in
        state order.
    initial_unknowns
        Every output and state derivative whose initial value is calculated, with the
        parameters and inputs it is calculated from.
    """
    parameters = [v.name for v in variables if v.causality == "parameter"]
    inputs = {v.name for v in variables if v.causality == "input"}
    outputs = [v for v in variables if v.causality == "output"]
    derivatives = [v for v in variables if v.derivative is not None]
    initial = []
    for var in (*outputs, *derivatives):
        if var.initial == "calculated":
            known = parameters if var.initial_from == ALL_PARAMETERS else list(var.initial_from)
            direct = inputs.intersection(var.depends_on)  # a derivative's states are not known yet
            initial.append((var, sorted(set(known) | direct)))
    return [(v, list(v.depends_on)) for v in outputs], [(v, list(v.depends_on)) for v in derivatives], initial


def finalize_model_description(xml: bytes, variables: Sequence[Var], stop_time: float, step_size: float) -> bytes:
    """modelDescription.xml with the table's attributes, units, dependencies and initial unknowns.

    Parameters
    ----------
    xml
        PythonFMU's modelDescription.xml.
    variables
        The slave's variable table, in value-reference order (checked against the XML).
    stop_time, step_size
        DefaultExperiment.
    """
    root = ET.fromstring(xml)
    scalars = root.find("ModelVariables").findall("ScalarVariable")
    names = [s.get("name") for s in scalars]
    if names != [v.name for v in variables]:
        raise RuntimeError(f"modelDescription variables {names} differ from the table {[v.name for v in variables]}")
    index = {v.name: i + 1 for i, v in enumerate(variables)}
    for element, var in zip(scalars, variables):
        if int(element.get("valueReference")) != index[var.name] - 1:
            raise RuntimeError(f"unexpected value reference of {var.name}")
        for key in ("description", "causality", "variability", "initial"):
            element.attrib.pop(key, None)
        element.set("description", var.description)
        element.set("causality", var.causality)
        element.set("variability", var.variability)
        if var.initial is not None:
            element.set("initial", var.initial)
        for child in list(element):
            element.remove(child)
        typed = ET.SubElement(element, var.type)
        if var.derivative is not None:
            typed.set("derivative", str(index[var.derivative]))
        if var.unit:
            typed.set("unit", var.unit)
        start = start_text(var)
        if start is not None:
            typed.set("start", start)
    # UnitDefinitions go right after CoSimulation (FMI 2.0 schema order).
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, unit_definitions(variables))
    experiment = root.find("DefaultExperiment")
    if experiment is None:
        experiment = ET.Element("DefaultExperiment")
        root.insert(list(root).index(root.find("ModelVariables")), experiment)
    experiment.attrib.update(startTime="0.0", stopTime=repr(stop_time), stepSize=repr(step_size))
    # ModelStructure: real dependencies (PythonFMU writes none, i.e. "depends on everything").
    root.remove(root.find("ModelStructure"))
    structure = ET.SubElement(root, "ModelStructure")
    outputs, derivatives, initial_unknowns = dependencies(variables)
    for element, unknowns in (("Outputs", outputs), ("Derivatives", derivatives), ("InitialUnknowns", initial_unknowns)):
        if unknowns:
            node = ET.SubElement(structure, element)
            for var, known in unknowns:
                ET.SubElement(node, "Unknown", index=str(index[var.name]), dependencies=_indices(known, index))
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


# ---------------------------------------------------------------------- status shim
def compile_shim(directory: Path) -> Path:
    """Compile the FMI status shim (fmu_src/shim) into ``directory``; return the shared library."""
    source = SLAVES_DIR / "shim" / "fmi2_status_shim.c"
    target = directory / "fmi2_status_shim.so"
    compiler = os.environ.get("CC", "cc")
    command = [compiler, "-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-Wall", "-Werror",
               "-o", str(target), str(source), "-ldl", "-lpthread"]
    try:
        subprocess.run(command, check=True, capture_output=True, text=True)
    except FileNotFoundError as exc:
        raise RuntimeError(f"the FMU build needs a C compiler ({compiler!r}; set CC): {exc}") from exc
    except subprocess.CalledProcessError as exc:
        raise RuntimeError(f"compiling the status shim failed:\n{exc.stderr}") from exc
    return target


def _variables(spec: FmuSpec) -> tuple[Var, ...]:
    module = importlib.import_module(f"{SLAVES_PACKAGE}.{spec.module}")
    base = getattr(module, spec.base)
    cls = type(spec.model, (base,), dict(spec.attributes))
    return cls.variables()


def build_fmu(spec: FmuSpec, destination: Path, shim: Path | None) -> Path:
    """Build one FMU into ``destination``; return its path."""
    from pythonfmu.builder import FmuBuilder

    with tempfile.TemporaryDirectory(prefix=f"build_{spec.model}_") as tmp:
        tmp = Path(tmp)
        staging = tmp / "stage"
        staging.mkdir()
        script = stage(spec, staging)
        raw = FmuBuilder.build_FMU(script, dest=tmp / f"{spec.model}.fmu", project_files=[staging / spec.bundle],
                                   canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                                   canHandleVariableCommunicationStepSize=True)
        for name in [m for m in sys.modules if m == spec.bundle or m.startswith(f"{spec.bundle}.")
                     or m == script.stem]:
            del sys.modules[name]
        target = destination / f"{spec.model}.fmu"
        partial = destination / f".{spec.model}.fmu.partial"
        members: dict[str, bytes] = {}
        with zipfile.ZipFile(raw) as source:
            for item in source.infolist():
                data = source.read(item.filename)
                name = item.filename
                if name == "modelDescription.xml":
                    data = finalize_model_description(data, _variables(spec), spec.stop_time, spec.step_size)
                elif "__pycache__" in name or name.endswith("/"):
                    continue
                elif shim is not None and name == f"binaries/linux64/{spec.model}.so":
                    members[f"binaries/linux64/{spec.model}_pythonfmu.so"] = data
                    data = shim.read_bytes()
                members[name] = data
        members["modelDescription.xml"] = reproducible_model_description(members)
        deterministic_zip(partial, members)
        os.replace(partial, target)
    return target


def reproducible_model_description(members: dict[str, bytes]) -> bytes:
    """The FMU's modelDescription.xml without PythonFMU's build time and with a GUID made from
    the FMU's files (PythonFMU writes the time and a time-based GUID): the same sources build the
    same bytes, so the SSP archives that hold the FMUs keep their SHA-256 and studies resume."""
    xml = re.sub(rb' generationDateAndTime="[^"]*"', b"", members["modelDescription.xml"])
    xml = re.sub(rb' guid="[^"]*"', b' guid=""', xml, count=1)
    digest = hashlib.sha256()
    for name in sorted(members):
        digest.update(name.encode() + b"\0" + (xml if name == "modelDescription.xml" else members[name]))
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, digest.hexdigest())) + "}"
    return xml.replace(b' guid=""', f' guid="{guid}"'.encode(), 1)


def deterministic_zip(path: Path, members: dict[str, bytes]) -> None:
    """Write ``members`` (name: bytes) into the zip ``path`` in name order with fixed times and
    permissions: the bytes depend on the members alone."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name in sorted(members):
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            archive.writestr(info, members[name])


def parse_command(argv: Sequence[str] | None, description: str, specs: Sequence, example: str) -> tuple[Path, list]:
    """Parse ``DEST [--only NAME ...]`` of a build command.

    Parameters
    ----------
    argv, description
        Arguments and the command's description.
    specs
        What it can build (anything with a ``model`` name).
    example
        A name for the ``--only`` help.

    Returns
    -------
    The destination directory (created) and the selected specs.
    """
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("destination", type=Path, help="directory to write the .fmu files into (e.g. dist)")
    parser.add_argument("--only", nargs="*", metavar="NAME", help=f"build only these FMUs (e.g. {example})")
    args = parser.parse_args(argv)
    unknown = set(args.only or ()) - {s.model for s in specs}
    if unknown:
        parser.error(f"unknown FMU(s): {', '.join(sorted(unknown))}")
    args.destination.mkdir(parents=True, exist_ok=True)
    return args.destination, [s for s in specs if not args.only or s.model in args.only]


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m fmu_src.build.pythonfmu DEST [--only NAME ...]``."""
    destination, specs = parse_command(argv, __doc__.splitlines()[0], FMUS, "OmniMavPlant")
    with tempfile.TemporaryDirectory(prefix="omnimav_shim_") as tmp:
        shim = compile_shim(Path(tmp)) if sys.platform.startswith("linux") else None
        for spec in specs:
            start = time.perf_counter()
            path = build_fmu(spec, destination, shim)
            print(f"built {path} ({time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
