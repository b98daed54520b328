"""The generated documentation agrees with what is built: docs/fmu-reference.md and docs/vehicle.png.

The reference is compared with the text generated from the FMUs in dist/ (as ./build.sh left
them); a copy of an FMU with one more variable shows that the comparison catches an interface
change that was not regenerated. A native twin's section points to its PythonFMU twin's tables
only when the generator found them identical: modified copies (one more variable, another
description, another dependency) get their full tables.
"""
from __future__ import annotations

import csv
import re
import shutil
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from fmu_support import FMI3_NAMES, FMU_NAMES, NATIVE_NAMES, PYTHONFMU_NAMES, fmu_path, python_twin
from harness.docs import paper as docs_paper
from harness.report import docs_reference, drawing
from harness.commands.cli import main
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
    fmus = {docs_reference.section_name(p): p for p in docs_reference.fmu_files(dist)}
    assert set(fmus) >= set(FMU_NAMES + FMI3_NAMES)
    assert set(listed) == set(fmus)
    for section, path in fmus.items():
        names = {v.name for v in read_model_description(str(path), validate=False).modelVariables}
        assert listed[section] == names, f"{section}: missing {names - listed[section]}, extra {listed[section] - names}"


def test_native_twins_point_to_their_pythonfmu_twins_tables(dist: Path) -> None:
    page = docs_reference.REFERENCE.read_text(encoding="utf-8")
    assert docs_reference.same_as_references(page) == {name: python_twin(name) for name in NATIVE_NAMES + FMI3_NAMES}
    for name in NATIVE_NAMES:
        native = read_model_description(str(dist / f"{name}.fmu"), validate=False)
        twin = read_model_description(str(dist / f"{python_twin(name)}.fmu"), validate=False)
        assert docs_reference.same_interface(native, twin), name
        section = docs_reference.fmu_reference(dist / f"{name}.fmu", dist / f"{python_twin(name)}.fmu")
        assert section.same_as == python_twin(name)
        assert "### Variables" not in section.text and "### Outputs" not in section.text
        assert "| `needsExecutionTool` | False |" in section.text
        assert f"| file | `dist/{name}.fmu` |" in section.text
        assert "| C sources to compile | " in section.text
        # listed in full when no twin is given
        assert "### Variables" in docs_reference.fmu_reference(dist / f"{name}.fmu").text
    for name in FMI3_NAMES:  # the FMI 3.0 versions: the same tables, in FMI 3.0's types, and the time
        fmi3 = read_model_description(str(dist / f"{name}.fmu"), validate=False)
        twin = read_model_description(str(dist / f"{python_twin(name)}.fmu"), validate=False)
        assert docs_reference.same_interface(fmi3, twin), name
        section = docs_reference.fmu_reference(dist / f"{name}.fmu", dist / f"{python_twin(name)}.fmu")
        assert section.same_as == python_twin(name) and section.name == name
        interfaces = "co-simulation and model exchange" if name.startswith("fmi3/OmniMavPlant") else "co-simulation"
        assert f"| FMI version | 3.0, {interfaces} |" in section.text
        assert re.search(r"^\| `time` \| independent \| continuous \| Float64 \| s \|", section.text, re.M)
    for name in PYTHONFMU_NAMES:  # the PythonFMU FMUs keep their full tables
        assert "### Variables" in docs_reference.fmu_reference(dist / f"{name}.fmu").text


def test_reference_shows_capabilities_and_units(dist: Path) -> None:
    section = docs_reference.fmu_reference(dist / "OmniMavPlant.fmu").text
    for capability in ("canGetAndSetFMUstate", "canSerializeFMUstate", "canHandleVariableCommunicationStepSize"):
        assert f"| `{capability}` |" in section
    assert "| `m_b` | parameter | fixed | Real | kg | 5.0 |" in section
    assert "| `u_Ns` | input | continuous | Real | N |" in section


def _with_model_description(source: Path, target: Path, old: str, new: str) -> None:
    """Copy the FMU ``source`` to ``target`` with ``old`` (found once) replaced by ``new`` in its
    modelDescription.xml."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode("utf-8")
                assert text.count(old) == 1, old
                data = text.replace(old, new).encode("utf-8")
            zout.writestr(item, data)


def _with_extra_variable(source: Path, target: Path, name: str) -> None:
    """Copy the FMU ``source`` to ``target`` with one more parameter ``name`` in its modelDescription."""
    extra = (f'<ScalarVariable name="{name}" valueReference="9999" causality="parameter" '
             'variability="fixed" description="added without regenerating"><Real start="1.0"/>'
             "</ScalarVariable>\n  </ModelVariables>")
    _with_model_description(source, target, "</ModelVariables>", extra)


def _twin_pair(dist: Path, tmp_path: Path, model: str) -> Path:
    """A dist/ copy holding only ``model`` and its native twin."""
    pair = tmp_path / "pair"
    pair.mkdir()
    for name in (model, f"{model}Native"):
        shutil.copy(dist / f"{name}.fmu", pair / f"{name}.fmu")
    return pair


def test_a_twin_with_one_more_variable_lists_only_the_added_one(dist: Path, tmp_path: Path) -> None:
    """A variable after the twin's (as the native plants' state derivatives): the twin's tables
    are pointed to, the added variable is listed."""
    pair = _twin_pair(dist, tmp_path, "OmniMavReference")
    assert docs_reference.same_as_references(docs_reference.generate(pair)) == {"OmniMavReferenceNative": "OmniMavReference"}
    _with_extra_variable(dist / "OmniMavReferenceNative.fmu", pair / "OmniMavReferenceNative.fmu", "new_gain")
    page = docs_reference.generate(pair)
    assert docs_reference.same_as_references(page) == {"OmniMavReferenceNative": "OmniMavReference"}
    native = page.split("## OmniMavReferenceNative", 1)[1]
    assert "### Variables" not in native and "### Outputs and their direct dependencies" not in native
    added = native.split("### Added to OmniMavReference's variables", 1)[1]
    assert [line.split(" | ")[0] for line in added.strip().splitlines()[2:]] == ["| `new_gain`"]
    listed = docs_reference.listed_variables(page)
    names = {v.name for v in read_model_description(str(pair / "OmniMavReferenceNative.fmu"), validate=False).modelVariables}
    assert "new_gain" in names and listed["OmniMavReferenceNative"] == names
    assert "new_gain" not in listed["OmniMavReference"]


def test_a_twin_differing_in_one_cell_gets_its_full_tables(dist: Path, tmp_path: Path) -> None:
    """Same names, another description: the comparison is of every cell, not of the names."""
    pair = _twin_pair(dist, tmp_path, "OmniMavPlant")
    _with_model_description(dist / "OmniMavPlantNative.fmu", pair / "OmniMavPlantNative.fmu",
                            'description="Mass of the main body"', 'description="Mass of the body"')
    page = docs_reference.generate(pair)
    assert "OmniMavPlantNative" not in docs_reference.same_as_references(page)
    native = page.split("## OmniMavPlantNative", 1)[1]
    assert "| `m_b` | parameter | fixed | Real | kg | 5.0 | exact | 0 | Mass of the body |" in native
    listed = docs_reference.listed_variables(page)
    derivatives = {name for name in listed["OmniMavPlantNative"] if name.startswith("der(")}
    assert listed["OmniMavPlantNative"] - derivatives == listed["OmniMavPlant"] and len(listed["OmniMavPlant"]) == 38
    assert len(derivatives) == 10  # the state derivatives of Model Exchange


def test_same_interface_compares_every_column_and_the_dependencies(dist: Path) -> None:
    def load(name: str):
        return read_model_description(str(dist / f"{name}.fmu"), validate=False)

    twin = load("OmniMavController")
    assert docs_reference.same_interface(load("OmniMavControllerNative"), twin)
    changes = {
        "a dependency less": lambda md: md.outputs[-1].dependencies.pop(),
        "dependencies not declared": lambda md: setattr(md.outputs[0], "dependencies", None),
        "another start value": lambda md: setattr(md.modelVariables[0], "start", "5.5"),
        "another value reference": lambda md: setattr(md.modelVariables[1], "valueReference", 99),
        "another unit": lambda md: setattr(md.modelVariables[0], "unit", "g"),
        "a variable less": lambda md: md.modelVariables.pop(),
    }
    for what, change in changes.items():
        native = load("OmniMavControllerNative")
        change(native)
        assert not docs_reference.same_interface(native, twin), what
    assert not docs_reference.same_interface(load("OmniMavControllerServoNative"), twin)


def test_listed_variables_follows_only_a_pointer_to_a_full_table() -> None:
    table = ["### Variables", "", "| name | causality |", "| --- | --- |", "| `k` | parameter | fixed |", ""]
    page = "\n".join([
        "## A", "", *table,
        "## B", "", "Variables and output dependencies: identical to [A](#a) (checked when this page is generated)", "",
        "## C", "", "Variables and output dependencies: identical to [B](#b) (checked when this page is generated)", "",
        "## D", "", "Variables and output dependencies: identical to [Z](#z) (checked when this page is generated)", "",
        "## E", "", "Variables and output dependencies: identical to [E](#e) (checked when this page is generated)", "",
    ])
    assert docs_reference.same_as_references(page) == {"B": "A", "C": "B", "D": "Z", "E": "E"}
    assert docs_reference.listed_variables(page) == {"A": {"k"}, "B": {"k"}, "C": set(), "D": set(), "E": set()}


def test_comparison_fails_when_a_variable_is_added(dist: Path, tmp_path: Path, capsys) -> None:
    changed = tmp_path / "dist"
    changed.mkdir()
    for path in docs_reference.fmu_files(dist):
        shutil.copy(path, changed / path.name)
    _with_extra_variable(dist / "OmniMavReference.fmu", changed / "OmniMavReference.fmu", "new_gain")
    diff = docs_reference.differences(docs_reference.REFERENCE, changed)
    assert any(line.startswith("+") and "`new_gain`" in line for line in diff)
    assert "new_gain" not in docs_reference.listed_variables(docs_reference.REFERENCE.read_text())["OmniMavReference"]
    # its native twin no longer has the same variables: listed in full, no pointer
    assert "OmniMavReferenceNative" not in docs_reference.same_as_references(docs_reference.generate(changed))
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


def test_reference_lists_the_interfaces_and_the_continuous_states(dist: Path) -> None:
    plants = ("OmniMavPlantNative", "OmniMavPlantServoNative", "OmniMavPlantType1Native")
    for path in docs_reference.fmu_files(dist):
        section = docs_reference.fmu_reference(path).text
        model_exchange = path.stem in plants  # the native plants, FMI 2.0 and 3.0
        interfaces = "co-simulation and model exchange" if model_exchange else "co-simulation"
        assert re.search(rf"^\| FMI version \| [23]\.0, {interfaces} \|$", section, re.M), path
        assert ("### Continuous states (Model Exchange) and their derivatives" in section) == model_exchange
    plant = docs_reference.fmu_reference(dist / "OmniMavPlantNative.fmu").text
    assert "| `x` | `der(x)` | `vx` |" in plant


def test_paper_page_is_what_the_code_and_the_results_give() -> None:
    diff = docs_paper.differences()
    assert not diff, "docs/paper.md is stale; run `.venv/bin/omnimav docs`:\n" + "\n".join(diff[:60])


def test_paper_page_reads_the_committed_results(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A study result changed (m_b's range of the whole-run Table I) changes the page."""
    results = tmp_path / "results"
    shutil.copytree(docs_paper.RESULTS, results)
    table = results / "whole-run" / "table1.csv"
    rows = {r["parameter"]: r for r in docs_paper.read_rows(table)}
    rows["m_b"]["delta_minus"], rows["m_b"]["delta_plus"] = "-0.5", "0.25"
    with table.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows["m_b"]))
        writer.writeheader()
        writer.writerows(rows.values())
    monkeypatch.setattr(docs_paper, "RESULTS", results)
    page = docs_paper.generate()
    assert "m_b [-50.0 %, +25.0 %]" in page
    assert page != docs_paper.PAGE.read_text(encoding="utf-8")
