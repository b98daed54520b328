"""Dynamic-extension input/output feedback-linearising controller (paper section IV, DESIGN.md 5).

With e = y_ref - y and the extended system's y'''' = b + D w, the law

    w = D^-1 (y_ref'''' + k_3 e''' + k_2 e'' + k_1 e' + k_0 e - b)

makes every pose error obey e'''' + k_3 e''' + k_2 e'' + k_1 e' + k_0 e = 0, whose
characteristic polynomial (s - p_1)...(s - p_4) has the four poles the user chose. y', y'', y'''
are computed from the controller's own model (its nominal parameters, independent of the plant's).

Integral action (beyond the paper; ``integral_pole`` given): with the integral sigma' = e of each
pose error, the law adds k_I sigma to the target, so each output's error obeys the fifth-order
chain sigma^(5) + k_3 sigma^(4) + k_2 sigma''' + k_1 sigma'' + k_0 sigma' + k_I sigma = 0 whose
poles are p_1..p_4 and the integral pole (:func:`gains_from_poles` of the five; they equal
python-control's ``place`` on the 5-integrator chain, :func:`design_gains`). A constant model
error or disturbance then leaves no steady pose error.

* Bumpless start (:meth:`FeedbackLinearizingController.consistent_integral`): sigma starts at
  -(e''' + k_3 e'' + k_2 e' + k_1 e) / k_0 with the paper's gains of p_1..p_4: the point of the
  5-chain's invariant subspace without the integral pole's mode. The first w then equals the
  paper's law's, and with an exact model the error transient is the paper's (the integral mode
  is excited only by what the model gets wrong). At an equilibrium on a set point, sigma = 0.
* Sampling (:meth:`FeedbackLinearizingController.advance_integral`): over a step h, sigma grows by
  h e + h^2/2 e', the error's Taylor polynomial from the measured state only (e and e' come from
  the plant's pose and velocity, not from the model), so the integrator's fixed point is zero
  pose error even when the model is wrong.
* Anti-windup: integration is frozen over a step whose law was flagged singular (w is then a
  bounded least-squares solution, not the linearising one) or whose thrust command z_1 or z_2 is
  negative (the plant clamps it to 0: the commanded acceleration is not applied).

Option 1 (servo): the ideal servo's reaction torque I_p (phi'' + tau_a) on the body makes y''
depend on tau_a directly, so the extension is exact only for option 2. For option 1 the law
treats tau_a like u_Nd (its own derivatives zero), which is exact when link N has no inertia
(the paper's option-1 assumption); the tests measure what that costs.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .config import SCALAR_PARAMETERS
from .kernels.c_header import has_control_law
from .kernels.models import CompiledLaw
from .limits import SINGULAR_RCOND
from .extension import (
    advance_compensator,
    check_extendable,
    hover_compensator_state,
    input_coefficients,
    output_derivatives,
)
from .params import VehicleParams
from .vehicle import ArrayLike, Vehicle

#: Default poles of each pose error's 4th-order dynamics [1/s]: real, so that each error decays
#: without overshoot from rest (Sim 1 keeps its thrusts positive and |phi| < 90 deg), distinct,
#: so pole placement is well conditioned, and with a slowest time constant of 1 s, so Sim 1
#: settles (1e-4) well inside its 20 s. The gains they give equal python-control's ``place`` on
#: the 4-integrator chain (:func:`design_gains`, checked by the tests).
DEFAULT_POLES: tuple[float, float, float, float] = (-1.0, -1.5, -2.0, -2.5)


#: Default integral pole [1/s] (integral action, beyond the paper): real, slower than every default
#: pole (the integral mode is the last to settle) and fast enough that Sim 1 with the plant's m_b
#: 10 % off ends within 1e-5 of the target after 40 s (tests/model/test_integral_action.py).
DEFAULT_INTEGRAL_POLE = -0.5


def gains_from_poles(poles: Sequence[complex], order: int = 4) -> np.ndarray:
    """Gains (k_0, ..., k_{n-1}) of s^n + k_{n-1} s^{n-1} + ... + k_0 = prod (s - p_i), n = ``order``.

    Parameters
    ----------
    poles
        ``order`` poles, finite, in the open left half-plane; complex ones in conjugate pairs.
    order
        4 (the paper's chains) or 5 (integral action: the integral pole among them).
    """
    poles = np.asarray(poles, dtype=complex)
    if poles.shape != (order,):
        raise ValueError(f"poles must be {order} numbers, got {poles.tolist()!r}")
    if not np.all(np.isfinite(poles)):
        raise ValueError(f"poles must be finite, got {poles.tolist()!r}")
    if np.any(poles.real >= 0):
        raise ValueError(f"poles must have negative real parts (stable error dynamics), got {poles.tolist()!r}")
    coefficients = np.poly(poles)
    if np.abs(coefficients.imag).max() > 1e-9 * np.abs(coefficients).max():
        raise ValueError(f"complex poles must come in conjugate pairs, got {poles.tolist()!r}")
    return coefficients.real[:0:-1].copy()


def integrator_chain(order: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the ``order``-integrator chain of one error: state (e, e', e'', e''') for order 4,
    (sigma, e, e', e'', e''') for order 5 (integral action)."""
    A = np.diag(np.ones(order - 1), 1)
    B = np.zeros((order, 1))
    B[-1, 0] = 1.0
    return A, B


def design_gains(poles: Sequence[complex]) -> np.ndarray:
    """Gains for ``poles`` (4; or 5 with the integral pole) by python-control's pole placement on
    the integrator chain of that order."""
    import control

    A, B = integrator_chain(len(poles))
    return np.asarray(control.place(A, B, list(poles))).ravel()


def lqr_poles(weights: Sequence[float], r: float = 1.0) -> np.ndarray:
    """Closed-loop poles of the LQR design on the integrator chain (python-control).

    Parameters
    ----------
    weights
        Diagonal of the state weight Q for (e, e', e'', e''').
    r
        Input weight.
    """
    import control

    A, B = integrator_chain()
    _, _, poles = control.lqr(A, B, np.diag(weights), [[r]])
    return np.asarray(poles)


@dataclass(frozen=True)
class ControllerOutput:
    """One evaluation of the control law.

    Attributes
    ----------
    u
        Plant inputs (f_1, u_Ns, u_Nd | tau_a): the compensator's thrusts and the third new input.
    w
        New inputs (v_1, v_2, u_Nd | tau_a) of the extended system.
    output_derivatives
        (y', y'', y''') of the controller's model, shape (3, 3).
    condition
        Reciprocal condition number of the decoupling matrix D with its columns scaled by
        their norms at the nominal hover (:func:`conditioning`; 0.18 at hover, 0: singular).
    singular
        True when ``condition`` < SINGULAR_RCOND or D is not finite; w is then a bounded
        least-squares solution and ``message`` says why.
    message
        Empty, or the reason for the singular flag.
    side
        (sign of det D, u_Ns, cos(theta_1)): which side of the singular set det D = 0 the state
        is on (det D has the sign of cos(theta_1) * u_Ns), and the two quantities whose vanishing
        makes D singular. Passed back to :meth:`FeedbackLinearizingController.evaluate` as
        ``previous``, a change of sign flags a crossing of the singular set between two samples.
    errors
        Pose errors and their derivatives e^(k) = y_ref^(k) - y^(k), k = 0..3 (rows: outputs),
        shape (3, 4); y', y'', y''' of the controller's model.
    """

    u: np.ndarray
    w: np.ndarray
    output_derivatives: np.ndarray
    condition: float
    singular: bool
    message: str
    side: tuple[float, float, float] = (0.0, math.nan, math.nan)
    errors: np.ndarray | None = None


class FeedbackLinearizingController:
    """The paper's dynamic feedback linearising controller for Type 2, N = 2.

    Where the vehicle's kernels are compiled, the law runs in C (``kernels/c/law.c``, the code the
    FMUs run); the methods below are then the reference it is tested against. Singular below
    :data:`~omnimav_fmu.limits.SINGULAR_RCOND`.

    Parameters
    ----------
    params
        The controller's nominal model (defaults: Table I, option 2). Perturbing the plant's
        parameters and not these is the robustness study.
    poles
        Four poles of each error's dynamics; default :data:`DEFAULT_POLES`.
    integral_pole
        None: the paper's law. A real number < 0 [1/s]: integral action (module docstring), the
        fifth pole of each error's chain (e.g. :data:`DEFAULT_INTEGRAL_POLE`).
    law_in_c
        False: this class's Python law even where the kernels are compiled (over the compiled
        dynamics; the tests' oracle for the C law).
    """

    def __init__(self, params: VehicleParams | None = None, poles: Sequence[complex] | None = None,
                 integral_pole: float | None = None, *, law_in_c: bool = True) -> None:
        self.vehicle = Vehicle(params)
        check_extendable(self.vehicle)
        #: Column norms of D at the nominal hover: the fixed scaling of :func:`conditioning`.
        self.column_scale = self._hover_column_norms()
        self.poles = tuple(DEFAULT_POLES if poles is None else poles)
        #: The paper's gains (k_0..k_3) of p_1..p_4.
        self.gains = gains_from_poles(self.poles)
        self.integral_pole = integral_pole
        #: Gains of the law: (k_I, k_0..k_3) of the five poles with integral action, else (0, gains).
        self.law_gains = np.concatenate(([0.0], self.gains))
        if integral_pole is not None:
            if not (isinstance(integral_pole, (int, float)) and integral_pole < 0):
                raise ValueError(f"integral_pole must be a real number < 0 (a stable integral mode), got {integral_pole!r}")
            self.law_gains = gains_from_poles((*self.poles, integral_pole), order=5)
        compiled = self.vehicle.compiled
        #: The law in C (None: this class's Python is the law).
        self.compiled: CompiledLaw | None = None
        if law_in_c and compiled is not None and has_control_law(self.vehicle.config):
            self.compiled = CompiledLaw.from_gains(compiled.library, self.params.vector(), self.gains, self.law_gains,
                                                   self.integral_action)

    @property
    def integral_action(self) -> bool:
        """True when the law integrates the pose errors (an ``integral_pole`` was given)."""
        return self.integral_pole is not None

    def _hover_column_norms(self) -> np.ndarray:
        """Column norms of D at the nominal hover; ValueError if the nominal model has none usable."""
        q, qd, _ = self.vehicle.equilibrium(0.0, 0.0, 0.0)
        try:
            _, D = self.extended_coefficients(np.concatenate((q, qd)), self.initial_state())
        except (FloatingPointError, np.linalg.LinAlgError) as exc:
            D, reason = None, str(exc)
        norms = None if D is None else np.sqrt((D * D).sum(axis=0))
        if norms is None or not (np.isfinite(norms).all() and norms.all()):
            default = VehicleParams()
            changed = {n: getattr(self.params, n) for n in SCALAR_PARAMETERS if getattr(self.params, n) != getattr(default, n)}
            reason = reason if norms is None else f"D at hover has column norms {norms.tolist()}"
            raise ValueError(f"the controller's nominal model (parameters {changed or 'as Table I'}) has no usable "
                             f"decoupling matrix at hover: {reason}")
        return norms

    @property
    def params(self) -> VehicleParams:
        """The controller's nominal model parameters."""
        return self.vehicle.params

    def initial_state(self) -> np.ndarray:
        """Compensator state at hover of the nominal model: z = (m g/2, m g/2, 0, 0)."""
        return hover_compensator_state(self.vehicle)

    def consistent_state(self, x: ArrayLike, ref: np.ndarray) -> np.ndarray:
        """Compensator state matched to a measured plant state (a bumpless start).

        The thrusts (u_1, u_Ns) are the least-squares solution of y''(x, u) = y_ref'' and their
        rates the least-squares solution of y''' = y_ref''' (y'' and y''' are affine in each).
        At an equilibrium with a set-point reference this is :meth:`initial_state`. Away from
        one (Sim 2) the hover thrusts leave a large initial e'' which the error dynamics turn
        into a body swing of several radians, into the singular set cos(theta_1) = 0.

        Parameters
        ----------
        x
            Plant state (q, q'), 10 numbers.
        ref
            Reference pose and derivatives at the start, shape (3, 5).
        """
        if self.compiled is not None:
            return self.compiled.consistent_state(x, ref)
        x = np.asarray(x, dtype=float)
        z = np.zeros(4)
        for order, pair in ((2, (0, 1)), (3, (2, 3))):
            base = output_derivatives(self.vehicle, x, z, np.zeros(3))[order - 1]
            columns = []
            for k in pair:
                unit = z.copy()
                unit[k] += 1.0
                columns.append(output_derivatives(self.vehicle, x, unit, np.zeros(3))[order - 1] - base)
            z[list(pair)] += np.linalg.lstsq(np.stack(columns, axis=1), ref[:, order] - base, rcond=None)[0]
        return z

    def evaluate(self, x: ArrayLike, z: ArrayLike, ref: np.ndarray,
                 previous: tuple[float, float, float] | None = None,
                 integral: ArrayLike | None = None) -> ControllerOutput:
        """The control law at plant state ``x``, compensator state ``z`` and reference ``ref``.

        Parameters
        ----------
        x
            Plant state (q, q'), 10 numbers.
        z
            Compensator state (u_1, u_Ns, u_1', u_Ns').
        ref
            Reference pose and derivatives, shape (3, 5) (see :mod:`omnimav_fmu.reference`).
        previous
            ``side`` of the evaluation at the previous sample, if any. A sampled check of D sees
            the singular set only if a sample lands in its thin neighbourhood; a trajectory that
            crosses it between two samples (phi through 90 deg, u_Ns through 0) changes the sign
            of det D, and that is flagged singular too (with the law of the regular D).
        integral
            With integral action: the integrator state sigma (3 numbers, the integrals of the pose
            errors); ignored without.
        """
        if self.compiled is not None:
            return self._compiled_evaluate(x, z, ref, previous, integral)
        x = np.asarray(x, dtype=float)
        z = np.asarray(z, dtype=float)
        drift, D = self.extended_coefficients(x, z)
        derivs = np.vstack((x[:3], drift[:3]))  # y and its derivatives 1..3 (rows), outputs as columns
        errors = ref[:, :4] - derivs.T
        if self.integral_pole is None:
            target = ref[:, 4] + errors @ self.gains - drift[3]
        else:
            target = ref[:, 4] + errors @ self.law_gains[1:] + self.law_gains[0] * np.asarray(integral, dtype=float) - drift[3]
        condition, reason = conditioning(x, z, D, self.column_scale)
        w = regularised_solve(D, target) if reason else np.linalg.solve(D, target)
        u = np.array([z[0], z[1], w[2]])
        det = float(np.linalg.det(D)) if not reason else 0.0
        side = (float(np.sign(det)) if math.isfinite(det) else 0.0, float(z[1]), math.cos(x[3]))
        if not reason and previous is not None:
            reason = crossing(previous, side)
        return ControllerOutput(u, w, drift[:3].copy(), condition, bool(reason), reason, side, errors)

    def _compiled_evaluate(self, x: ArrayLike, z: ArrayLike, ref: np.ndarray, previous: tuple[float, float, float] | None,
                           integral: ArrayLike | None) -> ControllerOutput:
        """:meth:`evaluate` by the C law."""
        v, out = self.compiled.evaluate(x, z, ref, previous, integral if self.integral_pole is not None else None)
        return ControllerOutput(v["u"].copy(), v["w"].copy(), v["derivatives"].copy(), out.condition,
                                bool(out.singular), out.message.decode(), tuple(v["side"].tolist()), v["errors"].copy())

    def consistent_integral(self, x: ArrayLike, z: ArrayLike, ref: np.ndarray) -> np.ndarray:
        """Integrator state for a bumpless start: sigma = -(e''' + k_3 e'' + k_2 e' + k_1 e) / k_0.

        With the paper's gains k of p_1..p_4, this puts each error's 5-chain on the invariant
        subspace without the integral pole's mode (module docstring): the law then starts with the
        paper's w. Zero at an equilibrium with a set-point reference.

        Parameters
        ----------
        x, z, ref
            Plant state, compensator state and reference at the start (as :meth:`evaluate`).
        """
        if self.compiled is not None:
            return self.compiled.consistent_integral(x, z, ref)
        errors = self.evaluate(x, z, ref, integral=np.zeros(3)).errors
        k = self.gains
        return -(errors[:, 3] + k[3] * errors[:, 2] + k[2] * errors[:, 1] + k[1] * errors[:, 0]) / k[0]

    @staticmethod
    def advance_integral(integral: ArrayLike, out: ControllerOutput, h: float) -> np.ndarray:
        """Integrator state after a step ``h`` from the evaluation ``out`` at its start.

        sigma + h e + h^2/2 e' (e, e' from the measured pose and velocity), or sigma unchanged
        (anti-windup) when ``out`` was flagged singular or a thrust command z_1, z_2 is negative.
        """
        integral = np.asarray(integral, dtype=float)
        if out.singular or out.u[0] < 0.0 or out.u[1] < 0.0:
            return integral.copy()
        return integral + h * out.errors[:, 0] + 0.5 * h * h * out.errors[:, 1]

    def extended_coefficients(self, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Drift y^(1..4) at w = 0, shape (4, 3), and the decoupling matrix D, (3, 3)."""
        if self.vehicle.compiled is not None:
            return self.vehicle.compiled.extended_coefficients(x, z)
        drift, coefficients = input_coefficients(self.vehicle, x, z)
        return drift, coefficients[-1]

    @staticmethod
    def advance(z: ArrayLike, w: ArrayLike, h: float) -> np.ndarray:
        """Compensator state after a step ``h`` with w held."""
        return advance_compensator(z, w, h)


def conditioning(x: np.ndarray, z: np.ndarray, D: np.ndarray, scale: np.ndarray) -> tuple[float, str]:
    """Reciprocal 1-norm condition number of D / scale, and why it is singular (or "").

    ``scale`` holds fixed column norms (the nominal hover's), which make the measure independent
    of the inputs' units while keeping what vanishes on the singular set: the u_Nd column
    shrinks with cos(theta_1) * u_Ns. (Scaling each column by its own current norm would hide
    exactly that.)
    """
    if not np.isfinite(D).all():
        return 0.0, "decoupling matrix D is not finite"
    if not np.sqrt((D * D).sum(axis=0)).all():
        return 0.0, f"decoupling matrix D has a zero column ({_where(x, z)})"
    Dn = D / scale
    try:
        condition = float(1.0 / (np.abs(Dn).sum(axis=0).max() * np.abs(np.linalg.inv(Dn)).sum(axis=0).max()))
    except np.linalg.LinAlgError:
        condition = 0.0
    if not condition >= SINGULAR_RCOND:
        return condition, f"decoupling matrix D is singular (1/cond = {condition:.3g}; {_where(x, z)})"
    return condition, ""


def crossing(previous: tuple[float, float, float], side: tuple[float, float, float]) -> str:
    """Why the state crossed the singular set between two samples (or "" if it did not).

    Parameters
    ----------
    previous, side
        :attr:`ControllerOutput.side` of the earlier and the later evaluation.
    """
    if not previous[0] * side[0] < 0:
        return ""
    changed = [f"{name} went from {a:.3g}{unit} to {b:.3g}{unit}"
               for name, unit, a, b in (("u_Ns", " N", previous[1], side[1]), ("cos(theta_1)", "", previous[2], side[2]))
               if a * b <= 0]
    what = " and ".join(changed) if changed else "det D changed sign"
    return f"crossed the singular set of D between two samples: {what}"


def _where(x: np.ndarray, z: np.ndarray) -> str:
    """The two quantities whose vanishing makes D singular, for messages."""
    return f"u_Ns = {z[1]:.3g} N, cos(theta_1) = {math.cos(x[3]):.3g}"


def regularised_solve(D: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Bounded least squares (D^T D + eps I) w = D^T target, eps = SINGULAR_RCOND * |D|_F^2."""
    D = np.nan_to_num(D, nan=0.0, posinf=0.0, neginf=0.0)
    target = np.nan_to_num(target, nan=0.0, posinf=0.0, neginf=0.0)
    eps = SINGULAR_RCOND * max(float(np.sum(D * D)), 1.0)
    return np.linalg.solve(D.T @ D + eps * np.eye(3), D.T @ target)
