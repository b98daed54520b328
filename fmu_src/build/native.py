"""Build the native FMUs: the PythonFMU FMUs' models behind an FMI 2.0 and an FMI 3.0 layer in C.

Usage: ``python -m fmu_src.build.native dist`` (build.sh runs it after the PythonFMU build): the
FMI 2.0 FMUs into ``dist/``, their FMI 3.0 twins (same file names) into ``dist/fmi3/``.

Each ``<Model>Native.fmu`` has the variables of ``<Model>.fmu`` (the same Python table, written
into a generated ``model_table.h`` and into modelDescription.xml by the same writer) and runs
the same compiled kernels (``kernels.c``, :mod:`omnimav_fmu.kernels`: the dynamics and the models'
behaviour, the code the PythonFMU slaves run too), under an FMI layer and thin model adapters in C
(``fmu_src/native/``). No Python at run time. The
archive carries a binary for each platform of :mod:`fmu_src.build.platforms` (x86-64 Linux, x86-64
Windows, aarch64 Linux, macOS on Intel and Apple silicon; cross-compiled here) and every source
under ``sources/`` (listed in modelDescription.xml), so that a tool on yet another platform can
compile it. The build is reproducible: the GUID is a hash of the sources and the table, the zip has fixed
times, the compiler runs in the staging directory on relative paths.

The plants are Model Exchange FMUs too (one FMU declaring ``<ModelExchange>`` and
``<CoSimulation>``): their continuous states are the state outputs (q, q'), with the state
derivatives ``der(x)`` ... of :func:`fmu_src.pythonfmu.plant.derivative_variables` added after the
twin's variables. The controller and the reference stay co-simulation only.
"""
from __future__ import annotations

import hashlib
import os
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
from omnimav_fmu import names
from omnimav_fmu.config import SCALAR_PARAMETERS
from omnimav_fmu.kernels.c_header import header_text
from omnimav_fmu.sampled import REFERENCE_PARAMETERS

from . import pythonfmu as python_build
from . import fmi3_xml
from .pythonfmu import FmuSpec
from .platforms import PLATFORMS, Platform, compile_with, fmu_binaries
from ..pythonfmu.plant import derivative_variables
from ..pythonfmu.runtime import NAME_LIMIT, TIME_TOLERANCE, Var

HERE = Path(__file__).resolve().parent
NATIVE_DIR = HERE.parent / "native"


def fmi_headers() -> Path:
    """Directory of the FMI 2.0 C headers (shipped with FMPy)."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def compile_shared(sources: Sequence[Path], target: Path, include: Sequence[Path] = (), cwd: Path | None = None) -> Path:
    """Compile C ``sources`` into the shared library ``target`` for this machine with ``$CC``
    (default ``cc``) and the flags of every native binary (:data:`~fmu_src.build.platforms.COMMON_FLAGS`).

    Only the symbols marked for export (the fmi2 functions) are visible. Relative paths are taken
    from ``cwd``. Raises RuntimeError with the compiler's output when it fails.
    """
    return compile_with([os.environ.get("CC", "cc")], sources, target, shared=True,
                        include=(*include, NATIVE_DIR, fmi_headers()), cwd=cwd, libraries=["-lm"])


# ---------------------------------------------------------------------- what to build
@dataclass(frozen=True)
class NativeSpec:
    """One native FMU: the C twin of a PythonFMU FMU (same variables, same model).

    Attributes
    ----------
    python
        The PythonFMU FMU it mirrors (variables, kernels, description, default experiment).
    fmi
        The FMI version of its layer: 2 (``fmi2_slave.c``) or 3 (``fmi3_slave.c``).
    """

    python: FmuSpec
    fmi: int = 2

    @property
    def folder(self) -> str:
        """Where in the destination it goes: the FMI 2.0 FMUs at the top, the FMI 3.0 ones in ``fmi3/``."""
        return "" if self.fmi == 2 else f"fmi{self.fmi}"

    @property
    def model(self) -> str:
        """modelIdentifier and file name: the PythonFMU FMU's with ``Native`` appended."""
        return f"{self.python.model}Native"

    @property
    def config(self) -> ModelConfig:
        """The vehicle configuration whose compiled kernels it links (the reference: the nominal one)."""
        return self.python.kernels[0]

    @property
    def model_exchange(self) -> bool:
        """Whether it is a Model Exchange FMU too (the plants: they have continuous states)."""
        return self.python.module == "plant"

    def sources(self) -> tuple[Path, ...]:
        """Hand-written C sources (the generated kernel source comes on top)."""
        model_exchange = ("model_exchange.c",) if self.model_exchange else ()
        return tuple(NATIVE_DIR / name for name in (f"fmi{self.fmi}_slave.c", *model_exchange, "slave_core.c",
                                                     f"{self.python.module}.c"))

    def variables(self) -> tuple[Var, ...]:
        """The variable table: the PythonFMU slave's, then (Model Exchange) the state derivatives."""
        twin = python_build._variables(self.python)
        return (*twin, *derivative_variables(self.config)) if self.model_exchange else twin

    def continuous_states(self) -> tuple[str, ...]:
        """Names of the continuous states in ``<Derivatives>`` order (none: co-simulation only)."""
        return tuple(v.derivative for v in self.variables() if v.derivative is not None)


#: Every native FMU: FMI 2.0, then FMI 3.0 (one name builds both).
NATIVE_FMUS: tuple[NativeSpec, ...] = tuple(NativeSpec(spec, fmi) for fmi in (2, 3) for spec in python_build.FMUS)


def layout_groups(spec: NativeSpec) -> list[tuple[str, ...]]:
    """Groups of variables the C model reads as consecutive value references (VR_first + i)."""
    config = spec.config
    if spec.python.module == "plant":
        states = config.state_names()
        return [SCALAR_PARAMETERS, tuple(names.start_parameter(n) for n in states), config.input_names(),
                names.DISTURBANCES, states,
                *([tuple(v.name for v in derivative_variables(config))] if spec.model_exchange else [])]
    if spec.python.module == "controller":
        return [SCALAR_PARAMETERS, names.pole_names(), config.state_names(), names.reference_names()]
    return [REFERENCE_PARAMETERS, names.reference_names()]


def check_layout(spec: NativeSpec) -> None:
    """Raise RuntimeError unless every :func:`layout_groups` group is consecutive in the table."""
    index = {v.name: i for i, v in enumerate(spec.variables())}
    for group in layout_groups(spec):
        vrs = [index[name] for name in group]
        if vrs != list(range(vrs[0], vrs[0] + len(vrs))):
            raise RuntimeError(f"{spec.model}: variables {group} are not consecutive in the table ({vrs})")


# ---------------------------------------------------------------------- generated C
def c_identifier(name: str) -> str:
    """C name of an FMI variable: ``theta[1]`` -> ``theta_1``, ``der(theta[1])`` -> ``der_theta_1``."""
    return name.replace("(", "_").replace("[", "_").replace("]", "").replace(")", "")


_C_TYPES = {"Real": "TYPE_REAL", "Integer": "TYPE_INTEGER", "Boolean": "TYPE_BOOLEAN"}
_C_CAUSALITIES = {"parameter": "CAUSALITY_PARAMETER", "input": "CAUSALITY_INPUT", "output": "CAUSALITY_OUTPUT",
                  "local": "CAUSALITY_LOCAL"}


def model_table(spec: NativeSpec, guid: str) -> str:
    """``model_table.h``: identity, configuration and the variable table of ``spec`` (see slave.h)."""
    variables = spec.variables()
    lines = [f"/* Generated by fmu_src.build.native for {spec.model}; do not edit. */",
             "#ifndef MODEL_TABLE_H", "#define MODEL_TABLE_H",
             f'#define MODEL_NAME "{spec.model}"', f'#define MODEL_GUID "{guid}"', f"#define N_VARS {len(variables)}",
             f"#define N_CONTINUOUS_STATES {len(spec.continuous_states())}",
             f"#define NAME_LIMIT {NAME_LIMIT}", f"#define SLAVE_TIME_TOLERANCE {TIME_TOLERANCE!r}"]
    # the sizes (NQ, NU, ...) are the kernels' (kernels.h)
    lines += [f"#define VEHICLE_TYPE {spec.config.vehicle_type}", f"#define OPTION {spec.config.option}"]
    lines.append("enum {")
    lines += [f"    VR_{c_identifier(v.name)} = {i}," for i, v in enumerate(variables)]
    lines.append("};")
    names = ", ".join(f'"{v.name}"' for v in variables)
    types = ", ".join(_C_TYPES[v.type] for v in variables)
    causalities = ", ".join(_C_CAUSALITIES[v.causality] for v in variables)
    starts = ", ".join(repr(float(v.start)) if v.initial != "calculated" else "0.0" for v in variables)
    lines += [f"static const char *const VAR_NAME[N_VARS] = {{{names}}};",
              f"static const unsigned char VAR_TYPE[N_VARS] = {{{types}}};",
              f"static const unsigned char VAR_CAUSALITY[N_VARS] = {{{causalities}}};",
              f"static const double VAR_START[N_VARS] = {{{starts}}};", "#endif", ""]
    return "\n".join(lines)


def staged_sources(spec: NativeSpec) -> dict[str, bytes]:
    """Every source file of the FMU by file name: the hand-written C, its headers, the generated
    kernel source (``kernels.c``) and its header (``kernels.h``), without ``model_table.h`` (it
    holds the GUID made from these)."""
    files = {path.name: path.read_bytes() for path in spec.sources()}
    for header in ("slave.h", "slave_core.h", "common.h", "model_exchange.h"):  # the layers include the ME one
        files[header] = (NATIVE_DIR / header).read_bytes()
    kernel = next(p for p in python_build.kernel_files(spec.config) if p.suffix == ".c")
    files["kernels.c"] = kernel.read_bytes()
    files["kernels.h"] = header_text(spec.config).encode()
    return files


def guid_of(spec: NativeSpec, files: dict[str, bytes]) -> str:
    """A GUID (FMI 3.0: the instantiation token) determined by the sources and the variable table
    (the build is reproducible)."""
    digest = hashlib.sha256(spec.model.encode())
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + files[name])
    digest.update(repr(spec.variables()).encode())
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, digest.hexdigest())) + "}"


# ---------------------------------------------------------------------- modelDescription.xml
def model_description(spec: NativeSpec, guid: str, c_files: Sequence[str]) -> bytes:
    """modelDescription.xml. FMI 2.0: a skeleton with the table's names and value references,
    completed by the PythonFMU build's :func:`~fmu_src.build.pythonfmu.finalize_model_description` (one writer
    for both); FMI 3.0: :func:`fmu_src.build.fmi3_xml.model_description`."""
    if spec.fmi == 3:
        return fmi3_xml.model_description(spec.model, guid, spec.python.description, spec.variables(),
                                          spec.python.stop_time, spec.python.step_size, spec.model_exchange)
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": spec.model, "guid": guid, "description": spec.python.description,
        "generationTool": "omnimav-fmu fmu_src.build.native", "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0"})
    interfaces = []
    if spec.model_exchange:
        interfaces.append(ET.SubElement(root, "ModelExchange", {
            "modelIdentifier": spec.model, "needsExecutionTool": "false", "completedIntegratorStepNotNeeded": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
            "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"}))
    cosim = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": spec.model, "needsExecutionTool": "false", "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"})
    for interface in (*interfaces, cosim):
        sources = ET.SubElement(interface, "SourceFiles")
        for name in c_files:
            ET.SubElement(sources, "File", name=name)
    categories = ET.SubElement(root, "LogCategories")
    for name, text in (("logStatusWarning", "Warnings"), ("logStatusError", "Errors"), ("logAll", "Everything")):
        ET.SubElement(categories, "Category", name=name, description=text)
    ET.SubElement(root, "DefaultExperiment")
    variables = ET.SubElement(root, "ModelVariables")
    for i, var in enumerate(spec.variables()):
        ET.SubElement(variables, "ScalarVariable", name=var.name, valueReference=str(i))
    ET.SubElement(root, "ModelStructure")
    skeleton = ET.tostring(root, encoding="utf-8")
    return python_build.finalize_model_description(skeleton, spec.variables(), spec.python.stop_time,
                                                   spec.python.step_size)


# ---------------------------------------------------------------------- the archive
def build_native_fmu(spec: NativeSpec, destination: Path, platforms: Sequence[Platform] = PLATFORMS) -> Path:
    """Build one native FMU into ``destination`` (its :attr:`~NativeSpec.folder` there) with binaries
    for ``platforms`` (default: all of :data:`~fmu_src.build.platforms.PLATFORMS`, in the folders of its
    FMI version); return its path."""
    check_layout(spec)
    files = staged_sources(spec)
    guid = guid_of(spec, files)
    files["model_table.h"] = model_table(spec, guid).encode()
    c_files = sorted(name for name in files if name.endswith(".c"))
    with tempfile.TemporaryDirectory(prefix=f"build_{spec.model}_") as tmp:
        stage = Path(tmp)
        for name, data in files.items():
            (stage / name).write_bytes(data)
        members = {f"sources/{name}": data for name, data in files.items()}
        members.update(fmu_binaries(spec.model, [Path(name) for name in c_files], include=(fmi_headers(),),
                                    cwd=stage, fmi_version=spec.fmi, platforms=platforms))
    members["modelDescription.xml"] = model_description(spec, guid, c_files)
    if spec.fmi == 3:
        members["sources/buildDescription.xml"] = fmi3_xml.build_description(spec.model, c_files)
    destination = destination / spec.folder
    destination.mkdir(exist_ok=True)
    target = destination / f"{spec.model}.fmu"
    partial = destination / f".{spec.model}.fmu.partial"
    python_build.deterministic_zip(partial, members)
    os.replace(partial, target)
    return target


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m fmu_src.build.native DEST [--only NAME ...]`` (a name builds both FMI versions)."""
    destination, specs = python_build.parse_command(argv, __doc__.splitlines()[0], NATIVE_FMUS, "OmniMavPlantNative")
    for spec in specs:
        start = time.perf_counter()
        path = build_native_fmu(spec, destination)
        print(f"built {path} ({time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
