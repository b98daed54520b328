"""The geometry helper agrees with the model, and ``omnimav animate`` turns Sim 1 into a GIF quickly.

Sim 1 is run through the built FMUs by ``omnimav simulate`` (as a user would) and animated by
``omnimav animate`` in a separate process, timed from the command's start.
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from fmu_support import FMU_NAMES, ROOT, fmu_path
from harness.report.animation import AnimationOptions, frame_indices, trajectory, vehicle_params
from harness.cosim.results import Result, read_csv
from omnimav_fmu import Vehicle, VehicleParams
from omnimav_fmu.geometry import com_offsets, geometry

CONFIGS = (
    VehicleParams(),
    VehicleParams(option=1),
    VehicleParams(vehicle_type=1, n_links=3),
    VehicleParams(n_links=3, theta_l=(0.1, -0.2, 0.3), gamma=(0.0, 2.0, 4.0), a=0.4, b=0.7, c=0.3),
)


@pytest.mark.parametrize("params", CONFIGS, ids=lambda p: p.config.key)
def test_geometry_gives_the_models_potential_energy_and_generalised_force(params: VehicleParams) -> None:
    rng = np.random.default_rng(7)
    vehicle = Vehicle(params)
    for _ in range(5):
        q = rng.normal(size=params.config.n_q)
        u = rng.uniform(1.0, 30.0, size=params.config.n_u)
        geo = geometry(params, q)
        _, potential = vehicle.energy(q, np.zeros_like(q))
        assert potential == pytest.approx(params.g * (params.m_b * q[1] + params.m_p * geo.link_coms[:, 1].sum()),
                                          rel=1e-12, abs=1e-9)
        force = geo.thrust_vectors(u[: params.n_links])
        arm = geo.propellers - geo.body
        torque = float(np.sum(arm[:, 0] * force[:, 1] - arm[:, 1] * force[:, 0]))
        if params.vehicle_type == 2 and params.option == 2:
            torque += params.a11 * u[-1]
        Q = vehicle.generalized_force(q, np.zeros_like(q), u)
        np.testing.assert_allclose(Q[:3], [*force.sum(axis=0), torque], atol=1e-9)


def test_geometry_conventions_at_a_known_configuration() -> None:
    params = VehicleParams()
    geo = geometry(params, [1.0, 2.0, np.pi / 2, -np.pi / 2, 0.0])
    np.testing.assert_allclose(geo.joints, [[1.0, 2.5], [1.0, 1.5]], atol=1e-12)  # gamma = (0, pi) turned 90 deg
    np.testing.assert_allclose(geo.axes, [[0.0, 1.0], [-1.0, 0.0]], atol=1e-12)  # beta = (0, pi/2)
    np.testing.assert_allclose(geo.propellers, [[1.0, 3.0], [0.5, 1.5]], atol=1e-12)
    np.testing.assert_allclose(geo.link_coms, [[1.0, 2.0], [1.0, 1.5]], atol=1e-12)  # link N of Type 2 on its joint
    assert list(com_offsets(params)) == [0.5, 0.0]
    batch = geometry(params, np.zeros((4, 5)))
    assert batch.propellers.shape == (4, 2, 2) and batch.body_axes.shape == (4, 2, 2)
    with pytest.raises(ValueError, match="N \\+ 3"):
        geometry(params, np.zeros(4))


def test_frames_are_subsampled_and_keep_both_ends() -> None:
    t = np.linspace(0.0, 20.0, 20001)
    rows, speed = frame_indices(t, AnimationOptions(fps=15, max_frames=300))
    assert rows[0] == 0 and rows[-1] == len(t) - 1
    assert 250 <= len(rows) <= 300 and np.all(np.diff(rows) > 0)
    assert speed == pytest.approx(20.0 * 15 / 299)
    rows, speed = frame_indices(t[:2001], AnimationOptions(fps=10))
    assert len(rows) == 21 and speed == 1.0


def _columns(names: list[str], rows: int = 3) -> Result:
    return Result(names, np.arange(rows, dtype=float), np.ones((rows, len(names))))


def test_vehicle_structure_is_read_from_the_columns() -> None:
    pose = ["plant.x", "plant.y", "plant.phi"]
    type1 = vehicle_params(_columns(pose + ["plant.theta[1]", "plant.theta[2]", "plant.theta[3]",
                                            "controller.f[1]", "controller.f[2]", "controller.f[3]"]))
    assert (type1.vehicle_type, type1.n_links) == (1, 3)
    servo = vehicle_params(_columns(pose + ["plant.theta[1]", "plant.theta[2]", "controller.f[1]",
                                            "controller.u_Ns", "controller.tau_a"]), {"plant.a": 0.6, "b": 0.4})
    assert (servo.vehicle_type, servo.option, servo.a, servo.b) == (2, 1, 0.6, 0.4)
    with pytest.raises(ValueError, match="unknown vehicle parameter"):
        vehicle_params(_columns(pose + ["plant.theta[1]", "plant.theta[2]", "controller.u_Ns"]), {"d": 1.0})
    with pytest.raises(ValueError, match="no plant pose"):
        vehicle_params(_columns(["controller.f[1]"]))


def _omnimav(*args: str, timeout: float) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness.commands.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def sim1_csv(tmp_path_factory) -> Path:
    """Sim 1 (20 s) run through the FMUs by ``omnimav simulate``."""
    assert all(fmu_path(name).is_file() for name in FMU_NAMES)
    out = tmp_path_factory.mktemp("sim1")
    done = _omnimav("simulate", "sim1", "--out", str(out), "--no-plots", "--quiet", timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"omnimav animate {out / 'sim1.csv'}" in done.stdout  # the summary tells how to animate
    return out / "sim1.csv"


def _frame(image: Image.Image, index: int) -> np.ndarray:
    image.seek(index)
    return np.asarray(image.convert("RGB"), dtype=int)


def test_animation_of_sim1_is_a_gif_whose_first_and_last_frames_differ(sim1_csv: Path, tmp_path: Path) -> None:
    gif = tmp_path / "sim1.gif"
    start = time.perf_counter()
    done = _omnimav("animate", str(sim1_csv), "--out", str(gif), timeout=120)
    elapsed = time.perf_counter() - start
    assert done.returncode == 0, done.stderr
    print(f"omnimav animate on Sim 1: {elapsed:.1f} s ({done.stdout.strip()})")
    assert elapsed < 60.0
    assert gif.read_bytes()[:6] == b"GIF89a"
    with Image.open(gif) as image:
        assert image.format == "GIF"
        assert image.n_frames >= 100
        first, last = _frame(image, 0), _frame(image, image.n_frames - 1)
    assert first.shape == last.shape == (384, 512, 3)
    changed = np.mean(np.abs(first - last).max(axis=-1) > 0)
    assert changed > 0.005, f"only {100 * changed:.2f} % of the pixels differ between first and last frame"


def test_animation_draws_the_recorded_configuration(sim1_csv: Path) -> None:
    result = read_csv(sim1_csv)
    params = vehicle_params(result)
    assert params == VehicleParams()
    traj = trajectory(result, params)
    np.testing.assert_array_equal(traj.q[:, 3], result["plant.theta[1]"])
    np.testing.assert_array_equal(traj.thrusts[:, 1], np.maximum(result["controller.u_Ns"], 0.0))
    final = geometry(params, traj.q[-1])
    np.testing.assert_allclose(final.body, [10.0, 8.0], atol=1e-3)  # at the Sim 1 target
    np.testing.assert_allclose(final.axes, [[0.0, 1.0], [0.0, 1.0]], atol=1e-3)  # propellers vertical at rest
