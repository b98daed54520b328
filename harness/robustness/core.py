"""One robustness probe: a circle-tracking co-simulation of the FMUs and what it is judged by.

A *probe* is one run of the closed-loop SSP (plant, controller, reference FMUs through
:class:`harness.cosim.master.Session`) on the paper's circle (DESIGN.md section 7) with

* the plant's perturbed parameters ``plant.p = (1 + Delta_p) * p`` (the controller keeps its
  nominal values), and/or
* the pose disturbance ``d(t) = A sin(omega t + psi)`` driven into the plant's inputs
  ``d_x``, ``d_y`` and ``d_phi`` (the same d in each pose acceleration, paper section V-B),
  evaluated at every communication point and held over the step.

Criteria (the docs of :mod:`harness.robustness` state them too), over the horizon of
``laps`` laps of the circle (lap time T = 2 pi / rate = 4 pi s):

completed
    The master reached the stop time: no FMU returned Error (the plant refuses a non-finite
    state, an invalid parameter is refused at initialisation).
finite
    Every recorded output is finite.
non-singular
    ``completed`` and the controller's ``singular`` output was never true at any recorded
    communication point (the decoupling matrix D stayed regular: cos theta_1 and u_Ns away
    from 0).
stable
    ``completed`` and ``finite``, the L-infinity errors over the final lap below the bounds,
    ``max ||o_a - o_d|| <= pos_bound`` and ``max |phi - phi_d| <= phi_bound``, and not
    growing: for each of the two errors, final-lap maximum
    ``<= (1 + growth) * previous-lap maximum + floor``.
admissible
    ``stable`` and ``non-singular`` (what the parameter ranges require) under the default
    criterion ``final-lap``. Under ``whole-run`` (the paper's own measure, transient included):
    ``completed``, ``finite``, ``non-singular``, the L-infinity position error over the whole
    run within the config's ``pos_threshold``, which :func:`whole_run_threshold` sets just above
    the nominal run's peak (:data:`WHOLE_RUN_MARGIN`), and the whole-run phi error within
    ``phi_bound``. (The nominal phi peak, 1.4e-4 rad at h = 10 ms, is a discretisation artefact
    that halves with h: a threshold relative to it would measure the step, not the vehicle.)

Every metric is computed from the recorded rows (every communication step); a probe is a pure
function of its inputs, so a probe re-run alone gives the same numbers bit for bit.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import logging
import math
import os
import threading
import time
from collections.abc import Iterator, Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from omnimav_fmu import names
from omnimav_fmu.params import PERTURBABLE, VehicleParams

from ..cosim.master import PreparedSystem, Session, load_system, run_prepared
from ..cosim.options import RunOptions
from ..systems.scenarios import get_scenario
from ..report.summary import POSE

#: The closed-loop SSP the studies run (built by ./build.sh): the native FMUs (same variables and
#: results as the PythonFMU FMUs of dist/ClosedLoop.ssp, which ``--ssp`` selects).
DEFAULT_SSP = Path(__file__).resolve().parents[2] / "dist" / "ClosedLoopNative.ssp"

#: The controller's singular flag, which ends a probe.
SINGULAR = names.qualified(names.CONTROLLER, "singular")

#: Plant inputs the pose disturbance drives (the same d(t) in each).
DISTURBANCE_INPUTS: tuple[str, ...] = tuple(names.qualified(names.PLANT, d) for d in names.DISTURBANCES)

#: The admissibility criteria a study can use (module docstring).
CRITERIA: tuple[str, ...] = ("final-lap", "whole-run")

#: The plant's ``max_step`` parameter (its longest RK4 sub-step) in every probe.
MAX_STEP = names.qualified(names.PLANT, "max_step")

#: Whole-run criterion: a probe's whole-run position peak may exceed the nominal run's by this
#: fraction. "Just above the nominal peak": 1 %, four times the peak's own discretisation error
#: (0.423 m at h = 10 ms against 0.424 m at 2.5 ms: 0.24 %), so that the step does not decide.
WHOLE_RUN_MARGIN = 0.01


@dataclass(frozen=True)
class StudyConfig:
    """Horizon, step and criteria shared by every probe of a study.

    Parameters
    ----------
    ssp
        SSP file of the closed loop (plant + controller + reference).
    scenario
        Parameter set of the SSP to run (``circle``: r = 1 m about (5, 5), theta = 0.5 t, phi_d = 0).
    step
        Communication step h [s]. Default 10 ms: a 3-lap probe takes ~0.04 s on the native FMUs with
        the default ``max_step`` (~0.7 s PythonFMU); the nominal final-lap error is 1.2 mm at
        10 ms and 0.6 mm at 5 ms (first order in h: the controller's outputs are held over the step).
    laps
        Horizon in laps of the circle (>= 2: the growth test compares the last two). Default 3:
        lap 1 holds the start-up transient (the vehicle starts at rest on the circle while the
        reference moves at 0.5 m/s), laps 2 and 3 are compared.
    pos_bound, phi_bound
        Bounds on the final-lap L-infinity position error [m] and phi error [rad]. Defaults
        0.5 m (half the circle's radius) and 0.5 rad (29 deg).
    growth, pos_floor, phi_floor
        Not growing: final-lap max <= (1 + growth) * previous-lap max + floor.
    ssp_digest
        If not empty, the SHA-256 (hex) the SSP file must have: a probe refuses to run FMUs that
        were rebuilt since the study started (see :meth:`pinned`), so a study never mixes FMU
        versions, and its saved samples are not resumed with other FMUs.
    criterion
        ``"final-lap"`` (default) or ``"whole-run"`` (module docstring).
    pos_threshold
        Whole-run criterion: bound on the whole-run L-infinity position error [m] (None until
        :func:`whole_run_threshold` sets it from the nominal run).
    sets
        Extra ``(component.variable, value)`` parameter values of every probe, e.g.
        ``(("controller.integral_action", 1.0),)``; the plant's perturbed parameters win.
    max_step
        The plant's longest RK4 sub-step [s] in every probe (its ``max_step`` parameter; None:
        the plant FMU's own value, 1 ms, which studies saved before this field existed ran).
        Default 10 ms: one sub-step per 10 ms communication step, a probe 3.2x cheaper than at
        1 ms (10 sub-steps). Measured (``benchmarks/study_max_step.py``: the nominal run and 200
        samples over Table I's ranges, against 1 ms): every metric of the admissible samples
        changes by at most 4e-8 (m or rad), the nominal run's by 2e-11, and no sample changes its
        admissible, stable or singular verdict (runs that cross a singular configuration diverge,
        and whether they end in an FMU error before the stop time depends on round-off).
    """

    ssp: str = str(DEFAULT_SSP)
    scenario: str = "circle"
    step: float = 0.01
    laps: int = 3
    pos_bound: float = 0.5
    phi_bound: float = 0.5
    growth: float = 0.05
    pos_floor: float = 1e-3
    phi_floor: float = 1e-3
    ssp_digest: str = ""
    criterion: str = "final-lap"
    pos_threshold: float | None = None
    sets: tuple[tuple[str, float], ...] = ()
    max_step: float | None = 0.01

    def __post_init__(self) -> None:
        object.__setattr__(self, "sets", tuple((str(name), float(value)) for name, value in self.sets))
        if self.criterion not in CRITERIA:
            raise ValueError(f"criterion must be one of {', '.join(CRITERIA)}, got {self.criterion!r}")
        if self.laps < 2:
            raise ValueError(f"laps must be >= 2 (the growth test compares the last two), got {self.laps}")
        if not (self.step > 0 and math.isfinite(self.step)):
            raise ValueError(f"step must be finite and > 0, got {self.step}")
        if self.max_step is not None and not (self.max_step > 0 and math.isfinite(self.max_step)):
            raise ValueError(f"max_step must be finite and > 0, got {self.max_step}")
        if MAX_STEP in dict(self.sets):
            raise ValueError(f"{MAX_STEP} is the study's max_step, not one of its sets")
        RunOptions(stop_time=self.stop_time, step_size=self.step)  # refuses an absurd step count up front

    @property
    def lap_time(self) -> float:
        """Time of one lap of the circle, 2 pi / rate [s]."""
        return _lap_time(self.scenario)

    @property
    def stop_time(self) -> float:
        """Horizon, ``laps`` laps [s]."""
        return self.laps * self.lap_time

    def to_dict(self) -> dict[str, Any]:
        """Plain values, as JSON gives them back (``sets`` as lists)."""
        return asdict(self) | {"sets": [list(pair) for pair in self.sets]}

    @classmethod
    def from_dict(cls, saved: Mapping[str, Any]) -> "StudyConfig":
        """The config :meth:`to_dict` saved; a study saved before ``max_step`` was a field ran
        the plant FMU's own value (None)."""
        return cls(**({"max_step": None} | dict(saved)))

    def parameters(self, deltas: Mapping[str, float] | None = None) -> dict[str, float]:
        """Every probe's parameter values: the ``sets``, the plant's ``max_step`` and the plant's
        parameters perturbed by ``deltas`` (:func:`plant_parameters`)."""
        own = {MAX_STEP: self.max_step} if self.max_step is not None else {}
        return {**dict(self.sets), **own, **plant_parameters(deltas or {})}

    def pinned(self) -> "StudyConfig":
        """This config bound to the SSP file as it is now: its absolute path (a Dask worker may run
        in another directory) and its :func:`ssp_digest`."""
        return replace(self, ssp=str(Path(self.ssp).resolve()), ssp_digest=ssp_digest(self.ssp))


@functools.lru_cache(maxsize=None)
def _lap_time(scenario: str) -> float:
    """2 pi / rate of a scenario's reference (computed once per process: every probe asks)."""
    return 2 * math.pi / get_scenario(scenario).reference.rate


@dataclass(frozen=True)
class Disturbance:
    """d(t) = amplitude * sin(omega * t + phase) in each pose acceleration.

    Constant disturbance: ``omega = 0``, ``phase = pi / 2``.
    """

    amplitude: float
    omega: float = 0.0
    phase: float = math.pi / 2

    def __call__(self, t: float) -> float:
        return self.amplitude * math.sin(self.omega * t + self.phase)


@dataclass
class ProbeResult:
    """What one probe measured (plain values: it travels through Dask and into JSON).

    Attributes
    ----------
    status
        ``"ok"`` (the run completed) or ``"fmu-error"`` (an FMU returned Error; ``message`` says
        which, when and why).
    e_pos, e_phi
        L-infinity errors over the whole run, ``max ||o_a - o_d||`` [m] and ``max |phi - phi_d|``
        [rad] (the paper's E_pos, E_phi), up to the failure for a failed run.
    e_pos_laps, e_phi_laps
        The same per lap (laps reached).
    singular, singular_time
        The controller flagged a singular configuration, and first when [s] (nan if never).
    completed, finite, nonsingular, stable, admissible
        The criteria (module docstring).
    final_time, wall_time
        Last recorded time [s]; wall-clock time of the run [s].
    series
        If asked for: ``time``, ``e_pos``, ``e_phi`` lists.
    """

    status: str
    message: str
    e_pos: float
    e_phi: float
    e_pos_laps: list[float]
    e_phi_laps: list[float]
    singular: bool
    singular_time: float
    completed: bool
    finite: bool
    nonsingular: bool
    stable: bool
    admissible: bool
    final_time: float
    wall_time: float
    series: dict[str, list[float]] | None = field(default=None)

    def to_dict(self) -> dict[str, Any]:
        """Plain values (for JSON); ``series`` left out when absent."""
        d = asdict(self)
        if d["series"] is None:
            del d["series"]
        return d


def plant_parameters(deltas: Mapping[str, float], nominal: VehicleParams | None = None) -> dict[str, float]:
    """``{"plant.p": (1 + Delta_p) * p}`` for the given relative perturbations.

    The values are given to the plant FMU as they are (a value the plant refuses, e.g. a negative
    mass, makes the run end with an FMU error). Only :data:`omnimav_fmu.params.PERTURBABLE`
    parameters are accepted.

    Raises
    ------
    ValueError
        For a parameter that is not perturbable.
    """
    nominal = nominal if nominal is not None else VehicleParams()
    bad = [name for name in deltas if name not in PERTURBABLE]
    if bad:
        raise ValueError(f"not perturbable: {', '.join(bad)} (perturbable: {', '.join(PERTURBABLE)})")
    return {f"plant.{name}": (1.0 + float(d)) * getattr(nominal, name) for name, d in deltas.items()}


# ----------------------------------------------------------------------------- worker-level cache
_SESSIONS: dict[tuple[str, int, int], Session] = {}
_LOCK = threading.Lock()


def _key(ssp: str) -> tuple[str, int, int]:
    path = Path(ssp).resolve()
    stat = path.stat()
    return (str(path), stat.st_mtime_ns, stat.st_size)


_DIGESTS: dict[tuple[str, int, int], str] = {}


def ssp_digest(ssp: str) -> str:
    """SHA-256 (hex) of the SSP file (computed once per file version and process)."""
    key = _key(ssp)
    if key not in _DIGESTS:
        _DIGESTS[key] = hashlib.sha256(Path(key[0]).read_bytes()).hexdigest()
    return _DIGESTS[key]


class SspChanged(RuntimeError):
    """The SSP file is not the one the study was started with (the FMUs were rebuilt)."""


def session(ssp: str) -> Session:
    """The process's :class:`~harness.cosim.master.Session` of ``ssp`` (created on first use).

    One per process and SSP file version: the FMUs are instantiated once per Dask worker and
    reset (``fmi2Reset``) between probes.
    """
    key = _key(ssp)
    s = _SESSIONS.get(key)
    if s is None:
        s = Session(ssp, logging_on=False)
        _SESSIONS[key] = s
    return s


def close_sessions() -> None:
    """Free every cached session of this process."""
    with _LOCK:
        for s in _SESSIONS.values():
            s.close()
        _SESSIONS.clear()


def cached_sessions() -> dict[str, int]:
    """``{ssp path: runs since the FMUs were instantiated}`` of this process's cached sessions
    (for tests and diagnostics: ``client.run(cached_sessions)`` shows the reuse on every worker)."""
    return {key[0]: s.runs for key, s in _SESSIONS.items()}


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Silence the FMU and master log lines during one probe (the probe's message keeps the
    reason of a failure); the loggers' levels are restored afterwards."""
    loggers = [logging.getLogger(name) for name in ("harness.fmu", "harness.cosim.master")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)


# ----------------------------------------------------------------------------- one probe
def simulate(config: StudyConfig, deltas: Mapping[str, float] | None = None,
             disturbance: Disturbance | None = None, series: bool = False, fresh: bool = False) -> dict[str, Any]:
    """Run one probe and judge it.

    Parameters
    ----------
    config
        Horizon, step and criteria.
    deltas
        Relative perturbations of the plant's parameters, e.g. ``{"m_b": -0.02}``.
    disturbance
        The pose disturbance (default none).
    series
        Also return the error time series.
    fresh
        Run through :func:`harness.cosim.master.run` (instantiate, run, free) instead of the process's
        cached, reset session; the numbers are the same.

    Returns
    -------
    dict
        :meth:`ProbeResult.to_dict`, plus ``pid`` (the process that ran it).
    """
    if config.ssp_digest and ssp_digest(config.ssp) != config.ssp_digest:
        raise SspChanged(f"{config.ssp} changed since the study started (sha256 {ssp_digest(config.ssp)[:12]}..., "
                         f"the study's {config.ssp_digest[:12]}...): its FMUs were rebuilt")
    options = RunOptions(stop_time=config.stop_time, step_size=config.step, parameter_set=config.scenario,
                         parameters=config.parameters(deltas), logging_on=False)
    inputs = {name: disturbance for name in DISTURBANCE_INPUTS} if disturbance is not None else None
    start = time.perf_counter()
    with _quiet():
        if fresh:
            result = run_prepared(PreparedSystem(load_system(config.ssp), options), inputs=inputs)
        else:
            with _LOCK:
                result = session(config.ssp).run(options, inputs=inputs)
    wall = time.perf_counter() - start
    out = judge(result, config, series=series)
    out.wall_time = wall
    d = out.to_dict()
    d["pid"] = os.getpid()
    return d


def errors(result) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time, ||o_a - o_d||, |phi - phi_d|) of a closed-loop result."""
    t = np.asarray(result.time, dtype=float)
    if len(t) == 0:
        return t, t.copy(), t.copy()
    (x, x_ref), (y, y_ref), (phi, phi_ref) = POSE
    e_pos = np.hypot(result[x] - result[x_ref], result[y] - result[y_ref])
    e_phi = np.abs(result[phi] - result[phi_ref])
    return t, e_pos, e_phi


def _max(a: np.ndarray) -> float:
    if len(a) == 0:
        return math.nan
    if not np.all(np.isfinite(a)):
        return math.inf
    return float(np.max(a))


def judge(result, config: StudyConfig, series: bool = False) -> ProbeResult:
    """Metrics and criteria of one closed-loop result (see the module docstring)."""
    t, e_pos, e_phi = errors(result)
    stop = config.stop_time
    final_time = float(t[-1]) if len(t) else math.nan
    completed = bool(result.ok and len(t) and final_time >= stop - 1e-9)
    finite = bool(len(t) and np.all(np.isfinite(result.values)))
    if len(t) and SINGULAR in result:
        flags = np.asarray(result[SINGULAR]) > 0.5
        singular = bool(flags.any())
        singular_time = float(t[np.argmax(flags)]) if singular else math.nan
    else:
        singular, singular_time = False, math.nan
    lap = np.minimum(np.floor(t / config.lap_time + 1e-12).astype(int), config.laps - 1) if len(t) else np.array([])
    n_laps = int(lap.max()) + 1 if len(t) else 0
    pos_laps = [_max(e_pos[lap == k]) for k in range(n_laps)]
    phi_laps = [_max(e_phi[lap == k]) for k in range(n_laps)]
    stable = False
    if completed and finite and n_laps == config.laps:
        p_last, p_prev = pos_laps[-1], pos_laps[-2]
        f_last, f_prev = phi_laps[-1], phi_laps[-2]
        stable = bool(p_last <= config.pos_bound and f_last <= config.phi_bound
                      and p_last <= (1 + config.growth) * p_prev + config.pos_floor
                      and f_last <= (1 + config.growth) * f_prev + config.phi_floor)
    nonsingular = bool(completed and not singular)
    if config.criterion == "whole-run":
        if config.pos_threshold is None:
            raise ValueError("the whole-run criterion needs pos_threshold (core.whole_run_threshold)")
        admissible = bool(completed and finite and nonsingular and _max(e_pos) <= config.pos_threshold
                          and _max(e_phi) <= config.phi_bound)
    else:
        admissible = bool(stable and nonsingular)
    out = ProbeResult(
        status="ok" if result.ok else "fmu-error", message=result.message,
        e_pos=_max(e_pos), e_phi=_max(e_phi), e_pos_laps=pos_laps, e_phi_laps=phi_laps,
        singular=singular, singular_time=singular_time, completed=completed, finite=finite,
        nonsingular=nonsingular, stable=stable, admissible=admissible,
        final_time=final_time, wall_time=float(result.wall_time),
    )
    if series:
        out.series = {"time": t.tolist(), "e_pos": e_pos.tolist(), "e_phi": e_phi.tolist()}
    return out


def whole_run_threshold(config: StudyConfig, nominal: Mapping[str, Any]) -> StudyConfig:
    """``config`` with ``pos_threshold`` set from the ``nominal`` probe's whole-run position peak,
    ``(1 + WHOLE_RUN_MARGIN) * e_pos``; ``config`` itself under the final-lap criterion."""
    if config.criterion != "whole-run":
        return config
    return replace(config, pos_threshold=(1.0 + WHOLE_RUN_MARGIN) * nominal["e_pos"])


def fresh_run(config: StudyConfig, deltas: Mapping[str, float] | None = None,
              disturbance: Disturbance | None = None) -> dict[str, Any]:
    """:func:`simulate` through a fresh :func:`harness.cosim.master.run` (no cache, no reset): a probe
    re-simulated alone."""
    return simulate(config, deltas, disturbance, series=True, fresh=True)
