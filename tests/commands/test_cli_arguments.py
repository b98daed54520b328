"""Every bad argument, value or file of ``omnimav simulate`` is a one-line usage error (exit 2)
naming it, found before the run (issue 15); an SSP input connected to nothing and given no value
is a warning naming it, an error with ``--strict``."""
from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from harness.commands.cli import main
from harness.cosim.options import MAX_STEPS
from harness.cosim.ssp import write_ssp
from harness.systems.ssp_build import CLOSED_LOOPS, closed_loop_connections, closed_loop_values

from fmu_support import ROOT

SSP = ROOT / "dist" / "ClosedLoopNative.ssp"


def simulate(capsys, *args: str) -> tuple[int, str, str]:
    """``omnimav simulate sim1 ARGS`` in this process: (exit status, stdout, stderr)."""
    try:
        code = main(["simulate", "sim1", "--no-plots", *args])
    except SystemExit as exc:  # argparse's own usage errors
        code = int(exc.code)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("args, message", [
    (["--set", "plant.m_b=abc"], "invalid start values: 'plant.m_b' = 'abc': a Real takes a finite number"),
    (["--set", "plant.m_b=nan"], "invalid start values: 'plant.m_b' = nan: a Real takes a finite number"),
    (["--set", "reference.mode=1.5"], "invalid start values: 'reference.mode' = 1.5: an Integer takes a whole number"),
    (["--set", "plant.nope=1"],
     "invalid start values: 'plant.nope': OmniMavPlantNative.fmu has no variable 'nope'"),
    (["--set", "nonsense"], "expected COMPONENT.NAME=VALUE, got 'nonsense'"),
    (["--step", "1e-300"], f"step_size (1e-300) gives 2e+301 steps over 20.0 s; at most {MAX_STEPS} are allowed"),
    (["--step", "5e-324"], f"steps over 20.0 s; at most {MAX_STEPS} are allowed"),
    (["--step", "30"], "step_size (30.0) is longer than the run (stop_time - start_time = 20.0)"),
    (["--step", "-1"], "step_size must be > 0, got -1.0"),
    (["--stop", "nan"], "stop_time must be finite, got nan"),
])
def test_a_bad_value_is_a_one_line_usage_error_naming_it(capsys, tmp_path, args, message):
    code, out, err = simulate(capsys, "--out", str(tmp_path), *args)
    assert code == 2
    assert err.strip().count("\n") == 0 and "Traceback" not in err, err
    assert err.startswith("omnimav simulate: error: ") and message in err, err
    assert out == "" and list(tmp_path.iterdir()) == []  # refused before the run


def _damaged(tmp_path: Path, how: str) -> Path:
    data = SSP.read_bytes()
    path = tmp_path / f"{how}.ssp"
    if how == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif how == "altered":  # one byte inside the compressed SystemStructure.ssd: its CRC fails
        with zipfile.ZipFile(SSP) as archive:
            info = archive.getinfo("SystemStructure.ssd")
        at = info.header_offset + 30 + len(info.filename) + len(info.extra) + info.compress_size // 2
        path.write_bytes(data[:at] + bytes([data[at] ^ 0xFF]) + data[at + 1:])
    else:
        path.write_text("not an archive\n")
    return path


@pytest.mark.parametrize("how", ["truncated", "altered", "text"])
def test_a_damaged_ssp_is_a_one_line_error_naming_the_file(capsys, tmp_path, how):
    path = _damaged(tmp_path, how)
    code, out, err = simulate(capsys, "--ssp", str(path), "--out", str(tmp_path / "out"))
    assert code == 2 and out == ""
    assert err.strip().count("\n") == 0 and "Traceback" not in err, err
    assert err.startswith(f"omnimav simulate: error: {path} is not a readable SSP archive"), err


def test_an_out_that_is_a_file_is_refused_before_the_run(capsys, tmp_path):
    target = tmp_path / "results"
    target.write_text("a file")
    code, out, err = simulate(capsys, "--out", str(target), "--stop", "0.1")
    assert code == 2 and out == ""
    assert err.strip() == f"omnimav simulate: error: --out {target} is a file, not a folder"


def test_an_unconnected_input_is_a_warning_naming_it_and_an_error_with_strict(capsys, tmp_path):
    spec = next(s for s in CLOSED_LOOPS if s.name == "ClosedLoopNative")
    fmus = spec.fmus(ROOT / "dist")
    connections = [c for c in closed_loop_connections(fmus) if (c.end_component, c.end_variable) != ("plant", "u_Nd")]
    path = write_ssp(tmp_path / "open.ssp", "open", fmus, connections, closed_loop_values(spec, "sim1"), "sim1", {},
                     stop_time=20.0, step_size=0.01)
    code, out, err = simulate(capsys, "--ssp", str(path), "--out", str(tmp_path / "out"), "--stop", "0.05")
    assert code == 0, err
    assert ("omnimav simulate: warning: input plant.u_Nd is connected to nothing and given no value: it stays at the "
            "FMU's start value") in err
    assert err.count("warning: input") == 1  # the disturbance inputs have their value in the SSP
    code, out, err = simulate(capsys, "--ssp", str(path), "--out", str(tmp_path / "strict"), "--strict")
    assert code == 2 and out == ""
    assert err.strip() == "omnimav simulate: error: input plant.u_Nd is connected to nothing and given no value (--strict)"


def test_the_closed_loops_of_dist_have_no_open_input(capsys, tmp_path):
    code, out, err = simulate(capsys, "--out", str(tmp_path), "--stop", "0.05", "--strict")
    assert code == 0, err
    assert "warning" not in err
