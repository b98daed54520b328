"""The SSP archives: layout, schema, round trip, and the other tools that read them."""
from __future__ import annotations

import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest
from fmpy.ssp.ssd import read_ssd

from harness.systems.scenarios import SCENARIO_NAMES, scenario_values
from harness.cosim.ssp import read_ssp
from harness.systems.ssp_build import CLOSED_LOOPS
from omnimav_fmu import VehicleParams


@pytest.mark.parametrize("spec", CLOSED_LOOPS, ids=lambda s: s.ssp)
def test_archive_layout(ssp_dir: Path, spec) -> None:
    names = set(zipfile.ZipFile(ssp_dir / spec.ssp).namelist())
    assert "SystemStructure.ssd" in names
    assert {f"resources/{f}" for f in (spec.plant, spec.controller, spec.reference)} <= names
    assert {f"{s}.ssd" for s in SCENARIO_NAMES if s != "sim1"} <= names


@pytest.mark.parametrize("spec", CLOSED_LOOPS, ids=lambda s: s.ssp)
def test_fmpy_reads_and_validates_the_ssd(ssp_dir: Path, spec) -> None:
    ssd = read_ssd(str(ssp_dir / spec.ssp), validate=True)  # against the SSP 1.0 XSD
    assert ssd.version == "1.0"
    assert {e.name for e in ssd.system.elements} == {"reference", "controller", "plant"}
    wires = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    last = "tau_a" if spec.option == 1 else "u_Nd"
    assert ("controller", last, "plant", last) in wires
    assert ("plant", "theta_dot[2]", "controller", "theta_dot[2]") in wires
    assert ("reference", "phi_ref_d4", "controller", "phi_ref_d4") in wires
    assert len(wires) == 15 + 10 + 3
    plant = next(e for e in ssd.system.elements if e.name == "plant")
    (binding,) = plant.parameterBindings
    values = {p.name: p.value for p in binding.parameterValues[0].parameters}
    assert float(values["m_b"]) == 5.0 and float(values["x0"]) == 0.0


def test_round_trip_parameter_sets(ssp_dir: Path) -> None:
    system = read_ssp(ssp_dir / "ClosedLoop.ssp")
    assert set(system.parameter_sets) == set(SCENARIO_NAMES)
    assert system.default_experiment == {"start": 0.0, "stop": 20.0, "step": 1e-3}
    for name in SCENARIO_NAMES:
        expected = scenario_values(name, VehicleParams())
        got = system.start_values(name)
        for key, value in expected.items():
            assert got[key] == value, (name, key)
    assert system.start_values("circle")["reference.mode"] == 1
    assert system.parameters["controller.pole[4]"] == -2.5
    with pytest.raises(KeyError, match="no parameter set 'nope'"):
        system.start_values("nope")


def test_libcosim_loads_and_runs_the_ssp(ssp_dir: Path) -> None:
    """libcosim (C++) applies the inline parameter set and runs Sim 1 to the target; in a child
    process so that its FMU instances cannot disturb this one."""
    script = textwrap.dedent(f"""
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimObserver import CosimObserver
        ex = CosimExecution.from_ssp_file({str(ssp_dir / 'ClosedLoop.ssp')!r}, step_size=int(1e7))
        assert ex.num_slaves() == 3
        obs = CosimObserver.create_last_value()
        ex.add_observer(obs)
        i = ex.slave_index_from_instance_name("plant")
        refs = {{v.name.decode(): v.reference for v in ex.slave_variables(i)}}
        assert ex.simulate_until(target_time=int(20e9))
        print("RESULT", *obs.last_real_values(i, [refs["x"], refs["y"], refs["phi"]]))
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    (line,) = [ln for ln in done.stdout.splitlines() if ln.startswith("RESULT ")]
    x, y, phi = map(float, line.split()[1:])
    assert abs(x - 10.0) < 1e-3 and abs(y - 8.0) < 1e-3 and abs(phi - 1.0471975511965976) < 1e-3
