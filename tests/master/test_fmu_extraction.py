"""The master extracts of an FMU only what running it here needs, once per file version."""
from __future__ import annotations

import os
import shutil
import zipfile
from pathlib import Path

import fmpy
import pytest

from harness.cosim import extraction

from fmu_support import DIST


def _files(directory: str) -> set[str]:
    return {str(p.relative_to(directory)) for p in Path(directory).rglob("*") if p.is_file()}


@pytest.mark.skipif(not (DIST / "OmniMavPlantNative.fmu").is_file(), reason="run ./build.sh first")
def test_only_this_platforms_binary_and_no_sources_are_extracted_once_per_version(tmp_path):
    fmu = tmp_path / "Plant.fmu"
    shutil.copy(DIST / "OmniMavPlantNative.fmu", fmu)
    members = set(zipfile.ZipFile(fmu).namelist())
    assert any(m.startswith("binaries/win64/") for m in members) and any(m.startswith("sources/") for m in members)
    first = extraction.extracted(fmu)
    own = {m for m in members if m.startswith(f"binaries/{fmpy.platform}/")}
    assert own and _files(first) == own | {"modelDescription.xml"}
    assert extraction.extracted(fmu) == first  # cached
    with zipfile.ZipFile(fmu, "a") as zf:  # the FMU changes: another file version
        zf.writestr("resources/extra.txt", "x")
    os.utime(fmu, ns=(0, os.stat(fmu).st_mtime_ns + 1))
    second = extraction.extracted(fmu)
    assert second != first and "resources/extra.txt" in _files(second)


@pytest.mark.skipif(not (DIST / "OmniMavPlant.fmu").is_file(), reason="run ./build.sh first")
def test_a_pythonfmu_fmu_keeps_its_resources():
    directory = extraction.extracted(DIST / "OmniMavPlant.fmu")
    names = _files(directory)
    assert "resources/slavemodule.txt" in names and any(n.startswith(f"binaries/{fmpy.platform}/") for n in names)
    assert not any(n.startswith("binaries/") and not n.startswith(f"binaries/{fmpy.platform}/") for n in names)
