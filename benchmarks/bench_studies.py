"""Scaling of the robustness studies on dask.distributed.

1. Throughput (probes per second) of the same batch of Monte Carlo samples on a LocalCluster of
   1 worker and of 2 workers, measured in one run; the target on a 2-core machine is a ratio
   >= 1.8. Cluster start-up and FMU loading are left out (each cluster is warmed up first:
   every worker loads the FMUs once through the FmuCache plugin and runs one probe). The two
   sizes are measured ``--repeat`` times, alternated, and the best throughput of each counts
   (other processes sharing the cores only ever slow a measurement down). The anchor: the same
   samples shared by 1 and by 2 plain processes started together, without Dask.
2. Growth of a Monte Carlo study's wall time with its number of samples (default 10, 30, 100;
   ``--sizes 10 100 1000`` for the full range), on one cluster, each study from scratch.
3. The whole ``omnimav robustness montecarlo --samples 1000`` process (``--command-samples``; 0
   skips it), cluster start-up, the worst cases' replay and Fig. 4 included, on the ranges of
   the committed final-lap Table I (``docs/results/paper-law/table1.csv``): the target is <= 25 s.

First the floor: the CPU time of the nominal probe run by the plain C host (``c_host/``, the
least a host can do: the same FMUs' functions called directly, the master's exchange plan), and
what 1000 probes on 2 workers need at least, whatever the master and Dask do.

Usage::

    .venv/bin/python benchmarks/bench_studies.py --skip-growth   # default horizon (3 laps, h = 10 ms)
    .venv/bin/python benchmarks/bench_studies.py --batch 24 --sizes 10 100 1000
    .venv/bin/python benchmarks/bench_studies.py --json results/bench_studies.json

The machine's load average is printed with the numbers: other processes sharing the cores lower
the 2-worker throughput first.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from bench_c_host import binaries, timed
from c_host.build import build_host
from c_host.plan import write_plan
from harness.cosim.options import RunOptions
from harness.robustness import core, montecarlo
from harness.robustness.cluster import TaskRunner, open_client

ROOT = Path(__file__).resolve().parents[1]
#: The ranges the whole command's Monte Carlo draws from (the committed final-lap Table I).
TABLE1 = ROOT / "docs" / "results" / "paper-law" / "table1.csv"

#: Seed of the throughput batches' samples (Dask and plain processes draw the same ones).
SEED = 11

#: Ranges of the benchmark's samples (the order of the paper's: masses tight, the rest loose).
RANGES = {"a": (-0.2, 0.2), "c": (-0.1, 1.0), "m_p": (-0.03, 0.03), "m_b": (-0.03, 0.03), "b_f": (-0.3, 0.3),
          "I_p": (-0.9, 2.0), "I_b": (-0.9, 9.0)}


def _warm(client, config: core.StudyConfig, workers: int) -> None:
    runner = TaskRunner(client, progress=False)
    for i in range(2 * workers):
        runner.submit(i, core.simulate, config, {}, key=f"warm-{i}-{id(runner)}")
    for _, _, error in runner:
        if error is not None:
            raise RuntimeError(f"warm-up probe failed: {error}")


def cpu_seconds() -> float:
    """CPU time (user + system) of this process so far [s] (run on the workers too)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def throughput(workers: int, batch: int, config: core.StudyConfig, seed: int = SEED) -> dict:
    """Probes per second of ``batch`` samples on a fresh LocalCluster of ``workers`` processes, and
    the CPU time the workers and this process (client and scheduler) spent per probe."""
    with open_client(workers=workers, ssp=config.ssp) as client:
        client.wait_for_workers(workers, timeout=120)
        _warm(client, config, workers)
        runner = TaskRunner(client, progress=False)
        before, own = client.run(cpu_seconds), cpu_seconds()
        start = time.perf_counter()
        size = montecarlo.batch_size(batch, workers)  # as the study batches them
        for first in range(0, batch, size):
            deltas = [montecarlo.sample_deltas(RANGES, seed, i) for i in range(first, min(first + size, batch))]
            runner.submit(first, montecarlo.simulate_samples, config, deltas, key=f"tp-{first}-{id(runner)}")
        pids, errors = set(), 0
        for _, values, task_error in runner:
            errors += task_error is not None
            for value, error in values or []:
                errors += error is not None
                if value is not None:
                    pids.add(value["pid"])
        wall = time.perf_counter() - start
        own, after = cpu_seconds() - own, client.run(cpu_seconds)
    worker_cpu = sum(after[w] - before[w] for w in after)
    return {"workers": workers, "batch": batch, "wall": wall, "throughput": batch / wall, "processes": len(pids),
            "errors": errors, "worker_cpu_per_probe": worker_cpu / batch, "client_cpu_per_probe": own / batch}


def _probe_share(config: core.StudyConfig, first: int, count: int, barrier) -> float:
    """In a plain process: one warm-up probe, wait for the others at ``barrier``, then the wall time [s]
    of ``count`` samples' probes from sample ``first`` on."""
    core.simulate(config, {})
    barrier.wait()
    start = time.perf_counter()
    for i in range(first, first + count):
        core.simulate(config, montecarlo.sample_deltas(RANGES, SEED, i))
    return time.perf_counter() - start


def without_dask(processes: int, batch: int, config: core.StudyConfig) -> float:
    """Probes per second of ``batch`` samples shared by ``processes`` plain processes started together,
    no Dask (the anchor of the 1-vs-2 scaling: what the machine gives two independent processes)."""
    share = batch // processes
    with multiprocessing.Manager() as manager, ProcessPoolExecutor(processes) as pool:
        barrier = manager.Barrier(processes)
        walls = list(pool.map(_probe_share, [config] * processes, range(0, batch, share), [share] * processes,
                              [barrier] * processes))
    return share * processes / max(walls)


def c_host_floor(config: core.StudyConfig, repeat: int = 3) -> float:
    """CPU time [s] (best of ``repeat``) of the plain C host's whole process running the nominal probe
    of ``config`` on the native FMUs (loading them included; no CSV)."""
    options = RunOptions(stop_time=config.stop_time, step_size=config.step, parameter_set=config.scenario,
                         parameters=config.parameters())
    with tempfile.TemporaryDirectory(prefix="bench-studies-host-") as tmp:
        work = Path(tmp)
        host, libs = build_host(work / "host"), binaries(work)
        plan = write_plan(config.ssp, options, work / "probe.plan")
        return min(timed("C host, no CSV", options, host, plan, libs, work)[1] for _ in range(repeat))


def growth(sizes: list[int], config: core.StudyConfig, workers: int | None) -> list[dict]:
    """Wall time of Monte Carlo studies of each size (one cluster, each study from scratch)."""
    out = []
    with open_client(workers=workers, ssp=config.ssp) as client:
        n_workers = len(client.scheduler_info()["workers"])
        _warm(client, config, n_workers)
        for n in sizes:
            directory = Path(tempfile.mkdtemp(prefix="bench-mc-"))
            try:
                start = time.perf_counter()
                result = montecarlo.run_montecarlo(client, config, RANGES, n, seed=1, out_dir=directory,
                                                   resume=False, progress=False)
                wall = time.perf_counter() - start
            finally:
                shutil.rmtree(directory, ignore_errors=True)
            out.append({"samples": n, "workers": n_workers, "wall": wall, "per_sample": wall / n,
                        "completed": result.counts()["completed"]})
            print(f"  {n:5d} samples: {wall:7.1f} s ({wall / n * 1e3:.0f} ms a sample)", flush=True)
    return out


def command(samples: int, workers: int | None) -> dict:
    """Wall time of the whole ``omnimav robustness montecarlo`` process (a fresh study in a temporary
    folder), and the load average before and after."""
    with tempfile.TemporaryDirectory(prefix="bench-mc-command-") as out:
        args = [sys.executable, "-m", "harness.commands.cli", "robustness", "montecarlo", "--samples", str(samples),
                "--ranges", str(TABLE1), "--out", out, "--quiet"] + (["--workers", str(workers)] if workers else [])
        load = os.getloadavg()[0]
        start = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True, cwd=ROOT)
        wall = time.perf_counter() - start
    return {"samples": samples, "wall": wall, "load_before": load, "load_after": os.getloadavg()[0]}


def main(argv: list[str] | None = None) -> int:
    """Run both measurements and print them (and write JSON if asked)."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batch", type=int, default=400, help="samples of the throughput batch (default 400: the last "
                   "tasks, of 10 samples each as in a study, finish within 2-4 %% of the run)")
    p.add_argument("--repeat", type=int, default=3, help="alternated repetitions of each cluster size; the best counts")
    p.add_argument("--sizes", type=int, nargs="+", default=[10, 30, 100], help="Monte Carlo sizes (default 10 30 100)")
    p.add_argument("--laps", type=int, default=core.StudyConfig.laps)
    p.add_argument("--step", type=float, default=core.StudyConfig.step)
    p.add_argument("--workers", type=int, default=None, help="workers of the growth study (default: one per CPU)")
    p.add_argument("--skip-growth", action="store_true")
    p.add_argument("--command-samples", type=int, default=1000,
                   help="samples of the whole command's run (default 1000; 0: skip it)")
    p.add_argument("--json", type=Path, default=None, help="also write the numbers there")
    args = p.parse_args(argv)
    config = core.StudyConfig(laps=args.laps, step=args.step)
    print(f"circle, {config.laps} laps ({config.stop_time:.1f} s), h = {config.step:g} s; "
          f"plant max_step = {config.max_step:g} s; {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}",
          flush=True)
    if args.command_samples:
        whole = command(args.command_samples, args.workers)
        print(f"whole 'omnimav robustness montecarlo --samples {whole['samples']}' process: {whole['wall']:.1f} s "
              f"(target <= 25 s; load average {whole['load_before']:.2f} before, {whole['load_after']:.2f} after)",
              flush=True)
    floor = c_host_floor(config)
    print(f"  the floor: the nominal probe in the plain C host, CPU {floor * 1e3:.1f} ms (the whole process, no CSV); "
          f"1000 probes on 2 workers >= {1000 * floor / 2:.1f} s", flush=True)
    runs: dict[int, list[dict]] = {1: [], 2: []}
    for _ in range(args.repeat):  # alternated, so a change of the machine's load hits both alike
        for workers in (1, 2):
            r = throughput(workers, args.batch, config)
            runs[workers].append(r)
            print(f"  {r['workers']} worker(s): {r['batch']} samples in {r['wall']:.2f} s = {r['throughput']:.2f} "
                  f"samples/s, {r['throughput'] / workers:.2f} per worker, {r['wall'] / r['batch'] * workers * 1e3:.0f} ms "
                  f"a probe ({r['processes']} processes; load average {os.getloadavg()[0]:.2f}); CPU a probe: "
                  f"workers {r['worker_cpu_per_probe'] * 1e3:.1f} ms, client and scheduler "
                  f"{r['client_cpu_per_probe'] * 1e3:.1f} ms", flush=True)
    one = max(runs[1], key=lambda r: r["throughput"])
    two = max(runs[2], key=lambda r: r["throughput"])
    ratio = two["throughput"] / one["throughput"]
    pairs = sorted(b["throughput"] / a["throughput"] for a, b in zip(runs[1], runs[2]))
    print(f"  speed-up 2 vs 1 workers (best of {args.repeat} each): {ratio:.2f}x (target >= 1.8x; the ratios of "
          f"the {len(pairs)} pairs measured one after the other: {', '.join(f'{r:.2f}' for r in pairs)}); "
          f"1000 samples at this rate on 2 workers: {1000 / two['throughput']:.0f} s (target <= 25 s)", flush=True)
    plain = {n: [] for n in (1, 2)}
    for _ in range(args.repeat):
        for n in (1, 2):
            plain[n].append(without_dask(n, args.batch, config))
    plain_pairs = sorted(b / a for a, b in zip(plain[1], plain[2]))
    print(f"  without Dask, the same samples in 1 and in 2 plain processes: best {max(plain[1]):.2f} and "
          f"{max(plain[2]):.2f} probes/s, {max(plain[2]) / max(plain[1]):.2f}x (the {len(plain_pairs)} pairs: "
          f"{', '.join(f'{r:.2f}' for r in plain_pairs)}): what two cores give two independent processes here", flush=True)
    cpu = min(r["worker_cpu_per_probe"] + r["client_cpu_per_probe"] for r in runs[2])
    print(f"  CPU a probe on 2 workers, all processes (least of {args.repeat}): {cpu * 1e3:.1f} ms: 1000 samples need "
          f"{1000 * cpu / 2:.1f} s of two idle cores besides start-up and the worst cases' replay", flush=True)
    report = {"config": config.to_dict(), "throughput": runs[1] + runs[2], "ratio": ratio,
              "without_dask": {str(n): v for n, v in plain.items()}}
    if args.command_samples:
        report["command"] = whole
    if not args.skip_growth:
        print("Monte Carlo growth:", flush=True)
        report["growth"] = growth(args.sizes, config, args.workers)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
