"""End-to-end: ``omnimav simulate`` on the FMUs and SSP files that build.sh made (in dist/)."""
from __future__ import annotations

import csv
import math
import re
import subprocess
import sys
import time
from pathlib import Path

import matplotlib.image
import pytest

from harness.cosim.results import read_csv
from harness.report.background_plots import draw_detached, error_file, figure_files, run_figures, wait_for_figures

from fmu_support import ROOT

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def omnimav(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """Run the CLI in a child process (its exit status is part of what is tested)."""
    return subprocess.run([sys.executable, "-m", "harness.commands.cli", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=600)


def read_rows(path: Path) -> tuple[list[str], list[dict[str, float]]]:
    with path.open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = [dict(zip(header, map(float, r))) for r in reader]
    return header, rows


def assert_png(path: Path) -> None:
    assert path.read_bytes()[:8] == PNG_SIGNATURE, path
    assert path.stat().st_size > 10_000, path
    image = matplotlib.image.imread(path)
    assert image.shape[0] >= 300 and image.shape[1] >= 300
    assert image.std() > 0.01  # not a blank canvas


@pytest.fixture(scope="module")
def sim1(tmp_path_factory) -> tuple[subprocess.CompletedProcess, Path]:
    assert (ROOT / "dist" / "ClosedLoop.ssp").is_file(), "run ./build.sh first"
    out = tmp_path_factory.mktemp("sim1")
    return omnimav("simulate", "sim1", "--step", "0.01", "--out", str(out)), out


def test_sim1_summary_and_exit_status(sim1) -> None:
    done, out = sim1
    assert done.returncode == 0, done.stderr
    for text in ("final pose error", "max pose error", "settling time", "thrust range", "wall time",
                 "real-time factor", str(out / "sim1.csv")):
        assert text in done.stdout


def test_sim1_csv_final_row(sim1) -> None:
    _, out = sim1
    header, rows = read_rows(out / "sim1.csv")
    assert header[0] == "time"
    assert {"plant.x", "plant.theta[2]", "controller.u_Ns", "controller.u_Nd", "reference.phi_ref_d4"} <= set(header)
    assert all(name.count(".") >= 1 for name in header[1:])
    assert len(rows) == 2001
    last = rows[-1]
    assert last["time"] == pytest.approx(20.0, abs=1e-12)
    assert abs(last["plant.x"] - 10.0) < 1e-3
    assert abs(last["plant.y"] - 8.0) < 1e-3
    assert abs(last["plant.phi"] - math.pi / 3) < 1e-3
    assert last["reference.x_ref"] == 10.0
    hover = 9.0 * 9.81 / 2  # m_tot g / N at the target equilibrium
    assert last["controller.f[1]"] == pytest.approx(hover, rel=1e-3)
    assert last["controller.u_Ns"] == pytest.approx(hover, rel=1e-3)


def test_sim1_figures(sim1) -> None:
    done, out = sim1
    wait_for_figures(out, "sim1")  # drawn by a detached process: the command did not wait for them
    assert "drawn by process" in done.stdout
    assert not error_file(out, "sim1").exists() and not list(out.glob(".sim1.figures-*"))  # no temporary left
    for kind in ("pose", "velocities", "inputs"):
        assert_png(out / f"sim1_{kind}.png")
    assert not (out / "sim1_path.png").exists()  # no path figure for a set-point


def test_sim1_summary_names_the_compiled_loop(sim1) -> None:
    done, _ = sim1
    assert "compiled loop)" in done.stdout  # a machine with a C compiler steps in C by default


@pytest.mark.parametrize("method", ["gauss-seidel", "jacobi"])
def test_loop_option_gives_the_same_csv_bit_for_bit(tmp_path: Path, method: str) -> None:
    csv = {}
    for loop in ("python", "compiled"):
        done = omnimav("simulate", "circle-attitude", "--loop", loop, "--method", method, "--step", "0.01",
                       "--stop", "4", "--set", "plant.m_b=5.1", "--no-plots", "--out", str(tmp_path / loop))
        assert done.returncode == 0, done.stderr
        assert f"{loop} loop)" in done.stdout
        csv[loop] = (tmp_path / loop / "circle-attitude.csv").read_bytes()
    assert csv["python"] == csv["compiled"] and len(csv["python"]) > 10_000


def test_circle_with_jacobi_set_and_ssp(tmp_path: Path) -> None:
    done = omnimav("simulate", "circle", "--method", "jacobi", "--step", "0.02", "--stop", "6",
                   "--ssp", str(ROOT / "dist" / "ClosedLoopServo.ssp"), "--set", "plant.m_b=5.1",
                   "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    header, rows = read_rows(tmp_path / "circle.csv")
    assert "controller.tau_a" in header and len(rows) == 301
    assert rows[-1]["time"] == pytest.approx(6.0)
    assert rows[-1]["reference.x_ref"] == pytest.approx(5.0 + math.cos(3.0), abs=1e-12)
    assert abs(rows[-1]["plant.x"] - rows[-1]["reference.x_ref"]) < 0.2
    wait_for_figures(tmp_path, "circle")
    for kind in ("pose", "velocities", "inputs", "path"):
        assert_png(tmp_path / f"circle_{kind}.png")


def test_figures_are_locked_until_drawn_and_appear_whole(sim1, tmp_path: Path) -> None:
    """The drawing process holds the lock from the moment draw_detached returns until the last
    figure is in place; a figure is never half-written (drawn aside, then renamed)."""
    import fcntl

    result = read_csv(sim1[1] / "sim1.csv")
    pid = draw_detached(run_figures(result, "again", tracking=True, title="again"), tmp_path, "again")
    assert isinstance(pid, int)
    with (tmp_path / ".again.figures.lock").open() as lock:
        with pytest.raises(BlockingIOError):
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)  # still drawing
        for path in figure_files(tmp_path, "again", True):
            assert not path.exists() or path.stat().st_size > 10_000
        wait_for_figures(tmp_path, "again")
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)  # free now
    for path in figure_files(tmp_path, "again", True):
        assert_png(path)
    wait_for_figures(tmp_path / "nothing-drawn-here", "again")  # returns at once


def test_the_drawing_holds_none_of_the_commands_locks(tmp_path: Path) -> None:
    """A study's folder lock (omnimav robustness montecarlo draws Fig. 4 detached) goes with the study."""
    from harness.robustness.lock import study_lock

    with study_lock(tmp_path):
        draw_detached(lambda folder: (time.sleep(1.0), [])[1], tmp_path, "slow")
    with study_lock(tmp_path):  # free although the drawing still runs
        pass
    wait_for_figures(tmp_path, "slow")


def test_a_failed_drawing_leaves_its_traceback(tmp_path: Path) -> None:
    def fails(folder: Path) -> list[Path]:
        raise ValueError("no data to draw")

    draw_detached(fails, tmp_path, "broken")
    wait_for_figures(tmp_path, "broken")
    assert "ValueError: no data to draw" in error_file(tmp_path, "broken").read_text()


def test_set_changes_the_run(tmp_path: Path) -> None:
    done = omnimav("simulate", "sim1", "--step", "0.02", "--set", "reference.x_target=3",
                   "--set", "reference.phi_target=0", "--out", str(tmp_path), "--no-plots")
    assert done.returncode == 0, done.stderr
    _, rows = read_rows(tmp_path / "sim1.csv")
    assert abs(rows[-1]["plant.x"] - 3.0) < 1e-3 and abs(rows[-1]["plant.phi"]) < 1e-3


@pytest.mark.parametrize("assignment, words", [
    ("plant.m_bb=5", ["plant.m_bb", "no variable 'm_bb'"]),
    ("robot.m_b=5", ["robot.m_b", "no component 'robot'"]),
    ("plant.m_b", ["COMPONENT.NAME=VALUE"]),
])
def test_bad_set_is_an_error_naming_it(tmp_path: Path, assignment: str, words: list[str]) -> None:
    done = omnimav("simulate", "sim1", "--set", assignment, "--out", str(tmp_path))
    assert done.returncode == 2
    for word in words:
        assert word in done.stderr
    assert not (tmp_path / "sim1.csv").exists()


def test_failed_run_exits_non_zero_and_keeps_the_rows(tmp_path: Path) -> None:
    done = omnimav("simulate", "sim1", "--step", "0.01", "--stop", "3", "--set", "plant.d_y=30",
                   "--through-singular", "--out", str(tmp_path))
    assert done.returncode == 1
    failed = re.search(r"run failed: FMU 'plant' returned Error from fmi2DoStep at t = (\S+) s", done.stderr)
    assert failed, done.stderr
    # the rows end at the failed step (after 1.22 s of singular D the two FMU sets' round-off
    # grows apart and they diverge at different times: 2.16 s PythonFMU, 2.61 s native)
    assert 2.0 < float(failed.group(1)) < 3.0
    _, rows = read_rows(tmp_path / "sim1.csv")
    assert rows[-1]["time"] == pytest.approx(float(failed.group(1)))


def test_help_starts_with_examples() -> None:
    done = omnimav("simulate", "--help")
    assert done.returncode == 0
    assert "Examples" in done.stdout and "omnimav simulate sim1" in done.stdout
