"""The generated documentation agrees with what is built: docs/fmu-reference.md and docs/vehicle.png.

The reference is compared with the text generated from the FMUs in dist/ (as ./build.sh left
them); a copy of an FMU with one more variable shows that the comparison catches an interface
change that was not regenerated.
"""
from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from fmu_support import FMU_NAMES, fmu_path
from harness import docs_reference, drawing
from harness.cli import main
from omnimav_fmu import VehicleParams


@pytest.fixture(scope="module")
def dist() -> Path:
    """dist/ with every FMU built."""
    return fmu_path(FMU_NAMES[0]).parent


def test_reference_matches_built_fmus(dist: Path) -> None:
    diff = docs_reference.differences(docs_reference.REFERENCE, dist)
    assert not diff, "docs/fmu-reference.md is stale; run `.venv/bin/omnimav docs`:\n" + "\n".join(diff[:60])


def test_reference_lists_every_variable_of_every_fmu(dist: Path) -> None:
    listed = docs_reference.listed_variables(docs_reference.REFERENCE.read_text(encoding="utf-8"))
    fmus = docs_reference.fmu_files(dist)
    assert {p.stem for p in fmus} >= set(FMU_NAMES)
    assert set(listed) == {p.stem for p in fmus}
    for path in fmus:
        names = {v.name for v in read_model_description(str(path), validate=False).modelVariables}
        assert listed[path.stem] == names, f"{path.stem}: missing {names - listed[path.stem]}, extra {listed[path.stem] - names}"


def test_reference_shows_capabilities_and_units(dist: Path) -> None:
    section = docs_reference.fmu_reference(dist / "OmniMavPlant.fmu").text
    for capability in ("canGetAndSetFMUstate", "canSerializeFMUstate", "canHandleVariableCommunicationStepSize"):
        assert f"| `{capability}` |" in section
    assert "| `m_b` | parameter | fixed | Real | kg | 5.0 |" in section
    assert "| `u_Ns` | input | continuous | Real | N |" in section


def _with_extra_variable(source: Path, target: Path, name: str) -> None:
    """Copy the FMU ``source`` to ``target`` with one more parameter ``name`` in its modelDescription."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode("utf-8")
                extra = (f'<ScalarVariable name="{name}" valueReference="9999" causality="parameter" '
                         'variability="fixed" description="added without regenerating"><Real start="1.0"/>'
                         "</ScalarVariable>\n  </ModelVariables>")
                assert text.count("</ModelVariables>") == 1
                data = text.replace("</ModelVariables>", extra).encode("utf-8")
            zout.writestr(item, data)


def test_comparison_fails_when_a_variable_is_added(dist: Path, tmp_path: Path, capsys) -> None:
    changed = tmp_path / "dist"
    changed.mkdir()
    for path in docs_reference.fmu_files(dist):
        shutil.copy(path, changed / path.name)
    _with_extra_variable(dist / "OmniMavReference.fmu", changed / "OmniMavReference.fmu", "new_gain")
    diff = docs_reference.differences(docs_reference.REFERENCE, changed)
    assert any(line.startswith("+") and "`new_gain`" in line for line in diff)
    assert "new_gain" not in docs_reference.listed_variables(docs_reference.REFERENCE.read_text())["OmniMavReference"]
    assert main(["docs", "--check", "--dist", str(changed)]) == 1
    assert "out of date" in capsys.readouterr().out


def test_docs_command_regenerates_the_committed_files(dist: Path, tmp_path: Path) -> None:
    assert main(["docs", "--dist", str(dist), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fmu-reference.md").read_text() == docs_reference.REFERENCE.read_text()
    assert drawing.image_difference(drawing.DRAWING, tmp_path / "vehicle.png") is None
    assert main(["docs", "--check", "--dist", str(dist)]) == 0


def test_drawing_comparison_sees_a_geometry_change(tmp_path: Path) -> None:
    other = drawing.draw_conventions(tmp_path / "longer_arms.png", VehicleParams(a=0.6))
    assert drawing.image_difference(drawing.DRAWING, other) is not None
