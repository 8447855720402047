"""Issue #17 items 8-10: plots that answer the question. Order lines of any member (speeds
from hand-computed gear ratios), their critical speeds against an independent root-find,
the Campbell / sensitivity / roots figures rendered on bundled models and checked on the
figure object (labels, legend outside the data, panels, non-overlapping labels), and the
new flags' bad values (exit 2, a message)."""
import math

import numpy as np
import pytest

import rotortrain
from rotortrain import plots
from rotortrain.backends import BACKENDS
from rotortrain.campbell import campbell
from rotortrain.cli import main
from rotortrain.common import RotortrainError
from rotortrain.orders import order_lines, speed_ratio

# wang_xia_2022.toml, by hand: d1 -s1- d2, g1 d2->d3 teeth 51/22, g2 d2->d7 53/11,
# d7 -s5- d8, g3 d8->d9 (its teeth read from the model), d9 -s6- d10; products by hand below
WANG_TEETH = {"g1": (51, 22), "g2": (53, 11)}


def _teeth(model, gear):
    return next(g.teeth for g in model.gears if g.id == gear)


def test_member_speeds_are_the_gear_ratio_products_on_wang_xia():
    model = rotortrain.load("wang_xia_2022")
    assert {g: _teeth(model, g) for g in WANG_TEETH} == WANG_TEETH
    n3 = _teeth(model, "g3")
    hand = {"d1": 1.0, "d2": 1.0, "d3": 51 / 22, "d4": 51 / 22, "d5": 51 / 22, "d6": 51 / 22,
            "d7": 53 / 11, "d8": 53 / 11, "d9": 53 / 11 * n3[0] / n3[1],
            "d10": 53 / 11 * n3[0] / n3[1]}
    for disk, ratio in hand.items():     # the rpm is d1's speed (no rotors: the first disk)
        assert speed_ratio(model, disk) == pytest.approx(ratio, rel=1e-15)
    lines = order_lines(model, ["d10:1,2", "d3:0.5"])
    assert [(o.member, o.order) for o in lines] == [("d10", 1.0), ("d10", 2.0), ("d3", 0.5)]
    assert lines[1].per_rev == pytest.approx(2 * hand["d10"], rel=1e-15)


def test_rotor_models_refer_the_rpm_to_every_rotor():
    model = rotortrain.load("xv15_config2")
    assert speed_ratio(model, "r1") == speed_ratio(model, "r2") == 1.0
    assert speed_ratio(model, "E1") == 1.0            # no gears: the drive train is referred
    with pytest.raises(RotortrainError, match="no rotor or disk 'TAIL'"):
        order_lines(model, ["TAIL:1"])


def test_order_critical_speeds_of_a_lumped_tree_are_60_f_over_order_times_ratio():
    """Frequencies do not depend on the speed in a lumped model: the crossing of mode k with
    f = order x ratio x rpm / 60 is at rpm = 60 f_k / (order x ratio), closed form."""
    model = rotortrain.load("wang_xia_2022")
    grid = np.linspace(0.0, 3000.0, 16)
    res = campbell(model, grid, solver="tmm", harmonics=0, orders={"d10": [1.0], "d3": [2.0]})
    f = BACKENDS["fem"].modes(model).frequencies_hz[1:]            # the other solver
    expected = sorted((60 * fk / line.per_rev, line.member) for line in res.orders for fk in f
                      if 60 * fk / line.per_rev <= grid[-1])
    got = sorted((c.rpm, c.line.member) for c in res.crossings)
    assert [m for _, m in got] == [m for _, m in expected]
    for (rpm, _), (want, _) in zip(got, expected):
        assert rpm == pytest.approx(want, rel=1e-9)
    d = res.to_dict()
    assert d["orders"][0] == {"member": "d10", "order": 1.0,
                              "speed_ratio": speed_ratio(model, "d10"),
                              "per_rev": speed_ratio(model, "d10")}
    assert {"member", "order", "speed_ratio"} <= set(d["critical_speeds"][0])


def test_order_critical_speeds_with_rotors_are_roots_of_f_equals_order_times_speed():
    """xv15_config2, a 2.5/rev rotor order (no n/rev line shares it): at every critical
    speed an independent FEM solve has a mode at 2.5 rpm / 60 Hz."""
    model = rotortrain.load("xv15_config2")
    res = campbell(model, np.linspace(0.0, 600.0, 13), harmonics=1, count=6,
                   orders=["r1:2.5"], operating=565.0)
    order = [c for c in res.crossings if c.line is not None]
    assert len(order) >= 3
    for c in order:
        f = BACKENDS["tmm"].modes(model, rpm=c.rpm, count=6).frequencies_hz
        assert np.min(np.abs(f - 2.5 * c.rpm / 60)) <= 1e-8 * c.frequency_hz
    op = res.to_dict()["operating"]
    near = min(res.crossings, key=lambda c: abs(c.rpm - 565.0))
    assert op["nearest_critical_speed"]["rpm"] == near.rpm
    assert op["margin_percent"] == pytest.approx(100 * (near.rpm - 565.0) / 565.0)
    assert "operating speed 565 rpm: nearest critical speed" in res.table()


@pytest.mark.parametrize("argv, message", [
    (["--operating", "700"], "inside the swept range 0-600 rpm"),
    (["--operating", "nan"], "inside the swept range"),
    (["--fmax", "-1", "--plot", "x.png"], "finite number of Hz > 0"),
    (["--fmax", "50", "--no-certify"], "add --plot FILE"),
    (["--orders", "r1"], "expected MEMBER:ORDER"),
    (["--orders", "r1:2,x"], "order 'x' is not a finite number > 0"),
    (["--orders", "r1:0"], "order '0' is not a finite number > 0"),
    (["--orders", "TAIL:1"], "no rotor or disk 'TAIL'"),
    (["--harmonics", "0"], "0 only with --orders"),
])
def test_campbell_flags_refuse_bad_values(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = main(["campbell", "xv15_config2", "--rpm", "0:600:3", *argv])
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err
    assert not (tmp_path / "x.png").exists()


def test_sensitivity_plot_raw_needs_plot(capsys):
    assert main(["sensitivity", "wang_xia_2022", "--plot-raw"]) == 2
    assert "add --plot FILE" in capsys.readouterr().err


def test_close_pairs_and_neighbouring_styles():
    f = np.array([[1.0, 50.0, 50.2, 80.0], [1.0, 51.0, 51.3, 70.0]])
    assert plots.close_pairs(f, [1, 2, 3]) == {2: 1}
    styles = [plots.mode_style(k) for k in range(12)]
    assert all(a[0] != b[0] and a[1] != b[1] for a, b in zip(styles, styles[1:]))


@pytest.fixture
def figures(monkeypatch):
    """Every figure saved, kept open for inspection (and still written)."""
    kept = []
    original = plots.save_figure

    def keep(fig, path):
        kept.append(fig)
        out = original(fig, path)         # drawn by savefig; pyplot closes it afterwards
        fig.test_renderer = fig.canvas.get_renderer()
        return out

    monkeypatch.setattr(plots, "save_figure", keep)
    return kept


def _png(path):
    data = path.read_bytes()
    assert len(data) > 10_000 and data[:8] == b"\x89PNG\r\n\x1a\n"


def _legend_right_of(fig, ax):
    leg = ax.get_legend() or fig.legends[0]
    renderer = fig.test_renderer
    return leg.get_window_extent(renderer).x0 >= ax.get_window_extent(renderer).x1


def _no_overlap(texts, renderer):
    boxes = [t.get_window_extent(renderer) for t in texts if t.get_text()]
    return all(not a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])


def test_campbell_plot_renders_orders_operating_fmax(figures, tmp_path):
    model = rotortrain.load("wang_xia_2022")
    res = campbell(model, np.linspace(0.0, 3000.0, 16), solver="tmm", harmonics=2,
                   orders=["d10:1", "d1:2"], operating=1500.0)
    path = plots.campbell_plot(res, tmp_path / "c.png", fmax=80.0)
    _png(path)
    fig = figures[-1]
    ax = fig.axes[0]
    assert ax.get_xlabel() == "speed of disk d1 [rpm]" and ax.get_ylabel() == "frequency [Hz]"
    assert ax.get_ylim() == (0.0, 80.0)
    assert _legend_right_of(fig, ax)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "operating speed 1500 rpm" in labels
    assert any(t.startswith("d10 orders 1 (speed 40.9") for t in labels)
    vertical = [ln for ln in ax.get_lines() if np.allclose(ln.get_xdata(), 1500.0)]
    assert vertical                                  # the operating line
    texts = [t.get_text() for t in ax.texts]
    assert "2/rev = d1 2x" in texts and "d10 1x" in texts   # coinciding lines share a label


def test_sensitivity_bars_one_panel_per_kind_each_element_once(figures, tmp_path, capsys):
    out = tmp_path / "s.png"
    assert main(["sensitivity", "wang_xia_2022", "--plot", str(out)]) == 0
    _png(out)
    fig = figures[-1]
    axes = [a for a in fig.axes if a.get_ylabel()]
    assert len(axes) == 3                             # inertia, stiffness, gear ratio
    assert [a.get_title(loc="left") for a in axes] == [
        "inertia (p in kg m²)", "stiffness (p in N m/rad)", "gear ratio (p in -)"]
    assert all(a.get_ylabel() == "(p/λ) dλ/dp [-]" for a in axes)     # normalised default
    renderer = fig.test_renderer
    ticks = [[t.get_text() for t in a.get_xticklabels()] for a in axes]
    assert sorted(ticks[0]) == sorted(d.id for d in rotortrain.load("wang_xia_2022").disks)
    assert all(len(set(t)) == len(t) for t in ticks)                  # each element once
    assert all(_no_overlap(a.get_xticklabels(), renderer) for a in axes)
    assert _legend_right_of(fig, axes[0])


def test_roots_plot_labels_in_words_legend_below_and_no_poles(figures, tmp_path):
    from rotortrain.roots import roots_report

    model = rotortrain.load("wang_xia_2022")
    path = plots.plot_frequency_function(model, roots_report(model), tmp_path / "r.png")
    _png(path)
    fig = figures[-1]
    ax = fig.axes[0]
    assert ax.get_ylabel() == "signed log |F| (pole-free frequency function)"
    renderer = fig.test_renderer
    assert (ax.get_legend().get_window_extent(renderer).y1
            <= ax.get_window_extent(renderer).y0)      # below the axes: clear of the staircase
    # pole-free: G keeps its sign across every pole that is not a root, and changes it at
    # every root (the roots of both back-ends)
    omega, _ = rotortrain.tmm.poles(model, 2 * math.pi * 0.01, 2 * math.pi * 200.0)
    roots = BACKENDS["fem"].modes(model).frequencies_hz[1:]
    for fp in omega / (2 * math.pi):
        if np.min(np.abs(roots - fp)) > 1e-6 * fp:
            sign, logg, _, _ = plots.pole_free_function(model, fp * (1 + np.array([-1e-7, 1e-7])))
            assert sign[0] == sign[1] and abs(logg[0] - logg[1]) < 1e-3
    for fr in roots:
        sign, _, _, _ = plots.pole_free_function(model, fr * (1 + np.array([-1e-7, 1e-7])))
        assert sign[0] == -sign[1]


GEARED = """schema = 1
name = "geared_rotor"
title = "engine E, a 20:1 reduction gear to G, mast to hub H with a 3-bladed rotor"
[[disk]]
id = "E"
inertia = 0.5
[[disk]]
id = "G"
inertia = 2.0
[[disk]]
id = "H"
inertia = 10.0
[[gear]]
id = "reduction"
between = ["E", "G"]
ratio = 0.05
[[shaft]]
id = "mast"
between = ["G", "H"]
stiffness = 1.0e5
[[rotor]]
id = "r1"
hub = "H"
blades = 3
root = "hinged"
root_radius = 0.4
lag_spring = 1.0e5
lag_damper = 0.0
[rotor.rigid_blade]
J_xixi = 200.0
J_xipsi = 250.0
J_psipsi = 400.0
S_xi = 100.0
"""


def test_the_readme_20_to_1_reduction_makes_the_engine_order_20_per_rev(tmp_path):
    path = tmp_path / "geared.toml"
    path.write_text(GEARED)
    model = rotortrain.load(str(path))
    assert speed_ratio(model, "E") == pytest.approx(20.0, rel=1e-15)
    assert speed_ratio(model, "G") == speed_ratio(model, "H") == speed_ratio(model, "r1") == 1.0
    line, = order_lines(model, ["E:1"])
    assert line.per_rev == pytest.approx(20.0, rel=1e-15)


def test_orders_on_the_flexible_fast_path():
    """--fast (sorted frequencies, no shapes) takes the same order lines: its 2.5/rev
    critical speed is a root of f = 2.5 rpm / 60 for an independent flexible TMM solve."""
    model = rotortrain.load("leadlag_validation")
    res = campbell(model, np.linspace(0.0, 600.0, 7), solver="tmm", blades="flexible",
                   fast=True, count=6, orders={"r1": [2.5]})
    order = [c for c in res.crossings if c.line is not None]
    assert len(order) == 1 and order[0].line.member == "r1"
    c = order[0]
    f = BACKENDS["tmm"].modes(model, rpm=c.rpm, blades="flexible", count=6).frequencies_hz
    assert np.min(np.abs(f - 2.5 * c.rpm / 60)) <= 1e-8 * c.frequency_hz


def test_harmonics_0_with_orders_draws_the_order_lines_only(capsys):
    import json

    assert main(["campbell", "wang_xia_2022", "--rpm", "0:3000:7", "--harmonics", "0",
                 "--orders", "d10:1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["harmonics"] == 0 and doc["critical_speeds"]
    assert all(c["member"] == "d10" and c["order"] == 1.0 for c in doc["critical_speeds"])
