"""README figures that no other test enforced (issue #14; the claim -> test map is
docs/claims.md): the `rotortrain roots` example and the diagnostics table of the TMM section,
the Campbell refinement to 1e-9 rpm, the memory per sweep point and the CLI grid limit."""
import re
from pathlib import Path

import numpy as np
import pytest

import rotortrain
from rotortrain.cli import main

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def roots_example():
    """The README's `rotortrain roots wang_xia_2022` output block (the lines after `$ ...`)."""
    block = re.search(r"```text\n\$ rotortrain roots wang_xia_2022[^\n]*\n(.*?)```", README,
                      flags=re.S)
    assert block, "the roots example is gone from the README"
    return block.group(1).splitlines()


def residual_matches(printed: str, value: float) -> bool:
    """A rounding-level residual as the README prints it: both it and the computed value
    within the 1e-13 that tests/test_diagnostics.py holds every TMM shape to, and within a
    factor 10 of each other. Its digits depend on the host's floating-point path (Numba
    compiles for the CPU it runs on), so they are not compared character for character."""
    shown = float(printed)
    return shown <= 1e-13 and value <= 1e-13 and 0.1 <= value / shown <= 10.0


def test_roots_example_is_what_the_cli_prints(capsys):
    """Every line of the README's example, character for character, except the figure of
    the certificate's 'max relative residual 1.3e-16' line (see residual_matches)."""
    assert main(["roots", "wang_xia_2022"]) == 0
    out = capsys.readouterr().out.splitlines()
    readme = roots_example()
    assert len(out) == len(readme)
    (row,) = [i for i, line in enumerate(readme) if "max relative residual" in line]
    head = readme[row].rsplit(" ", 1)[0]
    assert out[row].rsplit(" ", 1)[0] == head
    assert residual_matches(readme[row].rsplit(" ", 1)[1], float(out[row].rsplit(" ", 1)[1]))
    assert out[:row] + out[row + 1:] == readme[:row] + readme[row + 1:]


def diagnostics_table():
    """{model: (modes, evaluations, per root, brackets, poles rejected, cancelled roots,
    certificate, max residual as printed)} from the README's table of `rotortrain roots
    MODEL` at rest."""
    rows = {}
    for line in README.splitlines():
        m = re.match(r"\| (\w+) \| (\d+) \| (\d+) \(([\d.]+)\) \| (\d+) \| (\d+) \| (\d+) \| "
                     r"(\w+) \| ([^| ]+) \|$", line)
        if m:
            g = m.groups()
            rows[g[0]] = (int(g[1]), int(g[2]), float(g[3]), int(g[4]), int(g[5]), int(g[6]),
                          g[7], g[8])
    return rows


def test_roots_diagnostics_table_is_what_the_tmm_reports():
    """Modes, function evaluations (per root, to the printed decimal), brackets, poles
    rejected, cancelled roots, the certificate and the max residual (see residual_matches) of
    every bundled model at rest."""
    table = diagnostics_table()
    assert set(table) == {"wang_xia_2022", "xv15_config2_drivetrain", "xv15_config1_drivetrain",
                          "leadlag_validation", "xv15_config2", "xv15_config1"}
    for name, (modes, evals, per_root, brackets, poles, cancelled, cert, resid) in \
            table.items():
        res = rotortrain.tmm.modes(rotortrain.load(name))
        d = res.diagnostics
        assert len(res) == modes, name
        assert d["function_evaluations"] == evals, name
        assert round(d["evaluations_per_root"], 1) == per_root, name
        assert (d["brackets"], d["poles_rejected"], d["cancelled_roots"]) == \
            (brackets, poles, cancelled), name
        assert cert == ("ok" if d["certificate_ok"] else "FAILED"), name
        assert residual_matches(resid, d["max_relative_residual"]), \
            (name, d["max_relative_residual"])


@pytest.mark.parametrize("solver", ["fem", "tmm"])
def test_campbell_critical_speeds_are_refined_to_1e_9_rpm(solver):
    """README: 'refined by Brent to 1e-9 rpm'. On a rotor model, whose frequencies move with
    the speed, the error of each critical speed is its residual f_k(rpm) - n rpm / 60 over
    the slope of that function (central difference, h = 1e-3 rpm). Measured ~1e-11 rpm."""
    from rotortrain.campbell import campbell

    model = rotortrain.load("leadlag_validation")
    solve = getattr(rotortrain, solver).modes
    res = campbell(model, np.linspace(0.0, 600.0, 7), solver=solver, harmonics=4, count=3)
    assert len(res.crossings) >= 2
    for c in res.crossings:
        def g(r):
            f = [m.frequency_hz for m in solve(model, rpm=r, count=3).modes]
            return min(f, key=lambda x: abs(x - c.frequency_hz)) - c.harmonic * r / 60.0
        slope = (g(c.rpm + 1e-3) - g(c.rpm - 1e-3)) / 2e-3
        assert abs(g(c.rpm) / slope) <= 1e-9, (c.mode, c.harmonic, c.rpm)


def test_sweep_memory_per_point():
    """README: '16 B x modes x (coordinates + shafts) per point, 3.3 kB for xv15_config2
    (11 x (11 + 8))' -- the shapes and shaft torques the result holds."""
    from rotortrain.sweep import sweep

    res = sweep(rotortrain.load("xv15_config2"), [0.0, 565.0])
    assert res.shapes.shape == (2, 11, 11) and res.shaft_torque.shape == (2, 11, 8)
    assert (res.shapes.nbytes + res.shaft_torque.nbytes) / 2 == 16 * 11 * (11 + 8) == 3344


def test_cli_grids_stop_at_1e5_points():
    """README: 'the CLI's grids stop at 10^5 points'."""
    from rotortrain.common import RotortrainError
    from rotortrain.sweep import parse_grid

    assert len(parse_grid("0:600:100000")) == 100_000
    with pytest.raises(RotortrainError, match="at most 100000 points"):
        parse_grid("0:600:100001")


def test_quick_start_comment_is_what_fem_modes_gives():
    """The quick-start's `# Hz: 0, 3.675, 6.577, 34.62` comment, each value at its printed
    digits (half a unit of the last one)."""
    line = re.search(r"print\(result\.frequencies_hz\)\s+# Hz: ([^\n]+)", README)
    assert line, "the quick-start frequency comment is gone from the README"
    printed = [p.strip() for p in line.group(1).split(",")]
    got = rotortrain.fem.modes(rotortrain.load("wang_xia_2022"), count=4).frequencies_hz
    assert len(got) == len(printed)
    for text, value in zip(printed, got):
        decimals = len(text.split(".")[1]) if "." in text else 0
        assert abs(value - float(text)) <= 0.5 * 10.0 ** -decimals, (text, value)
