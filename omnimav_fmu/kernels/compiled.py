"""The compiled kernels: the C of a configuration (``c/``, joined by :mod:`.c_source`), loaded with ctypes.

The library holds the dynamics and every behaviour of the FMUs' models (the plant step, the
reference, the control law, the sampled controller, the parameter checks and their messages):
the one implementation that the library's compiled path, the PythonFMU slaves and the native FMUs
run. The readable Python of :mod:`omnimav_fmu` is the reference and the fallback: where no C
compiler or no library is available (or ``OMNIMAV_BACKEND=python`` asks for it) :func:`load_library`
returns None and the callers use it. The same numbers come out of both paths to round-off, the same
messages name the same variables and values (the tests compare them).

The compiled library is for the platform that built it; an FMU carried elsewhere compiles the C
it carries where a compiler is available, else it falls back to pure Python.
"""
from __future__ import annotations

import ctypes
import functools
import os
from pathlib import Path

import numpy as np

from ..config import ModelConfig
from ..limits import KERNEL_FAILURE, MESSAGE_SIZE
from .c_header import has_control_law, structs
from .cache import kernel_path
from .compiler import compile_library, library_path

_D = ctypes.c_double
_DP = ctypes.POINTER(_D)
_TEXT = ctypes.c_char_p
_SIZE = ctypes.c_size_t
_CTYPES = {"double": _D, "int": ctypes.c_int, "unsigned": ctypes.c_uint, "char": ctypes.c_char}


def backend_disabled() -> bool:
    """True when ``OMNIMAV_BACKEND=python`` asks for the pure-Python path."""
    return os.environ.get("OMNIMAV_BACKEND", "").lower() == "python"


def c_structs(config: ModelConfig) -> dict[str, type[ctypes.Structure]]:
    """ctypes mirrors of the structs of :func:`.c_header.structs` (the same description as the C)."""
    classes: dict[str, type[ctypes.Structure]] = {}
    for name, members in structs(config).items():
        layout = []
        for member in members:
            base = classes.get(member.ctype) or _CTYPES[member.ctype]
            layout.append((member.name, base * member.length if member.length > 1 else base))
        classes[name] = type(name, (ctypes.Structure,), {"_fields_": layout})
    return classes


def _signatures(config: ModelConfig, s: dict[str, type[ctypes.Structure]]) -> dict[str, tuple[list, object]]:
    """Argument and return types of the library's functions (kernels.h)."""
    P = ctypes.POINTER
    table = {
        "accelerations": ([_DP] * 6, ctypes.c_int),
        "rk4_advance": ([_DP, _DP, _DP, _D, ctypes.c_int, _DP, _DP], ctypes.c_int),
        "derivative_jets": ([_DP] * 7, ctypes.c_int),
        "plant_setup": ([P(s["PlantModel"]), _DP, _D, _TEXT, _SIZE], ctypes.c_int),
        "plant_step": ([P(s["PlantModel"]), P(s["PlantState"]), _DP, _DP, _D, _D, _TEXT, _TEXT, _SIZE], ctypes.c_int),
        "reference_check": ([_DP, _TEXT, _SIZE], ctypes.c_int),
        "reference_evaluate": ([_DP, _D, _DP], None),
    }
    if has_control_law(config):
        law, out, state = P(s["ControlLaw"]), P(s["LawOutput"]), P(s["ControllerState"])
        table |= {
            "extended_coefficients": ([_DP] * 4, ctypes.c_int),
            "law_build": ([law, _DP, _DP, _DP, ctypes.c_int, _TEXT, _SIZE], ctypes.c_int),
            "law_setup": ([law, _DP, _DP, ctypes.c_int, _D, _TEXT, _SIZE], ctypes.c_int),
            "law_consistent_state": ([law, _DP, _DP, _DP], ctypes.c_int),
            "law_evaluate": ([law, _DP, _DP, _DP, _DP, _DP, out], ctypes.c_int),
            "law_consistent_integral": ([law, _DP, _DP, _DP, _DP], ctypes.c_int),
            "law_advance_integral": ([_DP, out, _D, _DP], None),
            "law_advance": ([_DP, _DP, _D, _DP], None),
            "controller_reset": ([law, state], None),
            "controller_start": ([law, state, _DP, _DP, _TEXT, _SIZE], ctypes.c_int),
            "controller_evaluate": ([law, state, _DP, _DP, _D, _TEXT, _TEXT, _SIZE], ctypes.c_int),
            "controller_step": ([law, state, _DP, _DP, _D, _D, _TEXT, _TEXT, _SIZE], ctypes.c_int),
        }
    return table


class KernelLibrary:
    """One configuration's loaded library: its functions (typed) and its structs.

    Parameters
    ----------
    path
        The shared library.
    config
        Its configuration.
    """

    def __init__(self, path: Path, config: ModelConfig) -> None:
        self.config = config
        self.structs = c_structs(config)
        self.lib = ctypes.CDLL(str(path))
        for name, (argtypes, restype) in _signatures(config, self.structs).items():
            function = getattr(self.lib, name)
            function.argtypes, function.restype = argtypes, restype


@functools.lru_cache(maxsize=None)
def _load(config: ModelConfig, c_path: Path) -> KernelLibrary | None:
    lib = library_path(c_path)
    if not lib.is_file():
        if not c_path.is_file() or not os.access(c_path.parent, os.W_OK):
            return None
        lib = compile_library(c_path)
        if lib is None:
            return None
    try:
        return KernelLibrary(lib, config)
    except OSError:
        return None


def load_library(config: ModelConfig) -> KernelLibrary | None:
    """The compiled library of ``config``, or None (the pure-Python path).

    Compiles the C source beside the Python kernels if its library is missing.
    """
    if backend_disabled():
        return None
    return _load(config, kernel_path(config).with_suffix(".c"))


def doubles(values, n: int | None = None) -> ctypes.Array:
    """A C array of doubles holding ``values`` (flattened), for calls that are not hot."""
    flat = np.asarray(values, dtype=float).ravel()
    return (_D * (len(flat) if n is None else n))(*flat)


def message_buffer() -> ctypes.Array:
    """A buffer for one of the library's messages."""
    return ctypes.create_string_buffer(MESSAGE_SIZE)


def text(buffer: ctypes.Array) -> str:
    """The message in ``buffer``."""
    return buffer.value.decode()


class CompiledKernels:
    """The dynamics of one configuration's library with a fixed parameter vector and preallocated buffers.

    Parameters
    ----------
    library
        The loaded library.
    p
        The kernel parameter vector (fixed per instance).
    """

    def __init__(self, library: KernelLibrary, p: np.ndarray) -> None:
        self.library = library
        self._lib = library.lib
        config = library.config
        nq, nu = config.n_q, config.n_u
        self._buffers = {name: np.zeros(size) for name, size in {
            "q": nq, "qd": nq, "u": nu, "ud": nu, "udd": nu, "d": 3, "x": 2 * nq, "z": 4,
            "p": len(p), "out_q": nq, "out_x": 2 * nq, "out_jets": 3 * nq, "out_ext": 21}.items()}
        self._buffers["p"][:] = p
        self._ptr = {name: buf.ctypes.data_as(_DP) for name, buf in self._buffers.items()}
        self._nq = nq

    @staticmethod
    def _check(status: int, what: str) -> None:
        if status != 0:
            raise FloatingPointError(f"{what}: {KERNEL_FAILURE}")

    def accelerations(self, q, qd, u, d) -> np.ndarray:
        """q'' (see Vehicle.accelerations)."""
        b, p = self._buffers, self._ptr
        b["q"][:], b["qd"][:], b["u"][:], b["d"][:] = q, qd, u, d
        self._check(self._lib.accelerations(p["q"], p["qd"], p["u"], p["d"], p["p"], p["out_q"]), "accelerations")
        return b["out_q"].copy()

    def advance(self, x, u, d, h: float, nsub: int) -> np.ndarray:
        """State after ``nsub`` RK4 sub-steps over ``h`` (see integrate.advance)."""
        b, p = self._buffers, self._ptr
        b["x"][:], b["u"][:], b["d"][:] = x, u, d
        self._check(self._lib.rk4_advance(p["x"], p["u"], p["d"], h, nsub, p["p"], p["out_x"]), "advance")
        return b["out_x"].copy()

    def derivative_jets(self, q, qd, u, ud, udd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q'', q''', q'''') (see Vehicle.derivative_jets)."""
        b, p = self._buffers, self._ptr
        b["q"][:], b["qd"][:], b["u"][:], b["ud"][:], b["udd"][:] = q, qd, u, ud, udd
        self._check(self._lib.derivative_jets(p["q"], p["qd"], p["u"], p["ud"], p["udd"], p["p"], p["out_jets"]),
                    "derivative_jets")
        out = b["out_jets"].copy()
        n = self._nq
        return out[:n], out[n:2 * n], out[2 * n:]

    def extended_coefficients(self, x, z) -> tuple[np.ndarray, np.ndarray]:
        """(drift (4, 3), D (3, 3)) of the extended system (see extension.input_coefficients)."""
        b, p = self._buffers, self._ptr
        b["x"][:], b["z"][:] = x, z
        self._check(self._lib.extended_coefficients(p["x"], p["z"], p["p"], p["out_ext"]), "extended_coefficients")
        out = b["out_ext"]
        return out[:12].reshape(4, 3).copy(), out[12:].reshape(3, 3).copy()


def load_compiled(config: ModelConfig, p: np.ndarray) -> CompiledKernels | None:
    """The compiled dynamics of ``config`` with parameters ``p``, or None (pure-Python path)."""
    library = load_library(config)
    return None if library is None else CompiledKernels(library, p)
