"""Fixtures shared by several test modules."""
from __future__ import annotations

from pathlib import Path

import pytest

from harness.ssp_build import CLOSED_LOOPS, build

DIST = Path(__file__).resolve().parents[1] / "dist"


@pytest.fixture(scope="module")
def ssp_dir(tmp_path_factory) -> Path:
    """The closed-loop SSP archives built afresh from the FMUs in dist/."""
    out = tmp_path_factory.mktemp("ssp")
    for spec in CLOSED_LOOPS:
        build(spec, DIST, out)
    return out
