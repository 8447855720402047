"""Issue 15, item 1: the ``rotortrain response`` verb (text table, --json, --csv, --plot,
--compare) and its bad input (exit 2, one line, no traceback). Warm cost: about 2 s."""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

import rotortrain
from rotortrain.cli import main

TWO = """schema = 1
name = "two"
[[disk]]
id = "a"
inertia = 2.0
[[disk]]
id = "b"
inertia = 3.0
[[shaft]]
id = "s"
between = ["a", "b"]
stiffness = 1.0e4
damping = 5.0
"""


@pytest.fixture
def two(tmp_path):
    path = tmp_path / "two.toml"
    path.write_text(TWO)
    return str(path)


def closed_form(f, J1=2.0, J2=3.0, k=1.0e4, c=5.0):
    s = 1j * 2 * math.pi * np.asarray(f)
    z = k + c * s
    det = s ** 4 * J1 * J2 + s ** 2 * z * (J1 + J2)
    return (s ** 2 * J2 + z) / det, -z * s ** 2 * J2 / det


def run(capsys, argv):
    code = main(argv)
    out = capsys.readouterr()
    assert "Traceback" not in out.err
    return code, out.out, out.err


def test_text_table_with_units(two, capsys):
    code, out, _ = run(capsys, ["response", two, "--excite", "a=2", "--measure", "a,s",
                                "--freq", "1:31:4"])
    assert code == 0
    lines = out.splitlines()
    head = next(line for line in lines if line.lstrip().startswith("Hz"))
    assert "|a| [rad]" in head and "|s| [N m]" in head and "phase a [deg]" in head
    rows = [line.split() for line in lines[lines.index(head) + 1:]]
    Xa, Ts = closed_form([1.0, 11.0, 21.0, 31.0])
    got = np.array([[float(x) for x in r] for r in rows])
    assert np.allclose(got[:, 0], [1, 11, 21, 31])
    assert np.allclose(got[:, 1], 2 * np.abs(Xa), rtol=1e-6)       # 7 significant digits
    assert np.allclose(got[:, 4], np.degrees(np.angle(2 * Ts)), atol=2e-3)
    assert "excitation: a = 2 N m" in out


def test_json_csv_and_plot(two, tmp_path, capsys):
    png, table = str(tmp_path / "r.png"), str(tmp_path / "r.csv")
    code, out, err = run(capsys, ["response", two, "--excite", "a", "--excite", "b=0.5",
                                  "--measure", "b,s", "--freq", "0.5:40:9", "--json",
                                  "--csv", table, "--plot", png])
    assert code == 0
    data = json.loads(out)
    assert set(data) == {"model", "solver", "rpm", "excitation", "frequency_hz", "response",
                         "diagnostics"}
    assert data["excitation"] == {"a": 1.0, "b": 0.5}
    assert data["response"]["s"]["quantity"] == "torque" and data["response"]["s"]["unit"] == "N m"
    model = rotortrain.load(two)
    api = rotortrain.fem.response(model, {"a": 1.0, "b": 0.5}, ["b", "s"],
                                  np.linspace(0.5, 40, 9))
    got = np.array([complex(*v) for v in data["response"]["b"]["values"]])
    assert np.array_equal(got, api["b"])
    with open(table) as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:3] == ["frequency_hz", "b.re [rad]", "b.im [rad]"] and len(rows) == 10
    with open(png, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    assert f"wrote {png}" in err


def test_modal_damping_flag(tmp_path, capsys):
    path = tmp_path / "u.toml"
    path.write_text(TWO.replace("damping = 5.0\n", ""))
    code, out, _ = run(capsys, ["response", str(path), "--excite", "a", "--measure", "a",
                                "--freq", "1:30:3", "--modal-damping", "0.05", "--json"])
    assert code == 0
    data = json.loads(out)
    assert data["diagnostics"]["modal_damping"] == 0.05
    assert data["diagnostics"]["modes_superposed"] == 2


def test_compare_or_a_clear_error_when_tmm_has_no_response(two, capsys):
    argv = ["response", two, "--excite", "a", "--measure", "a,s", "--freq", "1:40:5",
            "--compare", "--json"]
    code, out, err = run(capsys, argv)
    if hasattr(rotortrain.tmm, "response"):
        assert code == 0
        cmp_ = json.loads(out)["diagnostics"]["compare"]
        assert cmp_["solvers"] == ["fem", "tmm"] and cmp_["max_relative_difference"] < 1e-9
    else:
        assert code == 2 and len(err.strip().splitlines()) == 1
        assert "not built in the tmm back-end" in err


@pytest.mark.parametrize("extra, words", [
    (["--excite", "zz", "--measure", "a", "--freq", "1:2:3"], "'zz' is not a disk"),
    (["--excite", "a", "--measure", "zz", "--freq", "1:2:3"], "'zz' is not a disk, shaft"),
    (["--excite", "s", "--measure", "a", "--freq", "1:2:3"], "is a shaft"),
    (["--excite", "a", "--measure", "a", "--freq", "0:2:3"], "no steady state at 0 Hz"),
    (["--excite", "a", "--measure", "a", "--freq", "5:1:3"], "reversed"),
    (["--excite", "a", "--measure", "a", "--freq", "1:1:3"], "empty or reversed"),
    (["--excite", "a", "--measure", "a", "--freq", "1:2"], "START:STOP:N"),
    (["--excite", "a=x", "--measure", "a", "--freq", "1:2:3"], "not a number"),
    (["--excite", "a", "--measure", "a", "--freq", "1:2:3", "--modal-damping", "0.02"],
     "shaft 's' has a damper"),
    (["--excite", "a", "--measure", "a", "--freq", "1:2:3", "--steps", "10"],
     "--steps is not used by the fem back-end"),
    (["--excite", "a", "--measure", "a", "--freq", "1:2:3", "--solver", "tmm",
      "--method", "rcs"], "--method is not used by the tmm back-end"),
])
def test_bad_input_exit_2_one_line(two, capsys, extra, words):
    code, _, err = run(capsys, ["response", two] + extra)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and words in err, err
