"""CLI: `modes --solver tmm`, the `roots` verb (table, JSON, plot), errors, lazy Numba."""
import json
import subprocess
import sys

import pytest

from rotortrain.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_modes_tmm_json_matches_fem_layout(capsys):
    code, out, _ = run(capsys, "modes", "wang_xia_2022", "--solver", "tmm", "--json")
    tmm = json.loads(out)
    _, out_f, _ = run(capsys, "modes", "wang_xia_2022", "--json")
    fem = json.loads(out_f)
    assert code == 0 and tmm["solver"] == "tmm" and len(tmm["modes"]) == len(fem["modes"])
    assert tmm["modes"][0].keys() == fem["modes"][0].keys()
    assert tmm["diagnostics"]["certificate_ok"] is True


def test_roots_table_and_plot(capsys, tmp_path):
    png = tmp_path / "det.png"
    code, out, err = run(capsys, "roots", "xv15_config1_drivetrain", "--plot", str(png))
    assert code == 0, err
    assert "laguerre" in out and "certificate: ok" in out and "poles [Hz]" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_roots_json_and_fmax(capsys):
    code, out, _ = run(capsys, "roots", "wang_xia_2022", "--fmax", "40", "--json")
    rep = json.loads(out)
    assert code == 0 and rep["fmax_hz"] == 40.0
    assert [r["frequency_hz"] < 40 for r in rep["diagnostics"]["roots"]] == [True] * 3
    assert all(r["expected"] == r["found"] for r in rep["diagnostics"]["roots"])


def test_roots_damped_model_lists_windings(capsys, model_file):
    path = model_file('schema = 1\nname = "d"\n[[disk]]\nid = "a"\ninertia = 1.0\n'
                      '[[disk]]\nid = "b"\ninertia = 2.0\ndamping = 1.5\n[[shaft]]\nid = "s"\n'
                      'between = ["a", "b"]\nstiffness = 1.0e4\ndamping = 2.0\n')
    code, out, _ = run(capsys, "roots", path)
    assert code == 0 and "winding" in out and "certificate: ok" in out


def test_roots_of_a_rotor_model(capsys):
    code, out, err = run(capsys, "roots", "leadlag_validation")
    assert code == 0, err
    assert "certificate: ok" in out and "poles [Hz]" in out


@pytest.mark.parametrize("argv", [["roots", "no_such_model"], ["roots", "wang_xia_2022", "--fmax", "-1"]])
def test_roots_errors_exit_2(capsys, argv):
    code, out, err = run(capsys, *argv)
    assert code == 2 and "rotortrain: error:" in err and "Traceback" not in err


def test_import_rotortrain_does_not_load_numba():
    code = ("import sys, rotortrain, rotortrain.cli; import rotortrain.tmm.modes; "
            "print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
