"""The public names (DESIGN.md section 6) have one owner, omnimav_fmu.names, and the FMUs carry them."""
from __future__ import annotations

import pytest

from omnimav_fmu import ModelConfig, names
from fmu_src.pythonfmu.controller import controller_variables
from fmu_src.pythonfmu.plant import plant_variables
from fmu_src.pythonfmu.reference import reference_variables


def test_names_of_the_main_configuration():
    assert names.state_names(2) == ("x", "y", "phi", "theta[1]", "theta[2]", "vx", "vy", "omega",
                                    "theta_dot[1]", "theta_dot[2]")
    assert names.initial_state_names(2)[3:5] == ("theta0[1]", "theta0[2]")
    assert names.input_names(2, 2, 2) == ("f[1]", "u_Ns", "u_Nd")
    assert names.input_names(2, 2, 1) == ("f[1]", "u_Ns", "tau_a")
    assert names.input_names(1, 3, 0) == ("f[1]", "f[2]", "f[3]")
    assert names.reference_names()[:5] == ("x_ref", "x_ref_d1", "x_ref_d2", "x_ref_d3", "x_ref_d4")
    assert names.qualified(names.PLANT, "theta[1]") == "plant.theta[1]"


@pytest.mark.parametrize("config", [ModelConfig(2, 2, 2), ModelConfig(2, 2, 1), ModelConfig(1, 3)], ids=str)
def test_plant_table_uses_the_names(config):
    table = {v.name: v for v in plant_variables(config)}
    n = config.n_links
    assert [v for v in table if table[v].causality == "output"] == [*names.state_names(n), "clamp_count"]
    assert [v for v in table if table[v].causality == "input"] == [
        *names.input_names(config.vehicle_type, n, config.option), *names.DISTURBANCES]
    assert set(names.initial_state_names(n)) <= set(table)


@pytest.mark.parametrize("option", [2, 1])
def test_controller_and_reference_tables_use_the_names(option):
    table = {v.name: v for v in controller_variables(option)}
    inputs = [v for v in table if table[v].causality == "input"]
    assert inputs == [*names.state_names(2), *names.reference_names()]
    assert set(names.pole_names()) | {names.INTEGRAL_ACTION, names.INTEGRAL_POLE} <= set(table)
    outputs = [v.name for v in reference_variables() if v.causality == "output"]
    assert outputs == list(names.reference_names())
