"""Gauss–Seidel and Jacobi converge to the continuous-time closed loop, first order in the step.

Measured (``pytest -s tests/master/test_master_convergence.py`` prints the table): error = max over
t in [0, 10 s] (every 0.04 s) of |pose_master - pose_continuous|, h = 0.04, 0.02, 0.01 s.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness.cosim.master import run
from harness.cosim.options import RunOptions
from harness.systems.ssp_build import CLOSED_LOOPS, build
from harness.systems.scenarios import get_scenario
from omnimav_fmu import Vehicle
from omnimav_fmu.closed_loop import simulate_continuous
from omnimav_fmu.controller import FeedbackLinearizingController

from fmu_support import DIST

HORIZON = 10.0
SAMPLE = 0.04
STEPS = (0.04, 0.02, 0.01)
POSE = ("plant.x", "plant.y", "plant.phi")


@pytest.fixture(scope="module")
def ssp(tmp_path_factory) -> Path:
    return build(CLOSED_LOOPS[0], DIST, tmp_path_factory.mktemp("ssp"))


def pose_errors(ssp: Path, scenario: str, method: str) -> np.ndarray:
    """Max pose error against the continuous loop for each step in STEPS."""
    sc = get_scenario(scenario)
    t_eval = np.arange(0.0, HORIZON + 1e-9, SAMPLE)
    exact = simulate_continuous(Vehicle(), FeedbackLinearizingController(), sc.reference, sc.x0, HORIZON, t_eval=t_eval)
    assert not exact.failure
    errors = []
    for h in STEPS:
        r = run(ssp, RunOptions(stop_time=HORIZON, step_size=h, parameter_set=scenario, method=method,
                                output_interval=SAMPLE))
        assert r.ok, r.message
        np.testing.assert_allclose(r.time, exact.t, atol=1e-9)
        pose = np.column_stack([r[c] for c in POSE])
        errors.append(np.abs(pose - exact.x[:, :3]).max())
    return np.array(errors)


@pytest.mark.parametrize("scenario", ["sim1", "circle"])
def test_first_order_convergence(ssp: Path, scenario: str) -> None:
    constants = {}
    for method in ("gauss-seidel", "jacobi"):
        e = pose_errors(ssp, scenario, method)
        orders = np.log2(e[:-1] / e[1:])
        constants[method] = e[-1] / STEPS[-1]
        print(f"\n{scenario} {method}: errors {np.array2string(e, precision=3)} orders "
              f"{np.array2string(orders, precision=3)} C = e/h = {constants[method]:.3f}")
        assert np.all((orders > 0.85) & (orders < 1.15)), orders
    ratio = constants["jacobi"] / constants["gauss-seidel"]
    print(f"{scenario}: Jacobi error / Gauss-Seidel error = {ratio:.2f}")
    assert ratio > 1.0  # Gauss–Seidel (no delay on the algebraic u_Nd) is the more accurate
