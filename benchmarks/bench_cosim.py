"""Sim 1 through the co-simulation vs the in-process loop, measured in one run.

Run: ``.venv/bin/python benchmarks/bench_cosim.py [--stop 20]`` (after ``./build.sh``).
Prints, for h = 1 ms and 5 ms:

* the in-process sampled-data loop (omnimav_fmu.closed_loop.simulate_sampled, same semantics),
* the three FMUs through our FMPy master (Gauss–Seidel, its compiled loop), for the native FMUs
  (dist/ClosedLoopNative.ssp) and the PythonFMU FMUs (dist/ClosedLoop.ssp),
* the same FMUs through libcosimpy (its fixed-step Jacobi algorithm, loaded from the SSP),

as wall times, ratios to the in-process loop and real-time factors; then one plant and one
controller doStep alone for each set, where the Python loop's time per communication step goes
(inside each FMI call vs the loop's own work; ``bench_c_host.py`` compares the compiled loop with a
plain C host), and the whole ``omnimav simulate sim1`` process
(start-up, FMU loading, plots and CSV included).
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
#: The two FMU sets: SSP and the FMU name suffix.
SETS: dict[str, tuple[Path, str]] = {
    "native": (ROOT / "dist" / "ClosedLoopNative.ssp", "Native"),
    "PythonFMU": (ROOT / "dist" / "ClosedLoop.ssp", ""),
}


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


def master(ssp: Path, h: float, stop: float) -> float:
    """Wall time of our master on ``ssp`` (FMU loading included)."""
    from harness.cosim.master import run
    from harness.cosim.options import RunOptions

    start = time.perf_counter()
    result = run(ssp, RunOptions(stop_time=stop, step_size=h, parameter_set="sim1"))
    wall = time.perf_counter() - start
    if not result.ok:
        raise RuntimeError(result.message)
    return wall


def libcosim(ssp: Path, h: float, stop: float) -> float:
    """Wall time of libcosimpy's simulate_until on ``ssp``, measured in a child process."""
    script = textwrap.dedent(f"""
        import time
        from libcosimpy.CosimExecution import CosimExecution
        ex = CosimExecution.from_ssp_file({str(ssp)!r}, step_size=int(round({h} * 1e9)))
        start = time.perf_counter()
        assert ex.simulate_until(target_time=int(round({stop} * 1e9)))
        print("WALL", time.perf_counter() - start)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    return float(next(line for line in done.stdout.splitlines() if line.startswith("WALL")).split()[1])


def master_breakdown(ssp: Path, h: float, stop: float) -> tuple[float, dict[str, float]]:
    """The Python loop's time per step and the part of it spent inside each FMU's FMI calls [us]
    (timed around the Python calls: the compiled loop makes the same calls from C)."""
    import harness.cosim.instance as instance
    from harness.cosim.master import run
    from harness.cosim.options import RunOptions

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
        run(ssp, RunOptions(stop_time=stop, step_size=h, parameter_set="sim1", loop="python"))
        total = time.perf_counter() - start
    finally:
        for (cls, name), original in originals.items():
            setattr(cls, name, original)
    steps = round(stop / h)
    return total / steps * 1e6, {k: v / steps * 1e6 for k, v in inside.items()}


def do_step_alone(fmu: str, h: float, calls: int = 5000, clock=time.perf_counter,
                  parameters: dict[str, float] | None = None) -> float:
    """Microseconds per (set one input, doStep) of one FMU alone, at its start values (hover),
    through the master's bare ctypes calls; setting an input makes the controller evaluate its law
    (an FMU without inputs only steps). ``clock``: e.g. ``time.process_time`` for CPU time;
    ``parameters``: values set before initialisation (e.g. the plant's ``max_step``)."""
    from harness.cosim.fmu_info import FmuInfo
    from harness.cosim.instance import FmuInstance

    inst = FmuInstance("alone", FmuInfo.read(ROOT / "dist" / f"{fmu}.fmu"), logging_on=False)
    try:
        inst.setup(0.0, None)
        inst.set_values(parameters or {})
        inst.enter_initialization()
        inst.exit_initialization()
        inputs = [v.name for v in inst.info.model_description.modelVariables if v.causality == "input"]
        port = inst.port(inputs[:1]) if inputs else None
        value = port.read() if port else None
        start = clock()
        for k in range(calls):
            if port:
                port.write(value)
            inst.do_step(k * h, h)
        return (clock() - start) / calls * 1e6
    finally:
        inst.free()


def cli(h: float, stop: float, ssp: Path | None = None) -> float:
    """Wall time of the whole ``omnimav simulate sim1`` process (default SSP unless ``ssp``)."""
    from harness.report.background_plots import wait_for_figures

    out = ROOT / "results" / "bench"
    command = [str(ROOT / ".venv" / "bin" / "omnimav"), "simulate", "sim1", "--step", str(h), "--stop", str(stop),
               "--out", str(out), "--quiet"] + (["--ssp", str(ssp)] if ssp else [])
    wait_for_figures(out, "sim1")  # the previous run's figures, drawn in the background, are not this run's cost
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=20.0, help="simulated time [s] (default 20)")
    stop = parser.parse_args().stop
    print(f"Sim 1, {stop:g} s simulated; ratio = wall time / in-process loop's, RTF = real-time factor")
    header = "".join(f" | {name + ' master':>17s} ratio   RTF | {'libcosim':>8s} ratio" for name in SETS)
    print(f"{'h':>6s} {'in-process':>10s}{header}")
    for h in (1e-3, 5e-3):
        base = in_process(h, stop)
        cells = []
        for ssp, _ in SETS.values():
            ours, theirs = master(ssp, h, stop), libcosim(ssp, h, stop)
            cells.append(f" | {ours:16.2f}s {ours / base:5.2f} {stop / ours:5.1f} | {theirs:7.2f}s {theirs / base:5.2f}")
        print(f"{h * 1e3:4.0f}ms {base:9.2f}s{''.join(cells)}")
    for name, (ssp, suffix) in SETS.items():
        plant, controller = (do_step_alone(f"{model}{suffix}", 1e-3) for model in ("OmniMavPlant", "OmniMavController"))
        per_step, inside = master_breakdown(ssp, 1e-3, min(stop, 5.0))
        own = per_step - sum(inside.values())
        parts = ", ".join(f"{k} {v:.1f}" for k, v in sorted(inside.items()))
        print(f"{name}: set + doStep alone, h = 1 ms: plant {plant:.1f} us, controller {controller:.1f} us; master's "
              f"Python loop {per_step:.1f} us per step: inside FMI calls {parts}; the master's own work {own:.1f} us")
    for h, ssp in ((1e-3, None), (1e-2, None), (1e-3, SETS["PythonFMU"][0])):
        wall = cli(h, stop, ssp)
        which = f" --ssp {ssp.relative_to(ROOT)}" if ssp else ""
        target = " (target >= 25)" if h == 1e-3 and ssp is None else ""
        print(f"whole 'omnimav simulate sim1 --step {h:g}{which}' process: {wall:.2f} s wall, "
              f"real-time factor {stop / wall:.1f}{target}")


if __name__ == "__main__":
    main()
