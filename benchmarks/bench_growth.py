"""How costs grow: q'' per call with the number of links, and the co-simulation with the horizon.

Run: ``.venv/bin/python benchmarks/bench_growth.py`` (after ``./build.sh``). Prints

* q'' per call for Type 1 with N = 1 .. 6 links, compiled and pure Python, in one process
  (the one-off derivation time per N is printed by ``benchmarks/bench_startup.py``);
* Sim 1 through our master at h = 5 ms for horizons of 5 .. 80 s: wall time and wall time per
  simulated second (constant when the cost is linear in the horizon).

Monte Carlo growth (10 .. 1000 samples) is in ``benchmarks/bench_studies.py``.
"""
from __future__ import annotations

import timeit
from pathlib import Path

import numpy as np

from omnimav_fmu import Vehicle, VehicleParams

SSP = Path(__file__).resolve().parents[1] / "dist" / "ClosedLoop.ssp"


def qdd_per_call(n_links: int) -> tuple[float, float]:
    """Microseconds per q'' evaluation of Type 1 with ``n_links`` links: (compiled, Python)."""
    vehicle = Vehicle(VehicleParams(vehicle_type=1, n_links=n_links))
    rng = np.random.default_rng(n_links)
    q, qd, u = rng.normal(size=vehicle.n_q), rng.normal(size=vehicle.n_q), rng.normal(size=vehicle.n_u)
    number = 2000
    compiled = min(timeit.repeat(lambda: vehicle.accelerations(q, qd, u), number=number, repeat=3)) / number
    python = min(timeit.repeat(lambda: vehicle.python_accelerations(q, qd, u), number=number, repeat=3)) / number
    return compiled * 1e6, python * 1e6


def horizon_wall(stop: float) -> float:
    """Wall time of Sim 1 through the master at h = 5 ms over ``stop`` seconds."""
    from harness.master import run
    from harness.options import RunOptions

    return run(SSP, RunOptions(stop_time=stop, step_size=5e-3, parameter_set="sim1")).wall_time


def main() -> None:
    print("Type 1, q'' per call [us]")
    print(f"{'N':>3s} {'compiled':>9s} {'Python':>8s} {'ratio':>6s}")
    for n in range(1, 7):
        c, p = qdd_per_call(n)
        print(f"{n:3d} {c:9.2f} {p:8.2f} {p / c:6.1f}")
    print("\nSim 1 through the master, h = 5 ms")
    print(f"{'horizon':>8s} {'wall':>7s} {'wall per simulated s':>21s}")
    for stop in (5.0, 10.0, 20.0, 40.0, 80.0):
        wall = horizon_wall(stop)
        print(f"{stop:7.0f}s {wall:6.2f}s {wall / stop * 1e3:17.1f} ms")


if __name__ == "__main__":
    main()
