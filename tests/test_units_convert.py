"""Issue #17 items 11-13: values with units, openTorsion import/export, JSON model files,
the HTML report.

Truth: unit factors computed by hand from the exact definitions (1 lb = 0.45359237 kg,
g_n = 9.80665 m/s^2, 1 ft = 0.3048 m, 1 in = 0.0254 m); openTorsion's own eigen-solution of
the exported assemblies (another code's matrices and solver); the TOML model's frequencies
for its JSON and round-tripped forms.
"""
from __future__ import annotations

import base64
import importlib.util
import json
import math
import re

import numpy as np
import pytest

import rotortrain
from rotortrain import convert
from rotortrain.cli import main
from rotortrain.common import ModelError, loads, model_to_dict
from rotortrain.common import units
from rotortrain.models import bundled_names

requires_pint = pytest.mark.skipif(importlib.util.find_spec("pint") is None,
                                   reason="the units extra (pint) is not installed")
requires_ot = pytest.mark.skipif(importlib.util.find_spec("opentorsion") is None,
                                 reason="openTorsion (test/bench extras) is not installed")

LBF = 0.45359237 * 9.80665              # N
FT, INCH = 0.3048, 0.0254               # m
# lumped: no rotors and massless shafts (fem.frequencies lists every mode of those; a model
# with shafts with inertia has an infinite spectrum: test_opentorsion_distributed_shafts)
LUMPED = [n for n in bundled_names() if not rotortrain.load(n).rotors
          and not any(s.inertia > 0 for s in rotortrain.load(n).shafts)]
DISTRIBUTED = [n for n in bundled_names() if not rotortrain.load(n).rotors
               and any(s.inertia > 0 for s in rotortrain.load(n).shafts)]

MODEL = """schema = 1
name = "units"
[[disk]]
id = "d1"
inertia = {j1}
[[disk]]
id = "d2"
inertia = 3.0
damping = {c}
[[shaft]]
id = "s1"
between = ["d1", "d2"]
stiffness = {k}
"""


def _model(j1="12.5", k="3.2e5", c="0.0"):
    return loads(MODEL.format(j1=j1, k=k, c=c))


@requires_pint
def test_hand_computed_si_values():
    assert LBF * FT == pytest.approx(1.3558179483314004, rel=1e-15)
    assert units.to_si("1 lbf*ft*s^2", "inertia") == pytest.approx(LBF * FT, rel=1e-15)
    assert units.to_si("12.5 lbf*ft*s^2", "inertia") == pytest.approx(12.5 * LBF * FT, rel=1e-15)
    assert units.to_si("3.2e5 lbf*ft/rad", "stiffness") == pytest.approx(3.2e5 * LBF * FT,
                                                                         rel=1e-15)
    assert units.to_si("1 N*m/deg", "stiffness") == pytest.approx(180 / math.pi, rel=1e-15)
    assert units.to_si("2 lbf*ft*s/rad", "damping") == pytest.approx(2 * LBF * FT, rel=1e-15)
    assert units.to_si("30 in", "span") == pytest.approx(30 * INCH, rel=1e-15)
    assert units.to_si("1 lb/ft", "mass") == pytest.approx(0.45359237 / FT, rel=1e-15)
    assert units.to_si("1 lbf*in^2", "lag_stiffness") == pytest.approx(LBF * INCH ** 2,
                                                                       rel=1e-15)
    assert units.to_si("1 N m s / rad", "damping") == 1.0
    model = _model(j1='"12.5 lbf*ft*s^2"', k='"3.2e5 lbf*ft/rad"', c='"1 lbf*ft*s/rad"')
    si = _model(j1=repr(12.5 * LBF * FT), k=repr(3.2e5 * LBF * FT), c=repr(LBF * FT))
    for a, b in zip(model.disks + model.shafts, si.disks + si.shafts):
        for field in ("inertia", "stiffness", "damping"):
            if hasattr(a, field):
                assert getattr(a, field) == pytest.approx(getattr(b, field), rel=1e-15)


@requires_pint
@pytest.mark.parametrize("value, field, words", [
    ('"2 kg*m^2"', "stiffness", "wrong dimension"),       # a stiffness given as an inertia
    ('"1.0"', "stiffness", "has no unit"),
    ('"3 furlongs per fortnight"', "stiffness", "wrong dimension"),
    ('"3 N*m/(rad"', "stiffness", "cannot read the unit"),
    ('"3 blorp"', "stiffness", "unknown unit"),
    ('"9**9**9 kg"', "stiffness", "cannot read the unit"),
    ('"1e400 N*m/rad"', "stiffness", "finite"),
    ('"-1 N*m/rad"', "stiffness", "> 0"),
    ('"1 ' + "N*" * 49 + 'm"', "stiffness", "at most 100 characters"),     # 101 characters
])
def test_bad_unit_strings_name_the_element_and_field(value, field, words):
    with pytest.raises(ModelError, match=words) as exc:
        _model(k=value)
    assert "shaft 's1': field 'stiffness'" in str(exc.value)


def test_a_string_in_a_field_without_unit_is_refused():
    text = MODEL.format(j1="1.0", k="1.0", c="0") + ('[[disk]]\nid = "d3"\ninertia = 1.0\n'
                                                     '[[gear]]\nid = "g1"\nbetween = ["d2", '
                                                     '"d3"]\nratio = "2"\n')
    with pytest.raises(ModelError, match="gear 'g1': field 'ratio': takes a plain number"):
        loads(text)


def test_pint_missing_is_a_clear_error(monkeypatch, tmp_path, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "pint", None)         # import pint -> ImportError
    units._registry.cache_clear()
    try:
        with pytest.raises(ModelError, match=r"disk 'd1': field 'inertia': .*optional package "
                                             r"pint.*rotortrain\[units\]"):
            _model(j1='"12.5 lbf*ft*s^2"')
        path = tmp_path / "u.toml"
        path.write_text(MODEL.format(j1='"12.5 lbf*ft*s^2"', k="1e5", c="0"))
        assert main(["validate", str(path)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "pint" in err and "Traceback" not in err
        assert _model().disks[1].inertia == 3.0                # plain numbers need no pint
    finally:
        units._registry.cache_clear()


@requires_pint
def test_cli_units_model_equals_si_model_and_freq_unit(tmp_path, capsys):
    path = tmp_path / "u.toml"
    path.write_text(MODEL.format(j1='"12.5 lbf*ft*s^2"', k='"3.2e5 lbf*ft/rad"', c="0"))
    assert main(["modes", str(path), "--json"]) == 0
    hz = json.loads(capsys.readouterr().out)
    j1, k, j2 = 12.5 * LBF * FT, 3.2e5 * LBF * FT, 3.0
    f = math.sqrt(k * (1 / j1 + 1 / j2)) / (2 * math.pi)       # two-disk closed form
    assert hz["modes"][1]["frequency_hz"] == pytest.approx(f, rel=1e-12)
    assert "frequency_unit" not in hz and "frequency" not in hz["modes"][1]
    for unit, scale in (("rpm", 60.0), ("rad/s", 2 * math.pi)):
        assert main(["modes", str(path), "--json", "--freq-unit", unit]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["frequency_unit"] == unit
        assert out["modes"][1]["frequency_hz"] == hz["modes"][1]["frequency_hz"]
        assert out["modes"][1]["frequency"] == pytest.approx(f * scale, rel=1e-12)
    assert main(["modes", str(path), "--freq-unit", "rpm"]) == 0
    text = capsys.readouterr().out
    assert "f [rpm]" in text and f"{f * 60:.6f}" in text
    assert main(["sensitivity", str(path), "--params", "inertia", "--freq-unit", "rpm"]) == 0
    text = capsys.readouterr().out
    assert "f [rpm]" in text and f"{f * 60:.4f}" in text
    assert main(["sensitivity", str(path), "--json", "--freq-unit", "rad/s"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["modes"][1]["frequency"] == pytest.approx(f * 2 * math.pi, rel=1e-12)
    assert out["modes"][1]["frequency_hz"] == pytest.approx(f, rel=1e-12)


@pytest.mark.parametrize("name", ["wang_xia_2022", "xv15_config2"])
def test_json_model_equals_toml_model(name, tmp_path):
    model = rotortrain.load(name)
    path = tmp_path / f"{name}.json"
    path.write_text(convert.model_json(model))
    again = rotortrain.load(str(path))
    assert again == model
    f_json = rotortrain.fem.modes(again, rpm=565.0).frequencies_hz
    assert np.array_equal(f_json, rotortrain.fem.modes(model, rpm=565.0).frequencies_hz)
    toml = tmp_path / f"{name}.toml"
    toml.write_text(convert.model_toml(model))
    assert rotortrain.load(str(toml)) == model


def test_bad_json_model_files(tmp_path, capsys):
    cases = {"[1, 2]": "holds one object", '{"schema": 1, "schema": 1}': "duplicate key",
             '{"schema": 1,': "JSON syntax error", "[" * 50 + "]" * 50: "nested deeper",
             json.dumps({**model_to_dict(rotortrain.load("wang_xia_2022")), "colour": 1}):
             "unknown key"}
    for i, (text, words) in enumerate(cases.items()):
        path = tmp_path / f"bad{i}.json"
        path.write_text(text)
        assert main(["validate", str(path)]) == 2
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err, err
        if "syntax" in words:
            assert re.search(r"line 1 column \d+", err), err


def _ot_frequencies(assembly):
    lam = assembly.undamped_modal_analysis()[0]
    return np.sort(np.sqrt(np.abs(lam.real))) / (2 * np.pi)


@requires_ot
@pytest.mark.parametrize("name", LUMPED)
def test_opentorsion_round_trip_same_frequencies(name, tmp_path, capsys):
    model = rotortrain.load(name)
    ours = rotortrain.fem.frequencies(model)
    elastic = ours > 0
    theirs = _ot_frequencies(convert.to_assembly(model))      # openTorsion's own eigen-solve
    assert theirs.shape == ours.shape
    np.testing.assert_allclose(theirs[elastic], ours[elastic], rtol=1e-10)
    assert np.all(theirs[~elastic] < 1e-5)         # its rigid-body root: sqrt of round-off
    back = convert.from_assembly(convert.to_assembly(model), name=name)
    np.testing.assert_allclose(rotortrain.fem.frequencies(back), ours, rtol=1e-13, atol=1e-9)
    exported = tmp_path / f"{name}.ot.json"                    # the CLI, both directions
    assert main(["convert", name, "--to", "opentorsion", "--out", str(exported)]) == 0
    assert main(["convert", str(exported), "--from", "opentorsion"]) == 0
    text = capsys.readouterr().out.split("\n", 1)[1]
    np.testing.assert_allclose(rotortrain.fem.frequencies(loads(text)), ours, rtol=1e-13,
                               atol=1e-9)


def _consistent_mass_frequencies(model):
    """Hz of ``model`` (disks and shafts, no gears) with each shaft with inertia J as ONE
    consistent-mass element, M_e = J / 6 [[2, 1], [1, 2]] (openTorsion's discretisation),
    assembled here from the description and solved by scipy's eigh."""
    import scipy.linalg

    assert not model.gears
    col = {d: i for i, d in enumerate(model.disk_ids)}
    M = np.diag([d.inertia for d in model.disks])
    K = np.zeros_like(M)
    for s in model.shafts:
        ix = np.ix_([col[s.between[0]], col[s.between[1]]], [col[s.between[0]], col[s.between[1]]])
        K[ix] += s.stiffness * np.array([[1.0, -1.0], [-1.0, 1.0]])
        M[ix] += s.inertia / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
    lam = scipy.linalg.eigh(K, M, eigvals_only=True)
    return np.sqrt(np.abs(lam)) / (2 * np.pi)


@requires_ot
@pytest.mark.parametrize("name", DISTRIBUTED)
def test_opentorsion_distributed_shafts(name, tmp_path):
    """A bundled model with shafts with inertia, exported: openTorsion's own eigen-solve is
    the same uniform shafts as ONE consistent-mass element each (the reference assembled
    here) to 1e-10 (with I = J the export would carry 6 J: openTorsion's Shaft(k, I) mass
    matrix is I [[2, 1], [1, 2]]); the import gives the model back exactly; the drive-train
    modes of that one-element model lie within its discretisation error of the exact TMM."""
    model = rotortrain.load(name)
    theirs = _ot_frequencies(convert.to_assembly(model))
    ref = _consistent_mass_frequencies(model)
    elastic = ref > 1e-3
    np.testing.assert_allclose(theirs[elastic], ref[elastic], rtol=1e-10)
    assert np.all(theirs[~elastic] < 1e-5)
    back = convert.from_assembly(convert.to_assembly(model), name=name)
    assert [v for s in back.shafts for v in (s.stiffness, s.inertia)] == pytest.approx(
        [v for s in model.shafts for v in (s.stiffness, s.inertia)], rel=1e-15, abs=0.0)
    exact = rotortrain.tmm.modes(model, count=len(ref)).frequencies_hz
    # one element per shaft: modes far below the shaft's own (317 Hz) within 2 %, and the
    # consistent mass over-estimates every frequency (Rayleigh-Ritz: an upper bound)
    assert np.all(ref[elastic] >= exact[elastic] * (1 - 1e-12))
    assert np.all(ref[elastic][:5] / exact[elastic][:5] - 1 < 0.02)


@requires_ot
def test_opentorsion_tors_file_and_refusals(tmp_path, capsys):
    import opentorsion as ot

    tors = {"structure": [], "components": [{"name": "c", "elements": [
        {"type": "Disk", "name": "d1", "inertia": 2.0, "damping": 0.0},
        {"type": "ShaftDiscrete", "name": "s1", "stiffness": 1.0e5, "damping": 0.0},
        {"type": "Disk", "name": "d2", "inertia": 0.5, "damping": 0.0},
        {"type": "GearElement", "name": "g1", "inertia": 0.1, "teeth": 20},
        {"type": "GearElement", "name": "g2", "inertia": 0.2, "teeth": 60, "parent": "g1"},
        {"type": "ShaftDiscrete", "name": "s2", "stiffness": 4.0e4, "damping": 0.0},
        {"type": "Disk", "name": "d3", "inertia": 1.5, "damping": 0.0}]}]}
    path = tmp_path / "train.tors"
    path.write_text(json.dumps(tors))
    model = convert.read_opentorsion(path)
    assert [g.teeth for g in model.gears] == [(20, 60)]
    theirs = _ot_frequencies(ot.Assembly.from_tors(tors))
    ours = rotortrain.fem.frequencies(model)
    np.testing.assert_allclose(theirs[ours > 0], ours[ours > 0], rtol=1e-10)
    data = convert.to_assembly_dict(rotortrain.load("wang_xia_2022"))
    refusals = [({**data, "elastic_gears": [{"node": 2, "I": 0.0, "R": 20},
                                            {"node": 3, "I": 0.0, "R": 40, "parent": 0}]},
                 "elastic gear #2: field 'k'.*no mesh stiffness"),
                ({**data, "elastic_gears": [{"node": 2, "I": 0.0, "R": 40, "k": 1e8,
                                             "parent": 99}]},
                 "elastic gear #1: field 'parent'"),
                ({**data, "shafts": [{**data["shafts"][0], "I": -1.0}] + data["shafts"][1:]},
                 "shaft 's1': field 'inertia': must be >= 0"),
                ({**data, "disks": [{**data["disks"][0], "k": 5.0}] + data["disks"][1:]},
                 "disk #1: field 'k'"),
                ({**data, "disks": data["disks"][1:]}, "node 0: field 'I'.*no inertia")]
    for i, (bad, words) in enumerate(refusals):
        p = tmp_path / f"bad{i}.json"
        p.write_text(json.dumps(bad))
        assert main(["convert", str(p), "--from", "opentorsion"]) == 2
        err = capsys.readouterr().err
        assert re.search(words, err) and "Traceback" not in err, err
    parent = ot.ElasticGear(1, 0.1, 20)
    meshed = ot.Assembly([ot.Shaft(0, 1, k=1e5, I=0.0)], disk_elements=[
        ot.Disk(0, 1.0), ot.Disk(1, 1.0), ot.Disk(2, 1.0)], elastic_gear_elements=[
        parent, ot.ElasticGear(2, 0.1, 40, k=1e8, c=0.0, parent=parent)])
    model = convert.from_assembly(meshed)          # an elastic mesh, K = k on the parent
    assert [(g.between, g.ratio, g.mesh_stiffness) for g in model.gears] == [
        (("n1", "n2"), 0.5, 1e8)]
    for assembly in (meshed, convert.to_assembly(model)):    # import, and export back
        theirs, ours = _ot_frequencies(assembly), rotortrain.fem.frequencies(model)
        np.testing.assert_allclose(theirs[ours > 0], ours[ours > 0], rtol=1e-10)
    assert main(["convert", "xv15_config2", "--to", "opentorsion"]) == 2
    assert "rotor 'r1'" in capsys.readouterr().err


def test_html_report_embeds_figures_and_tables(tmp_path):
    from rotortrain.compare import compare, table_variants
    from rotortrain.published import TABLE_6
    from rotortrain.report_html import write_html
    from rotortrain.sensitivity_report import bar_chart

    c = compare(TABLE_6, table_variants(TABLE_6))
    (tmp_path / "table6.md").write_text(c.to_markdown())
    (tmp_path / "figures").mkdir()
    png = tmp_path / "figures" / "bars.png"
    bar_chart(rotortrain.fem.sensitivity(rotortrain.load("wang_xia_2022"),
                                         params=["inertia"]), str(png))
    entries = [("Table 6", "[Table 6](table6.md): Wang & Xia. finding"),
               ("Fig. 1", "[Fig. 1](figures/bars.png): bars `x`.")]
    page = write_html(tmp_path, "report", "intro `code`", entries).read_text()
    blobs = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert [base64.b64decode(b) for b in blobs] == [png.read_bytes()]
    rows = re.findall(r"<tr>(.*?)</tr>", page)
    cells = [re.findall(r"<td>([^<]*)</td>", r) for r in rows]
    computed = rotortrain.fem.modes(rotortrain.load("wang_xia_2022"))     # independent solve
    omega = [m.omega_rad_s for m in computed.modes if not m.rigid_body][:5]
    assert [f"{w:.4f}" for w in omega] in [r[1:] for r in cells]
    for label, values, rel in c.table_rows():              # every row, every number
        shown = ["-" if v is None else f"{v:+.2e}" if rel else f"{v:.4f}" for v in values]
        assert [label.strip().replace("&", "&amp;")] + shown in cells, label
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")
