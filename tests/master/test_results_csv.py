"""``Result.to_csv`` writes every recorded double exactly: read back, the same floats, bit for bit."""
from __future__ import annotations

import math

import numpy as np

from harness.cosim.results import Result, csv_rows, read_csv


def _awkward_values(rng: np.random.Generator, rows: int, columns: int) -> np.ndarray:
    """Random doubles over many magnitudes, with the values float printers get wrong most."""
    values = rng.standard_normal((rows, columns)) * 10.0 ** rng.integers(-30, 30, (rows, columns))
    special = [0.0, -0.0, 0.1, 1e-5, 1e-4, 1e16, 1e17, 123456789012345678.0, 5e-324, 2.2250738585072014e-308,
               1.7976931348623157e308, -2.5, 1 / 3, 44.14500000000015]
    values.flat[: len(special)] = special
    return values


def _digits(number: str) -> str:
    """The significant digits of a decimal number's text (no sign, point, exponent or outer zeros)."""
    return number.lower().split("e")[0].lstrip("-").replace(".", "").strip("0")


def test_read_back_equals_the_recorded_floats(tmp_path):
    rng = np.random.default_rng(7)
    result = Result(["plant.x", "plant.theta[1]", "controller.u_Ns"], np.linspace(0.0, 2.0, 2001),
                    _awkward_values(rng, 2001, 3))
    back = read_csv(result.to_csv(tmp_path / "run.csv"))
    assert back.columns == result.columns
    assert back.time.tobytes() == result.time.tobytes() and back.values.tobytes() == result.values.tobytes()
    text = (tmp_path / "run.csv").read_bytes()
    assert text.startswith(b"time,plant.x,plant.theta[1],controller.u_Ns\r\n") and text.endswith(b"\r\n")
    for line in text.decode().splitlines()[1:200]:  # the shortest digits, as Python's repr finds them
        for field in line.split(","):
            assert _digits(field) == _digits(repr(float(field))), field


def test_rows_with_nan_or_infinity_are_written_exactly_too(tmp_path):
    values = np.arange(12.0).reshape(6, 2) / 7
    values[2, 1], values[3, 0], values[5, 1] = math.nan, math.inf, -math.inf
    result = Result(["a", "b"], np.arange(6) * 0.1, values)
    back = read_csv(result.to_csv(tmp_path / "bad.csv"))
    np.testing.assert_array_equal(back.values, values)  # NaN where NaN
    assert back.values[~np.isnan(values)].tobytes() == values[~np.isnan(values)].tobytes()
    assert csv_rows(np.empty((0, 3))) == b""
    assert csv_rows(np.array([[0.5, -0.0]])) == b"0.5,-0.0\r\n"
