"""Lumped FEM: closed forms, MCS = RCS, gear referral, rigid-body and damped conventions."""
import math

import numpy as np
import pytest

import rotortrain
from rotortrain.common import loads
from rotortrain.models import bundled_names

from conftest import toml_model


def fem(model, **kw):
    return rotortrain.fem.modes(model, **kw)


@pytest.mark.parametrize("name", bundled_names())
def test_mcs_equals_rcs_on_bundled_models(name):
    """Two independent constraint treatments (eq. 4-7 vs eq. 8-9) give one spectrum.

    A model with shafts with inertia (xv15_config1_interconnect) is compared on a
    200-element mesh per shaft, not the default 800: both treatments see the same mesh
    whatever its size, and 200 keeps the mesh above lumped.SPARSE_MIN coordinates (the
    sparse-factor path of the default mesh, asserted below). The RCS solve of the default
    mesh cost 29 s CPU of this test's 31 s; at 200 elements both take 0.35 s."""
    from rotortrain.fem import lumped

    model = rotortrain.load(name)
    kw = {}
    if any(s.inertia > 0 for s in model.shafts):
        kw = {"shaft_elements": 200}
    a, b = fem(model, method="mcs", **kw), fem(model, method="rcs", **kw)
    if kw:
        inside = a.diagnostics["shaft_elements"]["internal_coordinates"]
        assert inside > lumped.SPARSE_MIN
        assert b.diagnostics["shaft_elements"]["internal_coordinates"] == inside
    np.testing.assert_allclose(b.frequencies_hz, a.frequencies_hz, rtol=1e-10, atol=0)
    for ma, mb in zip(a.modes, b.modes):
        xa = np.array(list(ma.shape.values())).real
        xb = np.array(list(mb.shape.values())).real
        mac = (xa @ xb) ** 2 / ((xa @ xa) * (xb @ xb))
        assert mac > 1 - 1e-10


def test_two_disk_closed_form():
    """Free-free pair: omega^2 = k (J1 + J2) / (J1 J2); shape ratio -J1/J2; torque k x twist."""
    J1, J2, k = 3.0, 5.0, 7.0e4
    model = loads(toml_model(f"""
        [[disk]]
        id = "a"
        inertia = {J1}
        [[disk]]
        id = "b"
        inertia = {J2}
        [[shaft]]
        id = "s"
        between = ["a", "b"]
        stiffness = {k}
        """))
    res = fem(model)
    assert [m.rigid_body for m in res] == [True, False]
    assert res[0].eigenvalue == 0
    omega = math.sqrt(k * (J1 + J2) / (J1 * J2))
    assert res[1].omega_rad_s == pytest.approx(omega, rel=1e-13)
    assert res[1].eigenvalue.real == 0
    shape = res[1].shape
    assert shape["a"].real == pytest.approx(1.0)          # L-inf: |a| > |b| since J1 < J2
    assert shape["b"].real == pytest.approx(-J1 / J2, rel=1e-12)
    assert res[1].shaft_torque["s"].real == pytest.approx(k * (-J1 / J2 - 1.0), rel=1e-12)
    assert res[0].shape == {"a": 1.0, "b": 1.0}


GEARED = """
    [[disk]]
    id = "d1"
    inertia = 2.0
    [[disk]]
    id = "d2"
    inertia = 0.7
    [[disk]]
    id = "d3"
    inertia = 0.3
    [[disk]]
    id = "d4"
    inertia = 1.1
    [[shaft]]
    id = "s1"
    between = ["d1", "d2"]
    stiffness = 4.0e4
    [[gear]]
    id = "g"
    between = ["d2", "d3"]
    ratio = {n}
    [[shaft]]
    id = "s2"
    between = ["d3", "d4"]
    stiffness = 9.0e3
"""


@pytest.mark.parametrize("n", [0.25, 2.318, 7.0])
def test_gear_referral_invariance(n):
    """A geared chain equals its hand-referred equivalent (J2 + n^2 J3, n^2 k2, n^2 J4)."""
    geared = loads(toml_model(GEARED.format(n=n)))
    referred = loads(toml_model(f"""
        [[disk]]
        id = "d1"
        inertia = 2.0
        [[disk]]
        id = "d23"
        inertia = {0.7 + n * n * 0.3}
        [[disk]]
        id = "d4r"
        inertia = {n * n * 1.1}
        [[shaft]]
        id = "s1"
        between = ["d1", "d23"]
        stiffness = 4.0e4
        [[shaft]]
        id = "s2r"
        between = ["d23", "d4r"]
        stiffness = {n * n * 9.0e3}
        """))
    a, b = fem(geared), fem(referred)
    np.testing.assert_allclose(a.frequencies_hz, b.frequencies_hz, rtol=1e-12)
    for ma, mb in zip(a.modes[1:], b.modes[1:]):
        sa, sb = ma.shape, mb.shape
        # physical angles: psi3 = n psi2 and psi4 = n psi4' (referred coordinate)
        assert sa["d3"].real == pytest.approx(n * sa["d2"].real, rel=1e-12, abs=1e-14)
        ref_phys = np.array([sb["d1"], sb["d23"], n * sb["d23"], n * sb["d4r"]]).real
        geo = np.array([sa[k] for k in ("d1", "d2", "d3", "d4")]).real
        scale = geo[0] / ref_phys[0]
        np.testing.assert_allclose(geo, scale * ref_phys, rtol=1e-10, atol=1e-12)
        # shaft torques are the same physical quantities, up to the shape scale; on the geared
        # side the physical torque is n times the referred one (T = k2 (psi4 - psi3) = n T')
        assert ma.shaft_torque["s1"] == pytest.approx(scale * mb.shaft_torque["s1"], rel=1e-9)
        assert ma.shaft_torque["s2"] == pytest.approx(scale * mb.shaft_torque["s2r"] / n,
                                                      rel=1e-9)
    np.testing.assert_allclose(fem(geared, method="rcs").frequencies_hz, a.frequencies_hz,
                               rtol=1e-12)


def test_rigid_body_mode_present_and_exact():
    model = rotortrain.load("wang_xia_2022")
    res = fem(model)
    rigid = [m for m in res if m.rigid_body]
    assert len(rigid) == 1 and rigid[0].index == 1
    assert rigid[0].eigenvalue == 0j and rigid[0].frequency_hz == 0.0
    # rigid rotation: shafts carry no twist, gears scale the angle (psi3 = 51/22 psi2 ...)
    s = rigid[0].shape
    assert s["d3"] / s["d2"] == pytest.approx(51 / 22, rel=1e-14)
    assert s["d9"] / s["d8"] == pytest.approx(450 / 53, rel=1e-14)
    assert all(abs(t) < 1e-9 for t in rigid[0].shaft_torque.values())
    d = res.to_dict()["modes"][0]
    assert d["eigenvalue"] == [0.0, 0.0] and d["rigid_body"] is True


def test_grounded_disk_removes_rigid_mode_and_locks_geared_disks():
    """Disk d2 grounded: d3 and d7 (geared to it) are fixed too."""
    text = rotortrain.models.resources.files("rotortrain.models").joinpath(
        "wang_xia_2022.toml").read_text()
    text = text.replace('id = "d2"\ninertia = 111.45', 'id = "d2"\ninertia = 111.45\ngrounded = true')
    model = loads(text)
    res = fem(model)
    assert not any(m.rigid_body for m in res)
    assert len(res) == 6  # groups d1 | d2 d3 d7 (grounded) | d4 | d5 | d6 | d8 d9 | d10
    for m in res:
        assert m.shape["d2"] == 0 and m.shape["d3"] == 0 and m.shape["d7"] == 0
    np.testing.assert_allclose(res.frequencies_hz, fem(model, method="rcs").frequencies_hz,
                               rtol=1e-10)


def test_grounded_single_dof_closed_form():
    """J on a spring k to a grounded disk: omega = sqrt(k/J), one mode, no rigid body."""
    model = loads(toml_model("""
        [[disk]]
        id = "wall"
        inertia = 1.0
        grounded = true
        [[disk]]
        id = "j"
        inertia = 4.0
        [[shaft]]
        id = "k"
        between = ["wall", "j"]
        stiffness = 100.0
        """))
    res = fem(model)
    assert len(res) == 1
    assert res[0].omega_rad_s == pytest.approx(5.0, rel=1e-14)


def damped_sdof(c, ground_damping=0.0):
    return loads(toml_model(f"""
        [[disk]]
        id = "wall"
        inertia = 1.0
        grounded = true
        [[disk]]
        id = "j"
        inertia = 2.0
        damping = {ground_damping}
        [[shaft]]
        id = "k"
        between = ["wall", "j"]
        stiffness = 800.0
        damping = {c}
        """))


def test_damped_closed_form():
    """J s^2 + c s + k = 0 with J = 2, k = 800, c = 8: s = -2 +- i sqrt(396)."""
    res = fem(damped_sdof(8.0))
    assert len(res) == 1
    s = res[0].eigenvalue
    assert s.real == pytest.approx(-2.0, rel=1e-12)
    assert s.imag == pytest.approx(math.sqrt(396.0), rel=1e-12)
    assert res[0].damping_ratio == pytest.approx(8.0 / (2 * math.sqrt(800 * 2)), rel=1e-12)
    assert res[0].frequency_hz == pytest.approx(math.sqrt(396.0) / (2 * math.pi), rel=1e-12)
    d = res.to_dict()["modes"][0]
    assert d["shape"]["j"] == [1.0, 0.0]      # damped shapes are [re, im] pairs
    # torque (k + s c) x twist
    assert d["shaft_torque"]["k"][0] == pytest.approx(800 + 8 * s.real, rel=1e-12)


def test_overdamped_pair_is_two_real_entries():
    """c = 200: s = -50 +- sqrt(2500 - 400), both real, im = 0, listed as two entries."""
    res = fem(damped_sdof(200.0))
    assert len(res) == 2
    roots = sorted(m.eigenvalue.real for m in res)
    r = math.sqrt(2500 - 400)
    np.testing.assert_allclose(roots, [-50 - r, -50 + r], rtol=1e-12)
    assert all(m.eigenvalue.imag == 0 and m.frequency_hz == 0 for m in res)
    assert [m.index for m in res] == [1, 2]
    assert res[0].omega_rad_s < res[1].omega_rad_s  # ties in frequency sorted by |s|


def test_free_disk_with_ground_damper_keeps_exact_rigid_mode():
    """Free pair, damper c to ground on disk a: det(s^2 M + s C + K) =
    s (J1 J2 s^3 + c J2 s^2 + k (J1 + J2) s + c k), so s = 0 exactly plus three more roots."""
    model = loads(toml_model("""
        [[disk]]
        id = "a"
        inertia = 3.0
        damping = 5.0
        [[disk]]
        id = "b"
        inertia = 5.0
        [[shaft]]
        id = "s"
        between = ["a", "b"]
        stiffness = 7.0e3
        """))
    res = fem(model)
    assert res[0].rigid_body and res[0].eigenvalue == 0j
    # the remaining roots solve J1 J2 s^3 + c J2 s^2 + k (J1 + J2) s + c k = 0
    J1, J2, c, k = 3.0, 5.0, 5.0, 7.0e3
    roots = np.roots([J1 * J2, c * J2, k * (J1 + J2), c * k])
    expected = sorted([r for r in roots if r.imag >= 0], key=lambda z: (z.imag, abs(z)))
    got = [m.eigenvalue for m in res.modes[1:]]
    assert len(got) == len(expected) == 2
    np.testing.assert_allclose(got, expected, rtol=1e-10)
    assert res.diagnostics["max_relative_residual"] < 1e-12


def test_mcs_equals_rcs_damped_geared():
    text = toml_model(GEARED.format(n=2.5)).replace(
        'stiffness = 4.0e4', 'stiffness = 4.0e4\ndamping = 3.0').replace(
        'inertia = 1.1', 'inertia = 1.1\ndamping = 0.5')
    model = loads(text)
    a, b = fem(model, method="mcs"), fem(model, method="rcs")
    np.testing.assert_allclose(b.eigenvalues, a.eigenvalues, rtol=1e-10)


def test_repeated_root_gives_independent_shapes():
    """Three identical branches on a hub: omega^2 = k/J twice, hub at rest, two shapes."""
    body = '[[disk]]\nid = "hub"\ninertia = 2.0\n'
    for i in range(3):
        body += (f'[[disk]]\nid = "b{i}"\ninertia = 0.5\n[[shaft]]\nid = "k{i}"\n'
                 f'between = ["hub", "b{i}"]\nstiffness = 50.0\n')
    res = fem(loads(toml_model(body)))
    double = [m for m in res if abs(m.omega_rad_s - 10.0) < 1e-9]
    assert len(double) == 2
    shapes = np.array([[m.shape[k].real for k in ("b0", "b1", "b2")] for m in double])
    assert np.linalg.matrix_rank(shapes, tol=1e-8) == 2
    assert all(abs(m.shape["hub"]) < 1e-12 for m in double)


def test_count_and_fmax_selection():
    model = rotortrain.load("wang_xia_2022")
    full = fem(model)
    assert len(full) == 7
    first3 = fem(model, count=3)
    assert [m.index for m in first3] == [1, 2, 3]
    assert first3.modes[0].rigid_body    # rigid-body modes count like any other
    np.testing.assert_allclose(first3.frequencies_hz, full.frequencies_hz[:3])
    low = fem(model, fmax=10.0)
    assert len(low) == 3 and all(m.frequency_hz <= 10.0 for m in low)


def random_tree_text(rng, damped, grounded):
    """A random tree: each new disk joins an earlier one by a shaft or a gear."""
    n = int(rng.integers(3, 12))
    body = ""
    for i in range(n):
        body += f'[[disk]]\nid = "d{i}"\ninertia = {10 ** rng.uniform(-2, 2)}\n'
        if damped and rng.random() < 0.3:
            body += f"damping = {10 ** rng.uniform(-2, 1)}\n"
        if grounded and i == n - 1:
            body += "grounded = true\n"
    gears = 0
    for i in range(1, n):
        j = int(rng.integers(0, i))
        if rng.random() < 0.3 and gears < 3:
            gears += 1
            body += (f'[[gear]]\nid = "g{i}"\nbetween = ["d{j}", "d{i}"]\n'
                     f"teeth = [{int(rng.integers(10, 90))}, {int(rng.integers(10, 90))}]\n")
        else:
            body += (f'[[shaft]]\nid = "s{i}"\nbetween = ["d{j}", "d{i}"]\n'
                     f"stiffness = {10 ** rng.uniform(2, 6)}\n")
            if damped and rng.random() < 0.5:
                body += f"damping = {10 ** rng.uniform(-1, 2)}\n"
    return toml_model(body)


@pytest.mark.parametrize("seed", range(40))
def test_mcs_equals_rcs_random_geared_trees(seed):
    """Eigenvalues, shapes and shaft torques: MCS (T of eq. 4) = RCS (eq. 8 null space)."""
    rng = np.random.default_rng(seed)
    damped, grounded = bool(seed % 2), bool(seed % 3 == 0)
    model = loads(random_tree_text(rng, damped, grounded))
    a, b = fem(model, method="mcs"), fem(model, method="rcs")
    assert len(a) == len(b)
    scale = max(abs(a.eigenvalues).max(), 1.0)
    np.testing.assert_allclose(b.eigenvalues, a.eigenvalues, rtol=1e-9, atol=1e-9 * scale)
    for ma, mb in zip(a.modes, b.modes):
        if any(abs(mc.eigenvalue - ma.eigenvalue) < 1e-6 * scale
               for mc in a.modes if mc is not ma):
            continue          # a repeated root: any basis of its space is right
        xa = np.array([ma.shape[d] for d in model.disk_ids], dtype=complex)
        xb = np.array([mb.shape[d] for d in model.disk_ids], dtype=complex)
        ratio = xb[np.argmax(abs(xa))] / xa[np.argmax(abs(xa))]
        np.testing.assert_allclose(xb, ratio * xa, atol=1e-7)
        kmax = max(sh.stiffness for sh in model.shafts) if model.shafts else 0.0
        tscale = max([abs(t) for t in ma.shaft_torque.values()] + [0.0])
        for sid, ta in ma.shaft_torque.items():   # rounding of a unit shape: ~1e-16 k
            assert abs(mb.shaft_torque[sid] - ratio * ta) <= 1e-7 * tscale + 1e-12 * kmax
