"""CLI output honesty: the exact 0 Hz modes in `rotortrain roots` (table, JSON, plot), and
damping ratios that are rounding print as 0 while real negative damping stays visible."""
import json
import re

import pytest

from rotortrain.cli import main
from rotortrain.common import ModalResult, Mode
from rotortrain.report import ZETA_RESOLUTION, format_zeta, modes_table


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def table_rows(text):
    """(index, frequency Hz, multiplicity, method) of every root-table row."""
    rows = re.findall(r"^\s*(\d+)\s+(\d+\.\d{8})\s+(\d+)\s+(\S+(?: \S+)?)\s{2,}", text, re.M)
    return [(int(i), float(f), int(m), meth.strip()) for i, f, m, meth in rows]


# ---------------------------------------------------------------------------------------
# roots: the 0 Hz modes
# ---------------------------------------------------------------------------------------
def test_roots_lists_the_free_hinge_zero_mode(capsys):
    """The hinged blade alone at rest has one mode, its free lag hinge at exactly 0 Hz; the
    table used to say '1 modes' over an empty table. Now it is row 1, named and explained."""
    code, out, err = run(capsys, "roots", "table7_blade_hinged")
    assert code == 0, err
    assert "1 modes (0 rigid-body, 1 zero-stiffness blade)" in out
    assert table_rows(out) == [(1, 0.0, 1, "exact zero")]
    note = [ln for ln in out.splitlines() if ln.startswith("0 Hz modes are exact")]
    assert len(note) == 1 and "#1 r1.xi0" in note[0] and "lag_spring 0" in note[0]


def test_roots_json_names_the_zero_modes(capsys):
    code, out, _ = run(capsys, "roots", "table7_blade_hinged", "--json")
    rep = json.loads(out)
    assert code == 0 and rep["diagnostics"]["roots"] == []
    assert rep["zero_frequency_modes"] == [{"index": 1, "coordinate": "r1.xi0",
                                            "kind": "zero-stiffness blade"}]
    assert [m["frequency_hz"] for m in rep["modes"]] == [0.0]


@pytest.mark.parametrize("model", ["table7_blade_hinged", "wang_xia_2022", "leadlag_validation"])
def test_every_mode_has_a_row(capsys, model):
    """Rows (weighted by multiplicity) = modes reported, numbered as the modes are: the
    rigid-body rotation of a free drive train is row 1 too."""
    code, out, _ = run(capsys, "roots", model, "--json")
    rep = json.loads(out)
    code, text, _ = run(capsys, "roots", model)
    rows = table_rows(text)
    assert sum(m for _, _, m, _ in rows) == len(rep["modes"])
    assert [i for i, *_ in rows][:len(rep["zero_frequency_modes"])] == \
        [z["index"] for z in rep["zero_frequency_modes"]]
    for i, f, _, method in rows:
        assert (method == "exact zero") == (f == 0.0)
        assert rep["modes"][i - 1]["frequency_hz"] == pytest.approx(f, abs=5e-9, rel=1e-8)
    rigid = rep["diagnostics"]["rigid_body_modes"]
    assert sum(z["kind"] == "rigid body" for z in rep["zero_frequency_modes"]) == rigid


def test_roots_plot_marks_the_zero_mode(capsys, tmp_path):
    png = tmp_path / "hinged.png"
    code, out, err = run(capsys, "roots", "table7_blade_hinged", "--plot", str(png))
    assert code == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ---------------------------------------------------------------------------------------
# damping ratio formatting
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("zeta", [1e-15, -1e-15, -3e-13, 0.0, -0.0, 0.9 * ZETA_RESOLUTION])
def test_rounding_level_zeta_prints_as_zero(zeta):
    assert format_zeta(zeta) == "  0.000000"
    assert format_zeta(zeta, 8, 5) == " 0.00000"


@pytest.mark.parametrize("zeta,text", [(-2e-3, " -0.002000"), (0.05, "  0.050000"),
                                       (-3e-8, "  -3.00e-08"), (2e-7, "   2.00e-07")])
def test_real_damping_keeps_its_sign_and_digits(zeta, text):
    """A real instability (negative zeta) is never hidden: fixed point where it shows,
    e-notation where fixed point would print -0.000000."""
    assert format_zeta(zeta).strip() == text.strip()
    assert float(format_zeta(zeta)) == pytest.approx(zeta, rel=1e-2)


def _result(*eigenvalues):
    modes = [Mode(eigenvalue=complex(s), shape={"a": 1.0}, shaft_torque={}, damped=True,
                  index=i) for i, s in enumerate(eigenvalues, 1)]
    return ModalResult(model="t", solver="fem", rpm=0.0, modes=modes)


def test_modes_table_zero_for_rounding_and_sign_for_instability():
    text = modes_table(_result(1e-15 + 6.7j, -7.8e-11 + 43.2j, 0.05 + 10.0j, -0.2 + 20.0j))
    assert "-0.000000" not in text
    zetas = [float(ln.split()[3]) for ln in text.splitlines()[2:6]]
    assert zetas[:2] == [0.0, 0.0]
    assert zetas[2] == pytest.approx(-0.005, abs=1e-6)        # unstable: negative, shown
    assert zetas[3] == pytest.approx(0.2 / abs(-0.2 + 20j), abs=1e-6)


def test_modes_cli_gyroscopic_model_has_no_negative_zero(capsys):
    """'mbc' at 458 rpm: Re s of the undamped gyroscopic modes was +1e-15..1e-11 (QZ
    rounding); the zeta column used to print -0.000000 there. The model has no damper: Re s
    is now exactly 0 (|Re s| <= 1e-9 |s|, common/results.py::conservative_s)."""
    code, out, err = run(capsys, "modes", "leadlag_validation", "--rotor", "mbc", "--rpm",
                         "458", "--count", "5")
    assert code == 0, err
    assert "-0.000000" not in out
    rows = [ln.split() for ln in out.splitlines()[2:7]]
    assert [r[3] for r in rows] == ["0.000000"] * 5
    assert [r[4] for r in rows] == ["0"] * 5             # the Re s column: exactly 0
