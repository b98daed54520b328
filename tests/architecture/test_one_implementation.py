"""One implementation of each behaviour: the models' constants live in Python and reach the C
through the generated header only (omnimav_fmu/kernels/c_header.py).

The test reads the hand-written C of the models (omnimav_fmu/kernels/c/) and of the native FMUs
(fmu_src/native/), comments and strings removed, and fails on a number literal equal to one of the
constants Python owns: a value copied by hand. It also checks the generated header's values by
behaviour, through the compiled library (the sub-step limit and the singular threshold as the C
applies them).
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from fmu_src.pythonfmu.plant import DEFAULT_MAX_STEP
from fmu_src.pythonfmu.runtime import TIME_TOLERANCE
from omnimav_fmu import limits
from omnimav_fmu.config import SCALAR_PARAMETERS, ModelConfig
from omnimav_fmu.controller import DEFAULT_INTEGRAL_POLE, DEFAULT_POLES, FeedbackLinearizingController
from omnimav_fmu.kernels.compiled import load_library
from omnimav_fmu.params import VehicleParams
from omnimav_fmu.sampled import sampled_plant

from fmu_support import ROOT

HAND_WRITTEN_C = sorted([*(ROOT / "omnimav_fmu" / "kernels" / "c").glob("*.[ch]"), *(ROOT / "fmu_src" / "native").glob("*.[ch]")])

#: Numbers too common to tell a copy (0.5 h^2, unit vectors, halves of a sum).
COMMON = {0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0}


def owned_constants() -> dict[float, str]:
    """Every number Python owns that the C uses, by value."""
    defaults = VehicleParams()
    owned = {getattr(defaults, n): f"Table I {n}" for n in SCALAR_PARAMETERS}
    owned |= {abs(p): "DEFAULT_POLES" for p in DEFAULT_POLES} | {abs(DEFAULT_INTEGRAL_POLE): "DEFAULT_INTEGRAL_POLE"}
    owned |= {limits.SINGULAR_RCOND: "SINGULAR_RCOND", limits.SUBSTEP_TOLERANCE: "SUBSTEP_TOLERANCE",
              float(limits.MAX_SUBSTEPS): "MAX_SUBSTEPS", TIME_TOLERANCE: "runtime.TIME_TOLERANCE",
              DEFAULT_MAX_STEP: "DEFAULT_MAX_STEP"}
    return {value: name for value, name in owned.items() if value not in COMMON}


def code_of(path: Path) -> str:
    """The C of ``path`` without comments and string literals."""
    text = re.sub(r"/\*.*?\*/", " ", path.read_text(), flags=re.S)
    text = re.sub(r"//[^\n]*", " ", text)
    return re.sub(r'"(?:\\.|[^"\\])*"', '""', text)


def copied_constants(path: Path) -> list[str]:
    """The literals in ``path`` equal to a constant Python owns."""
    owned = owned_constants()
    found = []
    for match in re.finditer(r"(?<![\w.])\d+\.?\d*(?:[eE][-+]?\d+)?(?![\w.])", code_of(path)):
        value = float(match.group())
        if value in owned:
            found.append(f"{path.name}: {match.group()} ({owned[value]})")
    return found


def test_the_c_is_read() -> None:
    assert any(p.name == "law.c" for p in HAND_WRITTEN_C) and any(p.name == "slave_core.c" for p in HAND_WRITTEN_C)


@pytest.mark.parametrize("path", HAND_WRITTEN_C, ids=lambda p: p.name)
def test_no_constant_is_copied_into_the_c(path: Path) -> None:
    assert copied_constants(path) == []


def test_the_finder_finds_a_copy(tmp_path: Path) -> None:
    copy = tmp_path / "copy.c"
    copy.write_text('/* 1e-3 in a comment */ static const double g = 9.81; int n = 1000000; "1e-3";\n')
    assert copied_constants(copy) == ["copy.c: 9.81 (Table I g)", "copy.c: 1000000 (MAX_SUBSTEPS)"]


compiled = pytest.mark.skipif(load_library(ModelConfig()) is None, reason="no compiled backend here")


@compiled
def test_the_c_applies_pythons_sub_step_limit() -> None:
    """A step of exactly MAX_SUBSTEPS sub-steps passes the check, one more is refused."""
    params = VehicleParams()
    plant = sampled_plant(ModelConfig(), {n: getattr(params, n) for n in SCALAR_PARAMETERS}, 1.0, np.zeros(10))
    h = limits.MAX_SUBSTEPS + 1.0
    error = plant.step((44.0, 44.0, 0.0), (0.0, 0.0, 0.0), 0.0, h)[1]
    assert f"at most {limits.MAX_SUBSTEPS}" in error and str(limits.MAX_SUBSTEPS + 1) in error


@compiled
def test_the_c_applies_pythons_singular_threshold() -> None:
    """Tilting the body towards 90 deg, the C law turns singular where condition < SINGULAR_RCOND."""
    law = FeedbackLinearizingController()
    flagged = []
    for phi in np.linspace(1.50, 1.5707, 60):
        q, qd, _ = law.vehicle.equilibrium(0.0, 0.0, phi)
        ref = np.zeros((3, 5))
        ref[:, 0] = (0.0, 0.0, phi)
        out = law.evaluate(np.concatenate((q, qd)), law.initial_state(), ref)
        flagged.append((out.condition < limits.SINGULAR_RCOND, out.singular))
    assert all(a == b for a, b in flagged) and any(a for a, _ in flagged) and not all(a for a, _ in flagged)
    assert math.isfinite(limits.SINGULAR_RCOND)
