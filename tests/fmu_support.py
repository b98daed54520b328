"""Helpers of the FMU tests (tests/fmus/, tests/master/): load the built FMUs with FMPy, by name.

Nothing here imports the build (``fmu_src``): the FMUs are loaded from ``dist/`` as any host
would. If ``dist/`` lacks an FMU, they are built once in a separate process. Every PythonFMU
FMU has a native twin (``<name>Native``, same variables and model, FMI layer in C): the tests
parametrized over :data:`FMU_NAMES` run on both. The native twins' FMI 3.0 versions are named
``fmi3/<name>Native`` (:data:`FMI3_NAMES`, their path in ``dist/``); :class:`Instance` drives them
through FMPy's FMU3Slave behind FMU2Slave's method names (:class:`Fmi3AsFmi2`), so that a test
written against FMI 2.0 runs on them unchanged.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Model, FMU3Slave


ROOT = Path(__file__).resolve().parents[1]
DIST = ROOT / "dist"
PYTHONFMU_NAMES = ("OmniMavPlant", "OmniMavPlantServo", "OmniMavPlantType1", "OmniMavController",
                   "OmniMavControllerServo", "OmniMavReference")
NATIVE_NAMES = tuple(f"{name}Native" for name in PYTHONFMU_NAMES)
FMU_NAMES = PYTHONFMU_NAMES + NATIVE_NAMES
FMI3_NAMES = tuple(f"fmi3/{name}" for name in NATIVE_NAMES)
STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")

_EXTRACTED: dict[str, str] = {}


def fmu_path(name: str) -> Path:
    """Path of a built FMU (building all of them in a subprocess if one is missing)."""
    if not all((DIST / f"{n}.fmu").is_file() for n in FMU_NAMES + FMI3_NAMES):
        for build in ("fmu_src.build.pythonfmu", "fmu_src.build.native"):
            subprocess.run([sys.executable, "-m", build, str(DIST)], cwd=ROOT, check=True)
    return DIST / f"{name}.fmu"


def with_native(names: Sequence[str]) -> tuple[str, ...]:
    """``names`` followed by their native twins."""
    return (*names, *(f"{n}Native" for n in names))


def with_fmi3(names: Sequence[str]) -> tuple[str, ...]:
    """``names`` followed by the FMI 3.0 versions of the native ones among them."""
    return (*names, *(f"fmi3/{n}" for n in names if n in NATIVE_NAMES))


def python_twin(name: str) -> str:
    """The PythonFMU FMU a name stands for (``OmniMavPlantNative``, ``fmi3/OmniMavPlantNative`` ->
    ``OmniMavPlant``)."""
    return name.removeprefix("fmi3/").removesuffix("Native")


def fmi2_twin(name: str) -> str:
    """The FMI 2.0 FMU of an FMI 3.0 one (``fmi3/OmniMavPlantNative`` -> ``OmniMavPlantNative``)."""
    return name.removeprefix("fmi3/")


def _unzipped(name: str) -> str:
    if name not in _EXTRACTED:
        directory = tempfile.mkdtemp(prefix=f"test_{name.replace('/', '_')}_")
        _EXTRACTED[name] = extract(str(fmu_path(name)), unzipdir=directory)
    return _EXTRACTED[name]


def cleanup() -> None:
    """Remove the extracted FMUs."""
    for directory in _EXTRACTED.values():
        shutil.rmtree(directory, ignore_errors=True)
    _EXTRACTED.clear()


class Fmi3AsFmi2:
    """FMPy's FMU3Slave called with FMU2Slave's method names: ``setupExperiment`` keeps the
    experiment (start, stop time, tolerance) for ``enterInitializationMode`` (FMI 3.0 takes it there), ``setReal``/``getReal`` are
    ``setFloat64``/``getFloat64``, ``setInteger``/``getInteger`` the Int32 ones, ``getFMUstate``...
    the FMUState ones; every other name is FMU3Slave's own."""

    _NAMES = {"setReal": "setFloat64", "getReal": "getFloat64", "setInteger": "setInt32", "getInteger": "getInt32",
              "getFMUstate": "getFMUState", "setFMUstate": "setFMUState", "freeFMUstate": "freeFMUState",
              "serializeFMUstate": "serializeFMUState", "deSerializeFMUstate": "deserializeFMUState"}

    def __init__(self, slave: FMU3Slave) -> None:
        self.fmu3 = slave
        self._experiment: dict = {}

    def setupExperiment(self, tolerance=None, startTime=0.0, stopTime=None) -> None:
        self._experiment = {"tolerance": tolerance, "startTime": startTime, "stopTime": stopTime}

    def enterInitializationMode(self, **arguments) -> None:
        self.fmu3.enterInitializationMode(**{**self._experiment, **arguments})

    def __getattr__(self, name: str):
        return getattr(self.fmu3, self._NAMES.get(name, name))


class Instance:
    """One FMU instance driven through FMPy's FMU2Slave (FMI 3.0: FMU3Slave behind
    :class:`Fmi3AsFmi2`; Model Exchange: FMU2Model, FMU3Model), with variables by name.

    Log messages are kept in :attr:`messages` as (status label, text).

    Parameters
    ----------
    name
        FMU name (``OmniMavPlant``..., ``fmi3/OmniMavPlantNative``...).
    instance_name
        FMI instance name.
    logging_on
        FMI loggingOn (warnings and errors are delivered either way).
    model_exchange
        Instantiate the FMU's Model Exchange interface.
    """

    def __init__(self, name: str, instance_name: str = "instance", logging_on: bool = False,
                 model_exchange: bool = False) -> None:
        self.model_description = read_model_description(str(fmu_path(name)))
        self.variables = {v.name: v for v in self.model_description.modelVariables}
        self.fmi3 = self.model_description.fmiVersion == "3.0"
        self.messages: list[tuple[str, str]] = []
        kind = {(False, False): FMU2Slave, (False, True): FMU2Model, (True, False): FMU3Slave,
                (True, True): FMU3Model}[self.fmi3, model_exchange]
        interface = self.model_description.modelExchange if model_exchange else self.model_description.coSimulation
        slave = kind(guid=self.model_description.guid, unzipDirectory=_unzipped(name),
                     modelIdentifier=interface.modelIdentifier, instanceName=instance_name)
        if self.fmi3:
            slave.instantiate(loggingOn=logging_on, logMessage=self._log3)
            self.slave = Fmi3AsFmi2(slave)
        else:
            self.slave = slave
            self._logger = fmi2CallbackLoggerTYPE(self._log)
            self.callbacks = fmi2CallbackFunctions()
            self.callbacks.logger = self._logger
            self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self.slave.instantiate(callbacks=self.callbacks, loggingOn=logging_on)
        self.time = 0.0

    def _log(self, env, instance: bytes, status: int, category: bytes, message: bytes) -> None:
        self.messages.append((STATUS[status], message.decode("utf-8", "replace")))

    def _log3(self, env, status: int, category: bytes, message: bytes) -> None:
        self._log(env, b"", status, category, message)

    def _method(self, verb: str, name: str):
        """FMPy's getter or setter of a variable's type (``getReal``; FMI 3.0: ``getFloat64``)."""
        return getattr(self.slave, f"{verb}{self.variables[name].type}")

    def vr(self, name: str) -> int:
        """Value reference of a variable."""
        return self.variables[name].valueReference

    def set(self, values: Mapping[str, float | int | bool]) -> None:
        """Set variables by name (each with its FMI type)."""
        convert = {"Real": float, "Float64": float, "Integer": int, "Int32": int, "Boolean": bool}
        for name, value in values.items():
            self._method("set", name)([self.vr(name)], [convert[self.variables[name].type](value)])

    def get(self, names: Sequence[str]) -> list[float]:
        """Values of variables by name (Reals, Integers and Booleans)."""
        return [self._method("get", name)([self.vr(name)])[0] for name in names]

    def initialize(self, values: Mapping[str, float | int | bool] | None = None, start_time: float = 0.0) -> None:
        """setupExperiment, set ``values``, enter and exit initialisation mode."""
        self.slave.setupExperiment(startTime=start_time)
        self.set(values or {})
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        self.time = start_time

    def step(self, h: float) -> None:
        """doStep from the current time."""
        self.slave.doStep(self.time, h)
        self.time += h

    def free(self) -> None:
        """Terminate (if possible) and free the instance."""
        try:
            self.slave.terminate()
        except FMICallException:
            pass
        self.slave.freeInstance()

    def errors(self) -> list[str]:
        """Messages logged with status Error."""
        return [m for s, m in self.messages if s == "Error"]

    def warnings(self) -> list[str]:
        """Messages logged with status Warning."""
        return [m for s, m in self.messages if s == "Warning"]


def shim_payload(blob: bytes) -> bytes:
    """The PythonFMU slave's own bytes in a serialized FMU state of a PythonFMU FMU (the status
    shim puts a 24-byte header in front: magic, payload length, FNV-1a checksum)."""
    assert blob[:8] == b"OMNISTA1" and int.from_bytes(blob[8:16], "little") == len(blob) - 24
    return blob[24:]


def shim_signed(payload: bytes) -> bytes:
    """``payload`` with the status shim's header, as the shim would have serialized it."""
    checksum = 14695981039346656037
    for byte in payload:
        checksum = ((checksum ^ byte) * 1099511628211) % 2**64
    return b"OMNISTA1" + len(payload).to_bytes(8, "little") + checksum.to_bytes(8, "little") + payload


def status_of(call) -> int:
    """FMI status of ``call()`` (0 if it returned normally)."""
    try:
        call()
    except FMICallException as exc:
        text = str(exc)
        return int(text.split("status ")[1].split()[0])
    return 0


__all__ = ["DIST", "FMI3_NAMES", "FMU_NAMES", "NATIVE_NAMES", "PYTHONFMU_NAMES", "Fmi3AsFmi2", "Instance", "cleanup",
           "fmi2_twin", "fmu_path", "python_twin", "shim_payload", "shim_signed", "status_of", "with_fmi3", "with_native"]
