"""Zero dynamics ZD1 and ZD2: the field against the closed loop on the manifold, stability."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from harness.commands.cli import main
from omnimav_fmu import zero_dynamics as zd
from omnimav_fmu.analysis import zero_dynamics_jacobian
from omnimav_fmu.vehicle import Vehicle

POSE = np.array(zd.DEFAULT_POSE)


@pytest.mark.parametrize("name", ["zd1", "zd2"])
def test_field_agrees_with_the_closed_loop_started_on_the_manifold(name: str) -> None:
    case = zd.cases(POSE)[name]
    eta0 = case.starts[1]
    closed, pose_error = zd.simulate_closed_loop(case.params, eta0, 3.0, POSE, samples=61)
    field = zd.simulate(Vehicle(case.params), eta0, 3.0, POSE, samples=61)
    assert pose_error < 1e-9  # the closed loop stays on the manifold
    np.testing.assert_allclose(closed.eta, field.eta, atol=1e-7)
    assert np.abs(field.eta[-1] - field.eta[0]).max() > 0.05  # and it moved


def test_zd2_converges_to_the_equilibrium_from_every_plotted_state() -> None:
    case = zd.cases(POSE)["zd2"]
    vehicle = Vehicle(case.params)
    target = zd.equilibrium(POSE, vehicle)
    np.testing.assert_allclose(target, (-math.pi / 3, 0.0))
    distances = []
    for trajectory in zd.portrait(vehicle, case.starts, case.stop_time, POSE):
        distance = np.linalg.norm(trajectory.eta - target, axis=1)
        assert distance[-1] < 1e-3 * distance[0]
        distances.append(distance[-1])
    print(f"ZD2: largest |eta(T) - (-phi_d, 0)| over {len(case.starts)} starts at T = {case.stop_time} s: {max(distances):.2e}")


def test_zd2_is_asymptotically_stable_at_the_equilibrium() -> None:
    eigenvalues = np.linalg.eigvals(zero_dynamics_jacobian(Vehicle(zd.zd2_params()), POSE))
    assert np.all(eigenvalues.real < -0.5)


def test_zd1_diverges_from_its_equilibrium() -> None:
    """ZD1 is a double integrator here: a rate perturbation drifts linearly, without bound."""
    vehicle = Vehicle(zd.zd1_params())
    centre = zd.equilibrium(POSE, vehicle)
    rate = 0.05
    trajectory = zd.simulate(vehicle, centre + (0.0, rate), zd.ZD1_STOP, POSE, samples=31)
    drift = trajectory.eta[:, 0] - centre[0]
    np.testing.assert_allclose(drift, rate * trajectory.t, rtol=1e-6, atol=1e-12)
    assert np.all(np.diff(np.abs(drift)) > 0)
    np.testing.assert_allclose(zero_dynamics_jacobian(vehicle, POSE), [[0.0, 1.0], [0.0, 0.0]], atol=1e-4)


def test_zd1_plotted_states_drift_without_restoring_force() -> None:
    """Every plotted ZD1 state keeps its rate: theta_1(t) = theta_1(0) + theta_1'(0) t."""
    case = zd.cases(POSE)["zd1"]
    for trajectory in zd.portrait(Vehicle(case.params), case.starts, case.stop_time, POSE):
        eta0 = trajectory.eta[0]
        np.testing.assert_allclose(trajectory.eta[:, 0], eta0[0] + eta0[1] * trajectory.t, atol=1e-7)
        np.testing.assert_allclose(trajectory.eta[:, 1], eta0[1], atol=1e-7)


def test_cli_writes_the_phase_portraits(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["zero-dynamics", "--out", str(tmp_path)]) == 0
    for name in ("zero_dynamics_single.png", "zero_dynamics_portrait.png"):
        path = tmp_path / name
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = capsys.readouterr().out.split()
    assert printed == [str(tmp_path / "zero_dynamics_single.png"), str(tmp_path / "zero_dynamics_portrait.png")]
