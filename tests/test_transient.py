"""Transients (issue 15 item 3): both back-ends against closed forms, the static solution,
each other on every bundled model, and the energy balance; bad input through the CLI."""
import json
import math

import numpy as np
import pytest

import rotortrain
from rotortrain import fem, tmm
from rotortrain.cli import main
from rotortrain.common import RotortrainError, loads
from rotortrain.common.edit import replace_element
from rotortrain.common.time_response import History, parse_torque

PAIR = """
schema = 1
name = "pair"
[[disk]]
id = "a"
inertia = 2.0
{a_extra}
[[disk]]
id = "b"
inertia = 3.0
{b_extra}
[[shaft]]
id = "s"
between = ["a", "b"]
stiffness = 100.0
damping = {c}
"""
SOLVERS = (fem.transient, tmm.transient)


def pair(c=0.0, a_extra="", b_extra=""):
    return loads(PAIR.format(c=c, a_extra=a_extra, b_extra=b_extra))


@pytest.mark.parametrize("solve", SOLVERS)
def test_free_pair_step_is_uniform_acceleration_plus_the_closed_form_oscillation(solve):
    """Step T on a of a free undamped pair: shaft torque -T Jb/J (1 - cos wt), angles the
    mean T t^2 / (2J) plus the elastic part, speeds their derivatives."""
    T, t = 10.0, np.linspace(0.0, 2.0, 401)
    r = solve(pair(), {"a": T}, ["s", "a", "b"], t, speeds=True)
    w = math.sqrt(100.0 * (1 / 2 + 1 / 3))
    tau = -T * 3 / 5 * (1 - np.cos(w * t))
    mean = T / 5 * t ** 2 / 2
    assert np.max(np.abs(r["s"] - tau)) < 1e-10 * T
    assert np.max(np.abs(r["a"] - (mean - 3 / 5 * tau / 100))) < 1e-11
    assert np.max(np.abs(r["b.speed"] - (T / 5 * t + 2 / 5 * (-T * 3 / 5 * w * np.sin(w * t))
                                         / 100))) < 1e-10
    assert r.final[0] == pytest.approx(-6.0, rel=1e-12)          # the oscillation's mean
    assert math.isnan(r.final[1]) and math.isnan(r.final[3])     # a free model drifts


@pytest.mark.parametrize("solve", SOLVERS)
def test_grounded_damped_step_is_the_one_dof_closed_form(solve):
    """a grounded, b on a shaft k, c: J x'' + c x' + k x = T H(t - t0); the shaft torque
    k x + c x' and the final value T = the static solution."""
    k, c, J, T, t0 = 100.0, 4.0, 3.0, 7.0, 0.13
    model = pair(c, a_extra="grounded = true")
    t = np.linspace(0.0, 3.0, 601)
    r = solve(model, {"b": History.step(T, t0)}, ["b", "s"], t, speeds=True)
    wn, z = math.sqrt(k / J), c / (2 * math.sqrt(k * J))
    wd, tt = wn * math.sqrt(1 - z * z), np.maximum(t - t0, 0.0)
    x = T / k * (1 - np.exp(-z * wn * tt) * (np.cos(wd * tt) + z / math.sqrt(1 - z * z)
                                            * np.sin(wd * tt)))
    v = T / (J * wd) * np.exp(-z * wn * tt) * np.sin(wd * tt)
    assert np.max(np.abs(r["b"] - x)) < 1e-12
    assert np.max(np.abs(r["b.speed"] - v)) < 1e-11
    assert np.max(np.abs(r["s"] - (k * x + c * v))) < 1e-9
    assert r.final[0] == pytest.approx(T / k, rel=1e-12)          # static: K^-1 T
    assert r.final[1] == pytest.approx(T, rel=1e-12)


@pytest.mark.parametrize("solve", SOLVERS)
def test_steady_constant_speed_with_a_damper_to_ground(solve):
    """Free pair, damper c_b to ground on b, steady T on a: constant speed T / c_b, the shaft
    carrying -T; nothing changes (a zero step), so the histories are that steady state."""
    T, cb = 50.0, 5.0
    model = pair(b_extra=f"damping = {cb}")
    t = np.linspace(0.0, 1.0, 101)
    r = solve(model, {"a": 0.0}, ["s", "b"], t, steady={"a": T}, speeds=True)
    assert np.max(np.abs(r["s"] + T)) < 1e-9 * T
    assert np.max(np.abs(r["b.speed"] - T / cb)) < 1e-9 * T / cb
    assert np.allclose(np.diff(r["b"]), T / cb * np.diff(t), rtol=1e-9, atol=0)


def test_ramp_and_samples_are_exact_first_order_hold():
    """A ramp equals its samples at the knots (linear between: exact), and the callable of a
    linear function sampled on the grid equals it too."""
    model = pair(2.0, a_extra="grounded = true")
    t = np.linspace(0.0, 1.0, 201)
    a = fem.transient(model, {"b": History.ramp(5.0, 0.1, 0.3)}, ["s"], t)
    b = fem.transient(model, {"b": ([0.0, 0.1, 0.4], [0.0, 0.0, 5.0])}, ["s"], t)
    c = fem.transient(model, {"b": lambda x: 5.0 * min(max(x - 0.1, 0.0) / 0.3, 1.0)}, ["s"],
                      np.linspace(0.0, 1.0, 401))       # knots 0.1, 0.4 on this grid
    assert np.max(np.abs(a["s"] - b["s"])) < 1e-12
    assert np.max(np.abs(a["s"] - c["s"][::2])) < 1e-11
    assert "first-order hold" in c.diagnostics["input_notes"][0]


def _bundled_cases():
    """Every bundled model with massless shafts and a free disk (the Table 7 blade models'
    only disk is a grounded hub: no disk angle or shaft torque of theirs moves)."""
    for name in rotortrain.bundled_models():
        model = rotortrain.load(name)
        if any(s.inertia > 0 for s in model.shafts) or all(d.grounded for d in model.disks):
            continue
        yield name


@pytest.mark.parametrize("name", list(_bundled_cases()))
def test_fem_equals_tmm_on_every_bundled_model(name):
    """Issue 15: the two back-ends' transients agree to 1e-6 relative (rigid blades, 565 rpm
    with rotors; hub dampers on the xv15 models, from their steady state)."""
    model = rotortrain.load(name)
    free = [d.id for d in model.disks if not d.grounded]
    rpm = 565.0 if model.rotors else 0.0
    steady = None
    if name.startswith("xv15"):
        for hub in [r.hub for r in model.rotors] or ["H1", "H2"]:
            model = replace_element(model, hub, damping=600.0)
        steady = {free[0]: 1000.0}
    load = free[0]
    measure = [d.id for d in model.disks[-1:]] + [s.id for s in model.shafts[:3]]
    f_top = np.abs(fem.modes(model, rpm=rpm).s.imag).max() / (2 * np.pi)
    t = np.linspace(0.0, 0.5, int(0.5 * 4.5 * max(f_top, 1.0)) + 2)
    args = (model, {load: History.step(-300.0, 0.01)}, measure, t)
    a = fem.transient(*args, steady=steady, rpm=rpm, speeds=True)
    b = tmm.transient(*args, steady=steady, rpm=rpm, speeds=True)
    scale = np.max(np.abs(a.values), axis=0)
    assert np.all(scale > 0)
    assert np.max(np.abs(a.values - b.values) / scale) < 1e-6


@pytest.mark.parametrize("rotor", ["mbc", "blades"])
def test_fem_equals_tmm_with_gyroscopic_and_blade_coordinates(rotor):
    model = rotortrain.load("xv15_config2")
    t = np.linspace(0.0, 0.3, 301)
    args = (model, {"E1": History.ramp(100.0, 0.0, 0.02)}, ["KCG1", "H2"], t)
    a = fem.transient(*args, rpm=458.0, rotor=rotor)
    b = tmm.transient(*args, rpm=458.0, rotor=rotor)
    scale = np.max(np.abs(a.values), axis=0)
    assert np.max(np.abs(a.values - b.values) / scale) < 1e-6


def test_energy_balance_work_in_equals_kinetic_potential_and_dissipated():
    """Three disks, shaft and ground dampers: int T dtheta = KE + PE + dissipated, by
    Simpson on a fine grid (the histories are exact at the grid points)."""
    model = loads("""
schema = 1
name = "three"
[[disk]]
id = "a"
inertia = 1.5
[[disk]]
id = "b"
inertia = 0.8
damping = 0.7
[[disk]]
id = "c"
inertia = 2.2
[[shaft]]
id = "s1"
between = ["a", "b"]
stiffness = 400.0
damping = 1.1
[[shaft]]
id = "s2"
between = ["b", "c"]
stiffness = 250.0
""")
    from scipy.integrate import simpson

    t = np.linspace(0.0, 2.0, 2001)
    r = fem.transient(model, {"a": History.ramp(3.0, 0.05, 0.1)}, ["a", "b", "c"], t,
                      speeds=True)
    va, vb, vc = r["a.speed"], r["b.speed"], r["c.speed"]
    T = np.interp(t, [0.05, 0.15], [0.0, 3.0])
    work = simpson(T * va, x=t)
    ke = 0.5 * (1.5 * va ** 2 + 0.8 * vb ** 2 + 2.2 * vc ** 2)[-1]
    pe = 0.5 * (400.0 * (r["b"] - r["a"]) ** 2 + 250.0 * (r["c"] - r["b"]) ** 2)[-1]
    lost = simpson(0.7 * vb ** 2 + 1.1 * (vb - va) ** 2, x=t)
    assert ke + pe + lost == pytest.approx(work, rel=1e-9)        # measured 2.7e-12


def test_torque_syntax():
    assert parse_torque("E1=-5@0.2") == ("E1", History.step(-5.0, 0.2))
    assert parse_torque("E1=5@0.1/0.05")[1] == History.ramp(5.0, 0.1, 0.05)
    h = History.step(1.0, 0.1) + History.ramp(2.0, 0.0, 0.2)
    assert h(0.1, -1) == pytest.approx(1.0) and h(0.1, +1) == pytest.approx(2.0)


def _run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("argv, words", [
    (["--torque", "nope=1", "--measure", "KCG1"], "not a disk"),
    (["--torque", "KCG1=1", "--measure", "KCG1"], "is a shaft"),
    (["--torque", "E1=1", "--measure", "nope"], "not a disk, shaft"),
    (["--torque", "E1=x", "--measure", "KCG1"], "ID=VALUE"),
    (["--torque", "E1=1", "--measure", "KCG1", "--time", "0:-1:10"], "reversed"),
    (["--torque", "E1=1", "--measure", "KCG1", "--time", "0:1:100"], "cannot resolve mode"),
    (["--torque", "E1=1", "--measure", "KCG1", "--steady", "E1"], "ID=TORQUE"),
    (["--torque", "E1=1@-0.1", "--measure", "KCG1"], "T0 >= 0"),
    (["--torque", "E1=1", "--measure", "KCG1", "--time", "0:1:1"], "one point"),
])
def test_bad_input_exits_2_with_one_line(capsys, argv, words):
    if "--time" not in argv:
        argv = argv + ["--time", "0:0.1:101"]
    rc, out, err = _run(capsys, "transient", "xv15_config2", *argv)
    assert rc == 2 and words in err and len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err


def test_coarse_step_names_the_mode_and_the_step_that_would_do(capsys):
    rc, _, err = _run(capsys, "transient", "xv15_config2", "--torque", "E1=1", "--measure",
                      "KCG1", "--time", "0:1:100")
    assert rc == 2 and "177.6" in err and "--time 0:1:" in err
    rc, out, _ = _run(capsys, "transient", "xv15_config2", "--torque", "E1=1", "--measure",
                      "KCG1", "--time", "0:1:100", "--fmax", "20", "--json")
    assert rc == 0 and json.loads(out)["diagnostics"]["highest_mode_hz"] < 20


def test_shafts_with_inertia_fem_meshed_converges():
    """The FEM meshes shafts with inertia (shaft_elements; the default mesh is above the
    dense limit, said so) and converges at second order: the 8 / 16 / 32-element torques'
    differences fall by about 4 (the TMM's truncation: tests/test_transient_distributed.py)."""
    model = rotortrain.load("xv15_config1_interconnect")
    t = np.linspace(0.0, 0.05, 201)
    args = (model, {"E": History.step(100.0, 0.0)}, ["KCG1"], t)
    with pytest.raises(RotortrainError, match="shaft_elements"):
        fem.transient(*args, fmax=200.0)
    runs = [fem.transient(*args, fmax=800.0, shaft_elements=n)["KCG1"] for n in (8, 16, 32)]
    d1, d2 = np.max(np.abs(runs[1] - runs[0])), np.max(np.abs(runs[2] - runs[1]))
    assert 3.0 < d1 / d2 < 5.0 and d2 < 1e-2 * np.max(np.abs(runs[2]))


def test_cli_json_layout(capsys, tmp_path):
    csv = tmp_path / "h.csv"
    rc, out, err = _run(capsys, "transient", "xv15_config2", "--torque", "E1=-100@0.01",
                        "--steady", "E1=100,E2=100", "--time", "0:0.05:51", "--measure",
                        "KCG1,H1", "--speeds", "--rpm", "565", "--json", "--csv", str(csv))
    assert rc == 0, err
    data = json.loads(out)
    assert {"model", "solver", "time_s", "response", "diagnostics"} <= set(data)
    assert data["response"]["KCG1"]["unit"] == "N m"
    assert data["response"]["H1.speed"]["quantity"] == "speed"
    assert len(data["response"]["H1"]["values"]) == len(data["time_s"]) == 51
    assert csv.read_text().splitlines()[0] == "time_s,KCG1 [N m],H1 [rad],H1.speed [rad/s]"


@pytest.mark.parametrize("name, load, rotor, rpm", [
    ("leadlag_validation", "r1.lag", None, 300.0),
    ("xv15_config2", "r2.blade2", "blades", 458.0),
    ("xv15_config2", "r1.lag", "mbc", 565.0)])
def test_blade_lag_couples_fem_equals_tmm(name, load, rotor, rpm):
    """Blade tip couples (ROTOR.lag, ROTOR.bladeK) as transient loads: each back-end's own
    load term (FEM: generalised forces; TMM: the tree recursion), equal to 1e-6."""
    model = rotortrain.load(name)
    t = np.linspace(0.0, 0.2, 201)
    args = (model, {load: History.ramp(10.0, 0.0, 0.01)}, [s.id for s in model.shafts[:4]], t)
    a = fem.transient(*args, rpm=rpm, rotor=rotor, fmax=240.0)
    b = tmm.transient(*args, rpm=rpm, rotor=rotor, fmax=240.0)
    scale = np.max(np.abs(a.values), axis=0)
    assert np.all(scale > 0)
    assert np.max(np.abs(a.values - b.values) / scale) < 1e-6


def test_grid_limits_and_the_resolution_boundary():
    """README limits: 200 000 output times, 200 step sizes, 4 points per period of the
    highest mode asked for (a step just at it accepted, just above refused)."""
    from rotortrain.common import time_response as tr

    with pytest.raises(RotortrainError, match="200000"):
        tr.check_times(np.linspace(0.0, 1.0, tr.MAX_TIMES + 1))
    assert tr.MAX_STEP_SIZES == 200 and tr.MIN_POINTS_PER_PERIOD == 4
    knots = History.sampled(np.cumsum(np.arange(1, 203) * 1e-4), np.zeros(202))
    with pytest.raises(RotortrainError, match="more than 200 distinct step sizes"):
        fem.transient(pair(1.0, a_extra="grounded = true"), {"b": knots}, ["s"],
                      np.linspace(0.0, 2.1, 3), fmax=0.1)
    f = 10.0
    ok = np.linspace(0.0, 1.0, 41)                     # step 1/40 = 1 / (4 f)
    assert tr.check_resolution(ok, [0.0, f]) == f
    with pytest.raises(RotortrainError, match="cannot resolve mode 2"):
        tr.check_resolution(np.linspace(0.0, 1.0, 40), [0.0, f])


def test_dense_limit_and_a_lost_pole_are_refused(monkeypatch):
    """Above 500 reduced coordinates the FEM transient refuses; a TMM pole sum that misses a
    pole differs from tmm.transfer at the test points and is refused."""
    import importlib

    tt = importlib.import_module("rotortrain.tmm.transient")   # the module, not the function

    disks = "\n".join(f'[[disk]]\nid = "d{i}"\ninertia = 1.0' for i in range(501))
    shafts = "\n".join(f'[[shaft]]\nid = "s{i}"\nbetween = ["d{i}", "d{i + 1}"]\n'
                       f'stiffness = 1.0' for i in range(500))
    chain = loads(f'schema = 1\nname = "chain501"\n{disks}\n{shafts}\n')
    with pytest.raises(RotortrainError, match="above the transient limit of 500"):
        fem.transient(chain, {"d0": 1.0}, ["s0"], np.linspace(0, 1, 11), fmax=0.1)
    real = tt.poles_of
    monkeypatch.setattr(tt, "poles_of", lambda listing: (real(listing)[0][1:],
                                                         real(listing)[1]))
    with pytest.raises(RotortrainError, match="modal sum differs from tmm.transfer"):
        tmm.transient(pair(), {"a": 1.0}, ["s"], np.linspace(0, 1, 101))


def test_one_engine_inoperative_steady_values_are_the_static_torque_split():
    """rotortrain/oei.py (make reproduce): with equal hub dampers each rotor absorbs half the
    live power, so configuration 2's interconnect goes from 0 to Q/2 and configuration 1's
    cross shafts from Q to Q/2 (torque balance); both back-ends give the same histories."""
    from rotortrain import oei

    t = np.linspace(0.0, 1.0, 1001)
    c2 = oei.run("xv15_config2", "step", time_s=t)
    c1 = oei.run("xv15_config1", "ramp", time_s=t)
    assert abs(c2["KCG1"][0]) < 1e-9 * oei.Q
    assert c2.final[0] == pytest.approx(oei.Q / 2, rel=1e-9)
    assert c1["KCG1"][0] == pytest.approx(-oei.Q, rel=1e-9)
    assert c1.final == pytest.approx([-oei.Q / 2] * 2, rel=1e-9)
    other = oei.run("xv15_config2", "step", solver="tmm", time_s=t)
    assert np.max(np.abs(other.values - c2.values)) < 1e-6 * oei.Q


def test_a_grid_that_starts_later_keeps_the_earlier_knots():
    """The march starts at t = 0 whatever the first output time: a step at 0.05 s seen on a
    grid from 0.2 s equals the same step on a grid from 0."""
    model = pair(3.0, a_extra="grounded = true")
    full = fem.transient(model, {"b": History.step(2.0, 0.05)}, ["s"], np.linspace(0, 1, 201))
    late = fem.transient(model, {"b": History.step(2.0, 0.05)}, ["s"],
                         np.linspace(0.2, 1, 161))
    assert np.max(np.abs(full["s"][40:] - late["s"])) < 1e-12


def test_flexible_blades_fem_converges_to_the_tmm():
    """Flexible blades: the TMM superposes the modes tmm.modes lists (its check against
    tmm.transfer bounds what the others carry); the FEM with 16 elements per blade agrees to
    1e-6 (measured 1.3e-7; 8 elements 8.5e-7, 32 elements 1e-8)."""
    model = rotortrain.load("xv15_config2_table7")
    t = np.linspace(0.0, 0.2, 201)
    args = (model, {"E1": History.step(100.0, 0.0)}, ["KCG1", "H1"], t)
    b = tmm.transient(*args, rpm=565.0, blades="flexible", fmax=300.0)
    a = fem.transient(*args, rpm=565.0, blades="flexible", elements=16, fmax=300.0)
    scale = np.max(np.abs(a.values), axis=0)
    assert np.max(np.abs(a.values - b.values) / scale) < 1e-6
    assert b.diagnostics["residue_check"] < 1e-7


def test_fem_equals_tmm_with_one_lag_damper_inoperative():
    """Issue 15 item 1/3 'one damper inoperative' in the transients: xv15_config2 with lag
    dampers (3000, 3000, 0) on both rotors ('blades'), a 20 ms ramp on E1 at 458 rpm: FEM = TMM
    to 1e-6 of each history's largest magnitude (the issue's transient tolerance; measured
    1.7e-13)."""
    import dataclasses

    base = rotortrain.load("xv15_config2")
    model = dataclasses.replace(base, rotors=tuple(dataclasses.replace(r, lag_damper=(
        3e3, 3e3, 0.0)) for r in base.rotors))
    t = np.linspace(0.0, 0.3, 301)
    args = (model, {"E1": History.ramp(100.0, 0.0, 0.02)}, ["KCG1", "H2", "KPG1"], t)
    a = fem.transient(*args, rpm=458.0, rotor="blades")
    b = tmm.transient(*args, rpm=458.0, rotor="blades")
    scale = np.max(np.abs(a.values), axis=0)
    assert np.max(np.abs(a.values - b.values) / scale) < 1e-6
