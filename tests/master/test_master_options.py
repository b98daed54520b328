"""Run options: validation, the communication grid, output intervals."""
from __future__ import annotations


import numpy as np
import pytest

from harness.cosim.master import run
from harness.cosim.options import RunOptions
from harness.systems.ssp_build import CLOSED_LOOPS, build

from fmu_support import DIST


@pytest.mark.parametrize("kwargs, word", [
    ({"method": "newton"}, "method"),
    ({"step_size": 0.0}, "step_size"),
    ({"stop_time": 0.0}, "stop_time"),
    ({"step_size": 0.01, "output_interval": 0.015}, "output_interval"),
    ({"stop_time": float("nan")}, "stop_time"),
])
def test_invalid_options(kwargs: dict, word: str) -> None:
    with pytest.raises(ValueError, match=word):
        RunOptions(**kwargs)


def test_grid_ends_at_stop_time() -> None:
    o = RunOptions(stop_time=1.005, step_size=0.01)
    assert o.n_steps == 101
    assert o.time(100) == pytest.approx(1.0) and o.time(101) == 1.005
    assert RunOptions(stop_time=20.0, step_size=0.01).n_steps == 2000


def test_output_interval_and_short_last_step(tmp_path_factory) -> None:
    ssp = build(CLOSED_LOOPS[0], DIST, tmp_path_factory.mktemp("ssp"))
    result = run(ssp, RunOptions(stop_time=1.005, step_size=0.01, output_interval=0.1))
    assert result.ok, result.message
    np.testing.assert_allclose(result.time, [*np.arange(0.0, 1.05, 0.1), 1.005], atol=1e-12)
    assert result.real_time_factor > 0 and result.wall_time > 0
