"""Sim 1 through the co-simulation vs the in-process loop, measured in one run.

Run: ``.venv/bin/python benchmarks/bench_cosim.py [--stop 20]`` (after ``./build.sh``).
Prints, for h = 1 ms and 5 ms:

* the in-process sampled-data loop (omnimav_fmu.closed_loop.simulate_sampled, same semantics),
* the three FMUs through our FMPy master (Gauss–Seidel),
* the same FMUs through libcosimpy (its fixed-step Jacobi algorithm, loaded from the SSP),

as wall times, ratios to the in-process loop and real-time factors; then one plant doStep
alone, where the master's time per communication step goes (inside each FMI call vs the master's own work), and the whole
``omnimav simulate sim1`` process (start-up, FMU loading, plots and CSV included).
"""
from __future__ import annotations

import argparse
import collections
import subprocess
import sys
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SSP = ROOT / "dist" / "ClosedLoop.ssp"


def in_process(h: float, stop: float) -> float:
    """Wall time of the in-process sampled loop."""
    from omnimav_fmu import Vehicle
    from omnimav_fmu.closed_loop import simulate_sampled
    from omnimav_fmu.controller import FeedbackLinearizingController
    from omnimav_fmu.scenarios import scenarios

    plant, controller = Vehicle(), FeedbackLinearizingController()
    sim1 = scenarios(plant)["sim1"]
    start = time.perf_counter()
    simulate_sampled(plant, controller, sim1.reference, sim1.x0, h, stop)
    return time.perf_counter() - start


def master(h: float, stop: float) -> float:
    """Wall time of our master on the SSP (FMU loading included)."""
    from harness.master import run
    from harness.options import RunOptions

    start = time.perf_counter()
    result = run(SSP, RunOptions(stop_time=stop, step_size=h, parameter_set="sim1"))
    wall = time.perf_counter() - start
    if not result.ok:
        raise RuntimeError(result.message)
    return wall


def libcosim(h: float, stop: float) -> float:
    """Wall time of libcosimpy's simulate_until on the SSP, measured in a child process."""
    script = textwrap.dedent(f"""
        import time
        from libcosimpy.CosimExecution import CosimExecution
        ex = CosimExecution.from_ssp_file({str(SSP)!r}, step_size=int(round({h} * 1e9)))
        start = time.perf_counter()
        assert ex.simulate_until(target_time=int(round({stop} * 1e9)))
        print("WALL", time.perf_counter() - start)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    return float(next(line for line in done.stdout.splitlines() if line.startswith("WALL")).split()[1])


def master_breakdown(h: float, stop: float) -> tuple[float, dict[str, float]]:
    """Master's time per step and the part of it spent inside each FMU's FMI calls [us]."""
    import harness.instance as instance
    from harness.master import run
    from harness.options import RunOptions

    inside: dict[str, float] = collections.defaultdict(float)
    originals = {}

    def timed(cls, name):
        original = getattr(cls, name)
        originals[(cls, name)] = original

        def wrapper(self, *args):
            t0 = time.perf_counter()
            out = original(self, *args)
            owner = self.instance.name if hasattr(self, "instance") else self.name
            inside[owner] += time.perf_counter() - t0
            return out

        setattr(cls, name, wrapper)

    for cls, name in ((instance.Port, "read"), (instance.Port, "write"), (instance.FmuInstance, "do_step")):
        timed(cls, name)
    try:
        start = time.perf_counter()
        run(SSP, RunOptions(stop_time=stop, step_size=h, parameter_set="sim1"))
        total = time.perf_counter() - start
    finally:
        for (cls, name), original in originals.items():
            setattr(cls, name, original)
    steps = round(stop / h)
    return total / steps * 1e6, {k: v / steps * 1e6 for k, v in inside.items()}


def plant_do_step(h: float, calls: int = 5000) -> float:
    """Microseconds per doStep of the plant FMU alone (hovering), through FMPy's FMU2Slave."""
    from harness.fmu_info import FmuInfo
    from harness.instance import FmuInstance

    plant = FmuInstance("plant", FmuInfo.read(ROOT / "dist" / "OmniMavPlant.fmu"), logging_on=False)
    try:
        plant.setup(0.0, None)
        plant.enter_initialization()
        plant.exit_initialization()
        start = time.perf_counter()
        for k in range(calls):
            plant.do_step(k * h, h)
        return (time.perf_counter() - start) / calls * 1e6
    finally:
        plant.free()


def cli(h: float, stop: float) -> float:
    """Wall time of the whole ``omnimav simulate sim1`` process."""
    out = ROOT / "results" / "bench"
    start = time.perf_counter()
    subprocess.run([str(ROOT / ".venv" / "bin" / "omnimav"), "simulate", "sim1", "--step", str(h), "--stop", str(stop),
                    "--out", str(out)], check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=20.0, help="simulated time [s] (default 20)")
    stop = parser.parse_args().stop
    print(f"Sim 1, {stop:g} s simulated")
    print(f"{'h':>6s} {'in-process':>11s} {'master':>8s} {'ratio':>6s} {'RTF':>6s} {'libcosim':>9s} {'ratio':>6s} {'RTF':>6s}")
    for h in (1e-3, 5e-3):
        a, b, c = in_process(h, stop), master(h, stop), libcosim(h, stop)
        print(f"{h * 1e3:4.0f}ms {a:10.2f}s {b:7.2f}s {b / a:6.2f} {stop / b:6.1f} {c:8.2f}s {c / a:6.2f} {stop / c:6.1f}")
    print(f"plant FMU doStep alone, h = 1 ms: {plant_do_step(1e-3):.1f} us per call")
    per_step, inside = master_breakdown(1e-3, min(stop, 5.0))
    own = per_step - sum(inside.values())
    parts = ", ".join(f"{k} {v:.1f}" for k, v in sorted(inside.items()))
    print(f"master at h = 1 ms: {per_step:.1f} us per step; inside FMI calls: {parts}; the master's own work {own:.1f} us")
    for h in (1e-3, 1e-2):
        wall = cli(h, stop)
        print(f"whole 'omnimav simulate sim1 --step {h:g}' process: {wall:.2f} s wall, real-time factor {stop / wall:.1f}")


if __name__ == "__main__":
    main()
