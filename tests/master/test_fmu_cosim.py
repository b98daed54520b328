"""A second tool: plant + controller + reference coupled in libcosimpy (fixed-step Jacobi).

libcosim's fixed-step algorithm is Jacobi: every FMU steps, then every output is read and passed
on. The project's master (harness.cosim.master) set to ``method="jacobi"`` must give the same Sim 1,
and both converge with h to the continuous-time closed loop.
"""
from __future__ import annotations

import numpy as np
import pytest

libcosimpy = pytest.importorskip("libcosimpy")
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402
from libcosimpy.CosimSlave import CosimLocalSlave  # noqa: E402

from omnimav_fmu import Vehicle, VehicleParams  # noqa: E402
from omnimav_fmu.closed_loop import simulate_continuous  # noqa: E402
from omnimav_fmu.controller import FeedbackLinearizingController  # noqa: E402
from omnimav_fmu.reference import Reference  # noqa: E402

from fmu_support import fmu_path  # noqa: E402

POSE = ("x", "y", "phi")
STOP = 20.0


def run_libcosim(h: float, stop: float = STOP) -> dict[str, np.ndarray]:
    """Sim 1 in libcosim with step ``h``; pose of the plant at every step (t = h, 2h, ...)."""
    ns = round(h * 1e9)
    execution = CosimExecution.from_step_size(ns)
    index = {}
    for name, fmu in (("plant", "OmniMavPlant"), ("controller", "OmniMavController"), ("reference", "OmniMavReference")):
        index[name] = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmu_path(fmu)), instance_name=name))
    variables = {name: {v.name.decode(): v for v in execution.slave_variables(i)} for name, i in index.items()}

    def connect(src: str, dst: str) -> None:
        outputs = {n: v for n, v in variables[src].items() if v.causality == 2}  # CosimVariableCausality.OUTPUT
        for name, var in outputs.items():
            target = variables[dst].get(name)
            if target is not None and target.causality == 0:  # CosimVariableCausality.INPUT
                connect_fn = execution.connect_boolean_variables if var.type == 3 else execution.connect_real_variables
                assert connect_fn(index[src], var.reference, index[dst], target.reference) is not False

    connect("plant", "controller")
    connect("controller", "plant")
    connect("reference", "controller")
    observer = CosimObserver.create_time_series()
    execution.add_observer(observer)
    refs = [variables["plant"][n].reference for n in POSE]
    for r in refs:
        observer.start_time_series(index["plant"], r, libcosimpy.CosimEnums.CosimVariableType.REAL)
    n_steps = int(round(stop / h))
    assert execution.simulate_until(n_steps * ns)
    out = {}
    for name, r in zip(POSE, refs):
        samples = observer.time_series_real_samples(index["plant"], r, from_step=0, sample_count=n_steps + 2)
        times, steps, values = samples
        out[name] = np.array(values)
        out["t"] = np.array(times) * 1e-9
    return out


def run_master_jacobi(h: float, stop: float = STOP) -> dict[str, np.ndarray]:
    """Sim 1 in the project's master with Jacobi exchange."""
    from harness.cosim.master import run
    from harness.cosim.options import RunOptions
    from harness.systems.ssp_build import closed_loop_connections
    from harness.cosim.system import System

    fmus = {"plant": fmu_path("OmniMavPlant"), "controller": fmu_path("OmniMavController"),
            "reference": fmu_path("OmniMavReference")}
    system = System(components=fmus, connections=closed_loop_connections(fmus))
    result = run(system, RunOptions(stop_time=stop, step_size=h, method="jacobi", logging_on=False))
    assert result.ok, result.message
    return {"t": result["time"],
            **{n: result[f"plant.{n}"] for n in POSE}}


def _at(series: dict[str, np.ndarray], t: np.ndarray) -> np.ndarray:
    """Pose of ``series`` at the times ``t`` (which must be among its sample times)."""
    idx = np.searchsorted(series["t"], t - 1e-9)
    assert np.allclose(series["t"][idx], t, atol=1e-9)
    return np.array([series[n][idx] for n in POSE])


@pytest.fixture(scope="module")
def continuous():
    vehicle = Vehicle(VehicleParams())
    controller = FeedbackLinearizingController(VehicleParams())
    x0 = np.zeros(10)
    t = np.arange(1, 20) * 1.0
    res = simulate_continuous(vehicle, controller, Reference(), x0, STOP, t_eval=t)
    assert res.failure == ""
    return {"t": res.t, **{n: res.x[:, i] for i, n in enumerate(POSE)}}


@pytest.fixture(scope="module")
def libcosim_runs():
    return {h: run_libcosim(h) for h in (0.02, 0.01)}


def test_libcosim_matches_master_jacobi(libcosim_runs):
    h = 0.02
    theirs = libcosim_runs[h]
    ours = run_master_jacobi(h)
    t = np.arange(1, int(round(STOP / h))) * h  # libcosim's time series ends one step before STOP
    diff = np.abs(_at(theirs, t) - _at(ours, t)).max()
    assert diff < 1e-6, diff
    # Sim 1 reaches its target (10 m, 8 m, 60 deg).
    assert _at(ours, np.array([STOP]))[:, 0] == pytest.approx([10.0, 8.0, np.pi / 3], abs=2e-3)
    print(f"libcosim vs master (Jacobi, h = {h}): max pose difference {diff:.3g} over Sim 1")


def test_libcosim_converges_to_continuous_loop(libcosim_runs, continuous):
    t = continuous["t"]
    errors = {h: np.abs(_at(run, t) - _at(continuous, t)).max() for h, run in libcosim_runs.items()}
    assert errors[0.01] < errors[0.02]
    assert errors[0.01] / errors[0.02] < 0.7  # first order in h (one step of delay): about 1/2
    assert errors[0.01] < 0.05
    print("libcosim vs continuous closed loop, max pose error:", {h: f"{e:.3g}" for h, e in errors.items()})
