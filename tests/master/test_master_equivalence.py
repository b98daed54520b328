"""The FMPy master on the FMUs reproduces the in-process sampled-data loop to round-off."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness.cosim.fmu_info import FmuInfo
from harness.cosim.master import run
from harness.cosim.options import RunOptions
from harness.systems.scenarios import get_scenario
from harness.systems.ssp_build import CLOSED_LOOPS, build
from omnimav_fmu import ModelConfig, Vehicle
from omnimav_fmu.closed_loop import simulate_sampled
from omnimav_fmu.controller import FeedbackLinearizingController

from fmu_support import DIST

STEP = 0.01
INPUTS = ("controller.f[1]", "controller.u_Ns", "controller.u_Nd")


@pytest.fixture(scope="module")
def ssp(tmp_path_factory) -> Path:
    return build(CLOSED_LOOPS[0], DIST, tmp_path_factory.mktemp("ssp"))


def _plant_max_step() -> float:
    return float(FmuInfo.read(DIST / "OmniMavPlant.fmu").variable("max_step").start)


def _states(result) -> np.ndarray:
    return np.column_stack([result[f"plant.{n}"] for n in ModelConfig().state_names()])


@pytest.mark.parametrize("scenario", ["sim1", "circle"])
def test_gauss_seidel_equals_sampled_loop(ssp: Path, scenario: str) -> None:
    sc = get_scenario(scenario)
    reference = simulate_sampled(Vehicle(), FeedbackLinearizingController(), sc.reference, sc.x0, STEP,
                                 sc.stop_time, max_step=_plant_max_step())
    assert not reference.failure
    result = run(ssp, RunOptions(stop_time=sc.stop_time, step_size=STEP, parameter_set=scenario))
    assert result.ok, result.message
    np.testing.assert_allclose(result.time, reference.t, rtol=0, atol=1e-12)
    assert np.abs(_states(result) - reference.x).max() <= 1e-9
    inputs = np.column_stack([result[c] for c in INPUTS])
    assert np.abs(inputs - reference.u).max() <= 1e-9


def test_jacobi_is_not_the_sampled_loop(ssp: Path) -> None:
    """Jacobi reads u_Nd before the controller's inputs change: one step of delay, visibly different
    (so the comparison above does discriminate between the two exchange orders)."""
    sc = get_scenario("sim1")
    reference = simulate_sampled(Vehicle(), FeedbackLinearizingController(), sc.reference, sc.x0, STEP, 5.0,
                                 max_step=_plant_max_step())
    result = run(ssp, RunOptions(stop_time=5.0, step_size=STEP, parameter_set="sim1", method="jacobi"))
    assert result.ok, result.message
    assert np.abs(_states(result) - reference.x).max() > 1e-4
