"""The robustness studies' plant sub-step: what a longer ``max_step`` changes, and what it saves.

For each candidate ``StudyConfig.max_step`` this runs the nominal probe and ``--samples`` Monte
Carlo samples drawn over a ranges table (default: the committed final-lap Table I,
``docs/results/paper-law/table1.csv``) and compares them with the same probes at ``--reference``
(the plant FMU's own 1 ms), in one process:

* the largest change of every metric a study judges or reports (whole-run E_pos and E_phi, the
  final-lap errors, the previous lap's, which the growth test compares) over the samples that are
  admissible at both sub-steps, and on the nominal run;
* how many samples change a verdict (admissible, stable, singular) or their status (ok against
  FMU error: runs that cross a singular configuration diverge, and where they reach a non-finite
  state depends on round-off);
* the wall time of a probe.

Usage::

    .venv/bin/python benchmarks/study_max_step.py                    # 200 samples, 0.002 0.005 0.01
    .venv/bin/python benchmarks/study_max_step.py --samples 50 --candidates 0.01
"""
from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace
from pathlib import Path

from harness.robustness import core, montecarlo, ranges

ROOT = Path(__file__).resolve().parents[1]

#: (label, metric of a probe dict) compared between two sub-steps.
METRICS = (("E_pos", lambda r: r["e_pos"]), ("E_phi", lambda r: r["e_phi"]),
           ("final-lap E_pos", lambda r: r["e_pos_laps"][-1]), ("final-lap E_phi", lambda r: r["e_phi_laps"][-1]),
           ("previous-lap E_pos", lambda r: r["e_pos_laps"][-2]), ("previous-lap E_phi", lambda r: r["e_phi_laps"][-2]))
VERDICTS = ("admissible", "stable", "singular", "status")


def probes(config: core.StudyConfig, deltas: list[dict[str, float]]) -> tuple[list[dict], float]:
    """The probes of ``deltas`` (the nominal one first) and the wall time of one [s]."""
    start = time.perf_counter()
    out = [core.simulate(config, d) for d in deltas]
    return out, (time.perf_counter() - start) / len(deltas)


def compare(reference: list[dict], other: list[dict]) -> tuple[dict[str, float], dict[str, float], dict[str, int]]:
    """(nominal's metric changes, the admissible samples' largest changes, verdict changes)."""
    both = [(a, b) for a, b in zip(reference[1:], other[1:]) if a["admissible"] and b["admissible"]]
    nominal = {label: abs(f(reference[0]) - f(other[0])) for label, f in METRICS}
    samples = {label: max((abs(f(a) - f(b)) for a, b in both), default=0.0) for label, f in METRICS}
    flips = {v: sum(a[v] != b[v] for a, b in zip(reference, other)) for v in VERDICTS}
    return nominal, samples, flips | {"admissible at both": len(both)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--samples", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--ranges", type=Path, default=ROOT / "docs" / "results" / "paper-law" / "table1.csv")
    p.add_argument("--reference", type=float, default=1e-3, help="reference max_step [s] (default 1e-3)")
    p.add_argument("--candidates", type=float, nargs="+", default=[2e-3, 5e-3, 1e-2])
    args = p.parse_args(argv)
    table = ranges.read_ranges(args.ranges)
    deltas = [{}] + [montecarlo.sample_deltas(table, args.seed, i) for i in range(args.samples)]
    base = core.StudyConfig().pinned()
    print(f"circle, {base.laps} laps, h = {base.step:g} s; nominal + {args.samples} samples over {args.ranges.name}; "
          f"load average {os.getloadavg()[0]:.2f}", flush=True)
    reference, ref_time = probes(replace(base, max_step=args.reference), deltas)
    print(f"max_step {args.reference:g} s (reference): {ref_time * 1e3:.1f} ms a probe", flush=True)
    for candidate in args.candidates:
        other, wall = probes(replace(base, max_step=candidate), deltas)
        nominal, samples, flips = compare(reference, other)
        print(f"max_step {candidate:g} s: {wall * 1e3:.1f} ms a probe ({ref_time / wall:.2f}x faster); "
              f"verdicts changed: " + ", ".join(f"{k} {v}" for k, v in flips.items()), flush=True)
        for label, _ in METRICS:
            print(f"  {label:20s} largest change: nominal {nominal[label]:.2e}, admissible samples {samples[label]:.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
