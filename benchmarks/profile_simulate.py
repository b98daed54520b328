"""Where the whole ``omnimav simulate sim1`` process spends its time, and its real-time factor.

Run: ``.venv/bin/python benchmarks/profile_simulate.py [--step 0.001] [--repeat 3]`` (after ``./build.sh``).
Prints, in one run:

* the wall time of the whole process (best of ``--repeat``) and its real-time factor against the
  target (>= 25 at h = 1 ms), with and without the figures (``--no-plots``), and how long after the
  command's exit the figures are ready (a detached process draws them,
  :mod:`harness.report.background_plots`; every run first waits for the previous run's figures, so
  that it does not pay for them);
* the command's CPU time, and its phases from cProfile: the imports,
  reading the SSP and the FMUs' model descriptions, the checks, the run (loading, instantiating,
  initialising and stepping the FMUs), the CSV, the summary;
* the slowest imports (``python -X importtime``), cumulative, top-level packages only.
"""
from __future__ import annotations

import argparse
import os
import pstats
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OMNIMAV = ROOT / ".venv" / "bin" / "omnimav"

#: Phase label -> (file name ending, function name) whose cumulative time it is, in the parent.
PHASES: dict[str, tuple[str, str]] = {
    "imports": ("<frozen importlib._bootstrap>", "_find_and_load"),
    "scenario (get_scenario)": ("harness/systems/scenarios.py", "get_scenario"),
    "SSP and model descriptions (load_system)": ("harness/cosim/master.py", "load_system"),
    "checks and stages (PreparedSystem)": ("harness/cosim/master.py", "__init__"),
    "run: load, instantiate, initialise, step (run_prepared)": ("harness/cosim/master.py", "run_prepared"),
    "CSV (Result.to_csv)": ("harness/cosim/results.py", "to_csv"),
    "summary": ("harness/report/summary.py", "summarize"),
}


def arguments(step: float, out: Path, plots: bool) -> list[str]:
    return ["simulate", "sim1", "--step", str(step), "--out", str(out), "--quiet"] + ([] if plots else ["--no-plots"])


def wall(step: float, out: Path, plots: bool, repeat: int) -> tuple[float, float]:
    """Best wall time of the whole process, and the longest wait after it for its figures."""
    from harness.report.background_plots import wait_for_figures

    best, figures = float("inf"), 0.0
    for _ in range(repeat):
        wait_for_figures(out, "sim1")  # the previous run's figures are not this run's cost
        start = time.perf_counter()
        subprocess.run([str(OMNIMAV), *arguments(step, out, plots)], check=True, capture_output=True)
        end = time.perf_counter()
        wait_for_figures(out, "sim1")
        best, figures = min(best, end - start), max(figures, time.perf_counter() - end)
    return best, figures


#: Runs the CLI in a child interpreter, under cProfile with a CPU-time clock if a file is given,
#: and prints the CPU time of the process (the detached drawing process is not its child).
_CHILD = """
import cProfile, resource, sys, time
from harness.commands.cli import main
profile = cProfile.Profile(time.process_time) if sys.argv[1] else None
if profile: profile.enable()
main(sys.argv[2:])
if profile: profile.disable(); profile.dump_stats(sys.argv[1])
own = resource.getrusage(resource.RUSAGE_SELF)
print("CPU", own.ru_utime + own.ru_stime)
"""


def _child(step: float, out: Path, profile: str) -> float:
    from harness.report.background_plots import wait_for_figures

    wait_for_figures(out, "sim1")
    done = subprocess.run([sys.executable, "-c", _CHILD, profile, *arguments(step, out, True)],
                          check=True, capture_output=True, text=True, cwd=ROOT)
    return float(next(line for line in done.stdout.splitlines() if line.startswith("CPU")).split()[1])


def cpu(step: float, out: Path) -> float:
    """CPU time [s] of the command's process (user + system)."""
    return _child(step, out, "")


def phases(step: float, out: Path) -> dict[str, float]:
    """CPU time [s] of each phase of the parent (cProfile)."""
    profile = out / "simulate.prof"
    _child(step, out, str(profile))
    stats = pstats.Stats(str(profile)).stats  # {(file, line, function): (cc, nc, tottime, cumtime, callers)}
    return {label: sum(v[3] for (f, _, name), v in stats.items() if f.endswith(file_end) and name == function)
            for label, (file_end, function) in PHASES.items()}


def imports(step: float, out: Path, top: int) -> list[tuple[float, str]]:
    """The ``top`` slowest top-level imports (cumulative [s]) of the process without figures."""
    done = subprocess.run([sys.executable, "-X", "importtime", "-m", "harness.commands.cli", *arguments(step, out, False)],
                          check=True, capture_output=True, text=True, cwd=ROOT)
    rows = []
    for line in done.stderr.splitlines():
        match = re.match(r"import time:\s+\d+ \|\s+(\d+) \| (\S.*)$", line)
        if match and not match.group(2).startswith(" "):  # top level: no indentation
            rows.append((int(match.group(1)) * 1e-6, match.group(2)))
    return sorted(rows, reverse=True)[:top]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step", type=float, default=1e-3, help="communication step [s] (default 1e-3)")
    parser.add_argument("--repeat", type=int, default=3, help="runs of the whole process; the best counts")
    parser.add_argument("--top", type=int, default=8, help="slowest imports shown")
    args = parser.parse_args()
    stop = 20.0  # Sim 1's horizon
    # the bytecode a first run leaves (unless PYTHONDONTWRITEBYTECODE is set: then every run compiles the
    # project's modules again, about 0.15 s)
    subprocess.run([sys.executable, "-m", "compileall", "-q", "harness", "omnimav_fmu"], check=True, cwd=ROOT)
    with tempfile.TemporaryDirectory(prefix="omnimav-profile-") as tmp:
        out = Path(tmp)
        print(f"load average {os.getloadavg()[0]:.2f}")
        (with_plots, figures), (without, _) = wall(args.step, out, True, args.repeat), wall(args.step, out, False,
                                                                                           args.repeat)
        print(f"whole 'omnimav simulate sim1 --step {args.step:g}' process (best of {args.repeat}): "
              f"{with_plots:.2f} s, real-time factor {stop / with_plots:.1f} (target >= 25); "
              f"--no-plots {without:.2f} s, real-time factor {stop / without:.1f}; the figures ready at most "
              f"{figures:.2f} s after the command's exit (load average {os.getloadavg()[0]:.2f})")
        parent, found = cpu(args.step, out), phases(args.step, out)
        print(f"CPU time (user + system; other processes on the cores disturb it less than the wall time): "
              f"{parent:.2f} s; its phases (cProfile):")
        for label, seconds in found.items():
            print(f"  {label:58s} {seconds:6.3f} s")
        print("slowest top-level imports (-X importtime, cumulative):")
        for seconds, name in imports(args.step, out, args.top):
            print(f"  {name:58s} {seconds:6.3f} s")


if __name__ == "__main__":
    main()
