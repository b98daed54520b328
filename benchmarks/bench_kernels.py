"""Per-call cost of the model's hot path, compiled (C) vs pure Python, measured in one run.

Run: ``.venv/bin/python benchmarks/bench_kernels.py``. Prints microseconds per call and the
Python/C ratio for: q'' (Type 2, N = 2, option 2), one RK4 advance of 1 ms, the output
derivative jets, and the whole control law (b, D and the solve). Then, in the compiled process, the
control law in C (``kernels/c/law.c``, what the library's compiled path and every FMU run) against
the library's Python law over the same compiled kernels (the numpy-bound path that the C law
replaced: 34 us on a quiet machine). Targets: control law <= 8 us (issue 14), q'' <= 10 us.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

CASES = {
    "q'' (accelerations)": "v.accelerations(q, qd, u)",
    "RK4 advance, h = 1 ms": "advance(v, x, u, (0.0, 0.0, 0.0), 1e-3, 1e-3)",
    "derivative jets": "v.derivative_jets(q, qd, u, u, u)",
    "control law": "c.evaluate(x, z, ref)",
    "control law, Python law over C kernels": "numpy_law.evaluate(x, z, ref)",
}

SETUP = """
from omnimav_fmu import Vehicle
from omnimav_fmu.controller import FeedbackLinearizingController
from omnimav_fmu.integrate import advance
from omnimav_fmu.scenarios import scenarios
v = Vehicle(); c = FeedbackLinearizingController(); numpy_law = FeedbackLinearizingController(law_in_c=False)
s = scenarios(v)['sim2']; x = s.x0; q, qd = x[:5], x[5:]; z = c.initial_state(); ref = s.reference.evaluate(0.3)
u = v.hover_inputs() + 0.3
"""


def measure(backend: str) -> dict[str, float]:
    """Microseconds per call of every case, in a child process using ``backend``."""
    code = (
        "import timeit, json\n"
        f"setup = {SETUP!r}\n"
        f"cases = {CASES!r}\n"
        "ns = {}; exec(setup, ns)\n"
        "out = {}\n"
        "for name, stmt in cases.items():\n"
        "    n = 2000\n"
        "    out[name] = min(timeit.repeat(stmt, globals=ns, number=n, repeat=5)) / n * 1e6\n"
        "print(json.dumps(out))\n"
    )
    env = dict(os.environ, OMNIMAV_BACKEND=backend)
    result = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return json.loads(result.stdout)


def main() -> None:
    compiled, python = measure("c"), measure("python")
    print(f"{'per call':28s} {'C [us]':>10s} {'Python [us]':>12s} {'Python/C':>9s}")
    for name in list(CASES)[:-1]:
        print(f"{name:28s} {compiled[name]:10.2f} {python[name]:12.2f} {python[name] / compiled[name]:9.1f}")
    law, numpy_law = compiled["control law"], compiled["control law, Python law over C kernels"]
    print(f"\ncontrol law in C {law:.2f} us per evaluation (target <= 8 us), the Python law over the same C kernels "
          f"{numpy_law:.2f} us: {numpy_law / law:.1f}x faster (the target is 34/8 = 4.2x)")


if __name__ == "__main__":
    main()
