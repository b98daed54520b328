"""Monte Carlo study of combined perturbations (paper section V-B, Table II and Fig. 4).

Sample i draws every perturbable parameter's Delta_p independently and uniformly over its range
``[delta_minus, delta_plus]`` (from the ranges study's CSV), from its own random stream
``numpy.random.default_rng([seed, i])``: a sample's parameters depend only on (seed, i), never
on how many samples are run or in which order they finish. Each sample is one co-simulation
(:func:`harness.robustness.core.simulate`) run as a Dask task; its parameters and results are
appended to ``montecarlo.jsonl`` as soon as it finishes. Running the study again resumes:
sample ids already saved are skipped (``--retry-failed`` recomputes those recorded as failed).

Per sample: E_pos = max_t ||o_a - o_d|| and E_phi = max_t |phi - phi_d| over the whole horizon
(the paper's L-infinity norms, the start-up transient included) and the same over the final lap.
The worst cases are taken over the admissible samples (stable and non-singular, as in the ranges
study); the others (diverged, FMU error, singular) are counted and reported.
"""
from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from omnimav_fmu.params import PERTURBABLE, UNITS, VehicleParams

from . import core
from .cluster import DEFAULT_RETRIES, TaskRunner, describe
from .store import DamagedStore, JsonLines

SAMPLES_FILE = "montecarlo.jsonl"
META_FILE = "montecarlo.meta.json"

#: Most samples one Dask task runs. A task costs the client and scheduler about 10 ms of CPU
#: besides its probes (measured: 200 tasks of 20 ms on 2 workers, 2.2 s of the client's CPU), as
#: much as a quarter of a probe; batches of samples share it, and a study stopped or a worker
#: lost loses at most the batches in flight.
BATCH_MAX = 10

#: The worst cases reported: (key, metric, label).
WORST = (("pos", "e_pos", "position error E_pos"), ("phi", "e_phi", "phi error E_phi"),
         ("pos_final", "final_pos", "final-lap position error"), ("phi_final", "final_phi", "final-lap phi error"))


def sample_deltas(ranges: Mapping[str, tuple[float, float]], seed: int, index: int) -> dict[str, float]:
    """Delta_p of sample ``index``: uniform over each range, from the stream (seed, index)."""
    rng = np.random.default_rng([int(seed), int(index)])
    draws = rng.uniform(0.0, 1.0, size=len(PERTURBABLE))
    out = {}
    for name, u in zip(PERTURBABLE, draws):
        if name in ranges:
            lo, hi = ranges[name]
            out[name] = float(lo + (hi - lo) * u)
    return out


@dataclass
class MonteCarloResult:
    """A finished (or resumed and finished) Monte Carlo study.

    Attributes
    ----------
    records
        Every saved sample record by id (this run's and earlier runs').
    computed
        Ids computed by this run (not loaded from the file).
    worst
        For each key of :data:`WORST`, the record of the worst admissible sample (absent if none).
    wall, workers
        Wall time [s] this run took to compute :attr:`computed` (from the first task's submission to
        the last record), and the cluster's workers when it started.
    """

    records: dict[int, dict[str, Any]]
    computed: list[int]
    samples_file: Path
    worst: dict[str, dict[str, Any]] = field(default_factory=dict)
    wall: float = 0.0
    workers: int = 0

    def throughput(self) -> str:
        """``"1000 samples in 10.4 s on 2 workers: 96.2 a second, 48.1 per worker"`` (this run's)."""
        if not self.computed or self.wall <= 0:
            return "no sample computed in this run"
        rate = len(self.computed) / self.wall
        return (f"{len(self.computed)} samples in {self.wall:.1f} s on {self.workers} worker"
                f"{'s' if self.workers != 1 else ''}: {rate:.1f} a second, {rate / max(1, self.workers):.1f} per worker")

    def counts(self) -> dict[str, int]:
        """Samples by outcome."""
        c = {"total": len(self.records), "completed": 0, "admissible": 0, "singular": 0, "fmu-error": 0,
             "failed": 0}
        for r in self.records.values():
            if r["status"] == "failed":
                c["failed"] += 1
                continue
            res = r["result"]
            c["completed"] += bool(res["completed"])
            c["admissible"] += bool(res["admissible"])
            c["singular"] += bool(res["singular"])
            c["fmu-error"] += r["status"] == "fmu-error"
        return c


def metric(record: dict[str, Any], name: str) -> float:
    """``e_pos``/``e_phi`` (whole run) or ``final_pos``/``final_phi`` (final lap) of a record."""
    res = record["result"]
    if name == "final_pos":
        return float(res["e_pos_laps"][-1])
    if name == "final_phi":
        return float(res["e_phi_laps"][-1])
    return float(res[name])


def worst_cases(records: Mapping[int, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The worst *admissible* sample for each metric of :data:`WORST` (ties: the lowest id).

    Only admissible samples (stable and non-singular, the ranges' own criterion) compete: a
    sample that diverged, ended in an FMU error or crossed a singular configuration (where the
    controller's bounded fallback law can leave errors of kilometres) has no tracking error worth
    ranking; those samples are counted instead (:meth:`MonteCarloResult.counts`).
    """
    done = [r for _, r in sorted(records.items()) if r["status"] == "ok" and r["result"]["admissible"]]
    out = {}
    for key, name, _ in WORST:
        if done:
            out[key] = max(done, key=lambda r: (metric(r, name), -r["id"]))
    return out


def _check_meta(out_dir: Path, meta: dict[str, Any], resume: bool) -> None:
    path = out_dir / META_FILE
    samples = out_dir / SAMPLES_FILE
    if resume and path.is_file() and samples.is_file():
        old = json.loads(path.read_text())
        if old != meta:
            diff = sorted(k for k in set(old) | set(meta) if old.get(k) != meta.get(k))
            raise ValueError(f"{samples} was written by a study with other settings ({', '.join(diff)} differ); "
                             f"use another --out or --fresh")
        return
    if not resume and samples.exists():
        samples.unlink()
    out_dir.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n")


def batch_size(samples: int, workers: int) -> int:
    """Samples a task runs: at least 8 tasks per worker (so the last ones finish together), at most
    :data:`BATCH_MAX`."""
    return max(1, min(BATCH_MAX, samples // (8 * max(1, workers))))


def simulate_samples(config: core.StudyConfig, batch: list[dict[str, float]],
                     retries: int = DEFAULT_RETRIES) -> list[tuple[dict[str, Any] | None, str | None]]:
    """One task: :func:`harness.robustness.core.simulate` of each sample's ``deltas`` in ``batch``.

    Returns ``(probe, None)`` per sample, or ``(None, error)`` for a sample whose probe still raised
    after ``retries`` more attempts (as a task of its own would be retried); the other samples of
    the batch are not affected.
    """
    out: list[tuple[dict[str, Any] | None, str | None]] = []
    for deltas in batch:
        for attempt in range(retries + 1):
            try:
                out.append((core.simulate(config, deltas), None))
                break
            except Exception as exc:  # noqa: BLE001 - recorded as the sample's error, the batch goes on
                if attempt == retries:
                    out.append((None, describe(exc)))
    return out


def run_montecarlo(client, config: core.StudyConfig, ranges: Mapping[str, tuple[float, float]], samples: int,
                   seed: int, out_dir: str | Path, resume: bool = True, retry_failed: bool = False,
                   retries: int = DEFAULT_RETRIES, progress: bool = True,
                   on_record: Callable[[dict[str, Any]], None] | None = None) -> MonteCarloResult:
    """Run (or resume) the study; every sample's record is saved as it finishes.

    Parameters
    ----------
    client
        Dask client.
    config
        Horizon, step and criteria of every sample.
    ranges
        ``{parameter: (delta_minus, delta_plus)}``.
    samples, seed
        Sample ids 0 .. samples-1 and the seed of their streams.
    out_dir
        Directory of ``montecarlo.jsonl`` and ``montecarlo.meta.json``.
    resume
        Keep the saved samples and compute only the missing ids (False: start over).
    retry_failed
        Also recompute the ids recorded as ``failed`` (task errors), appending new records.
    retries
        Retries of a failing sample (in its task) before it is recorded as failed.
    on_record
        Called with every new record after it is saved (e.g. to stop a study in a test).

    Returns
    -------
    MonteCarloResult

    Raises
    ------
    ValueError
        If the saved samples were produced with other settings (seed, ranges, config).
    """
    out_dir = Path(out_dir)
    ranges = {k: (float(v[0]), float(v[1])) for k, v in ranges.items()}
    meta = {"seed": int(seed), "ranges": {k: list(v) for k, v in sorted(ranges.items())}, "config": config.to_dict()}
    _check_meta(out_dir, meta, resume)
    store = JsonLines(out_dir / SAMPLES_FILE)
    store.repair()
    records = read_samples(store)
    todo = [i for i in range(samples) if i not in records or (retry_failed and records[i]["status"] == "failed")]
    runner = TaskRunner(client, retries=retries, progress=progress, desc="montecarlo", total=len(todo))
    workers = len(client.scheduler_info()["workers"])
    size = batch_size(len(todo), workers)
    start_time = time.perf_counter()
    for start in range(0, len(todo), size):
        ids = todo[start:start + size]
        batch = [sample_deltas(ranges, seed, i) for i in ids]
        runner.submit(list(zip(ids, batch)), simulate_samples, config, batch, retries, probes=len(ids),
                      key=f"mc-{seed}-{ids[0]}-{id(runner)}")
    computed = []
    for tagged, values, task_error in runner:
        for (i, deltas), (value, error) in zip(tagged, values or [(None, task_error)] * len(tagged)):
            record = {"id": i, "seed": int(seed), "deltas": deltas}
            if error is not None:
                record.update(status="failed", error=error, result=None)
            else:
                record.update(status=value["status"], error=value["message"], result=value)
            store.append(record)
            records[i] = record
            computed.append(i)
            if on_record is not None:
                on_record(record)
    wall = time.perf_counter() - start_time
    wanted = {i: records[i] for i in range(samples) if i in records}
    return MonteCarloResult(wanted, computed, store.path, worst_cases(wanted), wall, workers)


def read_samples(store: JsonLines) -> dict[int, dict[str, Any]]:
    """The sample records of ``store`` by id; a later record of an id replaces an earlier one
    only if that one failed (``--retry-failed``).

    Raises
    ------
    DamagedStore
        For a damaged line, or a second record of an id that had not failed (two studies wrote to
        one folder): the file and both lines are named.
    """
    records: dict[int, dict[str, Any]] = {}
    lines: dict[int, int] = {}
    for number, record in store.numbered():
        i = int(record["id"])
        if i in records and records[i]["status"] != "failed":
            raise DamagedStore(f"{store.path}:{number}: sample id {i} again (first at line {lines[i]}, which did not "
                               f"fail): the samples of this folder are not one study's; start it afresh (--fresh)")
        records[i], lines[i] = record, number
    return records


def replay_worst(client, config: core.StudyConfig, result: MonteCarloResult) -> dict[str, dict[str, Any]]:
    """Re-simulate every worst case alone (a fresh master run, series kept) on the cluster.

    Returns ``{key: probe dict with series}`` and, in each, ``replay_diff``: the largest absolute
    difference of (E_pos, E_phi, final-lap E_pos, final-lap E_phi) from the saved record.
    """
    runner = TaskRunner(client, progress=False)
    for key, rec in result.worst.items():
        runner.submit(key, core.fresh_run, config, rec["deltas"], key=f"mc-replay-{key}-{id(runner)}")
    out = {}
    for key, value, error in runner:
        if error is not None:
            raise RuntimeError(f"replay of the worst case {key} failed: {error}")
        rec = result.worst[key]
        again = {"id": rec["id"], "result": value}
        value["replay_diff"] = max(abs(metric(again, n) - metric(rec, n)) for _, n, _ in WORST)
        out[key] = value
    return out


# ----------------------------------------------------------------------------- outputs
def table_rows(result: MonteCarloResult) -> list[dict[str, Any]]:
    """Table II: the Delta_p of each worst case [%], then the errors of each."""
    rows = []
    nominal = VehicleParams()
    for name in PERTURBABLE:
        row: dict[str, Any] = {"row": f"Delta {name}", "unit": "%", "nominal": getattr(nominal, name),
                               "nominal_unit": UNITS[name]}
        for key, _, _ in WORST:
            rec = result.worst.get(key)
            row[key] = 100.0 * rec["deltas"][name] if rec is not None and name in rec["deltas"] else math.nan
        rows.append(row)
    for label, n, unit in (("E_pos (whole run)", "e_pos", "m"), ("E_phi (whole run)", "e_phi", "rad"),
                           ("E_pos (final lap)", "final_pos", "m"), ("E_phi (final lap)", "final_phi", "rad")):
        row = {"row": label, "unit": unit, "nominal": math.nan, "nominal_unit": ""}
        for key, _, _ in WORST:
            rec = result.worst.get(key)
            row[key] = metric(rec, n) if rec is not None else math.nan
        rows.append(row)
    row = {"row": "sample id", "unit": "", "nominal": math.nan, "nominal_unit": ""}
    for key, _, _ in WORST:
        rec = result.worst.get(key)
        row[key] = rec["id"] if rec is not None else math.nan
    rows.append(row)
    return rows


def write_tables(result: MonteCarloResult, out_dir: str | Path) -> tuple[Path, Path]:
    """Table II as ``table2.csv`` and ``table2.md``."""
    import csv

    out_dir = Path(out_dir)
    rows = table_rows(result)
    keys = [k for k, _, _ in WORST]
    csv_path = out_dir / "table2.csv"
    with csv_path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["row", "unit", *[f"worst_{k}" for k in keys]])
        for r in rows:
            w.writerow([r["row"], r["unit"], *[repr(float(r[k])) for k in keys]])
    c = result.counts()
    lines = [
        f"Table II: worst-case combined perturbations among the {c['admissible']} admissible samples of "
        f"{c['total']} ({c['completed']} runs completed, {c['singular']} crossed a singular configuration, "
        f"{c['fmu-error']} ended in an FMU error (non-finite state), {c['failed']} failed tasks).",
        "",
        "| | worst position err. | worst phi err. | worst final-lap position err. | worst final-lap phi err. |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        if r["unit"] == "%":
            cells = [f"{r[k]:+.2f} %" if math.isfinite(r[k]) else "-" for k in keys]
        elif r["row"] == "sample id":
            cells = [f"{int(r[k])}" if math.isfinite(r[k]) else "-" for k in keys]
        else:
            cells = [f"{r[k]:.4g} {r['unit']}" if math.isfinite(r[k]) else "-" for k in keys]
        lines.append(f"| {r['row']} | " + " | ".join(cells) + " |")
    md_path = out_dir / "table2.md"
    md_path.write_text("\n".join(lines) + "\n")
    return csv_path, md_path


def plot_worst(replays: Mapping[str, dict[str, Any]], result: MonteCarloResult, path: str | Path) -> Path:
    """Fig. 4: the error evolution of the worst cases."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..report.plots import save_figure

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    labels = {k: label for k, _, label in WORST}
    for key, value in replays.items():
        s = value["series"]
        rec = result.worst[key]
        axes[0].plot(s["time"], s["e_pos"], label=f"worst {labels[key]} (sample {rec['id']})", lw=1)
        axes[1].plot(s["time"], s["e_phi"], label=f"worst {labels[key]} (sample {rec['id']})", lw=1)
    axes[0].set_ylabel(r"$e_{pos}(t) = \|o_a - o_d\|$ [m]")
    axes[1].set_ylabel(r"$|\phi - \phi_d|$ [rad]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"Worst cases of {len(result.records)} combined perturbations")
    return save_figure(fig, path)
