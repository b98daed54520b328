"""Parameter ranges (paper section V-B, Table I and Fig. 3).

Each of the 7 parameters is perturbed alone in the plant, delta_p = (1 +/- Delta_p) p (the
controller keeps the nominal p). For each sign, the largest Delta_p for which the circle
tracking stays *admissible* (:mod:`harness.robustness.core`: stable and non-singular under the
default final-lap criterion; under ``whole-run``, within the threshold :func:`calibrate` sets from
the nominal run's whole-run position peak) is found
by bisection to an absolute resolution of 0.001 in Delta_p (0.1 %), searching up to the caps
:data:`CAP_PLUS` (+900 %) and :data:`CAP_MINUS` (-90 %: the physical parameters must stay
positive; b_f, which may be 0, to -100 %). A range that reaches its cap is marked as capped
(the true limit is beyond it). The 14 bisections run side by side, one probe of each in flight.
"""
from __future__ import annotations

import csv
from collections.abc import Callable, Iterable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from omnimav_fmu.params import PERTURBABLE, UNITS, VehicleParams

from . import core
from .bisection import Bisection, run_bisections
from .cluster import DEFAULT_RETRIES, TaskRunner
from .store import JsonLines

#: Largest positive perturbation searched (+900 %, the paper's largest).
CAP_PLUS = 9.0
#: Largest negative perturbation searched, by parameter (a mass, length or inertia must stay > 0).
CAP_MINUS: dict[str, float] = {name: 0.9 for name in PERTURBABLE} | {"b_f": 1.0}
#: Resolution of the bisection in Delta_p (0.1 %).
RESOLUTION = 1e-3

CSV_FILE = "table1.csv"
PROBES_FILE = "ranges_probes.jsonl"


def admissible(result: Mapping[str, Any]) -> bool:
    """The ranges' criterion: stable and non-singular."""
    return bool(result["admissible"])


def read_ranges(path: str | Path) -> dict[str, tuple[float, float]]:
    """``{parameter: (delta_minus, delta_plus)}`` from a ``table1.csv`` written by :func:`write_tables`."""
    out = {}
    with Path(path).open(newline="") as f:
        for row in csv.DictReader(f):
            out[row["parameter"]] = (float(row["delta_minus"]), float(row["delta_plus"]))
    missing = [p for p in PERTURBABLE if p not in out]
    if missing:
        raise ValueError(f"{path}: no range for {', '.join(missing)}")
    return out


def calibrate(client, config: core.StudyConfig) -> core.StudyConfig:
    """``config`` with the whole-run threshold of its nominal probe (run on ``client``); ``config``
    itself under the final-lap criterion."""
    if config.criterion != "whole-run":
        return config
    nominal = replace(config, criterion="final-lap")  # its metrics; it cannot be judged without the threshold
    return core.whole_run_threshold(config, client.submit(core.simulate, nominal, pure=False).result())


def run_ranges(client, config: core.StudyConfig, parameters: Iterable[str] = PERTURBABLE,
               resolution: float = RESOLUTION, cap_plus: float = CAP_PLUS,
               cap_minus: Mapping[str, float] | None = None, retries: int = DEFAULT_RETRIES,
               progress: bool = True, probes_file: str | Path | None = None,
               on_probe: Callable[[Bisection, float, dict | None, str | None], None] | None = None
               ) -> dict[str, dict[str, Bisection]]:
    """Find the ranges.

    Parameters
    ----------
    client
        Dask client.
    config
        Horizon, step and criteria (whole-run: with its threshold, :func:`calibrate`).
    parameters
        Which parameters (default all 7).
    resolution
        Absolute resolution in Delta_p.
    cap_plus, cap_minus
        Largest Delta_p searched per sign (``cap_minus`` by parameter, magnitudes).
    probes_file
        If given, every probe is appended there as it finishes (JSON lines).

    Returns
    -------
    dict
        ``{parameter: {"+": Bisection, "-": Bisection}}``; ``Bisection.value`` is the magnitude
        of the largest admissible Delta_p.

    Raises
    ------
    RuntimeError
        If the unperturbed circle is not admissible (the criteria would be meaningless).
    """
    caps = dict(CAP_MINUS) | dict(cap_minus or {})
    nominal = core.simulate(config)
    if not nominal["admissible"]:
        raise RuntimeError(f"the nominal circle is not admissible with these criteria: {nominal}")
    store = JsonLines(probes_file) if probes_file is not None else None
    searches: dict[str, dict[str, Bisection]] = {}
    for name in parameters:
        searches[name] = {"+": Bisection(f"{name}+", 0.0, cap_plus, resolution),
                          "-": Bisection(f"{name}-", 0.0, caps[name], resolution)}
    owner = {id(b): (name, sign) for name, pair in searches.items() for sign, b in pair.items()}

    def task(b: Bisection, x: float):
        name, sign = owner[id(b)]
        return core.simulate, (config, {name: x if sign == "+" else -x})

    def record(b: Bisection, x: float, value, error) -> None:
        name, sign = owner[id(b)]
        if store is not None:
            store.append({"parameter": name, "sign": sign, "delta": x if sign == "+" else -x,
                          "admissible": bool(value and value["admissible"]), "error": error, "result": value})
        if on_probe is not None:
            on_probe(b, x, value, error)

    runner = TaskRunner(client, retries=retries, progress=progress, desc="ranges")
    run_bisections(runner, [b for pair in searches.values() for b in pair.values()], task, admissible, record)
    return searches


def table_rows(searches: Mapping[str, Mapping[str, Bisection]], config: core.StudyConfig) -> list[dict[str, Any]]:
    """Table I rows: parameter, nominal, unit, delta_minus (<= 0), delta_plus, capped flags, probes,
    and what limits each side (by ``config``'s criterion: an error above its bound, a growing one)."""
    nominal = VehicleParams()
    rows = []
    for name, pair in searches.items():
        plus, minus = pair["+"], pair["-"]
        rows.append({
            "parameter": name, "nominal": getattr(nominal, name), "unit": UNITS[name],
            "delta_minus": -minus.value, "delta_plus": plus.value,
            "capped_minus": minus.capped, "capped_plus": plus.capped,
            "probes": len(plus.probes) + len(minus.probes),
            "failed_probes": len(plus.errors) + len(minus.errors),
            "limit_minus": _reason(minus, config), "limit_plus": _reason(plus, config),
        })
    return rows


def _reason(b: Bisection, config: core.StudyConfig) -> str:
    """Why the first inadmissible probe above the answer failed (``cap`` if none)."""
    if b.capped:
        return "cap"
    bad = [(x, r) for x, ok, r in b.probes if not ok]
    if not bad:
        return ""
    x, r = min(bad, key=lambda p: p[0])
    if r is None:
        return "task failed"
    if not r["completed"]:
        return "run failed" + (" (singular first)" if r["singular"] else "")
    if r["singular"]:
        return "singular"
    if not r["finite"]:
        return "non-finite"
    if config.criterion == "whole-run":
        return "position peak" if r["e_pos"] > config.pos_threshold else "phi bound"
    return "error bound" if r["e_pos_laps"][-1] > config.pos_bound or r["e_phi_laps"][-1] > config.phi_bound else "growing error"


def write_tables(rows: list[dict[str, Any]], config: core.StudyConfig, out_dir: str | Path) -> tuple[Path, Path]:
    """Table I as ``table1.csv`` (full precision, read by the Monte Carlo study) and ``table1.md``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path = out_dir / CSV_FILE
    fields = list(rows[0]) if rows else ["parameter", "delta_minus", "delta_plus"]
    with csv_path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow({k: repr(v) if isinstance(v, float) else v for k, v in r.items()})
    if config.criterion == "whole-run":
        criterion = (f"admissible = completed, non-singular and the whole-run L-infinity errors <= "
                     f"{config.pos_threshold:.6g} m (the nominal run's peak + {100 * core.WHOLE_RUN_MARGIN:g} %) / "
                     f"{config.phi_bound:g} rad")
    else:
        criterion = (f"admissible = stable and non-singular: final-lap errors <= {config.pos_bound:g} m / "
                     f"{config.phi_bound:g} rad and not growing")
    sets = "".join(f"; {name} = {value:g}" for name, value in config.sets)
    lines = [
        "Table I: allowed perturbation range of each parameter perturbed alone in the plant "
        f"(circle, {config.laps} laps, h = {config.step:g} s{sets}; {criterion}; "
        f"resolution {RESOLUTION * 100:g} %; (cap): admissible up to the search cap).",
        "",
        "| Parameter p | Nominal | Range Delta p | limited by (-) | limited by (+) |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        lo = f"{100 * r['delta_minus']:.1f} %" + (" (cap)" if r["capped_minus"] else "")
        hi = f"+{100 * r['delta_plus']:.1f} %" + (" (cap)" if r["capped_plus"] else "")
        lines.append(f"| {r['parameter']} | {r['nominal']:g} {r['unit']} | [{lo}, {hi}] | {r['limit_minus']} | "
                     f"{r['limit_plus']} |")
    md_path = out_dir / "table1.md"
    md_path.write_text("\n".join(lines) + "\n")
    return csv_path, md_path


def extremes(client, config: core.StudyConfig, rows: list[dict[str, Any]]) -> dict[tuple[str, str], dict]:
    """The error series at both extremes of every range (re-simulated on the cluster)."""
    runner = TaskRunner(client, progress=False)
    for r in rows:
        for sign, key in (("+", "delta_plus"), ("-", "delta_minus")):
            runner.submit((r["parameter"], sign), core.simulate, config, {r["parameter"]: r[key]}, None, True,
                          key=f"ranges-extreme-{r['parameter']}{sign}-{id(runner)}")
    out = {}
    for tag, value, error in runner:
        if error is None:
            out[tag] = value
    return out


def plot_extremes(series: Mapping[tuple[str, str], dict], rows: list[dict[str, Any]], path: str | Path) -> Path:
    """Fig. 3: position and phi errors at +Delta (left) and -Delta (right) for every parameter."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..report.plots import save_figure

    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    delta = {(r["parameter"], "+"): r["delta_plus"] for r in rows} | {(r["parameter"], "-"): r["delta_minus"] for r in rows}
    for (name, sign), value in sorted(series.items()):
        col = 0 if sign == "+" else 1
        s = value["series"]
        label = f"{name} {100 * delta[(name, sign)]:+.1f} %"
        axes[0, col].plot(s["time"], s["e_pos"], lw=1, label=label)
        axes[1, col].plot(s["time"], s["e_phi"], lw=1, label=label)
    for col, sign in enumerate(("+", "-")):
        axes[0, col].set_title(f"({'a' if sign == '+' else 'b'}) position error, {sign}Delta")
        axes[1, col].set_title(f"({'c' if sign == '+' else 'd'}) orientation error, {sign}Delta")
        axes[0, col].set_ylabel(r"$\|o_a - o_d\|$ [m]")
        axes[1, col].set_ylabel(r"$|\phi - \phi_d|$ [rad]")
        axes[1, col].set_xlabel("t [s]")
        for ax in axes[:, col]:
            ax.set_yscale("log")
        axes[0, col].set_ylim(bottom=1e-5)
        axes[1, col].set_ylim(bottom=1e-7)
        for ax in axes[:, col]:
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
    return save_figure(fig, path)

