"""Readable text, nothing misleading (issue #17 items 4-7): labelled diagnostics, Re s exactly
0 on models without dampers, no negative zero anywhere, sensitivity without the zero damping
rows, the validate summary (speed ratios, hand-computed), `roots --rpm` at speed, and the
verb's own usage on a bad flag."""
import json
import math
import pathlib
import re

import numpy as np
import pytest

import rotortrain
import rotortrain.models
from conftest import toml_model
from rotortrain.cli import main
from rotortrain.common.results import ROUND_OFF_ZETA, conservative_s
from rotortrain.models import bundled_names, load_bundled

# '-0', '-0.0', '-0.000000', '-0.00e+00' (a negative zero in any format), not '-0.5'
NEG_ZERO = re.compile(r"(?<![\w.])-0(?:\.0*)?(?:e[+-]?\d+)?(?![\d.])")


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def negative_zeros(obj, path=""):
    """Paths of every float -0.0 in a JSON object."""
    if isinstance(obj, dict):
        return [p for k, v in obj.items() for p in negative_zeros(v, f"{path}/{k}")]
    if isinstance(obj, list):
        return [p for i, v in enumerate(obj) for p in negative_zeros(v, f"{path}[{i}]")]
    if isinstance(obj, float) and obj == 0.0 and math.copysign(1.0, obj) < 0:
        return [path]
    return []


# --- item 4: diagnostics as labelled lines --------------------------------------------
def test_fem_diagnostics_are_labelled_lines(capsys):
    code, out, _ = run(capsys, "modes", "xv15_config1", "--rpm", "458", "--rotor", "mbc")
    assert code == 0
    tail = out.splitlines()[out.splitlines().index("diagnostics:"):]
    assert tail == ["diagnostics:", "  method: mcs", "  rotor: mbc", "  blades: rigid",
                    "  degrees of freedom: 13", "  constraints: 0", "  rigid-body modes: 1",
                    "  first-order form: yes", "  eigen-solver: QZ, first-order form",
                    tail[9], "  modes computed: 13"]
    assert re.fullmatch(r"  max relative residual: \d\.\de-1[5-7]", tail[9])


def test_tmm_diagnostics_have_no_python_repr(capsys):
    code, out, _ = run(capsys, "modes", "wang_xia_2022", "--solver", "tmm")
    assert code == 0
    for token in ("{", "[{", "'", "True", "False", "None"):
        assert token not in out, token
    lines = out.splitlines()
    assert "  roots: 6, every one certified (expected = found) (each: --json)" in lines
    assert "  certificate: ok" in lines
    assert "  search range [Hz]: 0.225737 .. 37648.3" in lines
    assert ("  conditioning: stiffness ratio 39.5, inertia ratio 2.75e+04, frequency ratio "
            "35.9, min relative gap 0.139") in lines


# --- item 4: Re s exactly 0 without dampers, kept with them ---------------------------
def test_conservative_s_rule():
    w = 100.0
    s = np.array([0j, complex(-1e-12 * w, w), complex(-ROUND_OFF_ZETA * w, w),
                  complex(-2 * ROUND_OFF_ZETA * w, w), complex(-5.0, 0.0), complex(-0.0, -0.0)])
    out = conservative_s(s)
    assert out.real.tolist()[:3] == [0.0, 0.0, 0.0] and out.imag.tolist()[1:4] == [w, w, w]
    assert out[3] == s[3] and out[4] == -5.0          # real damping / a divergence root: kept
    assert all(math.copysign(1.0, x) > 0 for x in (out.real[5], out.imag[5]))


def test_undamped_gyroscopic_re_s_is_exactly_zero():
    """The first-order (QZ) 'mbc' solve at speed left Re s = -6.1e-12 on mode 12 of
    xv15_config1 at 458 rpm (|Re s| / |s| 7e-15); the model has no damper: now exactly 0,
    in the arrays and the JSON, while Im s is the TMM's to 1e-12."""
    model = rotortrain.load("xv15_config1")
    fem = rotortrain.fem.modes(model, rpm=458, rotor="mbc")
    assert fem.diagnostics["first_order"] and fem.damped.any()
    assert np.all(fem.s.real == 0.0) and np.all(fem.damping_ratios == 0.0)
    assert all(m["eigenvalue"][0] == 0.0 for m in fem.to_dict()["modes"])
    tmm = rotortrain.tmm.modes(model, rpm=458, rotor="mbc")
    assert np.all(tmm.s.real == 0.0)
    np.testing.assert_allclose(fem.s.imag, tmm.s.imag, rtol=1e-9, atol=1e-12)


def test_damped_model_keeps_its_re_s():
    """A lag damper giving zeta ~ 1e-5 (above ROUND_OFF_ZETA): Re s < 0 kept in both."""
    from rotortrain.common import loads

    path = pathlib.Path(rotortrain.models.__file__).parent / "leadlag_validation.toml"
    model = loads(path.read_text().replace("lag_damper = 0.0", "lag_damper = 5.0"))
    assert model.damped
    for backend in (rotortrain.fem, rotortrain.tmm):
        r = backend.modes(model, rpm=200, rotor="mbc")
        elastic = ~r.rigid_body
        assert np.all(r.s.real[elastic] < 0) and np.all(r.damping_ratios[elastic] > 1e-8)


# --- item 4: no negative zero in text, JSON or CSV of every bundled model --------------
@pytest.mark.parametrize("name", bundled_names())
def test_no_negative_zero_in_modes_output(capsys, name):
    model = load_bundled(name)
    reps = ([],) if not model.rotors else (["--rotor", "collective"], ["--rotor", "mbc"]) \
        if all(r.blades > 1 for r in model.rotors) else (["--rotor", "collective"],)
    for solver in ("fem", "tmm"):
        for rpm in ("0", "565"):
            for rep in reps:
                argv = ["modes", name, "--solver", solver, "--rpm", rpm, *rep]
                code, text, err = run(capsys, *argv)
                assert code == 0, err
                assert not NEG_ZERO.search(text), (argv, NEG_ZERO.search(text).group())
                code, out, err = run(capsys, *argv, "--json")
                assert negative_zeros(json.loads(out)) == [], argv
    code, text, _ = run(capsys, "roots", name)
    assert code == 0 and not NEG_ZERO.search(text)
    code, out, _ = run(capsys, "roots", name, "--json")
    assert code == 0 and negative_zeros(json.loads(out)) == []


def test_no_negative_zero_in_sensitivity_and_campbell(capsys):
    code, text, _ = run(capsys, "sensitivity", "xv15_config1", "--params", "damping,c_xi")
    assert code == 0 and not NEG_ZERO.search(text)
    code, out, _ = run(capsys, "sensitivity", "xv15_config1", "--json")
    assert code == 0 and negative_zeros(json.loads(out)) == []
    from rotortrain.campbell import campbell

    result = campbell(load_bundled("xv15_config1"), np.linspace(0, 600, 4))
    assert negative_zeros(json.loads(json.dumps(result.to_dict()))) == []     # the CLI JSON
    assert not NEG_ZERO.search(result.sweep.to_csv())


# --- item 5: sensitivity without dampers ---------------------------------------------
def test_sensitivity_hides_zero_damping_rows_by_default(capsys):
    code, out, _ = run(capsys, "sensitivity", "xv15_config1")
    assert code == 0
    assert ".damping" not in out and ".c_xi " not in out
    assert "damping parameters on these real modes" not in out
    model = load_bundled("xv15_config1")
    hidden = len(model.disks) + len(model.shafts) + len(model.rotors)       # 7 + 6 + 2
    assert out.splitlines()[-1] == (
        f"{hidden} damping parameter(s) not shown: the model has no dampers (d lambda/dp = 0; "
        "--params c_xi,damping lists them, with ds/dp)")
    code, out, _ = run(capsys, "sensitivity", "xv15_config1", "--params", "damping")
    rows = [ln.split()[0] for ln in out.splitlines() if ln.startswith(("E.", "KE."))]
    assert code == 0 and rows == ["E.damping", "KE.damping", "E.damping", "KE.damping"]
    assert "damping parameters on these real modes" in out


def test_sensitivity_json_keeps_every_parameter(capsys):
    """The JSON is the public contract (and the goldens): every default parameter stays."""
    code, out, _ = run(capsys, "sensitivity", "wang_xia_2022", "--json")
    keys = json.loads(out)["modes"][1]["sensitivity"]
    assert code == 0 and "d1.damping" in keys and "s1.damping" in keys


def test_damped_model_lists_damping_rows(capsys, model_file):
    path = model_file(toml_model("""
        [[disk]]
        id = "a"
        inertia = 1.0
        [[disk]]
        id = "b"
        inertia = 2.0
        [[shaft]]
        id = "s"
        between = ["a", "b"]
        stiffness = 100.0
        damping = 0.5
        """))
    code, out, _ = run(capsys, "sensitivity", path)
    assert code == 0 and "s.damping" in out and "not shown" not in out


# --- item 6: validate summary ---------------------------------------------------------
def test_validate_summary_of_a_geared_model(capsys):
    """wang_xia_2022 (seed Table 5): d3 = 51/22 d2, d7 = 53/11 d2, d9 = 450/53 d8 = 450/11,
    computed by hand: 2.31818, 4.81818, 40.9091."""
    code, out, _ = run(capsys, "validate", "wang_xia_2022")
    assert code == 0
    assert out.splitlines() == [
        "ok: wang_xia_2022: 10 disks, 6 shafts, 3 gears, 0 rotors; 7 drive-train degrees of "
        "freedom, 1 rigid-body mode",
        "speeds relative to d1 (first disk of the file): speed of the disk / speed of d1",
        "kinematic groups (disks locked together by gears; one degree of freedom each unless "
        "grounded):",
        "     1  free      d1 1",
        f"     2  free      d2 1, d3 {51 / 22:.6g}, d7 {53 / 11:.6g}",
        f"     3  free      d4 {51 / 22:.6g}",
        f"     4  free      d5 {51 / 22:.6g}",
        f"     5  free      d6 {51 / 22:.6g}",
        f"     6  free      d8 {53 / 11:.6g}, d9 {450 / 11:.6g}",
        f"     7  free      d10 {450 / 11:.6g}",
        "gears (ratio = speed of the 2nd disk / speed of the 1st = N1/N2 of teeth = [N1, N2]; "
        "angle of 2nd = ratio x angle of 1st):",
        "  g1  d2 -> d3  ratio 2.31818 (teeth 51/22): d3 turns 2.31818 x as fast as d2 "
        "(1:2.31818 step-up)",
        "  g2  d2 -> d7  ratio 4.81818 (teeth 53/11): d7 turns 4.81818 x as fast as d2 "
        "(1:4.81818 step-up)",
        "  g3  d8 -> d9  ratio 8.49057 (teeth 450/53): d9 turns 8.49057 x as fast as d8 "
        "(1:8.49057 step-up)",
        "components: 1 free (rigid-body rotation of the whole drive train); grounded disks: "
        "none"]


HELI = """
[[disk]]
id = "E1"
inertia = 0.5
[[disk]]
id = "P1"
inertia = 0.1
[[disk]]
id = "M"
inertia = 20.0
[[disk]]
id = "H"
inertia = 300.0
[[shaft]]
id = "k1"
between = ["E1", "P1"]
stiffness = 2.0e4
[[gear]]
id = "g1"
between = ["P1", "M"]
{gear}
[[shaft]]
id = "kr"
between = ["M", "H"]
stiffness = 5.0e6
[[rotor]]
id = "r1"
hub = "H"
blades = 4
root = "hinged"
root_radius = 0.3
lag_spring = 0.0
lag_damper = 0.0
[rotor.rigid_blade]
J_xixi = 900.0
J_xipsi = 1000.0
J_psipsi = 1150.0
S_xi = 180.0
"""


@pytest.mark.parametrize("gear, line, engine", [
    ("ratio = 0.05", "g1  P1 -> M  ratio 0.05: M turns 20 x slower than P1 (20:1 reduction)",
     "20"),
    ("teeth = [20, 400]", "g1  P1 -> M  ratio 0.05 (teeth 20/400): M turns 20 x slower than P1"
     " (20:1 reduction)", "20"),
    ("ratio = 20", "g1  P1 -> M  ratio 20: M turns 20 x as fast as P1 (1:20 step-up)", "0.05"),
])
def test_validate_shows_a_20_to_1_reduction(capsys, model_file, gear, line, engine):
    """The README's worked example: a 20:1 reduction from the engine to the rotor is
    ratio = 0.05 (or teeth [20, 400]); `ratio = 20` reads as a 1:20 step-up, and the engine
    at 0.05 of the rotor's speed."""
    code, out, _ = run(capsys, "validate", model_file(toml_model(HELI.format(gear=gear))))
    assert code == 0
    lines = out.splitlines()
    assert lines[1] == ("speeds relative to H (hub of rotor r1; --rpm is its speed): speed of "
                        "the disk / speed of H")
    assert f"     1  free      E1 {engine}" in lines
    assert f"     2  free      P1 {engine}, M 1" in lines
    assert f"  {line}" in lines
    assert ("      rigid blade, given ([rotor.rigid_blade]): J_xixi 900, J_xipsi 1000, "
            "J_psipsi 1150 kg m^2, S_xi 180 kg m") in lines


def test_validate_refer_to_and_derived_blade_and_grounded(capsys, model_file):
    code, out, _ = run(capsys, "validate", "xv15_config2_table7", "--refer-to", "E1")
    assert code == 0 and "speeds relative to E1 (--refer-to)" in out
    # derived rigid blade (eq. 31-34) equals common.blade.rigid_blade of the segments
    from rotortrain.common.blade import rigid_blade

    b = rigid_blade(load_bundled("xv15_config2_table7").rotors[0])
    assert (f"derived from 6 segment(s), eq. 31-34: J_xixi {b.J_xixi:.6g}, J_xipsi "
            f"{b.J_xipsi:.6g}, J_psipsi {b.J_psipsi:.6g} kg m^2, S_xi {b.S_xi:.6g} kg m") in out
    code, _, err = run(capsys, "validate", "wang_xia_2022", "--refer-to", "nope")
    assert code == 2 and "--refer-to 'nope': no disk or rotor of that id" in err
    grounded = HELI.format(gear="ratio = 0.05").replace('id = "E1"\ninertia = 0.5',
                                                        'id = "E1"\ninertia = 0.5\n'
                                                        'grounded = true')
    code, out, _ = run(capsys, "validate", model_file(toml_model(grounded)))
    assert code == 0
    assert "     1  grounded  E1 20" in out
    assert out.splitlines()[-1] == (
        "components: 1 moving part(s), each held by shafts to the disks at rest (no rigid-body "
        "mode); grounded disks (and every disk geared to one): E1")


# --- item 7: roots at speed, the verb's usage -----------------------------------------
@pytest.mark.parametrize("rotor", ["collective", "mbc"])
def test_roots_at_speed_matches_modes(capsys, rotor):
    code, out, err = run(capsys, "roots", "xv15_config1", "--rpm", "458", "--rotor", rotor,
                         "--json")
    assert code == 0, err
    rep = json.loads(out)
    assert rep["rpm"] == 458.0 and rep["rotor"] == rotor
    fem = rotortrain.fem.modes(rotortrain.load("xv15_config1"), rpm=458, rotor=rotor)
    got = np.array([m["frequency_hz"] for m in rep["modes"]])
    np.testing.assert_allclose(got, fem.frequencies_hz, rtol=1e-9, atol=1e-12)
    at_rest = rotortrain.fem.modes(rotortrain.load("xv15_config1"), rotor=rotor)
    assert np.max(np.abs(got - at_rest.frequencies_hz[:len(got)])) > 1e-3   # speed acts
    code, text, _ = run(capsys, "roots", "xv15_config1", "--rpm", "458", "--rotor", rotor)
    assert text.startswith(f"xv15_config1: TMM roots, rpm 458, rotor {rotor}, "
                           f"{len(got)} modes")
    if rotor == "mbc":          # the gyroscopic pairs, apart from the tree search
        pairs = [float(x) for x in re.findall(r"^\s+\d+\s+r\d\.xi1c\s+(\d+\.\d+)", text, re.M)]
        assert len(pairs) == 4
        np.testing.assert_allclose(sorted(pairs), sorted(
            f for f in fem.frequencies_hz if np.min(np.abs(np.array(pairs) - f)) < 1e-6),
            rtol=1e-9)


@pytest.mark.parametrize("verb", ["modes", "roots", "validate", "sensitivity"])
def test_bad_flag_shows_the_verb_usage(capsys, verb):
    with pytest.raises(SystemExit) as exc:
        main([verb, "wang_xia_2022", "--bogus"])
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert err.startswith(f"usage: rotortrain {verb} [-h]")
    assert err.splitlines()[-1] == f"rotortrain {verb}: error: unrecognized arguments: --bogus"


def test_bad_flag_before_the_verb_shows_the_top_usage(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--bogus", "validate", "wang_xia_2022"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.startswith("usage: rotortrain [-h]")


def test_readme_validate_example_is_the_output(capsys, model_file):
    """The README's worked 20:1 example prints exactly what the README shows."""
    readme = (pathlib.Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = re.search(r"```text\n\$ rotortrain validate heli.toml\n(.*?)```", readme, re.S)
    code, out, _ = run(capsys, "validate",
                       model_file(toml_model(HELI.format(gear="ratio = 0.05"))))
    assert code == 0 and out == block.group(1)


def test_validate_summary_limits(capsys, model_file):
    """At most MAX_GROUPS groups listed (45-disk chain: 40 lines and '... 5 more groups')
    and MAX_PER_LINE disks per group (a hub geared to 14 disks: 12 and '... 3 more')."""
    from rotortrain.model_summary import MAX_GROUPS, MAX_PER_LINE

    assert (MAX_GROUPS, MAX_PER_LINE) == (40, 12)       # the README's figures
    body = "".join(f'[[disk]]\nid = "d{i}"\ninertia = 1.0\n' for i in range(45))
    body += "".join(f'[[shaft]]\nid = "s{i}"\nbetween = ["d{i}", "d{i + 1}"]\nstiffness = 1.0\n'
                    for i in range(44))
    code, out, _ = run(capsys, "validate", model_file(toml_model(body)))
    groups = [ln for ln in out.splitlines() if re.match(r"^\s+\d+  free ", ln)]
    assert code == 0 and len(groups) == 40 and "  ... 5 more groups" in out.splitlines()
    body = "".join(f'[[disk]]\nid = "d{i}"\ninertia = 1.0\n' for i in range(15))
    body += "".join(f'[[gear]]\nid = "g{i}"\nbetween = ["d0", "d{i}"]\nratio = 2.0\n'
                    for i in range(1, 15))
    code, out, _ = run(capsys, "validate", model_file(toml_model(body)))
    line = [ln for ln in out.splitlines() if ln.startswith("     1  free")][0]
    assert code == 0 and line.endswith("d11 2, ... 3 more") and line.count(" 2,") == 11


def test_validate_names_segments_beside_a_given_rigid_blade(capsys, model_file):
    both = HELI.format(gear="ratio = 0.05") + (
        "[[rotor.segment]]\nspan = [0.3, 5.0]\nmass = 10.0\nlag_stiffness = 1.0e5\n")
    code, out, _ = run(capsys, "validate", model_file(toml_model(both)))
    assert code == 0
    assert ("      rigid blade, given ([rotor.rigid_blade]); its 1 segment(s) serve --blades "
            "flexible: J_xixi 900, J_xipsi 1000") in out


def test_validate_notes_rotors_at_different_speeds(capsys, model_file):
    """A tail rotor geared 4.5 x faster than the main rotor: --rpm gives both one speed, and
    the summary says so."""
    tail = HELI.format(gear="ratio = 0.05") + """
[[disk]]
id = "T"
inertia = 2.0
[[disk]]
id = "TH"
inertia = 1.0
[[gear]]
id = "gt"
between = ["M", "T"]
teeth = [90, 20]
[[shaft]]
id = "kt"
between = ["T", "TH"]
stiffness = 1.0e5
[[rotor]]
id = "tr"
hub = "TH"
blades = 2
root = "hinged"
root_radius = 0.1
lag_spring = 1.0e3
lag_damper = 0.0
[rotor.rigid_blade]
J_xixi = 1.0
J_xipsi = 1.1
J_psipsi = 1.2
S_xi = 2.0
"""
    code, out, err = run(capsys, "validate", model_file(toml_model(tail)))
    assert code == 0, err
    assert "  tr on TH (speed 4.5): 2 hinged blades" in out
    assert out.splitlines()[-2] == ("  note: the rotor hubs turn at different speeds here (H 1, "
                                    "TH 4.5), but --rpm gives every rotor the same speed")
