"""Sim 1 through the FMUs, both closed loops, both master algorithms."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from harness.cosim.master import run
from harness.cosim.options import RunOptions

TARGET = {"plant.x": 10.0, "plant.y": 8.0, "plant.phi": math.pi / 3}


@pytest.mark.parametrize("loop", ["ClosedLoop", "ClosedLoopServo"])
@pytest.mark.parametrize("method", ["gauss-seidel", "jacobi"])
def test_sim1_reaches_the_target(ssp_dir: Path, loop: str, method: str) -> None:
    result = run(ssp_dir / f"{loop}.ssp", RunOptions(stop_time=20.0, step_size=0.01, method=method,
                                                     parameter_set="sim1", output_interval=0.1))
    assert result.ok, result.message
    assert result.final_time == pytest.approx(20.0, abs=1e-12)
    for name, target in TARGET.items():
        assert abs(result[name][-1] - target) < 1e-3, (name, result[name][-1])
    assert result["controller.singular"].max() == 0


def test_defaults_of_the_fmus_are_sim1(ssp_dir: Path) -> None:
    """DESIGN.md 6: with no parameter set at all, plant + controller + reference run Sim 1."""
    from harness.cosim.ssp import read_ssp

    system = read_ssp(ssp_dir / "ClosedLoop.ssp")
    system.parameters = {}
    result = run(system, RunOptions(stop_time=20.0, step_size=0.01, output_interval=1.0))
    assert result.ok, result.message
    for name, target in TARGET.items():
        assert abs(result[name][-1] - target) < 1e-3
