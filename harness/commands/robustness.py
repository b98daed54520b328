"""``omnimav robustness STUDY``: the paper's section V-B robustness studies on dask.distributed.

Examples::

    omnimav robustness ranges                          # Table I + Fig. 3 in results/robustness/
    omnimav robustness ranges --criterion whole-run --out results/whole-run   # the paper's measure
    omnimav robustness ranges --set controller.integral_action=1 --out results/integral
    omnimav robustness montecarlo --samples 1000 --seed 1   # Table II + Fig. 4 (resumes if stopped)
    omnimav robustness disturbance                     # Fig. 5: largest A per frequency
    omnimav robustness replay --id 17                  # one saved sample re-simulated alone
    omnimav robustness montecarlo --scheduler tcp://10.0.0.5:8786 --samples 1000

Every probe is a co-simulation of the FMUs of dist/ClosedLoopNative.ssp (--ssp) on the circle (r = 1 m,
theta = 0.5 t, phi_d = 0) over --laps laps with the step --step, run as a Dask task on a
LocalCluster of --workers processes (default: one per CPU) or on the cluster at --scheduler.
Admissible (ranges): the run completes, the controller never flags a singular configuration,
and the final-lap errors stay within --pos-bound / --phi-bound without growing from the
previous lap (--criterion final-lap, the default); or (--criterion whole-run) the L-infinity
position error over the whole run, transient included, stays within 1 % above the nominal run's
peak and the phi error within --phi-bound (harness/robustness/core.py). --set gives every probe's FMUs extra parameter values (e.g. the
controller's integral action).
"""
from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time
from pathlib import Path

from omnimav_fmu.params import PERTURBABLE

from ..robustness import core

DEFAULT_OUT = Path("results") / "robustness"

#: The Monte Carlo study's Fig. 4 (drawn by a detached process: harness.report.background_plots).
FIG4 = "fig4_worst.png"


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``robustness`` (with :func:`run` as its ``func``)."""
    p = subparsers.add_parser("robustness", help="robustness studies of the paper's section V-B (Dask)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="study", required=True)
    common = argparse.ArgumentParser(add_help=False)
    g = common.add_argument_group("study")
    g.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output directory (default: {DEFAULT_OUT})")
    g.add_argument("--ssp", type=Path, default=core.DEFAULT_SSP, help="closed-loop SSP (default: dist/ClosedLoopNative.ssp; dist/ClosedLoop.ssp: the PythonFMU FMUs)")
    g.add_argument("--step", type=float, default=core.StudyConfig.step, help="communication step h [s] (default: 0.01)")
    g.add_argument("--laps", type=int, default=core.StudyConfig.laps, help="horizon in laps of 4*pi s (default: 3)")
    g.add_argument("--max-step", type=float, default=core.StudyConfig.max_step,
                   help="the plant's longest RK4 sub-step in every probe [s] (default: 0.01, one sub-step per "
                        "10 ms step: the metrics agree with 1 ms to 1e-7, harness/robustness/README.md)")
    g.add_argument("--pos-bound", type=float, default=core.StudyConfig.pos_bound,
                   help="bound on the final-lap position error [m] (default: 0.5)")
    g.add_argument("--phi-bound", type=float, default=core.StudyConfig.phi_bound,
                   help="bound on the final-lap phi error [rad] (default: 0.5)")
    g.add_argument("--set", dest="assignments", action="append", default=[], metavar="COMPONENT.NAME=VALUE",
                   help="a parameter value of every probe, e.g. controller.integral_action=1 (repeatable)")
    d = common.add_argument_group("dask")
    d.add_argument("--workers", type=int, default=None, help="LocalCluster worker processes (default: one per CPU)")
    d.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on the existing Dask scheduler at ADDRESS")
    d.add_argument("--retries", type=int, default=2, help="retries of a failing probe before it is recorded as failed")
    d.add_argument("--quiet", action="store_true", help="no progress bar")

    r = sub.add_parser("ranges", parents=[common], help="Table I and Fig. 3: each parameter's admissible range")
    r.add_argument("--parameters", nargs="+", default=None, help="only these parameters (default: all 7)")
    r.add_argument("--criterion", choices=core.CRITERIA, default="final-lap",
                   help="admissible by the final-lap errors (default) or by the whole-run position error against "
                        "the nominal run's peak (the paper's L-infinity measure, transient included)")
    m = sub.add_parser("montecarlo", parents=[common], help="Table II and Fig. 4: worst cases of combined perturbations")
    m.add_argument("--samples", type=int, default=1000, help="number of samples (default: 1000)")
    m.add_argument("--seed", type=int, default=0, help="seed of the samples (default: 0)")
    m.add_argument("--ranges", type=Path, default=None, help="ranges CSV (default: OUT/table1.csv)")
    m.add_argument("--fresh", action="store_true", help="discard saved samples and start over (default: resume)")
    m.add_argument("--resume", action="store_true", help="resume from the saved samples (the default)")
    m.add_argument("--retry-failed", action="store_true", help="recompute samples recorded as failed")
    m.add_argument("--no-replay", action="store_true", help="do not re-simulate the worst cases (no Fig. 4)")
    dist = sub.add_parser("disturbance", parents=[common], help="Fig. 5: largest disturbance amplitude per frequency")
    dist.add_argument("--omegas", type=float, nargs="+", default=None, help="frequencies [rad/s] (0: constant)")
    rp = sub.add_parser("replay", parents=[common], help="re-simulate one saved Monte Carlo sample alone, no Dask")
    rp.add_argument("--id", type=int, default=None, help="sample id (default: the worst position error)")
    rp.add_argument("--samples-file", type=Path, default=None, help="default: OUT/montecarlo.jsonl")
    p.set_defaults(func=run)
    return p


def _config(args: argparse.Namespace) -> core.StudyConfig:
    """The study's config from the arguments; ValueError for a bad --set or criterion."""
    from ..cosim.parameters import parse_assignment

    sets = []
    for text in args.assignments:
        name, value = parse_assignment(text)
        if name.startswith("plant.") and name[len("plant."):] in PERTURBABLE:
            raise ValueError(f"--set {text}: the studies perturb the plant's {name[len('plant.'):]} themselves")
        if name == core.MAX_STEP:
            raise ValueError(f"--set {text}: the study's sub-step is --max-step")
        if isinstance(value, str):
            raise ValueError(f"--set {text}: expected a number or true/false, got {value!r}")
        sets.append((name, float(value)))
    return core.StudyConfig(ssp=str(args.ssp), step=args.step, laps=args.laps, pos_bound=args.pos_bound,
                            phi_bound=args.phi_bound, criterion=getattr(args, "criterion", "final-lap"),
                            sets=tuple(sets), max_step=args.max_step)



def _error(message: str) -> int:
    print(f"omnimav robustness: error: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    """Run the study; 0 on success, 1 if a check failed, 2 for bad arguments."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if not Path(args.ssp).is_file():
        return _error(f"{args.ssp} not found (run ./build.sh to build the FMUs and SSP files)")
    try:
        config = _config(args).pinned()  # the study runs these FMUs, or refuses to go on
    except ValueError as exc:
        return _error(str(exc))
    if args.out.exists() and not args.out.is_dir():
        return _error(f"--out {args.out} is a file, not a folder")
    if args.study == "replay":
        return _replay(args, config)
    from ..robustness.cluster import open_client
    from ..robustness.lock import FolderBusy, study_lock

    start = time.perf_counter()
    try:
        with study_lock(args.out), open_client(args.workers, args.scheduler, ssp=config.ssp) as client:
            workers = len(client.scheduler_info()["workers"])
            print(f"dask: {workers} workers ({client.scheduler.address}); circle, {config.laps} laps "
                  f"({config.stop_time:.2f} s), h = {config.step:g} s, plant max_step = {config.max_step:g} s")
            code = {"ranges": _ranges, "montecarlo": _montecarlo, "disturbance": _disturbance}[args.study](
                args, config, client)
    except FolderBusy as exc:
        return _error(str(exc))
    print(f"wall time: {time.perf_counter() - start:.1f} s")
    return code


def _ranges(args, config, client) -> int:
    from ..robustness import ranges

    params = args.parameters or list(PERTURBABLE)
    bad = [p for p in params if p not in PERTURBABLE]
    if bad:
        return _error(f"not perturbable: {', '.join(bad)}")
    probes = args.out / ranges.PROBES_FILE
    if probes.exists():
        probes.unlink()
    config = ranges.calibrate(client, config)
    if config.criterion == "whole-run":
        print(f"whole-run position threshold (the nominal peak + {100 * core.WHOLE_RUN_MARGIN:g} %): "
              f"{config.pos_threshold:.6g} m")
    searches = ranges.run_ranges(client, config, params, retries=args.retries, progress=not args.quiet,
                                 probes_file=probes)
    rows = ranges.table_rows(searches, config)
    csv_path, md_path = ranges.write_tables(rows, config, args.out)
    print(md_path.read_text())
    fig = ranges.plot_extremes(ranges.extremes(client, config, rows), rows, args.out / "fig3_ranges.png")
    print(f"  table: {csv_path}, {md_path}\n  figure: {fig}\n  probes: {probes}")
    return 0


def _montecarlo(args, config, client) -> int:
    from ..robustness import montecarlo, ranges

    ranges_file = args.ranges if args.ranges is not None else args.out / ranges.CSV_FILE
    if not ranges_file.is_file():
        return _error(f"{ranges_file} not found: run 'omnimav robustness ranges' first or give --ranges FILE")
    if args.samples < 1:
        return _error("--samples must be >= 1")
    try:
        result = montecarlo.run_montecarlo(client, config, ranges.read_ranges(ranges_file), args.samples, args.seed,
                                           args.out, resume=not args.fresh, retry_failed=args.retry_failed,
                                           retries=args.retries, progress=not args.quiet)
    except ValueError as exc:
        return _error(str(exc))
    counts = result.counts()
    print(f"samples: {counts} ({len(result.computed)} computed now, "
          f"{counts['total'] - len(result.computed)} loaded from {result.samples_file})\n  {result.throughput()}")
    csv_path, md_path = montecarlo.write_tables(result, args.out)
    print(md_path.read_text())
    code = 0
    if not args.no_replay and result.worst:
        replays = montecarlo.replay_worst(client, config, result)
        worst_diff = max(v["replay_diff"] for v in replays.values())
        print(f"worst cases re-simulated alone: largest difference from the saved errors {worst_diff:.3g}")
        if not worst_diff <= 1e-9:
            print("omnimav robustness: the re-simulated worst cases differ from the saved ones", file=sys.stderr)
            code = 1
        from ..report.background_plots import draw_detached

        fig = args.out / FIG4
        drawer = draw_detached(lambda folder: [montecarlo.plot_worst(replays, result, folder / fig.name)], args.out,
                               fig.stem)
        where = f" (drawn by process {drawer} in the background, ready in a few seconds)" if drawer else ""
        print(f"  figure: {fig}{where}")
    print(f"  table: {csv_path}, {md_path}\n  samples: {result.samples_file}")
    return code


def _disturbance(args, config, client) -> int:
    from ..robustness import disturbance

    probes = args.out / disturbance.PROBES_FILE
    if probes.exists():
        probes.unlink()
    omegas = tuple(args.omegas) if args.omegas else disturbance.DEFAULT_OMEGAS
    study = disturbance.run_disturbance(client, config, omegas, retries=args.retries, progress=not args.quiet,
                                        probes_file=probes)
    csv_path, md_path = disturbance.write_table(study, config, args.out)
    print(md_path.read_text())
    fig = disturbance.plot(study, args.out / "fig5_disturbance.png")
    print(f"  table: {csv_path}, {md_path}\n  figure: {fig}\n  probes: {probes}")
    return 0


def _replay(args, config) -> int:
    from ..robustness import montecarlo
    from ..robustness.store import JsonLines

    path = args.samples_file if args.samples_file is not None else args.out / montecarlo.SAMPLES_FILE
    meta = path.parent / montecarlo.META_FILE
    if meta.is_file():  # the study's own horizon, step and criteria
        config = core.StudyConfig.from_dict(json.loads(meta.read_text())["config"])
    try:
        records = montecarlo.read_samples(JsonLines(path))
    except ValueError as exc:
        return _error(str(exc))
    if not records:
        return _error(f"no samples in {path}")
    if args.id is None:
        rec = montecarlo.worst_cases(records).get("pos")
        if rec is None:
            return _error("no completed sample to replay")
    elif args.id in records:
        rec = records[args.id]
    else:
        return _error(f"no sample {args.id} in {path}")
    if rec["status"] == "failed":
        return _error(f"sample {rec['id']} was recorded as failed: {rec['error']}")
    try:
        again = {"id": rec["id"], "result": core.fresh_run(config, rec["deltas"])}
    except core.SspChanged as exc:
        return _error(f"{exc}; the saved samples cannot be reproduced with these FMUs")
    print(f"sample {rec['id']}: " + ", ".join(f"{k} = {v * 100:+.3f} %" for k, v in rec["deltas"].items()))
    diff = 0.0
    for _, name, label in montecarlo.WORST:
        saved, now = montecarlo.metric(rec, name), montecarlo.metric(again, name)
        d = abs(saved - now) if math.isfinite(saved) or math.isfinite(now) else 0.0
        diff = max(diff, d)
        print(f"  {label:28s} saved {saved!r:24s} re-simulated {now!r:24s} |diff| {d:.3g}")
    print(json.dumps({"id": rec["id"], "max_abs_diff": diff}))
    return 0 if diff <= 1e-9 else 1
