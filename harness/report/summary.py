"""Figures of merit of a closed-loop run: pose errors, settling time, thrust range, speed."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from omnimav_fmu import names

from ..cosim.results import Result

#: (actual, reference) columns of the three pose outputs.
POSE: tuple[tuple[str, str], ...] = tuple((names.qualified(names.PLANT, axis), names.qualified(names.REFERENCE, names.reference_signal(axis)))
                                         for axis in names.POSE)

#: Thrust columns (the controller's outputs driving thrusts).
THRUSTS: tuple[str, ...] = tuple(names.qualified(names.CONTROLLER, n) for n in names.input_names(2, 2, 2)[:2])

#: Settling band: an error has settled once it stays within this fraction of its largest value
#: (and at least :data:`SETTLING_FLOOR`) for the rest of the run.
SETTLING_FRACTION = 0.02
SETTLING_FLOOR = 1e-6


@dataclass(frozen=True)
class Summary:
    """What ``omnimav simulate`` prints.

    Attributes
    ----------
    final_error, max_error
        |y_ref - y| at the last recorded time and its maximum over the run, for (x, y, phi)
        [m, m, rad].
    settling_time
        Time after which every pose error stays in its 2 % band [s] (nan if it never does).
    thrust_min, thrust_max
        Range of every thrust column over the run [N].
    input_ranges
        (min, max) of every controller output.
    wall_time, simulated_time, real_time_factor
        Speed of the run.
    ok, message
        How the run ended.
    loop
        The stepping loop that ran (``Result.info["loop"]``: "compiled" or "python"; "" if none).
    """

    final_error: tuple[float, float, float]
    max_error: tuple[float, float, float]
    settling_time: float
    thrust_min: float
    thrust_max: float
    input_ranges: dict[str, tuple[float, float]]
    wall_time: float
    simulated_time: float
    real_time_factor: float
    ok: bool
    message: str
    loop: str = ""


def pose_errors(result: Result) -> np.ndarray:
    """y_ref - y for (x, y, phi), shape (K, 3)."""
    return np.column_stack([result[ref] - result[act] for act, ref in POSE])


def settling_time(t: np.ndarray, error: np.ndarray, fraction: float = SETTLING_FRACTION,
                  floor: float = SETTLING_FLOOR) -> float:
    """First time after which |error| stays within ``max(fraction * max|error|, floor)``.

    Parameters
    ----------
    t
        Times, shape (K,).
    error
        One error signal, shape (K,).
    """
    magnitude = np.abs(error)
    band = max(fraction * float(magnitude.max()), floor)
    outside = np.nonzero(magnitude > band)[0]
    if len(outside) == 0:
        return float(t[0])
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < len(t) else math.nan


def summarize(result: Result) -> Summary:
    """The :class:`Summary` of a closed-loop result (nan figures when nothing was recorded)."""
    loop = result.info.get("loop") or ""
    if len(result.time) == 0:
        nan3 = (math.nan,) * 3
        return Summary(nan3, nan3, math.nan, math.nan, math.nan, {}, result.wall_time, 0.0, 0.0,
                       result.ok, result.message, loop)
    e = pose_errors(result)
    t = result.time
    settle = max(settling_time(t, e[:, i]) for i in range(3))
    thrusts = np.concatenate([result[c] for c in THRUSTS if c in result]) if len(t) else np.array([np.nan])
    ranges = {c: (float(np.min(result[c])), float(np.max(result[c])))
              for c in result.columns if c.startswith("controller.") and result[c].dtype.kind == "f"}
    return Summary(
        final_error=tuple(float(abs(v)) for v in e[-1]),
        max_error=tuple(float(v) for v in np.abs(e).max(axis=0)),
        settling_time=settle,
        thrust_min=float(np.min(thrusts)),
        thrust_max=float(np.max(thrusts)),
        input_ranges=ranges,
        wall_time=result.wall_time,
        simulated_time=result.simulated_time,
        real_time_factor=result.real_time_factor,
        ok=result.ok,
        message=result.message,
        loop=loop,
    )


def format_summary(s: Summary, title: str = "") -> str:
    """Readable multi-line text of a :class:`Summary`."""
    deg = math.degrees
    lines = [title] if title else []
    if math.isnan(s.final_error[0]):
        lines.append("  nothing recorded")
        lines.append(f"  FAILED: {s.message}" if not s.ok else "")
        return "\n".join(lines)
    lines += [
        f"  final pose error    x {s.final_error[0]:.3e} m   y {s.final_error[1]:.3e} m   "
        f"phi {s.final_error[2]:.3e} rad ({deg(s.final_error[2]):.3g} deg)",
        f"  max pose error      x {s.max_error[0]:.3e} m   y {s.max_error[1]:.3e} m   "
        f"phi {s.max_error[2]:.3e} rad ({deg(s.max_error[2]):.3g} deg)",
        f"  settling time (2 %) {s.settling_time:.3f} s" if math.isfinite(s.settling_time)
        else "  settling time (2 %) not settled",
        f"  thrust range        {s.thrust_min:.4g} .. {s.thrust_max:.4g} N",
    ]
    for name, (lo, hi) in s.input_ranges.items():
        if name not in THRUSTS:
            lines.append(f"  {name:<19} {lo:.4g} .. {hi:.4g}")
    stepped = f", {s.loop} loop" if s.loop else ""
    lines.append(f"  wall time           {s.wall_time:.2f} s for {s.simulated_time:.3g} s simulated "
                 f"(real-time factor {s.real_time_factor:.2f}{stepped})")
    if not s.ok:
        lines.append(f"  FAILED: {s.message}")
    return "\n".join(lines)
