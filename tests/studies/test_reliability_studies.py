"""A real Ctrl-C (issue 8, item 6): SIGINT to a running ``omnimav robustness montecarlo``, then a
resume that computes only the samples not saved. test_robustness.py covers a killed worker, an
FMU error in one sample and a resume after an in-process interruption."""
from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from omnimav_fmu.params import PERTURBABLE

from fmu_support import ROOT

SAMPLES = 10


def _ids(path: Path) -> list[int]:
    ids = []
    for line in path.read_text().splitlines():
        try:
            ids.append(json.loads(line)["id"])
        except (json.JSONDecodeError, KeyError):
            pass  # a line cut off by the interrupt
    return ids


def test_ctrl_c_then_resume_recomputes_no_saved_sample(tmp_path):
    (tmp_path / "table1.csv").write_text("parameter,delta_minus,delta_plus\n"
                                         + "".join(f"{p},-0.02,0.02\n" for p in PERTURBABLE))
    args = [sys.executable, "-m", "harness.commands.cli", "robustness", "montecarlo", "--samples", str(SAMPLES), "--seed", "5",
            "--out", str(tmp_path), "--workers", "2", "--laps", "2", "--step", "0.02", "--quiet", "--no-replay"]
    samples = tmp_path / "montecarlo.jsonl"
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not (samples.is_file() and len(_ids(samples)) >= 2):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no sample saved within 120 s"
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)  # Ctrl-C
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode != 0, out  # interrupted, not finished
    saved = _ids(samples)
    assert 2 <= len(saved) < SAMPLES and len(set(saved)) == len(saved)
    before = samples.read_bytes()
    done = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    match = re.search(r"\((\d+) computed now, (\d+) loaded from", done.stdout)
    assert match, done.stdout
    assert (int(match.group(1)), int(match.group(2))) == (SAMPLES - len(saved), len(saved))
    assert samples.read_bytes().startswith(before.rsplit(b"\n", 1)[0])  # saved lines untouched
    ids = _ids(samples)
    assert sorted(ids) == list(range(SAMPLES))  # each sample once: none recomputed
