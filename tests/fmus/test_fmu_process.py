"""All FMUs, and two instances of one, in one fresh Python process (no sympy, no python-control)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from fmu_support import FMU_NAMES, fmu_path

SCRIPT = r"""
import json, sys
sys.path.insert(0, {tests!r})
from fmu_support import Instance, FMU_NAMES
instances = [Instance(name, name) for name in FMU_NAMES]
a, b = Instance("OmniMavPlant", "a"), Instance("OmniMavPlant", "b")
for inst in instances:
    inst.initialize()
a.initialize({{"f[1]": 50.0}})
b.initialize({{"f[1]": 40.0}})
for _ in range(10):
    for inst in (*instances, a, b):
        inst.step(0.01)
out = {{
    "a": a.get(["x", "y", "phi"]), "b": b.get(["x", "y", "phi"]),
    "plant": instances[0].get(["x", "y"]), "type1": instances[2].get(["y"]),
    "controller": instances[3].get(["f[1]", "u_Ns", "u_Nd", "condition", "singular"]),
    "reference": instances[5].get(["x_ref", "y_ref", "phi_ref"]),
    "errors": [m for i in (*instances, a, b) for m in i.errors()],
    "heavy": sorted(m for m in sys.modules if m.split(".")[0] in ("sympy", "control", "fmu_src")),
}}
for inst in (*instances, a, b):
    inst.free()
print(json.dumps(out))
"""


def test_all_fmus_and_two_instances_in_one_process():
    for name in FMU_NAMES:
        fmu_path(name)
    tests = str(Path(__file__).resolve().parents[1])
    result = subprocess.run([sys.executable, "-c", SCRIPT.format(tests=tests)], capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    out = json.loads(result.stdout.strip().splitlines()[-1])
    assert out["errors"] == []
    assert out["heavy"] == []
    assert out["a"] != out["b"]  # independent instances
    assert out["a"][2] > 0 > out["b"][2] or out["a"][2] < 0 < out["b"][2]
    assert max(map(abs, out["plant"] + out["type1"])) < 1e-12  # hovering
    assert not out["controller"][4] and out["controller"][3] > 0
    assert out["reference"] == [10.0, 8.0, 1.0471975511965976]
