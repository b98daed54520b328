"""The master's Session (FMUs reset between runs) and input signals, as the robustness studies use them."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

from harness.cosim.master import Session, run
from harness.cosim.options import RunOptions
from harness.robustness.core import DEFAULT_SSP

SSP = str(DEFAULT_SSP)
pytestmark = pytest.mark.skipif(not os.path.isfile(SSP), reason="dist/ClosedLoop.ssp not built (run ./build.sh)")


def _options(**parameters) -> RunOptions:
    return RunOptions(stop_time=3.0, step_size=0.01, parameter_set="circle", parameters=parameters, logging_on=False)


def test_reset_runs_equal_fresh_runs_bit_for_bit():
    perturbed = _options(**{"plant.m_b": 5.2, "plant.I_p": 0.004})
    with Session(SSP, logging_on=False) as session:
        first = session.run(perturbed)
        other = session.run(_options())  # a different run in between
        again = session.run(perturbed)
        assert session.runs == 3 and len(session.instances) == 3
    fresh = run(SSP, perturbed)
    assert first.ok and other.ok and again.ok and fresh.ok
    assert np.array_equal(first.values, again.values)
    assert np.array_equal(first.values, fresh.values)
    assert not np.array_equal(first.values, other.values)


def test_a_session_runs_on_after_an_fmu_error():
    with Session(SSP, logging_on=False) as session:
        bad = session.run(_options(**{"plant.m_b": -1.0}))
        good = session.run(_options())
    assert not bad.ok and "m_b" in bad.message
    assert good.ok and np.array_equal(good.values, run(SSP, _options()).values)


def test_a_constant_input_signal_equals_the_input_start_value():
    with Session(SSP, logging_on=False) as session:
        driven = session.run(_options(), inputs={"plant.d_x": lambda t: 0.3, "plant.d_phi": lambda t: -0.2})
        started = session.run(_options(**{"plant.d_x": 0.3, "plant.d_phi": -0.2}))
        sine = session.run(_options(), inputs={"plant.d_y": lambda t: 0.5 * math.sin(3.0 * t)})
        none = session.run(_options())
    assert np.array_equal(driven.values, started.values)
    assert not np.array_equal(driven.values, none.values)
    y = sine.columns.index("plant.y")
    assert not np.allclose(sine.values[:, y], none.values[:, y])


@pytest.mark.parametrize("name, match", [("plant.f[1]", "is connected"), ("plant.nope", "not a Real input"),
                                         ("plant.m_b", "not a Real input")])
def test_input_signals_must_be_unconnected_real_inputs(name, match):
    with Session(SSP, logging_on=False) as session, pytest.raises(ValueError, match=match):
        session.run(_options(), inputs={name: lambda t: 0.0})
