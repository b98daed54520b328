"""Every ``bash`` and ``python`` block of docs/guide.md runs, exactly as written, as from the repo root.

The blocks run in a scratch copy of the repository root: a temporary folder with links to the
repository's ``.venv``, ``dist`` and ``docs`` (and ``PYTHONPATH`` at the repository, as ``python -c``
run in the root would have it), so the relative paths of the guide resolve as they do for a user
while what the guide writes under ``results/guide/`` stays out of the work tree. Blocks run in
document order (later ones read files earlier ones wrote), each in its own process group with a
timeout; whatever a block leaves running (the guide's stand-in Dask cluster) is ended with its
group. A block passes when it exits 0 and prints no Python traceback; the python blocks check
their own results with asserts.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from fmu_support import FMU_NAMES, ROOT, fmu_path
from harness.systems.scenarios import SCENARIO_NAMES
from omnimav_fmu import VehicleParams

GUIDE = ROOT / "docs" / "guide.md"
README = ROOT / "README.md"

#: What the scratch root links to in the repository.
LINKED = (".venv", "dist", "docs")

#: Per-block timeout [s]; the Dask block starts a scheduler and workers.
TIMEOUT = 60.0
TIMEOUT_DASK = 150.0

_FENCE = re.compile(r"^```(\w*)\s*$")


@dataclass(frozen=True)
class Block:
    """One fenced code block of the guide."""

    language: str
    code: str
    line: int

    @property
    def name(self) -> str:
        first = next((ln for ln in self.code.splitlines() if ln.strip() and not ln.startswith("#")), "")
        return f"L{self.line}-{self.language}-{first[:40]}"


def blocks(text: str) -> list[Block]:
    """Every fenced block of a Markdown text, with its language and first line number.

    Raises
    ------
    ValueError
        If a fence is not closed.
    """
    found: list[Block] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if m:
            start = i
            i += 1
            body = []
            while i < len(lines) and lines[i].rstrip() != "```":
                body.append(lines[i])
                i += 1
            if i == len(lines):
                raise ValueError(f"unclosed code block at line {start + 1}")
            found.append(Block(m.group(1), "\n".join(body) + "\n", start + 1))
        i += 1
    return found


GUIDE_BLOCKS = blocks(GUIDE.read_text(encoding="utf-8"))
RUNNABLE = [b for b in GUIDE_BLOCKS if b.language in ("bash", "python")]


def test_guide_has_only_runnable_blocks_and_covers_every_scenario() -> None:
    assert [b.language for b in GUIDE_BLOCKS if b not in RUNNABLE] == [], "every code block must be bash or python"
    bash = "\n".join(b.code for b in RUNNABLE if b.language == "bash")
    for name in SCENARIO_NAMES:
        assert re.search(rf"omnimav simulate {re.escape(name)}\s", bash), f"the guide does not run {name}"
    for needed in ("omnimav animate", "--scheduler", "fmpy simulate", "omnimav docs --check"):
        assert needed in bash
    python = "\n".join(b.code for b in RUNNABLE if b.language == "python")
    for needed in ("FMU2Slave", "simulate_fmu", "libcosimpy", "dist/ClosedLoop.ssp"):
        assert needed in python


def test_readme_links_the_guide_and_keeps_its_two_commands() -> None:
    readme = README.read_text(encoding="utf-8")
    assert "](docs/guide.md)" in readme
    assert "./build.sh && .venv/bin/omnimav simulate sim1" in readme
    assert "./build.sh && .venv/bin/python -m pytest" in readme


def test_parameter_table_matches_the_library() -> None:
    text = GUIDE.read_text(encoding="utf-8")
    table = text.split("<!-- parameters:", 1)[1].split("\n\n", 1)[0]
    rows = re.findall(r"^\| `(\w+)` \| ([0-9.eE+-]+) \|", table, flags=re.M)
    nominal = VehicleParams()
    assert {name for name, _ in rows} == {"a", "b", "c", "m_p", "m_b", "b_f", "I_p", "I_b", "a11", "g"}
    for name, value in rows:
        assert float(value) == getattr(nominal, name), name


@dataclass
class GuideRun:
    """The scratch root the blocks run in, and each block's run time [s]."""

    root: Path
    times: dict[str, float]


@pytest.fixture(scope="module")
def guide_run(tmp_path_factory) -> GuideRun:
    """The built FMUs and a scratch root linking to the repository's .venv, dist and docs."""
    assert all(fmu_path(name).is_file() for name in FMU_NAMES)
    root = tmp_path_factory.mktemp("guide_root")
    for name in LINKED:
        (root / name).symlink_to(ROOT / name, target_is_directory=True)
    run = GuideRun(root, {})
    yield run
    print(f"\nguide blocks: {len(run.times)} run in {sum(run.times.values()):.1f} s: "
          + ", ".join(f"{k.split('-', 1)[0]} {v:.1f} s" for k, v in run.times.items()))


def _interpreter() -> str:
    venv = ROOT / ".venv" / "bin" / "python"
    return str(venv) if venv.is_file() else sys.executable


def _run(block: Block, root: Path, timeout: float) -> subprocess.CompletedProcess:
    command = (["bash", "-e", "-o", "pipefail", "-c", block.code] if block.language == "bash"
               else [_interpreter(), "-c", block.code])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH", "")) if p)
    proc = subprocess.Popen(command, cwd=root, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, stdin=subprocess.DEVNULL)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f"guide block at line {block.line} took more than {timeout:g} s\n{out[-3000:]}\n{err[-3000:]}")
    finally:
        try:
            os.killpg(proc.pid, signal.SIGTERM)  # anything the block left running in its group
        except ProcessLookupError:
            pass
    return subprocess.CompletedProcess(command, proc.returncode, out, err)


@pytest.mark.parametrize("block", RUNNABLE, ids=lambda b: b.name)
def test_guide_block_runs(block: Block, guide_run: GuideRun) -> None:
    timeout = TIMEOUT_DASK if "--scheduler" in block.code else TIMEOUT
    start = time.perf_counter()
    done = _run(block, guide_run.root, timeout)
    guide_run.times[block.name] = time.perf_counter() - start
    report = f"guide block at line {block.line} ({block.language}):\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    assert done.returncode == 0, report
    assert "Traceback" not in done.stdout + done.stderr, report


def test_guide_outputs_exist(guide_run: GuideRun) -> None:
    """What the guide's commands say they write (runs after the blocks: same module, later)."""
    if len(guide_run.times) < len(RUNNABLE):
        pytest.skip("not every guide block ran in this session")
    output = guide_run.root / "results" / "guide"
    for name in SCENARIO_NAMES:
        assert (output / f"{name}.csv").is_file()
    assert (output / "anim" / "sim1.gif").read_bytes()[:6] == b"GIF89a"
    assert (output / "plant-hover.csv").is_file() and (output / "circle-2s.csv").is_file()
    assert (output / "robustness" / "table1.csv").is_file()
