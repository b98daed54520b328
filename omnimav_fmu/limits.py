"""Numerical limits and failure messages of the models, owned here and generated into the C kernels.

The Python reference implementation (:mod:`.integrate`, :mod:`.controller`, :mod:`.sampled`) and
the C one (``omnimav_fmu/kernels/c/``, which the compiled path and every FMU run) read these same
values: :mod:`.kernels.c_header` prints them into the generated header.
"""
from __future__ import annotations

#: Most RK4 sub-steps one step may take (a tiny max_step would otherwise hang a doStep).
MAX_SUBSTEPS = 1_000_000

#: A step h is split into ceil(h / max_step - SUBSTEP_TOLERANCE) sub-steps, so that a max_step that
#: divides h up to round-off (h = 0.01, max_step = 0.001) does not add one.
SUBSTEP_TOLERANCE = 1e-9

#: Below this reciprocal condition number (1-norm, D with its columns scaled by their norms at the
#: nominal hover, see :func:`omnimav_fmu.controller.conditioning`) the controller reports a singular
#: configuration (cos(theta_1) -> 0 or u_Ns -> 0) and falls back to a bounded regularised
#: least-squares law. Measured at equilibria: 0.18 at phi = 0, 0.040 at 60 deg, 1.0e-3 at 89 deg;
#: at phi = 17 deg with u_Ns = 0.1 N it is 1.8e-3.
SINGULAR_RCOND = 1e-3

#: Why a kernel fails: M(q) is positive definite for every finite q, so a failed factorisation means
#: a non-finite state or parameters so extreme that M is numerically singular.
KERNEL_FAILURE = ("the mass matrix could not be factored (the state is not finite: the motion diverged; "
                  "or the parameters are extreme)")

#: Why a controller cannot start at the initial plant state (its bumpless z needs the kernels there).
START_FAILURE = "initialisation failed: the mass matrix could not be factored at the initial plant state"

#: Longest message the C kernels write (bytes, with the terminating zero); longer ones are cut.
MESSAGE_SIZE = 512
