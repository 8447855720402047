"""Mode shapes for reading (issue 17 items 1-3): referred shapes (seed Table 4), mass
normalisation, labels, CSV / pandas export, the shape text and the shape plot.

Truth: a geared chain's closed form; the bundled xv15_config2 (already referred to the rotor
shaft) against the same drive train with its engines put back behind 20:1 gears; the FEM's
own mass matrices (fem.physical_matrices) for the modal mass."""
import csv
import io
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import rotortrain
from rotortrain.cli import main
from rotortrain.common import RotortrainError, from_dict, model_to_dict
from rotortrain.common.topology import branches

from readme_blocks import SHAPE_BLOCK, SHAPE_GROUP, run_block

ROOT = Path(__file__).resolve().parents[1]
GEARED = ROOT / "examples" / "xv15_config2_geared.toml"

J1, J2, J3, K, N = 2.0, 0.5, 0.1, 3.0e4, 4.0
CHAIN = {"schema": 1, "name": "geared_chain",
         "disk": [{"id": "a", "inertia": J1}, {"id": "b", "inertia": J2},
                  {"id": "c", "inertia": J3}],
         "shaft": [{"id": "s", "between": ["a", "b"], "stiffness": K}],
         "gear": [{"id": "g", "between": ["b", "c"], "ratio": N}]}


@pytest.mark.parametrize("solver", ["fem", "tmm"])
@pytest.mark.parametrize("reference", ["a", "c"])
def test_referred_geared_chain_is_the_closed_form(solver, reference):
    """a -k- b =gear n= c: referred to a (or c), b and c read alike and the elastic mode is
    [1, -J1/Je, -J1/Je] with Je = J2 + n^2 J3, w^2 = k (1/J1 + 1/Je) (Table 4's Je)."""
    model = from_dict(CHAIN)
    res = getattr(rotortrain, solver).modes(model, refer_to=reference)
    je = J2 + N ** 2 * J3
    assert res.frequencies_hz[1] == pytest.approx(math.sqrt(K * (1 / J1 + 1 / je)) / (2 * math.pi),
                                                  rel=1e-12)
    assert res.referred_to == reference
    np.testing.assert_allclose(res.shapes[1], [1.0, -J1 / je, -J1 / je], rtol=1e-12)
    np.testing.assert_allclose(res.shapes[0], [1.0, 1.0, 1.0], rtol=1e-12)   # rigid: one shaft
    # the shaft torque referred by the shaft's speed f relative to the reference is the
    # referred stiffness k f^2 (Table 4's Ke) times the referred twist
    f = 1.0 if reference == "a" else 1.0 / N
    assert res.shaft_torques[1, 0] == pytest.approx(
        K * f ** 2 * (res.shapes[1, 1] - res.shapes[1, 0]), rel=1e-12)


@pytest.fixture(scope="module")
def geared_pair():
    geared = rotortrain.load(str(GEARED))
    plain = rotortrain.load("xv15_config2")
    return (geared, rotortrain.fem.modes(geared, rpm=565, count=8),
            plain, rotortrain.fem.modes(plain, rpm=565, count=8))


def test_referred_to_the_hub_the_geared_tiltrotor_is_the_bundled_referred_one(geared_pair):
    """Engines behind 20:1 gears, referred to H1, are xv15_config2 (seed Table 11 values are
    already referred to the rotor shaft): same frequencies and shapes; unreferred, the fast
    engine dominates and the hub is 1/20 in the rigid mode, 0.072 in the first rotor mode."""
    geared, g, plain, p = geared_pair
    np.testing.assert_allclose(g.frequencies_hz, p.frequencies_hz, rtol=1e-9, atol=1e-9)
    h = g.coordinates.index("H1")
    assert g.shapes[0, h] == pytest.approx(1 / 20, rel=1e-12)
    assert g.shapes[1, h] == pytest.approx(0.0720, abs=5e-5)
    ref = g.referred(geared, "H1")
    for c in p.coordinates:
        np.testing.assert_allclose(ref.shapes[:, ref.coordinates.index(c)],
                                   p.shapes[:, p.coordinates.index(c)], atol=1e-9)
    np.testing.assert_allclose(ref.shapes[:, ref.coordinates.index("EGin1")],
                               ref.shapes[:, ref.coordinates.index("EG1")], rtol=1e-12)
    for s in p.shafts:
        np.testing.assert_allclose(ref.shaft_torques[:, ref.shafts.index(s)],
                                   p.shaft_torques[:, p.shafts.index(s)], rtol=1e-7, atol=1e-4)
    assert ref.shapes[1, h] == pytest.approx(1.0, rel=1e-12)   # was 0.072


@pytest.mark.parametrize("rotor", ["collective", "blades", "mbc"])
def test_mass_normalised_shapes_have_unit_modal_mass_in_the_fem_mass_matrix(rotor):
    model = rotortrain.load("xv15_config2")
    res = rotortrain.fem.modes(model, rpm=565, count=8, rotor=rotor, normalise="mass")
    M = rotortrain.fem.physical_matrices(model, 565 * math.pi / 30, rotor)[0]
    assert res.normalisation == "mass"
    energy = np.einsum("mi,ij,mj->m", np.conj(res.shapes), M, res.shapes)
    np.testing.assert_allclose(energy, 1.0, rtol=1e-12)


def test_mass_normalisation_and_referring_commute(geared_pair):
    """x^T M x is the same referred (J n^2, x / n): refer-then-mass = mass-then-refer."""
    geared, g, _, _ = geared_pair
    a = g.referred(geared, "H1", normalise="mass")
    b = g.normalised(geared, "mass").referred(geared, "H1", normalise="mass")
    np.testing.assert_allclose(a.shapes, b.shapes, rtol=1e-12, atol=1e-15)
    speeds = np.array([20.0 if c in ("E1", "EGin1", "E2", "EGin2") else 1.0
                       for c in g.coordinates])
    plain = g.normalised(geared, "mass").shapes
    sign = np.sign(np.sum(a.shapes * speeds * plain, axis=1))   # eq. 13's sign: the referred
    np.testing.assert_allclose(a.shapes * speeds, sign[:, None] * plain,   # largest entry's
                               rtol=1e-12, atol=1e-15)


def test_flexible_stations_refuse_mass_normalisation():
    model = rotortrain.load("table7_blade_hinged")
    res = rotortrain.common.ModalResult("x", "fem", 0.0, s=[1j], shapes=[[1.0, 0.5]],
                                        coordinates=("hub", "rotor.V1"), shaft_torques=[[]],
                                        shafts=())
    rotor = model.rotors[0].id
    res.coordinates = ("hub", f"{rotor}.V1")
    with pytest.raises(RotortrainError, match="flexible-blade stations V"):
        res.normalised(model, "mass")


def test_bad_reference_and_normalisation_are_refused_before_the_solve():
    model = rotortrain.load("wang_xia_2022")
    with pytest.raises(RotortrainError, match="has no such disk"):
        rotortrain.tmm.modes(model, refer_to="d99")
    with pytest.raises(RotortrainError, match="normalise must be one of linf, mass"):
        rotortrain.fem.modes(model, normalise="max")


@pytest.mark.parametrize("name, rotor", [("wang_xia_2022", None), ("leadlag_validation", "mbc")])
def test_csv_round_trip_gives_the_arrays_exactly(name, rotor, tmp_path):
    res = rotortrain.fem.modes(rotortrain.load(name), rpm=200, rotor=rotor)
    path = tmp_path / "m.csv"
    text = res.to_csv(path)
    assert path.read_text() == text
    rows = list(csv.reader(io.StringIO(text)))
    head, body = rows[0], rows[1:]
    assert head[:5] == ["mode", "frequency_hz", "omega_rad_s", "damping_ratio", "rigid_body"]
    assert [int(r[0]) for r in body] == list(range(1, len(res) + 1))
    n, h = len(res.coordinates), len(res.shafts)
    cast = complex if np.iscomplexobj(res.shapes) else float
    shapes = np.array([[cast(v) for v in r[5:5 + n]] for r in body])
    torques = np.array([[cast(v) for v in r[5 + n:5 + n + h]] for r in body])
    assert np.array_equal(shapes, res.shapes) and np.array_equal(torques, res.shaft_torques)
    assert np.array_equal([float(r[1]) for r in body], res.frequencies_hz)
    if rotor == "mbc":
        assert np.iscomplexobj(res.shapes)          # the complex case is exercised


def test_to_dataframe_without_pandas_says_so(monkeypatch):
    res = rotortrain.fem.modes(rotortrain.load("wang_xia_2022"), count=3)
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(RotortrainError, match="needs pandas.*pip install pandas"):
        res.to_dataframe()


def test_to_dataframe_rows_are_the_printed_mode_numbers():
    pytest.importorskip("pandas")
    res = rotortrain.fem.modes(rotortrain.load("wang_xia_2022"), count=3)
    df = res.to_dataframe()
    assert df.loc[2, "shape:d3"] == res.shapes[1, res.coordinates.index("d3")]
    assert df.loc[2, "frequency_hz"] == res.frequencies_hz[1]


def test_labels_python_index_and_printed_number_agree(capsys):
    res = rotortrain.fem.modes(rotortrain.load("wang_xia_2022"), count=4)
    assert res.labels == ("mode 1", "mode 2", "mode 3", "mode 4")
    assert res[1].index == 2 and res.to_dict()["modes"][1]["index"] == 2
    assert main(["modes", "wang_xia_2022", "--count", "4"]) == 0
    out = capsys.readouterr().out
    assert "mode # is result[# - 1] in Python" in out
    assert "Measured.mode of rotortrain.identify counts elastic modes only" in out


def test_text_names_the_class_the_disks_and_the_shafts(capsys):
    """xv15_config2 at 565 rpm, mode 2 (first elastic): asymmetric, hubs +-1, the
    interconnect shafts KCG1/KCG2 carry most torque (their value from the arrays)."""
    model = rotortrain.load("xv15_config2")
    res = rotortrain.fem.modes(model, rpm=565, count=6)
    assert main(["modes", "xv15_config2", "--rpm", "565", "--count", "6", "--shapes"]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("   2  asymmetric"))
    t = res.shaft_torques[1, res.shafts.index("KCG1")]
    assert "H1 1, H2 -1" in line and f"KCG1 {t:.3g}" in line
    assert [x.split()[1] for x in out.splitlines()
            if x[:4].strip() in "123456" and x[4:6] == "  " and len(x.split()) > 2
            and x.split()[1] in ("symmetric", "asymmetric", "none")] == \
        ["symmetric", "asymmetric", "symmetric", "asymmetric", "symmetric", "asymmetric"]
    row = next(x for x in out.splitlines() if x.startswith("PG1 "))
    np.testing.assert_allclose([float(v) for v in row.split()[1:]],
                               res.shapes[:, res.coordinates.index("PG1")], rtol=1e-4)


def test_cli_refer_to_json_adds_keys_only_when_asked(capsys):
    assert main(["modes", "wang_xia_2022", "--count", "3", "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert "referred_to" not in plain and "normalisation" not in plain
    assert main(["modes", "wang_xia_2022", "--count", "3", "--json", "--refer-to", "d1",
                 "--normalise", "mass"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["referred_to"] == "d1" and data["normalisation"] == "mass"
    assert [m["frequency_hz"] for m in data["modes"]] == [m["frequency_hz"] for m in plain["modes"]]
    assert main(["modes", "wang_xia_2022", "--refer-to", "H1"]) == 2
    err = capsys.readouterr().err
    assert "--refer-to 'H1'" in err and "no such disk" in err and "Traceback" not in err


def test_branches_come_from_the_topology_not_the_ids():
    """xv15_config2 with every id renamed (no trailing 1/2, shuffled file order of names):
    the same three branches, mapped."""
    model = rotortrain.load("xv15_config2")
    expected = [["H1", "PG1", "EG1", "CG", "EG2", "PG2", "H2"], ["EG1", "E1"], ["EG2", "E2"]]
    assert branches(model) == expected
    rename = {"E1": "zeta", "EG1": "alpha", "PG1": "qq", "H1": "left", "CG": "mid",
              "E2": "beta", "EG2": "gamma", "PG2": "pp", "H2": "right"}
    data = model_to_dict(model)
    for d in data["disk"]:
        d["id"] = rename[d["id"]]
    for s in data["shaft"]:
        s["between"] = [rename[x] for x in s["between"]]
    for r in data.get("rotor", []):
        r["hub"] = rename[r["hub"]]
    data.pop("symmetry", None)
    renamed = from_dict(data)
    assert branches(renamed) == [[rename[x] for x in b] for b in expected]


def test_the_shape_plot_of_a_bundled_model_is_drawn(tmp_path):
    """wang_xia_2022 referred to d1 (two branches, gears): the PNG exists, has the expected
    panel grid size and is not blank (the README block draws a rotor model and flexible
    blades: test_the_readme_shape_commands_run_as_written_and_show_the_referral)."""
    import matplotlib.image

    for argv, rows in ((["wang_xia_2022", "--count", "4", "--refer-to", "d1"], 4),):
        path = tmp_path / f"{argv[0]}.png"
        assert main(["modes", *argv, "--plot", str(path)]) == 0
        img = matplotlib.image.imread(path)
        assert img.shape[0] == pytest.approx(120 * (2.5 * rows + 0.6), abs=2)
        assert img.shape[1] == 1200                      # two panels of 5 in at 120 dpi
        assert (img[..., :3] < 0.5).mean() > 0.005       # ink: lines, bars, labels


def _readme_block(lang, needle):
    import re

    text = (ROOT / "README.md").read_text()
    found = [b for b in re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S) if needle in b]
    assert len(found) == 1, f"the README's {lang} block with {needle!r} is gone"
    return found[0]


@pytest.mark.xdist_group(SHAPE_GROUP)
def test_the_readme_shape_commands_run_as_written_and_show_the_referral():
    """Each command of the README's shape block, parsed by bash and run in process (the run
    that tests/test_readme_and_packaging.py checks for exit 0, shared: readme_blocks.py):
    the referral moves the largest entries from engines to hubs."""
    block = _readme_block("bash", SHAPE_BLOCK)
    outputs = []
    for argv, code, out, err in run_block(block):
        assert code == 0, (argv, err)
        outputs.append(out)
    first, second = ([x for x in out.splitlines() if x.startswith("   2  asymmetric")][0]
                     for out in outputs[:2])
    assert "E2 -1" in first and "E1 1" in first                   # unreferred: the engines
    assert "H1 1" in second and "H2 -1" in second                 # referred to H1: the hubs
    assert "angles referred to H1" in outputs[1] and "shaft torques (N m):" in outputs[1]
    for name in ("shapes.png", "flexible_shapes.png", "wang_xia_modes.csv"):
        assert (ROOT / "out" / name).stat().st_size > 1000
    assert "wrote out/wang_xia_modes.csv" in outputs[3]


def test_the_readme_shape_python_block_prints_what_it_says(monkeypatch, capsys):
    block = _readme_block("python", "refer_to=\"H1\"")
    monkeypatch.chdir(ROOT)          # in this process, as a script in the checkout
    exec(compile(block, "<README block>", "exec"), {"__name__": "__readme__"})
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "mode 2 0.0720" and out[1] == "1.0000 (4, 8)"
    assert out[2].startswith("mode,frequency_hz,omega_rad_s,damping_ratio,rigid_body,shape")


def test_blade_modes_are_named_not_listed_by_round_off(capsys):
    """leadlag_validation in mbc at 200 rpm: modes 2 and 3 are cyclic lag modes with the
    disks at rest (below 1e-6 of the mode's largest entry; torques of round-off size)."""
    model = rotortrain.load("leadlag_validation")
    res = rotortrain.fem.modes(model, rpm=200, rotor="mbc")
    disks = [res.coordinates.index(d.id) for d in model.disks]
    assert main(["modes", "leadlag_validation", "--rpm", "200", "--rotor", "mbc"]) == 0
    lines = {x[:4].strip(): x for x in capsys.readouterr().out.splitlines() if x[4:6] == "  "}
    for i in range(len(res)):
        at_rest = np.abs(res.shapes[i, disks]).max() <= 1e-6 * np.abs(res.shapes[i]).max()
        assert ("disks at rest: a blade mode" in lines[str(i + 1)]) == at_rest
        assert at_rest == (i in (1, 2))
