"""Reliability of the master and the CLI (issue 8, items 3, 4 and 5): singular configurations stop
the run with the time and the cause, bad systems are refused before any stepping, an FMU's
traceback reaches the user, the same run gives the same bytes.

test_master_errors.py covers bad connections on an in-memory System, bad start values and an
FMU Error mid-run; here the same through SSP files and the CLI, and the singular stops.
"""
from __future__ import annotations

import math
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import harness.cosim.instance as instance
from harness.cosim.connections import ConnectionError
from harness.cosim.master import run
from harness.cosim.options import RunOptions
from harness.cosim.results import read_csv
from harness.cosim.ssp import SSD_FILE, SspError, read_ssp
from harness.cosim.system import System
from omnimav_fmu import Vehicle, VehicleParams
from omnimav_fmu.closed_loop import simulate_sampled
from omnimav_fmu.controller import FeedbackLinearizingController
from omnimav_fmu.reference import Reference

from fmu_support import ROOT

SSP = ROOT / "dist" / "ClosedLoop.ssp"
STOP = ("controller.singular",)
#: A set-point 50 m below, straight down: the controller cuts the thrust, u_Ns goes through 0.
FALL = {"reference.x_target": 0.0, "reference.y_target": -50.0, "reference.phi_target": 0.0}


def omnimav(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness.commands.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)


def _first_singular(result) -> int:
    flags = result["controller.singular"]
    assert flags[-1] == 1 and not flags[:-1].any()  # the run ended on the first flag
    return len(flags) - 1


# ------------------------------------------------------------------ 3. singular configurations
def test_reference_through_90_degrees_stops_the_cli_naming_time_and_cause(tmp_path):
    """phi_target = 2 rad (115 deg): the body turns towards phi = 90 deg; the controller flags the
    ill-conditioned D before cos(theta_1) reaches 0 (it would cross between two samples at 3.77 s)."""
    done = omnimav("simulate", "sim1", "--step", "0.01", "--set", "reference.phi_target=2.0", "--no-plots",
                   "--out", str(tmp_path))
    assert done.returncode == 1, done.stderr
    message = done.stderr.strip().splitlines()[-1]
    assert message.startswith("omnimav simulate: run failed: stopped at t = 3.7 s: controller.singular is true")
    assert "decoupling matrix D is singular (1/cond = 0.000982" in message and "cos(theta_1) = 0.0294" in message
    assert "Error" not in done.stderr  # no FMU failed: the master stopped on the flag
    written = read_csv(tmp_path / "sim1.csv")  # the rows up to the stop
    assert written.time[-1] == pytest.approx(3.7) and len(written.time) == 371
    _first_singular(written)
    assert (written["plant.theta[1]"] > -math.pi / 2).all()  # stopped ahead of the singular set
    # --through-singular keeps going (and then the loop does blow up)
    through = omnimav("simulate", "sim1", "--step", "0.01", "--set", "reference.phi_target=2.0", "--no-plots",
                      "--through-singular", "--out", str(tmp_path / "through"))
    assert through.returncode == 1 and "FMU 'plant' returned Error" in through.stderr
    assert read_csv(tmp_path / "through" / "sim1.csv").time[-1] > 4.0


def test_reference_at_90_degrees_stops_on_the_ill_conditioned_matrix(tmp_path):
    """phi_target = 1.5708: the body creeps towards cos(theta_1) = 0 until 1/cond(D) < 1e-3."""
    csv = tmp_path / "at90.csv"
    result = run(SSP, RunOptions(stop_time=20.0, step_size=0.01, parameters={"reference.phi_target": 1.5708},
                                 stop_when=STOP, result_file=csv))
    assert not result.ok
    assert result.message.startswith("stopped at t = 7.17 s: controller.singular is true")
    assert "decoupling matrix D is singular (1/cond = 0.000991" in result.message
    assert result["controller.condition"][-1] < 1e-3 <= result["controller.condition"][:-1].min()
    np.testing.assert_array_equal(read_csv(csv).values, result.values)
    assert result.info["failed_at"] == pytest.approx(7.17)


def test_thrust_through_zero_stops_naming_u_ns(tmp_path):
    csv = tmp_path / "fall.csv"
    result = run(SSP, RunOptions(stop_time=5.0, step_size=0.01, parameters=FALL, stop_when=STOP, result_file=csv))
    assert not result.ok
    assert result.message.startswith("stopped at t = 0.34 s: controller.singular is true")
    assert "u_Ns went from 1.38 N to -0.144 N" in result.message
    k = _first_singular(result)
    assert result["controller.u_Ns"][k - 1] > 0 > result["controller.u_Ns"][k]
    assert read_csv(csv).time[-1] == pytest.approx(0.34)
    # without the stop condition the run goes on through the flag
    free = run(SSP, RunOptions(stop_time=1.0, step_size=0.01, parameters=FALL))
    assert free.ok and free["controller.singular"].sum() >= 1


def test_in_process_sampled_loop_stops_at_the_same_instant():
    """The library's sampled-data loop (the master's yardstick) stops at the same instant, for the
    same reason."""
    res = simulate_sampled(Vehicle(VehicleParams()), FeedbackLinearizingController(), Reference(phi_target=2.0),
                           np.zeros(10), 0.01, 5.0)
    assert res.failure.startswith("singular configuration at t = 3.7 s: decoupling matrix D is singular")
    assert "cos(theta_1) = 0.0294" in res.failure


def test_stop_when_must_name_boolean_outputs():
    created = instance._next_key
    for bad in (("controller.singulr",), ("controller.condition",), ("plant.d_x",), ("robot.singular",)):
        with pytest.raises(ValueError, match=re.escape(repr(bad[0]))):
            run(SSP, RunOptions(stop_time=1.0, step_size=0.1, stop_when=bad))
    with pytest.raises(ValueError, match="tuple"):
        RunOptions(stop_when="controller.singular")
    assert instance._next_key == created  # refused before any FMU was instantiated


# ------------------------------------------------------------------ 4. bad systems, tracebacks
def _rewritten_ssp(tmp_path: Path, old: str, new: str) -> Path:
    """A copy of ClosedLoop.ssp with one string of its SystemStructure.ssd replaced."""
    out = tmp_path / "edited.ssp"
    with zipfile.ZipFile(SSP) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == SSD_FILE:
                text = data.decode()
                assert text.count(old) == 1, old
                data = text.replace(old, new).encode()
            dst.writestr(item, data)
    return out


@pytest.mark.parametrize("old, new, words", [
    ('startElement="plant" startConnector="theta[1]"', 'startElement="plant" startConnector="theta[7]"',
     ["plant.theta[7] -> controller.theta[1]", "no variable 'theta[7]'"]),
    ('endElement="controller" endConnector="phi_ref"', 'endElement="controller" endConnector="phi_reference"',
     ["controller.phi_reference", "no variable 'phi_reference'"]),
    ('startElement="reference" startConnector="x_ref"', 'startElement="controller" startConnector="singular"',
     ["type mismatch, controller.singular is Boolean but controller.x_ref is Real"]),
])
def test_bad_ssp_connection_is_refused_before_stepping(tmp_path, old, new, words):
    ssp = _rewritten_ssp(tmp_path, old, new)
    created = instance._next_key
    with pytest.raises(ConnectionError) as info:
        run(ssp, RunOptions(stop_time=1.0, step_size=0.1))
    for word in words:
        assert word in str(info.value)
    assert instance._next_key == created
    done = omnimav("simulate", "sim1", "--ssp", str(ssp), "--out", str(tmp_path / "out"))
    assert done.returncode == 2
    assert all(word in done.stderr for word in words), done.stderr
    assert not (tmp_path / "out").exists()  # nothing ran, nothing written


def test_missing_fmu_or_ssp_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="SSP file not found"):
        run(tmp_path / "nowhere.ssp")
    done = omnimav("simulate", "sim1", "--ssp", str(tmp_path / "nowhere.ssp"), "--out", str(tmp_path / "out"))
    assert done.returncode == 2 and "SSP file not found" in done.stderr and "nowhere.ssp" in done.stderr
    ssp = _rewritten_ssp(tmp_path, 'source="resources/OmniMavPlant.fmu"', 'source="resources/OmniMavPlnt.fmu"')
    with pytest.raises(SspError, match="'plant': 'resources/OmniMavPlnt.fmu' is not in edited.ssp"):
        read_ssp(ssp)
    system = read_ssp(SSP)
    shutil.copy(system.components["plant"], tmp_path / "plant.fmu")
    components = {**system.components, "plant": tmp_path / "gone.fmu"}
    created = instance._next_key
    with pytest.raises(FileNotFoundError, match="FMU not found: .*gone.fmu"):
        run(System(components, system.connections), RunOptions(stop_time=1.0, step_size=0.1))
    assert instance._next_key == created


def test_plant_failure_inside_do_step_reaches_the_cli_user(tmp_path):
    """A finite but absurd disturbance overflows the plant's integrator: the CLI user reads the
    plant's message naming the step (the same C in both FMU sets), and the rows before it."""
    done = omnimav("simulate", "sim1", "--step", "0.01", "--stop", "0.1", "--set", "plant.d_y=1e300",
                   "--no-plots", "--out", str(tmp_path), "--ssp", str(SSP))
    assert done.returncode == 1
    failed = done.stderr[done.stderr.index("omnimav simulate: run failed"):]
    assert "FMU 'plant' returned Error from fmi2DoStep at t = 0.01 s" in failed
    assert "failed: the mass matrix could not be factored" in failed, failed
    assert len(read_csv(tmp_path / "sim1.csv").time) == 2  # the rows at t = 0 and 0.01 s


# ------------------------------------------------------------------ 5. determinism
def test_same_run_twice_gives_byte_identical_csv(tmp_path):
    args = ("simulate", "circle-attitude", "--step", "0.01", "--stop", "4", "--no-plots", "--set",
            "plant.m_b=5.2")
    first = omnimav(*args, "--out", str(tmp_path / "a"))
    second = omnimav(*args, "--out", str(tmp_path / "b"))
    assert first.returncode == second.returncode == 0, first.stderr
    a, b = (tmp_path / d / "circle-attitude.csv" for d in "ab")
    assert a.read_bytes() == b.read_bytes()
    assert len(a.read_bytes()) > 100_000
