"""Elastic gear meshes (issue #16 item 1): ``[[gear]] mesh_stiffness`` / ``mesh_damping``.

The mesh is a torsional spring between the first member and the second referred by the
ratio: potential 1/2 K (theta_2 / n - theta_1)^2 (K, C referred to ``between[0]``).
Truth: closed forms derived here (two disks through a mesh; the proportional damper), the
first-order perturbation of a rigid gear by a compliance 1 / K, the other back-end (FEM MCS
and RCS against the TMM on random trees with elastic meshes), central differences for the
sensitivities, and the schema's messages for bad input (CLI exit 2).
"""
import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import rotortrain
from rotortrain.cli import main
from rotortrain.common import (ModelError, from_dict, get_parameter, kinematic_groups, loads,
                               model_to_dict, with_parameters)
from rotortrain.common.topology import speed_ratios

from conftest import toml_model, uniform_blade_rotor
from test_tmm_random_trees import random_tree

TWO = """
[[disk]]
id = "a"
inertia = 2.0
{ground}
[[disk]]
id = "b"
inertia = 0.5
[[gear]]
id = "g"
between = ["a", "b"]
ratio = 3.0
mesh_stiffness = 1.0e5
{mesh}
"""


def two(mesh="", ground=""):
    return loads(toml_model(TWO.format(mesh=mesh, ground=ground)))


def elastic_s(result):
    return np.array([s for s, rb in zip(result.s, result.rigid_body) if not rb])


SOLVERS = [("fem", dict(method="mcs")), ("fem", dict(method="rcs")), ("tmm", {})]


def modes(solver, model, **kw):
    return getattr(rotortrain, solver).modes(model, **kw)


@pytest.mark.parametrize("solver,kw", SOLVERS)
def test_two_disks_closed_form(solver, kw):
    """Two free disks J1, J2 through a mesh K of ratio n: M = diag(J1, J2), K v v^T with
    v = (-1, 1/n); one rigid mode (1, n) and omega^2 = K (1/J1 + 1/(n^2 J2)), shape
    theta_1 / theta_2 = -(1/n) J2 / J1 (momentum J1 th1 + n J2 th2 = 0)."""
    J1, J2, n, K = 2.0, 0.5, 3.0, 1e5
    r = modes(solver, two(), **kw)
    assert list(r.rigid_body) == [True, False]
    w = math.sqrt(K * (1 / J1 + 1 / (n * n * J2)))
    assert abs(r.s[1].imag - w) <= 1e-13 * w and r.s[1].real == 0.0
    a, b = r.shapes[1]
    assert abs(a / b - (-n * J2 / J1)) <= 1e-13 * n * J2 / J1
    assert abs(r.shapes[0][0] / r.shapes[0][1] - 1 / n) <= 1e-15


@pytest.mark.parametrize("solver,kw", SOLVERS)
def test_two_disks_damped_closed_form(solver, kw):
    """With a mesh damper C the damping is proportional (C v v^T): s^2 + (C/K) w0^2 s + w0^2
    = 0 for the elastic mode, s = 0 twice for the rigid one (no damper acts on it)."""
    J1, J2, n, K, C = 2.0, 0.5, 3.0, 1e5, 40.0
    r = modes(solver, two("mesh_damping = 40.0"), **kw)
    w2 = K * (1 / J1 + 1 / (n * n * J2))
    b = C / K * w2
    s = complex(-b / 2, math.sqrt(w2 - b * b / 4))
    got = [z for z in elastic_s(r) if z.imag > 0]
    assert len(got) == 1 and abs(got[0] - s) <= 1e-12 * abs(s), (got, s)


@pytest.mark.parametrize("solver,kw", SOLVERS)
def test_mesh_to_a_grounded_disk(solver, kw):
    """A mesh to a disk at rest is a spring to ground on the free one: K / n^2 referred to
    b, so omega^2 = K / (n^2 J2) (the rigid gear would hold b at rest)."""
    J2, n, K = 0.5, 3.0, 1e5
    r = modes(solver, two(ground="grounded = true"), **kw)
    assert not any(r.rigid_body) and len(r.s) == 1
    w = math.sqrt(K / (n * n * J2))
    assert abs(r.s[0].imag - w) <= 1e-13 * w


def test_topology_speed_ratio_and_summary(capsys, model_file):
    m = two()
    assert len(kinematic_groups(m)) == 2                  # a mesh does not lock a and b
    assert speed_ratios(m, "a") == {"a": 1.0, "b": 3.0}   # but the speed ratio is n
    assert from_dict(model_to_dict(m)) == m
    damped = two("mesh_damping = 40.0")
    assert damped.damped and from_dict(model_to_dict(damped)) == damped
    path = model_file(toml_model(TWO.format(mesh="mesh_damping = 40.0", ground="")))
    assert main(["validate", path]) == 0
    out = capsys.readouterr().out
    assert "elastic mesh 100000 N m/rad, 40 N m s/rad (referred to a)" in out
    assert "2 drive-train degrees of freedom" in out
    for solver in ("fem", "tmm"):     # referred to b (angle / speed ratio 3): rigid mode flat
        rigid = modes(solver, m, refer_to="b").shapes[0]
        assert abs(rigid[0] - rigid[1]) <= 1e-15 * abs(rigid[1])


BAD = {
    "zero stiffness": ("mesh_stiffness = 0.0", "must be > 0"),
    "negative stiffness": ("mesh_stiffness = -1.0e5", "must be > 0"),
    "infinite stiffness": ("mesh_stiffness = inf", "must be finite"),
    "nan stiffness": ("mesh_stiffness = nan", "must be finite"),
    "negative damping": ("mesh_stiffness = 1.0e5\nmesh_damping = -1.0", "must be >= 0"),
    "damping alone": ("mesh_damping = 1.0", "without 'mesh_stiffness'"),
    "text": ('mesh_stiffness = "stiff"', "mesh_stiffness"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_mesh_fields_exit_2(case, model_file, capsys):
    line, needle = BAD[case]
    body = TWO.replace("mesh_stiffness = 1.0e5\n{mesh}\n", line + "\n").format(ground="")
    assert main(["modes", model_file(toml_model(body))]) == 2
    out, err = capsys.readouterr()
    field = "mesh_damping" if "damping" in case else "mesh_stiffness"
    assert out == "" and "Traceback" not in err
    assert "gear 'g'" in err and f"'{field}'" in err and needle in err, err


def test_mesh_loop_still_refused():
    body = TWO.format(mesh="", ground="") + """
[[shaft]]
id = "s"
between = ["a", "b"]
stiffness = 1.0e4
"""
    with pytest.raises(ModelError, match="gear loop"):
        loads(toml_model(body))


CHAIN = """
[[disk]]
id = "d1"
inertia = 1.0
[[disk]]
id = "d2"
inertia = 0.3
[[disk]]
id = "d3"
inertia = 0.2
[[disk]]
id = "d4"
inertia = 4.0
[[shaft]]
id = "s1"
between = ["d1", "d2"]
stiffness = 2.0e4
[[shaft]]
id = "s2"
between = ["d3", "d4"]
stiffness = 5.0e4
[[gear]]
id = "g"
between = ["d2", "d3"]
ratio = 2.5
{mesh}
"""


@pytest.mark.parametrize("solver", ["fem", "tmm"])
def test_stiff_mesh_recovers_rigid_gear_at_first_order(solver):
    """As K -> oo the rigid-gear frequencies are recovered with an error linear in 1/K:
    a compliance 1/K in series with the constraint lowers each eigenvalue by
    T^2 / (K x^T M x) to first order, T the mesh torque on d2 in the rigid-gear mode x
    (the d'Alembert torque of the first side: T = -w^2 (J1 x1 + J2 x2))."""
    rigid = loads(toml_model(CHAIN.format(mesh="")))
    ref = modes(solver, rigid)
    J = np.array([1.0, 0.3, 0.2, 4.0])
    for k in (1, 2):                                   # both elastic modes of the rigid gear
        w_r = ref.s[k].imag
        x = ref.shapes[k]
        T = -w_r ** 2 * (J[0] * x[0] + J[1] * x[1])
        coef = T * T / float(x @ (J * x))              # K (w_r^2 - w^2) -> coef
        errs = []
        for K in (1e8, 1e9, 1e10):
            m = loads(toml_model(CHAIN.format(mesh=f"mesh_stiffness = {K:e}")))
            w = modes(solver, m).s[k].imag
            errs.append(w_r ** 2 - w ** 2)
            assert abs(K * errs[-1] / coef - 1.0) <= 30.0 * coef / (K * w_r ** 2) + 1e-5
        assert 9.9 < errs[0] / errs[1] < 10.1 and 9.9 < errs[1] / errs[2] < 10.1


def with_elastic_meshes(model, rng, damped):
    """The tree with about half its gears made elastic (K comparable to its shafts, referred
    to the first member; a mesh damper on some when damped)."""
    gears = []
    for g in model.gears:
        if rng.random() < 0.5:
            c = float(10 ** rng.uniform(-2, 2)) if damped and rng.random() < 0.5 else 0.0
            g = dataclasses.replace(g, mesh_stiffness=float(10 ** rng.uniform(2, 8)),
                                    mesh_damping=c)
        gears.append(g)
    return from_dict(model_to_dict(dataclasses.replace(model, gears=tuple(gears))))


def assert_same_roots(a, b, rtol):
    """Same number of roots and of rigid-body modes; each root of a within rtol |s| of its
    partner in b (the best one-to-one matching)."""
    sa, sb = np.asarray(a.s), np.asarray(b.s)
    assert len(sa) == len(sb)
    assert list(a.rigid_body).count(True) == list(b.rigid_body).count(True)
    diff = np.abs(sa[:, None] - sb[None, :])
    gap = diff / np.maximum(np.maximum(np.abs(sb), 1e-300)[None, :], diff * 1e-200)
    rows, cols = linear_sum_assignment(gap)
    for i, j in zip(rows, cols):
        assert abs(sa[i] - sb[j]) <= rtol * max(abs(sb[j]), 1e-300), (sa[i], sb[j])


@pytest.mark.parametrize("damped", [False, True])
def test_random_trees_fem_equals_tmm(damped):
    """Random geared trees (shafts, rigid gears, grounded disks, identical branches) with
    elastic meshes: FEM (MCS and RCS) = TMM to 1e-9, root by root (|s| relative)."""
    rng = np.random.default_rng(16)
    checked = 0
    for _ in range(40 if not damped else 25):
        model = random_tree(rng, n_max=12, damped=damped, decades=3.0)
        if not model.gears:
            continue
        model = with_elastic_meshes(model, rng, damped)
        if not any(g.elastic for g in model.gears):
            continue
        t = rotortrain.tmm.modes(model)
        for method in ("mcs", "rcs"):
            assert_same_roots(rotortrain.fem.modes(model, method=method), t, 1e-9)
        checked += 1
    assert checked >= 10


SENS = CHAIN.replace('id = "d4"\ninertia = 4.0', 'id = "d4"\ninertia = 4.0\ndamping = 3.0')


@pytest.mark.parametrize("damped", [False, True])
@pytest.mark.parametrize("layout", ["forward", "reversed", "grounded"])
def test_sensitivities_fem_tmm_central_differences(damped, layout):
    """ds/dp for GEAR.mesh_stiffness, GEAR.mesh_damping and GEAR.ratio of an elastic mesh:
    FEM (analytic) = TMM (forward mode) = central differences (h = 1e-6 relative). Reversed
    (between = [d3, d2], ratio 0.4, the same physics with K referred to d3) the TMM hangs the
    mesh from its second member (K / n^2, which the ratio moves too); grounded: d1 and d2
    held, the mesh a spring to ground on d3."""
    mesh = "mesh_stiffness = 3.0e4" + ("\nmesh_damping = 2.0" if damped else "")
    text = (SENS if damped else CHAIN).format(mesh=mesh)
    if layout == "reversed":
        text = text.replace('between = ["d2", "d3"]\nratio = 2.5', 'between = ["d3", "d2"]\n'
                            'ratio = 0.4')
    elif layout == "grounded":
        text = text.replace('inertia = 0.3', 'inertia = 0.3\ngrounded = true')
    model = loads(toml_model(text))
    keys = ["g.mesh_stiffness", "g.ratio"] + (["g.mesh_damping"] if damped else [])
    f = rotortrain.fem.sensitivity(model, params=keys)
    t = rotortrain.tmm.sensitivity(model, params=keys)
    assert list(f.sensitivity_parameters) == keys == list(t.sensitivity_parameters)
    base = rotortrain.fem.modes(model)
    for j, key in enumerate(keys):
        p = get_parameter(model, key)
        h = 1e-6 * p
        up = rotortrain.fem.modes(with_parameters(model, {key: p + h})).s
        dn = rotortrain.fem.modes(with_parameters(model, {key: p - h})).s
        for i, s in enumerate(base.s):
            if base.rigid_body[i] or (damped and s.imag < 0):
                continue
            fd = (up[i] - dn[i]) / (2 * h)
            scale = abs(s) / p
            assert abs(f.ds[i, j] - fd) <= 1e-6 * scale, (key, i, f.ds[i, j], fd)
            assert abs(t.ds[i, j] - f.ds[i, j]) <= 1e-9 * scale, (key, i, t.ds[i, j], f.ds[i, j])


def xv15_with_mesh(damper=0.0, mesh_damping=0.0):
    """xv15_config1 with its shaft KPG1 (PG1 - H1) replaced by an elastic 2:1 reduction
    (K referred to PG1; the rotor then turns at half the pinion speed)."""
    m = rotortrain.load("xv15_config1")
    shafts = tuple(s for s in m.shafts if s.id != "KPG1")
    gear = rotortrain.common.Gear(id="GM1", between=("PG1", "H1"), ratio=0.5,
                                  mesh_stiffness=2.0e5, mesh_damping=mesh_damping)
    m = from_dict(model_to_dict(dataclasses.replace(m, shafts=shafts, gears=(gear,))))
    if damper:
        m = with_parameters(m, {f"{r.id}.c_xi": damper for r in m.rotors})
    return m


@pytest.mark.parametrize("rep", ["collective", "blades", "mbc"])
@pytest.mark.parametrize("rpm,damper,c_mesh", [(0.0, 0.0, 0.0), (458.0, 0.0, 0.0),
                                                (458.0, 1000.0, 50.0)])
def test_rotor_model_with_mesh_fem_equals_tmm(rep, rpm, damper, c_mesh):
    """A rotor on an elastic mesh, rigid blades in every representation, at rest and
    spinning, with lag and mesh dampers: FEM = TMM root by root to 1e-9."""
    model = xv15_with_mesh(damper, c_mesh)
    t = rotortrain.tmm.modes(model, rpm=rpm, rotor=rep)
    f = rotortrain.fem.modes(model, rpm=rpm, rotor=rep)
    assert_same_roots(f, t, 1e-9)


FLEX = """
[[disk]]
id = "E"
inertia = 20.0
[[disk]]
id = "PG"
inertia = 2.0
[[disk]]
id = "hub"
inertia = 30.0
[[shaft]]
id = "KE"
between = ["E", "PG"]
stiffness = 3.0e6
[[gear]]
id = "GM"
between = ["PG", "hub"]
ratio = 0.1
mesh_stiffness = 5.0e7
mesh_damping = {c}
"""


def flex_model(mesh_damping=0.0):
    """Three uniform flexible blades (conftest.uniform_blade_rotor: 0.4 ... 5.6 m, EI 1e6
    N m^2, 10 kg/m, two segments) on a hub driven through an elastic 10:1 reduction."""
    rotor = dataclasses.replace(
        uniform_blade_rotor(e=0.4, length=5.2, ei=1.0e6, m=10.0, segments=2), hub="hub",
        blades=3, lag_damper=(0.0,) * 3)
    model = loads(toml_model(FLEX.format(c=mesh_damping)))
    return from_dict(model_to_dict(dataclasses.replace(model, rotors=(rotor,))))


@pytest.mark.parametrize("rep,c_mesh", [("collective", 0.0), ("blades", 0.0),
                                         ("collective", 300.0)])
def test_flexible_blades_on_a_mesh_tmm_equals_converged_fem(rep, c_mesh):
    """Flexible blades on a hub driven through an elastic 10:1 reduction, at 565 rpm (and
    with a mesh damper: tmm/flexible_damped.py): the TMM's exact blade against the FEM
    Richardson-extrapolated from 32 and 64 elements (h^4), as tests/test_tmm_flexible.py
    holds the models without meshes: 1e-6."""
    from test_tmm_flexible import assert_close, fem_converged

    model = flex_model(c_mesh)
    t = rotortrain.tmm.modes(model, rpm=565.0, count=8, blades="flexible", rotor=rep)
    assert_close(t.frequencies_hz, fem_converged(model, 565.0, 8, rotor=rep))


def test_flexible_blade_sensitivities_on_a_mesh():
    """Flexible blades, undamped (tmm/flexible_sensitivity.py, energy forms: the mesh's
    twist w theta_b - theta_a, w = 1 / ratio): GEAR.mesh_stiffness and GEAR.ratio of the
    mesh, against central differences of the TMM's own exact frequencies (h = 1e-6) to
    1e-6 and against the FEM's analytic ones (96 elements) to 1e-5 (its discretisation)."""
    model = flex_model()
    keys = ["GM.mesh_stiffness", "GM.ratio"]
    kw = dict(rpm=565.0, count=6, blades="flexible")
    t = rotortrain.tmm.sensitivity(model, params=keys, **kw)
    f = rotortrain.fem.sensitivity(model, params=keys, **kw)
    base = t.s
    for j, key in enumerate(keys):
        p = get_parameter(model, key)
        h = 1e-6 * p
        up = rotortrain.tmm.modes(with_parameters(model, {key: p + h}), **kw).s
        dn = rotortrain.tmm.modes(with_parameters(model, {key: p - h}), **kw).s
        for i, s in enumerate(base):
            if t.rigid_body[i]:
                continue
            scale = abs(s) / p
            fd = (up[i] - dn[i]) / (2 * h)
            assert abs(t.ds[i, j] - fd) <= 1e-6 * scale, (key, i, t.ds[i, j], fd)
            assert abs(t.ds[i, j] - f.ds[i, j]) <= 1e-5 * scale, (key, i, t.ds[i, j], f.ds[i, j])


def mesh_chain(n, every, grounded=False, seed=3):
    """A chain of n disks (kg m^2 0.1 .. 10), shafts (1e4 .. 1e6 N m/rad) with every
    ``every``-th link an elastic mesh of ratio 0.5 .. 2 (and one rigid gear)."""
    rng = np.random.default_rng(seed)
    disks = [{"id": f"d{i}", "inertia": float(10 ** rng.uniform(-1, 1))} for i in range(n)]
    if grounded:
        disks[0]["grounded"] = True
    shafts, gears = [], []
    for i in range(n - 1):
        pair = [f"d{i}", f"d{i + 1}"]
        k = float(10 ** rng.uniform(4, 6))
        if i % every == every - 1:
            gears.append({"id": f"g{i}", "between": pair, "ratio": float(rng.uniform(0.5, 2)),
                          "mesh_stiffness": k})
        elif i == 1:
            gears.append({"id": f"g{i}", "between": pair, "ratio": 1.5})
        else:
            shafts.append({"id": f"s{i}", "between": pair, "stiffness": k})
    return from_dict({"schema": 1, "name": "chain", "disk": disks, "shaft": shafts,
                      "gear": gears})


@pytest.mark.parametrize("n,grounded", [(60, False), (260, True)])
def test_long_chains_every_fem_path_equals_tmm(n, grounded):
    """Chains past fem.lumped.JACOBI_MAX (tridiagonal path) and fem.large.SELECT_MIN (the
    O(n) selected path), the frequencies-only paths of both back-ends: FEM = TMM to 1e-9."""
    model = mesh_chain(n, 4, grounded)
    t = rotortrain.tmm.modes(model, count=12)
    for f in (rotortrain.fem.modes(model, count=12), rotortrain.fem.modes(model).truncate(12)):
        assert_same_roots(f, t, 1e-9)
    ft = rotortrain.tmm.frequencies(model, count=12)
    ff = rotortrain.fem.frequencies(model, count=12)
    np.testing.assert_allclose(ft, t.frequencies_hz, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ff, t.frequencies_hz, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("key,values", [("g.mesh_stiffness", [1e4, 3e4, 1e5, 1e7]),
                                        ("g.ratio", [0.3, 0.4, 2.0])])
@pytest.mark.parametrize("reversed_", [False, True])
def test_frequencies_grid_over_mesh_parameters(key, values, reversed_):
    """tmm.frequencies_grid over GEAR.mesh_stiffness and the mesh's ratio (the mesh hung
    from its first or its second member) equals tmm.frequencies of each edited model."""
    text = CHAIN.format(mesh="mesh_stiffness = 3.0e4")
    if reversed_:
        text = text.replace('between = ["d2", "d3"]', 'between = ["d3", "d2"]')
    model = loads(toml_model(text))
    grid = rotortrain.tmm.frequencies_grid(model, key, np.array(values))
    for row, v in zip(grid, values):
        ref = rotortrain.tmm.frequencies(with_parameters(model, {key: v}))
        np.testing.assert_allclose(row, ref, rtol=1e-14, atol=0.0)


@pytest.mark.parametrize("K", [1e-30, 1e-10, 1e10, 1e30])
@pytest.mark.parametrize("reversed_", [False, True])
@pytest.mark.parametrize("c_mesh", [0.0, 1e-3])
def test_mesh_stiffness_range_fem_equals_tmm(K, reversed_, c_mesh):
    """The README's range: mesh stiffnesses 1e-30 ... 1e30 N m/rad on the four-disk chain
    (shafts 2e4, 5e4 N m/rad), hung from either disk, undamped and damped: FEM = TMM to 1e-12
    root by root (measured: 6e-16 at worst)."""
    text = CHAIN.format(mesh=f"mesh_stiffness = {K:e}\nmesh_damping = {c_mesh}")
    if reversed_:
        text = text.replace('between = ["d2", "d3"]\nratio = 2.5', 'between = ["d3", "d2"]\n'
                            'ratio = 0.4')
    model = loads(toml_model(text))
    assert_same_roots(rotortrain.fem.modes(model), rotortrain.tmm.modes(model), 1e-12)


def test_campbell_and_sweep_through_a_mesh():
    """The speed ratio through an elastic mesh is its ratio: an order line of the pinion PG
    (driving the hub through the 10:1 mesh) is 10/rev of the rotor; the Campbell sweeps of
    both back-ends track the same frequencies (1e-9), and a sweep over GEAR.mesh_stiffness
    equals the modes of each edited model."""
    from rotortrain.campbell import campbell
    from rotortrain.sweep import sweep

    model = flex_model()
    rpm = [0.0, 300.0, 600.0]
    runs = [campbell(model, rpm, solver=s, count=4, orders=["PG:1"]) for s in ("fem", "tmm")]
    assert [(o.member, o.speed_ratio) for o in runs[0].orders] == [("PG", 10.0)]
    np.testing.assert_allclose(runs[1].sweep.eigenvalues, runs[0].sweep.eigenvalues,
                               rtol=1e-9, atol=1e-9)
    values = [1e6, 5e7, 1e9]
    sw = sweep(model, values, parameter="GM.mesh_stiffness", solver="tmm", count=4, rpm=300.0)
    for p, v in enumerate(values):
        ref = rotortrain.fem.modes(with_parameters(model, {"GM.mesh_stiffness": v}), rpm=300.0,
                                   count=4)
        np.testing.assert_allclose(np.sort_complex(sw.eigenvalues[p]), np.sort_complex(ref.s),
                                   rtol=1e-9, atol=1e-9)


def test_file_order_does_not_matter_with_meshes():
    """Shuffled elements (disks, shafts, gears) of a tree with elastic meshes, rigid gears
    and dampers: the FEM (canonical order) gives the same roots bit for bit, the TMM to 1e-13
    (README: file order does not matter)."""
    rng = np.random.default_rng(7)
    checked = 0
    while checked < 5:
        model = random_tree(rng, n_max=14, damped=True, decades=3.0)
        model = with_elastic_meshes(model, rng, True)
        if not any(g.elastic for g in model.gears):
            continue
        data = model_to_dict(model)
        for key in ("disk", "shaft", "gear"):
            data[key] = [data[key][i] for i in rng.permutation(len(data[key]))]
        shuffled = from_dict(data)
        a, b = rotortrain.fem.modes(model), rotortrain.fem.modes(shuffled)
        assert np.array_equal(np.sort_complex(a.s), np.sort_complex(b.s))
        assert_same_roots(rotortrain.tmm.modes(shuffled), rotortrain.tmm.modes(model), 1e-13)
        checked += 1


CASES_50 = 8      # trees with meshes per kind (undamped, damped): ~3 s warm in all


def test_random_trees_with_meshes_match_a_50_digit_reference():
    """Random trees with elastic meshes against the 50-digit reference built from the
    description alone (tests/test_tmm_random_trees.py::reference_matrices: a mesh adds
    K v v^T, v = (f_b / n) e_b - f_a e_a, and locks no group): undamped, every mode of both
    back-ends to 1e-12 of its own frequency; damped, the TMM to 1e-12 and the FEM to the 1e-9
    it certifies (relative to |s|); rigid modes exact. Measured worst: undamped TMM 2.0e-16,
    FEM 6.1e-16; damped TMM 2.1e-16, FEM 7.4e-16."""
    from test_tmm_random_trees import (RTOL_DAMPED, RTOL_UNDAMPED, assert_rigid_modes,
                                       matched_relative_errors, reference_eigenvalues,
                                       reference_omegas)

    rng = np.random.default_rng(1616)
    done = {False: 0, True: 0}
    while min(done.values()) < CASES_50:
        damped = done[False] >= CASES_50
        model = random_tree(rng, n_max=8, damped=damped, decades=3.0)
        if not model.gears:
            continue
        model = with_elastic_meshes(model, rng, damped)
        if not any(g.elastic for g in model.gears):
            continue
        if damped:
            ref, free = reference_eigenvalues(model)
        else:
            ref, free = reference_omegas(model)
        for solver in (rotortrain.tmm, rotortrain.fem):
            res = solver.modes(model)
            assert_rigid_modes(res, free, done)
            if damped:
                err = matched_relative_errors(np.asarray(res.eigenvalues, complex), ref)
                tol = RTOL_DAMPED[solver.__name__]
            else:
                got = np.array([m.omega_rad_s for m in res])
                assert len(got) == len(ref)
                err = np.abs(got[ref > 0] - ref[ref > 0]) / ref[ref > 0]
                tol = RTOL_UNDAMPED
            assert np.all(err <= tol), (solver.__name__, damped, err.max())
        done[damped] += 1


@pytest.mark.parametrize("rep", ["collective", "blades", "mbc"])
def test_rotor_model_mesh_sensitivities_fem_equals_tmm(rep):
    """A damped rotor model on an elastic mesh at 458 rpm: GEAR.mesh_stiffness,
    GEAR.mesh_damping and GEAR.ratio (with a lag damper and a disk inertia beside them), FEM
    = TMM as tests/test_tmm_sensitivity.py holds the bundled rotor models (1e-6 on
    (p/s) ds/dp)."""
    from test_tmm_sensitivity import assert_same_sensitivities

    model = xv15_with_mesh(1000.0, 50.0)
    keys = ["GM1.mesh_stiffness", "GM1.mesh_damping", "GM1.ratio", "r1.c_xi", "E.inertia"]
    t = rotortrain.tmm.sensitivity(model, rpm=458.0, rotor=rep, params=keys)
    f = rotortrain.fem.sensitivity(model, rpm=458.0, rotor=rep, params=keys)
    assert assert_same_sensitivities(t, f) >= 30
