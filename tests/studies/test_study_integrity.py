"""Studies that cannot be corrupted (issue 15): one study at a time on an output folder, a store
that names the file and line of any damage and refuses a repeated sample, strict JSON, a
reproducible build (so that a study resumes after ``./build.sh``), and an absolute ``--ssp``."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from harness.robustness import core
from harness.robustness.lock import FolderBusy, study_lock
from harness.robustness.montecarlo import read_samples
from harness.robustness.store import DamagedStore, JsonLines

from fmu_support import ROOT


def _strict(text: str):
    """``json.loads`` that refuses NaN and Infinity, as every JSON reader but Python's does."""
    def refuse(constant: str):
        raise ValueError(f"not JSON: {constant}")
    return json.loads(text, parse_constant=refuse)


def test_store_lines_are_strict_json_and_non_finite_numbers_round_trip(tmp_path):
    store = JsonLines(tmp_path / "probes.jsonl")
    record = {"e": math.nan, "laps": [1.0, math.inf, -math.inf], "nested": {"x": math.nan}, "ok": 2.5}
    store.append(record)
    line = store.path.read_text()
    assert "NaN" not in line and "Infinity" not in line
    assert _strict(line)["e"] == {"$float": "nan"}
    [back] = list(store)
    assert math.isnan(back["e"]) and back["laps"][1:] == [math.inf, -math.inf] and math.isnan(back["nested"]["x"])
    assert back["ok"] == 2.5


def test_a_file_of_the_old_encoding_with_bare_nan_is_still_read(tmp_path):
    path = tmp_path / "old.jsonl"
    path.write_text('{"e": NaN, "id": 0}\n')
    [record] = list(JsonLines(path))
    assert math.isnan(record["e"])


def test_a_garbled_line_names_the_file_and_the_line(tmp_path):
    path = tmp_path / "montecarlo.jsonl"
    path.write_text('{"id": 0, "status": "ok"}\n{"id": 1, "sta\x00tus": ok}\n{"id": 2, "status": "ok"}\n')
    with pytest.raises(DamagedStore, match=rf"^{path}:2: damaged line, not a JSON record"):
        list(JsonLines(path))
    path.write_text('{"id": 0}\n[1, 2]\n')
    with pytest.raises(DamagedStore, match=rf"^{path}:2: damaged line, a JSON list, not a record"):
        list(JsonLines(path))


def test_a_last_line_cut_by_a_kill_is_not_damage(tmp_path):
    path = tmp_path / "montecarlo.jsonl"
    path.write_text('{"id": 0}\n{"id": 1, "sta')
    assert [r["id"] for r in JsonLines(path)] == [0]


def _sample(i: int, status: str) -> dict:
    return {"id": i, "status": status, "deltas": {}, "result": None}


def test_a_repeated_sample_id_is_refused_unless_it_retries_a_failure(tmp_path):
    store = JsonLines(tmp_path / "montecarlo.jsonl")
    for record in (_sample(0, "ok"), _sample(1, "failed"), _sample(1, "ok"), _sample(2, "ok")):
        store.append(record)
    assert {i: r["status"] for i, r in read_samples(store).items()} == {0: "ok", 1: "ok", 2: "ok"}
    store.append(_sample(0, "ok"))  # a second study wrote sample 0 again
    with pytest.raises(DamagedStore, match=rf"^{store.path}:5: sample id 0 again \(first at line 1, which did not fail\)"):
        read_samples(store)


HOLDER = """
import sys, time
from harness.robustness.lock import study_lock
with study_lock(sys.argv[1]):
    print("locked", flush=True)
    time.sleep(60)
"""


def test_a_second_study_on_the_same_folder_is_refused_with_a_clear_message(tmp_path):
    out = tmp_path / "out"
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(FolderBusy, match=rf"another study is running on {out} \(pid {holder.pid} holds"):
            with study_lock(out):
                pass
        cli = subprocess.run([sys.executable, "-m", "harness.commands.cli", "robustness", "ranges", "--out", str(out),
                              "--workers", "1"], cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert cli.returncode == 2, cli.stdout + cli.stderr
        assert cli.stderr.strip().splitlines()[-1].startswith(
            f"omnimav robustness: error: another study is running on {out} (pid {holder.pid}")
        assert "dask:" not in cli.stdout  # refused before anything ran
    finally:
        holder.kill()
        holder.wait()
    with study_lock(out):  # the lock died with its process: no stale lock
        pass


def test_the_ssp_path_sent_to_the_cluster_is_absolute(monkeypatch):
    monkeypatch.chdir(ROOT)
    config = core.StudyConfig(ssp="dist/ClosedLoopNative.ssp").pinned()
    assert Path(config.ssp).is_absolute() and Path(config.ssp) == ROOT / "dist" / "ClosedLoopNative.ssp"
    assert config.ssp_digest == core.ssp_digest(str(ROOT / "dist" / "ClosedLoopNative.ssp"))


def test_the_same_sources_build_byte_identical_fmus_and_ssp(tmp_path):
    """PythonFMU writes the build time and a time-based GUID into every FMU, and the SSP archive
    recorded the time of its members: a rebuild changed the SSP's SHA-256, and a study pinned to it
    could not resume."""
    outputs = []
    for run in ("a", "b"):
        dest = tmp_path / run
        subprocess.run([sys.executable, "-m", "fmu_src.build.pythonfmu", str(dest), "--only", "OmniMavReference"], cwd=ROOT,
                       check=True, capture_output=True, timeout=300)
        outputs.append((dest / "OmniMavReference.fmu").read_bytes())
    assert outputs[0] == outputs[1]
    with zipfile.ZipFile(tmp_path / "a" / "OmniMavReference.fmu") as fmu:
        assert {info.date_time for info in fmu.infolist()} == {(1980, 1, 1, 0, 0, 0)}
        assert b"generationDateAndTime" not in fmu.read("modelDescription.xml")
    from harness.systems.ssp_build import CLOSED_LOOPS, build

    digests = []
    for run in ("c", "d"):
        os.utime(ROOT / "dist" / "OmniMavPlant.fmu")  # a rebuild that changed nothing: a new mtime
        digests.append(build(CLOSED_LOOPS[0], ROOT / "dist", tmp_path / run).read_bytes())
    assert digests[0] == digests[1]
