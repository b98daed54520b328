"""ctypes fronts of the models' C (``c/plant.c``, ``reference.c``, ``law.c``, ``controller.c``).

Each front holds its C structs and preallocated buffers and turns a failure's message into the
error the Python reference raises or returns (:mod:`omnimav_fmu.sampled`,
:mod:`omnimav_fmu.controller` choose between the two).
"""
from __future__ import annotations

import ctypes
from collections.abc import Sequence

import numpy as np

from ..limits import MESSAGE_SIZE
from .compiled import KernelLibrary, doubles, message_buffer, text

_DP = ctypes.POINTER(ctypes.c_double)


def _view(array: ctypes.Array, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """A numpy view of a ctypes array of doubles (no copy)."""
    view = np.frombuffer(array, dtype=float)
    return view if shape is None else view.reshape(shape)


class _Buffers:
    """Named numpy buffers with C pointers, for the hot calls."""

    def __init__(self, **sizes: int) -> None:
        self.array = {name: np.zeros(size) for name, size in sizes.items()}
        self.pointer = {name: a.ctypes.data_as(_DP) for name, a in self.array.items()}


class CompiledPlant:
    """The sampled plant in C (``plant_setup``, ``plant_step``).

    Raises ValueError with the C check's message for an invalid parameter or max_step.
    """

    def __init__(self, library: KernelLibrary, scalars: Sequence[float], max_step: float, x0: Sequence[float]) -> None:
        self._lib = library.lib
        s = library.structs
        self._model, self._state = s["PlantModel"](), s["PlantState"]()
        message = message_buffer()
        if self._lib.plant_setup(self._model, doubles(scalars), float(max_step), message, MESSAGE_SIZE):
            raise ValueError(text(message))
        self.x = _view(self._state.x)
        self.x[:] = x0
        config = library.config
        self._buffers = _Buffers(command=config.n_u, d=3)
        self._warning, self._error = message_buffer(), message_buffer()

    @property
    def clamp_count(self) -> int:
        """(step, thrust) pairs whose negative thrust was clamped to 0."""
        return self._state.clamp_count

    @property
    def clamped(self) -> int:
        """Bit i set: thrust i was negative at the last step."""
        return self._state.clamped

    def restore(self, x: Sequence[float], clamp_count: int, clamped: int) -> None:
        """Set the state, the count and the clamp episode (an FMU state)."""
        self.x[:] = x
        self._state.clamp_count, self._state.clamped = int(clamp_count), int(clamped)

    def snapshot(self) -> dict:
        """The state as plain data (an FMU state): x, clamp_count, clamped."""
        return {"x": self.x.tolist(), "clamp_count": self.clamp_count, "clamped": self.clamped}

    def step(self, command: Sequence[float], d: Sequence[float], t: float, h: float) -> tuple[list[str], str]:
        """doStep(t, h): (warnings, error); error "" when the step succeeded (x then advanced)."""
        b = self._buffers
        b.array["command"][:], b.array["d"][:] = command, d
        self._lib.plant_step(self._model, self._state, b.pointer["command"], b.pointer["d"], t, h, self._warning,
                             self._error, MESSAGE_SIZE)
        warning = text(self._warning)
        return (warning.split("\n") if warning else []), text(self._error)


def reference_check(library: KernelLibrary, params: Sequence[float]) -> None:
    """ValueError with the C check's message unless ``params`` (Reference's fields in order) are valid."""
    message = message_buffer()
    if library.lib.reference_check(doubles(params), message, MESSAGE_SIZE):
        raise ValueError(text(message))


class CompiledReference:
    """The pose reference in C: ``evaluate(t)`` is Reference.evaluate (checked at construction)."""

    def __init__(self, library: KernelLibrary, params: Sequence[float]) -> None:
        reference_check(library, params)
        self._lib = library.lib
        self._params = doubles(params)
        self._out = (ctypes.c_double * 15)()
        self._view = _view(self._out, (3, 5))

    def evaluate(self, t: float) -> np.ndarray:
        """The reference pose and its derivatives 0..4 at ``t``, shape (3, 5)."""
        self._lib.reference_evaluate(self._params, t, self._out)
        return self._view.copy()


class _LawCall:
    """The buffers of ``law_evaluate``'s arguments and its output, made once per law that is evaluated."""

    def __init__(self, law: "CompiledLaw") -> None:
        library = law.library
        self._lib = library.lib
        self.out = library.structs["LawOutput"]()
        buffers = _Buffers(x=2 * library.config.n_q, z=4, ref=15, previous=3, integral=3)
        self._x, self._z, self._previous, self._integral = (buffers.array[n] for n in ("x", "z", "previous", "integral"))
        self._ref = buffers.array["ref"].reshape(3, 5)
        # the hot call's arguments, made once: (law, x, z, ref, previous, integral, out)
        self._arguments = (ctypes.pointer(law.law), *(buffers.pointer[n] for n in ("x", "z", "ref", "previous",
                                                                                     "integral")),
                           ctypes.pointer(self.out))
        self._without_previous = (*self._arguments[:4], None, *self._arguments[5:])
        out = self.out
        self.views = {"u": _view(out.u), "w": _view(out.w), "derivatives": _view(out.derivatives, (3, 3)),
                      "side": _view(out.side), "errors": _view(out.errors, (3, 4))}

    def __call__(self, x, z, ref, previous, integral) -> int:
        """``law_evaluate`` into :attr:`out`; 0, or -1 (message in out)."""
        self._x[:], self._z[:], self._ref[:] = x, z, ref
        if integral is not None:
            self._integral[:] = integral
        if previous is None:
            return self._lib.law_evaluate(*self._without_previous)
        self._previous[:] = previous
        return self._lib.law_evaluate(*self._arguments)


class CompiledLaw:
    """The control law in C, built from gains (``law_build``) or from the FMU's parameters (``law_setup``).

    Use :meth:`from_gains` or :meth:`from_poles`; both raise ValueError with the C message.
    """

    def __init__(self, library: KernelLibrary) -> None:
        self.library = library
        self._lib = library.lib
        self.law = library.structs["ControlLaw"]()
        self._call: _LawCall | None = None

    @classmethod
    def _built(cls, library: KernelLibrary, build: str, *arguments) -> "CompiledLaw":
        """The law the C function ``build`` fills from ``arguments``; ValueError with its message."""
        self = cls(library)
        message = message_buffer()
        if getattr(self._lib, build)(self.law, *arguments, message, MESSAGE_SIZE):
            raise ValueError(text(message))
        return self

    @classmethod
    def from_gains(cls, library: KernelLibrary, p: Sequence[float], gains: Sequence[float],
                   law_gains: Sequence[float], integral_action: bool) -> "CompiledLaw":
        """The law of the kernel parameter vector ``p`` of checked parameters and computed gains
        (FeedbackLinearizingController)."""
        return cls._built(library, "law_build", doubles(p), doubles(gains), doubles(law_gains), int(integral_action))

    @classmethod
    def from_poles(cls, library: KernelLibrary, scalars: Sequence[float], poles: Sequence[float],
                   integral_action: bool, integral_pole: float) -> "CompiledLaw":
        """The law of the controller FMU's parameters, checked as the FMU checks them."""
        return cls._built(library, "law_setup", doubles(scalars), doubles(poles), int(integral_action),
                          float(integral_pole))

    def evaluate(self, x, z, ref, previous, integral) -> tuple[dict[str, np.ndarray], object]:
        """``law_evaluate``: (views of the output's arrays u, w, derivatives, side, errors; the LawOutput),
        valid until the next call; FloatingPointError with the C message when the law fails."""
        if self._call is None:
            self._call = _LawCall(self)
        call = self._call
        if call(x, z, ref, previous, integral):
            raise FloatingPointError(call.out.message.decode())
        return call.views, call.out

    def consistent_state(self, x, ref) -> np.ndarray:
        """z matched to (x, ref); FloatingPointError when the kernels fail."""
        z = (ctypes.c_double * 4)()
        if self._lib.law_consistent_state(self.law, doubles(x), doubles(ref), z):
            raise FloatingPointError("consistent_state: the kernels failed at the initial plant state")
        return np.array(z)

    def consistent_integral(self, x, z, ref) -> np.ndarray:
        """The bumpless integrator state; FloatingPointError when the kernels fail."""
        sigma = (ctypes.c_double * 3)()
        if self._lib.law_consistent_integral(self.law, doubles(x), doubles(z), doubles(ref), sigma):
            raise FloatingPointError("consistent_integral: the kernels failed at the initial plant state")
        return np.array(sigma)


class CompiledController:
    """The sampled controller in C (``controller_*``) over a :class:`CompiledLaw`."""

    def __init__(self, law: CompiledLaw) -> None:
        self.law = law
        self._lib = law.library.lib
        self.state = law.library.structs["ControllerState"]()
        self._lib.controller_reset(law.law, self.state)
        self._buffers = _Buffers(x=2 * law.library.config.n_q, ref=15)
        self._warning, self._error = message_buffer(), message_buffer()
        self.z, self.integral = _view(self.state.z), _view(self.state.integral)
        self.previous = _view(self.state.previous)

    @property
    def out(self):
        """The law's output at the inputs now set (a LawOutput: u, w, condition, singular, ...), None when not current."""
        return self.state.out if self.state.current else None

    @property
    def was_singular(self) -> bool:
        """A singular episode is going on (its warning was given)."""
        return bool(self.state.was_singular)

    def snapshot(self) -> dict:
        """The state as plain data (an FMU state): z, integral, was_singular, previous."""
        state = self.state
        return {"z": self.z.tolist(), "integral": self.integral.tolist(), "was_singular": bool(state.was_singular),
                "previous": self.previous.tolist() if state.has_previous else None}

    def restore(self, snapshot: dict) -> None:
        """Set the state of a :meth:`snapshot` (its values checked by the caller)."""
        state = self.state
        self.z[:], self.integral[:] = snapshot["z"], snapshot["integral"]
        state.was_singular = int(bool(snapshot["was_singular"]))
        state.has_previous = int(snapshot["previous"] is not None)
        self.previous[:] = snapshot["previous"] if state.has_previous else (0.0, 0.0, 0.0)
        state.current = 0

    def _inputs(self, x, ref) -> tuple:
        a, p = self._buffers.array, self._buffers.pointer
        a["x"][:], a["ref"][:] = x, np.ravel(ref)
        return p["x"], p["ref"]

    def start(self, x, ref) -> str:
        """``controller_start``: the error, or ""."""
        self._lib.controller_start(self.law.law, self.state, *self._inputs(x, ref), self._error, MESSAGE_SIZE)
        return text(self._error)

    def invalidate(self) -> None:
        """An input changed: the next read evaluates the law again."""
        self.state.current = 0

    def evaluate(self, x, ref, t: float) -> tuple[str, str]:
        """``controller_evaluate``: (warning, error); the result in :attr:`out`."""
        if self.state.current:
            return "", ""
        self._lib.controller_evaluate(self.law.law, self.state, *self._inputs(x, ref), t, self._warning, self._error,
                                      MESSAGE_SIZE)
        return text(self._warning), text(self._error)

    def step(self, x, ref, t: float, h: float) -> tuple[str, str]:
        """``controller_step``: (warning, error)."""
        self._lib.controller_step(self.law.law, self.state, *self._inputs(x, ref), t, h, self._warning, self._error,
                                  MESSAGE_SIZE)
        return text(self._warning), text(self._error)
