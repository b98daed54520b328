"""Our master against the plain C host (``c_host/cosim_host.c``) on the same native FMUs, in one run.

Run: ``.venv/bin/python benchmarks/bench_c_host.py [--repeat 5]`` (after ``./build.sh``; needs ``cc``).

The C host is the anchor: a C program that loads the native FMUs' shared libraries with
``dlopen`` and runs the master's own exchange plan (``c_host/plan.py``) with direct calls, the
least a host can do. For each case it prints the wall time of

* the C host, the whole process (loading, instantiating, initialising, stepping, and writing the
  CSV of every communication point), and the same without the CSV (``OUT`` ``-``: the stepping
  alone, like for like with the master's run without ``to_csv``);
* ``harness.cosim.master.run`` with the compiled loop (``RunOptions.loop="compiled"``), the whole call
  (reading the SSP and the model descriptions, instantiating, initialising, stepping, recording;
  no CSV), and the same followed by ``Result.to_csv`` (what the C host's figure includes);
* ``harness.cosim.master.run`` with the Python loop (``loop="python"``, the loop before the compiled one);

the ratios to the C host, and the time per communication step measured as the difference between
a long and a short run of the same case (start-up cancels out); the same in CPU time (user +
system), which other processes on a shared machine disturb less than the wall time. Each figure is the best of
``--repeat`` runs, the cases alternated so a change of the machine's load hits all alike.

Cases: Sim 1 at h = 1 ms (20 s; the issue's target: the master <= 1.5x the C host), and one
robustness probe (the circle, 3 laps = 37.7 s, h = 10 ms: the plant integrates 10 RK4 sub-steps of
1 ms per step, so the FMUs' own work dominates).
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
import zipfile
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from c_host.build import build_host  # noqa: E402
from c_host.plan import write_plan  # noqa: E402
from harness.cosim.fmu_info import FmuInfo  # noqa: E402
from harness.cosim.master import load_system, run  # noqa: E402
from harness.cosim.options import RunOptions  # noqa: E402

SSP = ROOT / "dist" / "ClosedLoopNative.ssp"
#: name -> (options of the long run, stop time of the short run).
CASES: dict[str, tuple[RunOptions, float]] = {
    "Sim 1, h = 1 ms, 20 s": (RunOptions(stop_time=20.0, step_size=1e-3, parameter_set="sim1"), 2.0),
    "probe: circle, h = 10 ms, 3 laps": (RunOptions(stop_time=3 * 4 * 3.141592653589793, step_size=1e-2,
                                                     parameter_set="circle"), 3.77),
}
WAYS = ("C host", "C host, no CSV", "master, compiled loop", "master, compiled loop + CSV", "master, Python loop")


def binaries(work: Path) -> list[Path]:
    """The linux64 shared libraries of the SSP's FMUs, in the plan's component order, extracted."""
    out = []
    for name, fmu in load_system(SSP).components.items():
        identifier = FmuInfo.read(fmu).model_description.coSimulation.modelIdentifier
        with zipfile.ZipFile(fmu) as archive:
            out.append(Path(archive.extract(f"binaries/linux64/{identifier}.so", work / name)))
    return out


def timed(way: str, options: RunOptions, host: Path, plan: Path, libs: list[Path], work: Path) -> tuple[float, float]:
    """Wall and CPU time [s] of one run of ``options`` the ``way`` named (CPU: user + system, of the
    host's process or of this one; less sensitive than the wall time to other processes on the cores)."""
    start, cpu = time.perf_counter(), _cpu()
    if way.startswith("C host"):
        out = "-" if way.endswith("no CSV") else str(work / "host.csv")
        subprocess.run([str(host), "run", str(plan), repr(options.step_size), repr(options.stop_time), out,
                        *map(str, libs)], check=True, capture_output=True)
    else:
        loop = "python" if way.endswith("Python loop") else "compiled"
        result = run(SSP, replace(options, loop=loop))
        if not result.ok:
            raise RuntimeError(result.message)
        if way.endswith("CSV"):
            result.to_csv(work / "master.csv")
    return time.perf_counter() - start, _cpu() - cpu


def _cpu() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs of each; the best counts (default 5)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="omnimav-c-host-") as tmp:
        work = Path(tmp)
        host, libs = build_host(work / "host"), binaries(work)
        run(SSP, RunOptions(stop_time=0.1))  # the master's one-off costs: the FMUs' extraction, the library
        for case, (options, short_stop) in CASES.items():
            lengths = {"long": options, "short": replace(options, stop_time=short_stop)}
            plans = {k: write_plan(SSP, o, work / f"{k}.plan") for k, o in lengths.items()}
            best = {(way, k): (float("inf"), float("inf")) for way in WAYS for k in lengths}
            for _ in range(args.repeat):
                for k, o in lengths.items():
                    for way in WAYS:
                        wall, cpu = timed(way, o, host, plans[k], libs, work)
                        best[way, k] = (min(best[way, k][0], wall), min(best[way, k][1], cpu))
            steps = options.n_steps - lengths["short"].n_steps
            print(f"{case}: best of {args.repeat} (load average {os.getloadavg()[0]:.1f}); a step: the long run "
                  f"minus one of {short_stop:g} s; ratios to the C host")
            print(f"  {'':28s} {'wall':>8s} {'ratio':>6s} {'a step':>9s} {'ratio':>6s} | {'CPU':>8s} {'ratio':>6s} "
                  f"{'a step':>9s} {'ratio':>6s}")
            for way in WAYS:
                cells = []
                for j in (0, 1):  # wall, CPU
                    total, anchor = best[way, "long"][j], best["C host", "long"][j]
                    step = (best[way, "long"][j] - best[way, "short"][j]) / steps
                    anchor_step = (best["C host", "long"][j] - best["C host", "short"][j]) / steps
                    cells.append(f"{total:7.3f}s {total / anchor:6.2f} {step * 1e6:7.2f}us {step / anchor_step:6.2f}")
                print(f"  {way:28s} {cells[0]} | {cells[1]}")


if __name__ == "__main__":
    main()
