"""Sweeps with MAC tracking, Campbell crossings, symmetric / asymmetric classification."""
import json
import math

import numpy as np
import pytest

import rotortrain
from rotortrain.campbell import campbell, campbell_plot
from rotortrain.cli import main
from rotortrain.common import loads
from rotortrain.sweep import parse_grid, sweep
from rotortrain.symmetry import classify

from conftest import toml_model


def two_oscillators(k_couple):
    """a and b (J = 1 kg m^2) each on a spring to ground (k_a swept, k_b = 100 N m/rad),
    coupled by k_couple: their frequencies cross (k_couple -> 0) or veer (k_couple large)
    where k_a passes k_b."""
    return loads(toml_model(f"""
        [[disk]]
        id = "g"
        inertia = 1.0
        grounded = true
        [[disk]]
        id = "a"
        inertia = 1.0
        [[disk]]
        id = "b"
        inertia = 1.0
        [[disk]]
        id = "h"
        inertia = 1.0
        grounded = true
        [[shaft]]
        id = "ka"
        between = ["g", "a"]
        stiffness = 100.0
        [[shaft]]
        id = "kc"
        between = ["a", "b"]
        stiffness = {k_couple}
        [[shaft]]
        id = "kb"
        between = ["b", "h"]
        stiffness = 100.0
        """))


def test_crossing_pair_keeps_identity():
    """Weak coupling: the two frequencies cross at k_a = k_b; the tracked 'a' mode follows
    sqrt(k_a) through the crossing, where the sorted order swaps."""
    values = np.linspace(50.0, 150.0, 201) + 0.123       # no grid point on the crossing
    res = sweep(two_oscillators(1e-6), values, parameter="ka.stiffness")
    a_mode = int(np.argmax([abs(res.shapes[0, k, res.coordinates.index("a")])
                            for k in range(2)]))
    np.testing.assert_allclose(res.frequencies_hz[:, a_mode] * 2 * np.pi, np.sqrt(values),
                               rtol=1e-6)
    sorted_lower = np.sort(res.frequencies_hz, axis=1)[:, 0]
    assert not np.allclose(res.frequencies_hz[:, a_mode], sorted_lower)   # it did cross
    assert res.min_mac.min() > 0.99


def test_veering_pair_tracked_through_the_veering():
    """Strong coupling: the pair veers instead of crossing; tracking keeps each branch
    continuous (the lower stays the lower) with high MAC between neighbours."""
    res = sweep(two_oscillators(5.0), np.linspace(60.0, 140.0, 201), parameter="ka.stiffness")
    assert res.min_mac.min() > 0.9
    np.testing.assert_allclose(res.frequencies_hz, np.sort(res.frequencies_hz, axis=1))
    # the shapes do exchange character across the veering: 'a' dominates the lower branch
    # at the start and the upper branch at the end
    ia = res.coordinates.index("a")
    low = np.argmin(res.frequencies_hz[0])
    assert abs(res.shapes[0, low, ia]) > abs(res.shapes[-1, low, ia])


def test_symmetric_pair_of_configuration_2_does_not_swap():
    """The 59.97 / 59.98 Hz pair over a 200-point rpm sweep: each keeps its symmetry class."""
    model = rotortrain.load("xv15_config2")
    res = sweep(model, np.linspace(0.0, 600.0, 200), count=8)
    pair = [k for k in range(res.eigenvalues.shape[1])
            if 59.0 < res.frequencies_hz[0, k] < 61.0]
    assert len(pair) == 2
    for k in pair:
        kinds = {classify(model, dict(zip(res.coordinates, res.shapes[i, k])))
                 for i in range(len(res.values))}
        assert len(kinds) == 1 and kinds != {"none"}, kinds
    assert res.min_mac[:, pair].min() > 0.999


def test_symmetry_classes_on_configuration_2():
    model = rotortrain.load("xv15_config2_drivetrain")
    res = rotortrain.fem.modes(model)
    kinds = [classify(model, m.shape) for m in res.modes]
    assert set(kinds) == {"symmetric", "asymmetric"}
    for m, kind in zip(res.modes, kinds):
        if kind == "asymmetric":
            assert abs(m.shape["CG"]) < 1e-9          # the centre gearbox at rest
            # the interconnect shafts carry the same torque (transmission across)
            assert m.shaft_torque["KCG1"] == pytest.approx(m.shaft_torque["KCG2"], rel=1e-8)
    assert classify(rotortrain.load("wang_xia_2022"),
                    rotortrain.fem.modes(rotortrain.load("wang_xia_2022")).modes[2].shape) is None


def test_campbell_crossings_closed_form():
    """Two disks, no rotor: a constant frequency f crosses n/rev at rpm = 60 f / n."""
    model = loads(toml_model("""
        [[disk]]
        id = "a"
        inertia = 1.0
        [[disk]]
        id = "b"
        inertia = 1.0
        [[shaft]]
        id = "s"
        between = ["a", "b"]
        stiffness = 800.0
        """))
    f = math.sqrt(1600.0) / (2 * math.pi)
    res = campbell(model, np.linspace(0.0, 400.0, 11), harmonics=3)
    got = sorted(c.rpm for c in res.crossings)
    np.testing.assert_allclose(got, sorted(60 * f / n for n in (1, 2, 3)), rtol=1e-10)


def test_campbell_fem_and_tmm_crossings_agree():
    model = rotortrain.load("xv15_config2")
    grid = np.linspace(0.0, 600.0, 31)
    a = campbell(model, grid, solver="fem", harmonics=4, count=5)
    b = campbell(model, grid, solver="tmm", harmonics=4, count=5)   # a TMM error fails
    assert len(a.crossings) == len(b.crossings) > 5
    for x, y in zip(a.crossings, b.crossings):
        assert (x.mode, x.harmonic) == (y.mode, y.harmonic)
        assert abs(x.rpm - y.rpm) <= 1e-6          # rpm, the README's figure (measured 3e-13)


def test_campbell_cli_json_and_plot(tmp_path, capsys):
    png = tmp_path / "camp.png"
    assert main(["campbell", "leadlag_validation", "--rpm", "0:600:13", "--plot", str(png),
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["model"] == "leadlag_validation" and len(doc["rpm"]) == 13
    assert {"mode", "harmonic", "rpm", "frequency_hz", "name"} <= set(doc["critical_speeds"][0])
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize("grid", ["0:600", "600:0:5", "0:600:1", "a:b:c"])
def test_bad_grids(grid, capsys):
    assert main(["campbell", "leadlag_validation", "--rpm", grid]) == 2
    err = capsys.readouterr().err
    assert "START:STOP:N" in err or "no room" in err


def test_parse_grid_includes_ends():
    np.testing.assert_allclose(parse_grid("0:600:61")[[0, -1]], [0.0, 600.0])
    assert len(parse_grid("0:600:61")) == 61


def test_symmetry_validation(model_file, capsys):
    body = ('[[disk]]\nid = "a"\ninertia = 1.0\n[[disk]]\nid = "b"\ninertia = 1.0\n'
            '[[shaft]]\nid = "s"\nbetween = ["a", "b"]\nstiffness = 1.0\n'
            '[symmetry]\npairs = [["a", "zz"]]\n')
    assert main(["validate", model_file(toml_model(body))]) == 2
    assert "symmetry" in capsys.readouterr().err


def test_one_damper_inoperative_hits_asymmetric_modes_harder():
    """Seed 6.1 on configuration 2: with blade 3 of rotor 1 undamped, the interconnect torque
    of the (well separated) asymmetric modes changes more than that of the symmetric ones."""
    from rotortrain.studies import interconnect_change, one_damper_inoperative

    uniform, faulty = one_damper_inoperative("xv15_config2", count=10)
    rows = [r for r in interconnect_change(uniform, faulty) if r["mac"] > 0.9]
    asym = max(r["relative_change"] for r in rows if r["kind"] == "asymmetric")
    sym = max(r["relative_change"] for r in rows if r["kind"] == "symmetric")
    assert asym > 2 * sym and asym > 0.05


def test_mode_shape_and_torque_figures_render(tmp_path):
    from rotortrain import figures, studies

    model = rotortrain.load("xv15_config2_table7")
    table = studies.drive_train_modes(model, 100.0, count=2, tolerance=1e-6,
                                      blades="flexible", elements=12)
    out = figures.mode_shape_plot(model, table, tmp_path / "modes.png", studies.chains(model),
                                  modes=2)
    assert out.stat().st_size > 10_000
    assert table.kinds[0] in ("symmetric", "asymmetric")
    tables = {"c2": studies.drive_train_modes(rotortrain.load("xv15_config2"), 565.0, count=4)}
    assert figures.torque_plot(tables, tmp_path / "t.png").stat().st_size > 5_000


def test_sweep_on_an_executor_equals_the_serial_sweep():
    """sweep(..., executor=...) accepts any concurrent.futures.Executor; a process pool gives
    the serial result exactly (the points are independent, the tracking runs afterwards)."""
    from concurrent.futures import ProcessPoolExecutor

    model = rotortrain.load("xv15_config2")
    grid = np.linspace(0.0, 600.0, 9)
    serial = sweep(model, grid, count=6)
    with ProcessPoolExecutor(max_workers=2) as pool:
        parallel = sweep(model, grid, count=6, executor=pool)
    np.testing.assert_array_equal(parallel.eigenvalues, serial.eigenvalues)
    np.testing.assert_array_equal(parallel.shapes, serial.shapes)


@pytest.mark.parametrize("grid", ["0:1e308:3", "0:inf:3", "0:600:1000000000"])
def test_unreasonable_grids_are_refused(grid, capsys):
    assert main(["campbell", "leadlag_validation", "--rpm", grid]) == 2
    assert "grid" in capsys.readouterr().err


def test_element_chains_without_shafts_holds_the_rotor():
    """A blade alone on a fixed hub has no shaft: the single fallback chain still holds its
    rotor (the sensitivity bar charts showed no rotor bars before)."""
    from rotortrain.studies import element_chains

    chains = element_chains(rotortrain.load("table7_blade_hinged"))
    assert chains == {"all": {"hub", "r1"}}
