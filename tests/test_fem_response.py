"""Issue 15, item 1: the FEM forced response (``rotortrain.fem.response`` / ``transfer``)
against independent truth: two-disk closed forms (grounded and free), a uniform shaft with
inertia (closed form), the modal-residue identity with ``fem.modes``' mass-normalised
shapes, reciprocity, the energy balance, openTorsion's ``ss_response`` and ``C_modal``,
modal damping closed forms, the resonance flag, and the two assemblies / constraint methods
against each other. Warm cost: about 3 s."""
from __future__ import annotations

import dataclasses
import importlib.util
import math
import sys

import numpy as np
import pytest

import rotortrain
from rotortrain import fem
from rotortrain.common import Disk, Model, RotortrainError, Shaft
from rotortrain.common.edit import replace_element
from rotortrain.fem import response_system

TWO_PI = 2.0 * math.pi
requires_ot = pytest.mark.skipif(importlib.util.find_spec("opentorsion") is None,
                                 reason="openTorsion (test/bench extras) is not installed")


def two_disk(J1=2.0, J2=3.0, k=1.0e4, c=5.0, grounded=False):
    return Model(name="two", title="", disks=(Disk("a", J1), Disk("b", J2, grounded=grounded)),
                 shafts=(Shaft("s", ("a", "b"), k, c),), gears=(), rotors=())


def chain(n=8, seed=3, disk_c=0.0, shaft_c=0.0, ground_last=False):
    rng = np.random.default_rng(seed)
    J, k = rng.uniform(1, 10, n), rng.uniform(1e5, 1e6, n - 1)
    disks = tuple(Disk(f"c{i}", float(J[i]), damping=disk_c * (i % 2),
                       grounded=ground_last and i == n - 1) for i in range(n))
    shafts = tuple(Shaft(f"k{i}", (f"c{i}", f"c{i + 1}"), float(k[i]), shaft_c)
                   for i in range(n - 1))
    return Model(name="chain", title="", disks=disks, shafts=shafts, gears=(), rotors=()), J, k


def rel(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b)) / np.abs(np.asarray(b))))


def test_two_disk_free_closed_form():
    J1, J2, k, c = 2.0, 3.0, 1.0e4, 5.0
    f = np.linspace(0.5, 40.0, 60)
    r = fem.response(two_disk(J1, J2, k, c), {"a": 2.5}, ["a", "b", "s"], f)
    s = 1j * TWO_PI * f
    z = k + c * s
    det = s ** 4 * J1 * J2 + s ** 2 * z * (J1 + J2)
    assert rel(r["a"], 2.5 * (s ** 2 * J2 + z) / det) < 1e-13
    assert rel(r["b"], 2.5 * z / det) < 1e-13
    assert rel(r["s"], -2.5 * z * s ** 2 * J2 / det) < 1e-12     # (k + s c)(X_b - X_a)
    assert r.units == ("rad", "rad", "N m")


def test_two_disk_grounded_closed_form_and_transfer_at_complex_s():
    J, k, c = 2.0, 1.0e4, 5.0
    m = two_disk(J1=J, k=k, c=c, grounded=True)
    f = np.linspace(0.0, 40.0, 41)                  # 0 Hz is fine on a grounded model
    r = fem.response(m, {"a": 1.0}, ["a", "s"], f)
    w = TWO_PI * f
    H = 1.0 / (k - w ** 2 * J + 1j * w * c)
    assert rel(r["a"], H) < 1e-14
    assert rel(r["s"], -(k + 1j * w * c) * H) < 1e-14
    s = np.array([-3.0 + 40.0j, 2.0 - 7.0j, 0.5])
    T = fem.transfer(m, {"a": 1.0}, ["a"], s)
    assert rel(T[:, 0], 1.0 / (J * s ** 2 + c * s + k)) < 1e-14


def test_shaft_with_inertia_closed_form():
    """A uniform shaft (k, J_s) clamped at one end, a disk J_d at the other:
    F = (k beta cot beta - w^2 J_d) X, beta = w sqrt(J_s / k); the torque at the shaft's
    clamped end k beta X / sin beta. The FEM lumped-mass mesh (800 elements) is second
    order: the error falls 4x when N doubles (measured 1.9e-5 at N = 400, 4.6e-6 at the
    default 800, next to the root)."""
    k, Js, Jd = 5.0e4, 0.6, 0.4
    m = Model(name="dist", title="", disks=(Disk("g", 1.0, grounded=True), Disk("a", Jd)),
              shafts=(Shaft("s", ("g", "a"), k, inertia=Js),), gears=(), rotors=())
    w1 = 2.0 * math.sqrt(k / Js)                      # beta up to 2 (first root beta ~ 1.3)
    f = np.linspace(1.0, w1 / TWO_PI, 23)
    w = TWO_PI * f
    beta = w * math.sqrt(Js / k)
    X = 1.0 / (k * beta / np.tan(beta) - w ** 2 * Jd)
    err = {}
    for n in (200, 400):
        r = fem.response(m, {"a": 1.0}, ["a", "s"], f, shaft_elements=n)
        err[n] = (rel(r["a"], X), rel(r["s"], k * beta * X / np.sin(beta)))
        assert r.diagnostics["shaft_elements"] == n
    assert max(err[400]) < 5e-5
    for coarse, fine in zip(err[200], err[400]):
        assert 3.7 < coarse / fine < 4.3


def test_receptance_is_the_sum_of_modal_residues():
    """H_ij(w) = sum_r phi_ir phi_jr / (w_r^2 - w^2), phi mass-normalised (fem.modes), on a
    geared tree and on a rotor model (rigid blades, the blade coordinates included)."""
    for name, rotor in (("wang_xia_2022", None), ("xv15_config1", "blades")):
        model = rotortrain.load(name)
        res = fem.modes(model, normalise="mass", rotor=rotor)
        disks = [d.id for d in model.disks]
        cols = [res.coordinates.index(d) for d in disks]
        phi = np.asarray(res.shapes).real[:, cols]                 # [mode, disk]
        lam = np.abs(np.asarray(res.s)) ** 2
        f = np.array([0.37, 3.1, 17.3, 61.0])
        w = TWO_PI * f
        j = disks[2]
        r = fem.response(model, {j: 1.0}, disks, f, rotor=rotor)
        expect = (phi[None, :, :] * phi[None, :, [2]] /
                  (lam[None, :, None] - w[:, None, None] ** 2)).sum(axis=1)
        assert rel(r.values, expect) < 1e-9, name


def damped(model, c_disk=30.0, c_lag=(900.0, 900.0, 0.0)):
    """The model with a damper on every other disk and lag dampers (one inoperative)."""
    for i, d in enumerate(model.disks):
        if i % 2 and not d.grounded:
            model = replace_element(model, d.id, validate=False, damping=c_disk)
    for r in model.rotors:
        model = replace_element(model, r.id, validate=False, lag_damper=c_lag)
    return model


@pytest.mark.parametrize("rotor,rpm", [("blades", 0.0), ("blades", 565.0)])
def test_reciprocity_with_dampers(rotor, rpm):
    model = damped(rotortrain.load("xv15_config2"))
    f = np.array([0.9, 5.3, 12.0, 40.0])
    i, j = "H1", model.disks[1].id
    a = fem.response(model, {i: 1.0}, [j], f, rpm=rpm, rotor=rotor)
    b = fem.response(model, {j: 1.0}, [i], f, rpm=rpm, rotor=rotor)
    assert rel(a[j], b[i]) < 1e-10


def test_energy_balance_with_disk_shaft_and_mesh_dampers():
    """Mean input power (w / 2) Im(F conj X) = the dampers' (w^2 / 2) c |twist|^2."""
    model, J, k = chain(6, disk_c=40.0, shaft_c=12.0)
    model = dataclasses.replace(model, disks=model.disks + (Disk("e", 2.0),),
                                gears=(rotortrain.common.Gear("m", ("c5", "e"), 2.0,
                                                              mesh_stiffness=3e5,
                                                              mesh_damping=7.0),))
    f = np.linspace(2.0, 150.0, 9)
    w = TWO_PI * f
    F = 3.0 - 1.0j
    ids = [d.id for d in model.disks]
    r = fem.response(model, {"c2": F}, ids + ["m"], f)
    X = {d: r[d] for d in ids}
    p_in = 0.5 * w * np.imag(F * np.conj(X["c2"]))
    p_out = sum(0.5 * w ** 2 * d.damping * np.abs(X[d.id]) ** 2 for d in model.disks)
    p_out = p_out + sum(0.5 * w ** 2 * s.damping * np.abs(X[s.between[1]] - X[s.between[0]]) ** 2
                        for s in model.shafts)
    twist = X["e"] / 2.0 - X["c5"]
    p_out = p_out + 0.5 * w ** 2 * 7.0 * np.abs(twist) ** 2
    assert rel(p_in, p_out) < 1e-10
    assert rel(r["m"], (3e5 + 1j * w * 7.0) * twist) < 1e-12


@requires_ot
def test_opentorsion_ss_response_on_the_same_chain():
    import opentorsion as ot

    model, J, k = chain(10, disk_c=25.0, shaft_c=8.0)
    asm = ot.Assembly([ot.Shaft(i, i + 1, k=float(k[i]), c=8.0, I=0.0) for i in range(9)],
                      disk_elements=[ot.Disk(i, float(J[i]), c=25.0 * (i % 2))
                                     for i in range(10)])
    f = np.linspace(1.0, 250.0, 40)
    U = np.zeros((10, len(f)), complex)
    U[3] = 1.0
    q, _ = asm.ss_response(U, TWO_PI * f)
    r = fem.response(model, {"c3": 1.0}, [d.id for d in model.disks], f)
    assert rel(r.values, q.T) < 1e-9


@requires_ot
def test_modal_damping_equals_opentorsion_c_modal():
    """openTorsion's C_modal (C = Phi^-T diag(2 zeta w_r) Phi^-1) in a direct solve is
    modal damping zeta on every mode: equal to our modal superposition."""
    import opentorsion as ot

    model, J, k = chain(7, ground_last=True)
    asm = ot.Assembly([ot.Shaft(i, i + 1, k=float(k[i]), I=0.0) for i in range(6)],
                      disk_elements=[ot.Disk(i, float(J[i])) for i in range(6)])
    # openTorsion has no grounded disk: disk 6 is the ground, the last shaft a spring to it
    asm = ot.Assembly([ot.Shaft(i, i + 1, k=float(k[i]), I=0.0) for i in range(5)],
                      disk_elements=[ot.Disk(i, float(J[i])) for i in range(5)]
                      + [ot.Disk(5, float(J[5]), k=float(k[5]))])
    C = asm.C_modal(asm.M, asm.K, xi=0.03)
    f = np.linspace(1.0, 200.0, 30)
    U = np.zeros((6, len(f)), complex)
    U[1] = 1.0
    q, _ = asm.ss_response(U, TWO_PI * f, C=C)
    r = fem.response(model, {"c1": 1.0}, [f"c{i}" for i in range(6)], f, modal_damping=0.03)
    assert rel(r.values, q.T) < 1e-8
    assert r.diagnostics["modes_superposed"] == 6


def test_modal_damping_closed_form_free_two_disk():
    """Rigid-body mode undamped, the elastic one with zeta: X_a = -1/((J1+J2) w^2) +
    J2^2 / (J1 J2 (J1+J2)) / (w_e^2 - w^2 + 2 i zeta w_e w)."""
    J1, J2, k, zeta = 2.0, 3.0, 1.0e4, 0.05
    m = two_disk(J1, J2, k, 0.0)
    f = np.linspace(0.5, 40.0, 50)
    w = TWO_PI * f
    r = fem.response(m, {"a": 1.0}, ["a", "b"], f, modal_damping=zeta)
    we = math.sqrt(k * (J1 + J2) / (J1 * J2))
    norm = J1 * J2 * (J1 + J2)
    h = 1.0 / (we ** 2 - w ** 2 + 2j * zeta * we * w)
    assert rel(r["a"], -1.0 / ((J1 + J2) * w ** 2) + J2 * J2 / norm * h) < 1e-12
    assert rel(r["b"], -1.0 / ((J1 + J2) * w ** 2) - J1 * J2 / norm * h) < 1e-12


def test_modal_damping_refused_with_dampers_or_gyroscopic_terms():
    with pytest.raises(RotortrainError, match="shaft 's' has a damper"):
        fem.response(two_disk(c=5.0), {"a": 1.0}, ["a"], [1.0], modal_damping=0.02)
    m = rotortrain.load("xv15_config1")
    with pytest.raises(RotortrainError, match="gyroscopic"):
        fem.response(m, {"H1": 1.0}, ["H1"], [1.0], rpm=565.0, rotor="mbc", modal_damping=0.02)
    with pytest.raises(RotortrainError, match="damping ratio"):
        fem.response(m, {"H1": 1.0}, ["H1"], [1.0], modal_damping=-0.1)


def test_resonance_flag_on_an_undamped_model():
    J1, J2, k = 2.0, 3.0, 1.0e4
    fe = math.sqrt(k * (J1 + J2) / (J1 * J2)) / TWO_PI
    f = np.array([0.5 * fe, fe * (1 + 3e-10), 1.5 * fe])
    r = fem.response(two_disk(J1, J2, k, 0.0), {"a": 1.0}, ["a", "s"], f)
    assert r.resonant.tolist() == [False, True, False]
    d = r.to_dict()
    assert d["response"]["a"]["values"][1] == [None, None]
    assert "resonance (no damping)" in d["diagnostics"]["resonance"]
    assert np.all(np.isfinite(r.values[[0, 2]]))
    # 1e-7 away: a (large) steady state, not flagged
    r = fem.response(two_disk(J1, J2, k, 0.0), {"a": 1.0}, ["a"], [fe * (1 + 1e-7)])
    assert not r.resonant[0] and np.isfinite(r.values[0, 0])


def test_dense_and_sparse_assemblies_and_both_methods_agree(monkeypatch):
    """The cached fem.modes assembly (dense) and the sparse one (MCS: T^T M T; RCS: the
    Lagrange saddle point; each by the banded LU and by SuperLU), on a geared tree and a
    damped rotor model at speed."""
    cases = [(rotortrain.load("wang_xia_2022"), {"d1": 1.0}, ["d3", "d10", "s2"], {}),
             (damped(rotortrain.load("xv15_config1")), {"r1.blade2": 1.0, "E": 0.5},
              ["H1", "H2", "KE", "KCG2"], {"rpm": 458.0, "rotor": "blades"})]
    f = np.linspace(0.7, 60.0, 13)
    for model, ex, me, kw in cases:
        ref = fem.response(model, ex, me, f, **kw)
        assert ref.diagnostics["assembly"] == "dense"
        rcs = fem.response(model, ex, me, f, method="rcs", **kw)
        assert rel(rcs.values, ref.values) < 1e-10
        monkeypatch.setattr(response_system, "DENSE_MAX", 0)
        for band_max, lu in ((8, "banded LU"), (-1, "SuperLU")):
            monkeypatch.setattr(sys.modules["rotortrain.fem.response"], "BAND_MAX", band_max)
            for method in ("mcs", "rcs"):
                sparse = fem.response(model, ex, me, f, method=method, **kw)
                assert sparse.diagnostics["assembly"] == "sparse"
                assert lu in sparse.diagnostics["solve"]
                assert rel(sparse.values, ref.values) < 1e-10
        monkeypatch.undo()


def test_flexible_blades_dense_and_sparse_agree_with_extended_precision(monkeypatch):
    """Flexible blades (24 elements, 103 coordinates): the sparse assembly + SuperLU (the
    default above DENSE_MAX) and the dense fem.modes matrices + LAPACK LU agree (measured
    1.3e-11; against a 40-digit mpmath solve of the same matrices both are within 1.3e-11)."""
    model = rotortrain.load("xv15_config1_table7")
    f = np.array([3.3, 17.0, 41.0])
    kw = dict(blades="flexible", elements=24)
    sparse = fem.response(model, {"r1.lag": 1.0}, ["H1", "KE"], f, **kw)
    assert sparse.diagnostics["assembly"] == "sparse"
    monkeypatch.setattr(response_system, "DENSE_MAX", 10 ** 6)
    dense = fem.response(model, {"r1.lag": 1.0}, ["H1", "KE"], f, **kw)
    assert dense.diagnostics["assembly"] == "dense"
    assert rel(sparse.values, dense.values) < 1e-10


def test_representations_agree_on_the_drive_train():
    """A blade load's response at the disks and shafts is the same in 'collective', 'mbc'
    and 'blades' (an isotropic rotor: only the collective lag couples to the hub)."""
    model = damped(rotortrain.load("xv15_config2"), c_lag=(700.0,) * 3)
    f = np.linspace(0.5, 50.0, 11)
    me = ["H1", "H2"] + [s.id for s in model.shafts][:3]
    for rpm in (0.0, 565.0):
        ref = fem.response(model, {"r1.blade3": 1.0}, me, f, rpm=rpm, rotor="blades")
        for rotor in ("collective", "mbc"):
            got = fem.response(model, {"r1.blade3": 1.0}, me, f, rpm=rpm, rotor=rotor)
            assert rel(got.values, ref.values) < 1e-9, (rpm, rotor)


def test_flexible_blades_modal_cutoff_plus_residual_flexibility(monkeypatch):
    """Undamped flexible blades, zeta = 0: every mode superposed is the direct solve; with
    the cut-off (MODAL_CUTOFF x the top frequency) the modes above it enter by their static
    residual flexibility, an O((f / f_cut)^2) approximation (measured 8.0e-5 pointwise, 1.3e-6 of the peak)."""
    model = rotortrain.load("xv15_config1_table7")
    f = np.linspace(0.5, 30.0, 9)
    me = ["H1", model.shafts[0].id]
    kw = dict(blades="flexible", elements=24)
    direct = fem.response(model, {"r1.lag": 1.0}, me, f, **kw)
    modal = fem.response(model, {"r1.lag": 1.0}, me, f, modal_damping=0.0, **kw)
    assert modal.diagnostics["residual_flexibility_modes"] > 0
    assert modal.diagnostics["modal_cutoff_hz"] == pytest.approx(300.0)
    assert rel(modal.values, direct.values) < 1e-4
    monkeypatch.setattr(sys.modules["rotortrain.fem.response_modal"], "MODAL_CUTOFF", 1e9)
    every = fem.response(model, {"r1.lag": 1.0}, me, f, modal_damping=0.0, **kw)
    assert every.diagnostics["residual_flexibility_modes"] == 0
    assert rel(every.values, direct.values) < 1e-9
    damped_ = fem.response(model, {"r1.lag": 1.0}, me, f, modal_damping=0.02, **kw)
    assert np.all(np.isfinite(damped_.values))


def test_bad_input_is_refused():
    m = two_disk()
    with pytest.raises(RotortrainError, match="0 Hz"):
        fem.response(m, {"a": 1.0}, ["a"], [0.0, 1.0])
    with pytest.raises(RotortrainError, match="is a shaft"):
        fem.response(m, {"s": 1.0}, ["a"], [1.0])
    with pytest.raises(RotortrainError, match="not a disk, shaft"):
        fem.response(m, {"a": 1.0}, ["zz"], [1.0])
    with pytest.raises(RotortrainError, match="rigid-body pole"):
        fem.transfer(m, {"a": 1.0}, ["a"], [0.0])


def test_large_chain_sparse_path_against_a_dense_reference():
    """A damped 600-disk chain (above DENSE_MAX: the sparse assembly and banded LU) against
    numpy's dense solve of (s^2 M + s C + K) assembled here from the elements."""
    model, J, k = chain(600, disk_c=3.0, shaft_c=2.0)
    n = 600
    c_d = np.array([d.damping for d in model.disks])
    K = np.zeros((n, n))
    for i, kk in enumerate(k):
        K[i:i + 2, i:i + 2] += kk * np.array([[1.0, -1.0], [-1.0, 1.0]])
    C = np.zeros((n, n))
    for i in range(n - 1):
        C[i:i + 2, i:i + 2] += 2.0 * np.array([[1.0, -1.0], [-1.0, 1.0]])
    C += np.diag(c_d)
    f = np.array([0.3, 7.0, 55.0, 140.0])       # (a random chain localises waves: probes
    r = fem.response(model, {"c10": 1.0}, ["c0", "c10", "c40", "k30"], f)   # near the load)
    assert r.diagnostics["assembly"] == "sparse" and "banded" in r.diagnostics["solve"]
    F = np.zeros(n)
    F[10] = 1.0
    for i, fi in enumerate(f):
        s = 2j * math.pi * fi
        X = np.linalg.solve(s * s * np.diag(J) + s * C + K, F)
        want = [X[0], X[10], X[40], (k[30] + 2.0 * s) * (X[31] - X[30])]
        assert np.max(np.abs(r.values[i] - want) / np.abs(want)) < 1e-9


def test_fem_frequencies_jacobi_path_with_a_sparse_factor():
    """fem.frequencies of a lumped model above fem.lumped.SPARSE_MIN coordinates whose data
    send it to the Jacobi SVD (two shafts meshed into 110 stiff elements each) crashed on its sparse
    factor (the response's resonance check reached it on xv15_config1_interconnect); now
    it answers, and equals the TMM's frequencies of the same lumped mesh."""
    from rotortrain.fem import distributed, fast

    fine = distributed.meshed(rotortrain.load("xv15_config1_interconnect"), 110)  # 225 dof
    got = fem.frequencies(fine, fmax=40.0)
    assert fast.path(fine) == "dense-jacobi"
    want = rotortrain.tmm.frequencies(fine, fmax=40.0)        # the same lumped mesh
    assert len(got) == len(want) == 5 and np.allclose(got[1:], want[1:], rtol=1e-10)


def test_resonance_flag_on_a_large_tree_by_the_eigenvalue_count():
    """Above DENSE_MAX the flag comes from Sylvester's inertia of K - w^2 M (fem._tree_ldl):
    grid points at natural frequencies of a 500-disk chain (fem.frequencies, dqds) are
    flagged, points 1e-6 away are not."""
    model, J, k = chain(500)
    fn = fem.frequencies(model)[[1, 7, 300]]
    f = np.sort(np.concatenate([fn, fn * (1 + 1e-6)]))
    r = fem.response(model, {"c0": 1.0}, ["c3"], f)
    assert r.resonant.tolist() == [True, False] * 3
    assert np.all(np.isfinite(r.values[1::2]))


def test_resonance_flag_with_gyroscopic_terms():
    """'mbc' at speed, no dampers: the natural frequencies are the imaginary roots of the
    gyroscopic pencil (fem.modes' certified first-order roots); grid points on them are
    flagged, the rest solved."""
    model = rotortrain.load("xv15_config1")
    res = fem.modes(model, rpm=565.0, rotor="mbc", fmax=20.0)
    fn = np.abs(np.asarray(res.s).imag)[~np.asarray(res.rigid_body)] / TWO_PI
    f = np.sort(np.concatenate([fn[:3], [0.5 * fn[0]]]))
    r = fem.response(model, {"E": 1.0}, ["H1"], f, rpm=565.0, rotor="mbc")
    assert r.resonant.tolist() == [False, True, True, True]
    assert np.isfinite(r.values[0, 0])


def test_rigid_blade_tip_couple_is_the_stiff_limit_of_the_flexible_blade():
    """A rigid blade's tip section turns by psi - xi (xi positive lagging, eq. 35), a
    flexible one's by psi + V'(tip): a hinged flexible blade made stiff (EI x 1e2, x 1e4)
    answers ROTOR.lag like the rigid blade of the same sections, the difference falling as
    1 / EI (measured 2.0e-2, 2.0e-4; the opposite sign would differ by O(1))."""
    model = rotortrain.load("leadlag_validation")
    r = model.rotors[0]
    f = np.linspace(0.5, 20.0, 7)
    err = []
    for scale in (1e2, 1e4):
        segs = tuple(dataclasses.replace(s, lag_stiffness=s.lag_stiffness * scale)
                     for s in r.segments)
        m = replace_element(model, r.id, root="hinged", lag_spring=2.0e5, segments=segs)
        a = fem.response(m, {"r1.lag": 1.0}, ["engine", "hub", "mast"], f)
        b = fem.response(m, {"r1.lag": 1.0}, ["engine", "hub", "mast"], f, blades="flexible",
                         elements=24)
        err.append(rel(a.values, b.values))
    assert err[1] < 1e-3 and 50.0 < err[0] / err[1] < 200.0


def test_registry_response_and_transfer_reach_the_fem():
    """backends.get('fem').response / .transfer are fem.response / fem.transfer (its
    options checked: a TMM option is refused naming the back-end)."""
    from rotortrain import backends

    model = damped(rotortrain.load("xv15_config2"))
    f = np.array([1.0, 9.0])
    b = backends.get("fem")
    assert np.array_equal(b.response(model, {"E1": 1.0}, ["H1"], f, rotor="blades").values,
                          fem.response(model, {"E1": 1.0}, ["H1"], f, rotor="blades").values)
    s = np.array([-0.5 + 8.0j, 3.0j])
    got = b.transfer(model, {"E1": 1.0}, ["H1"], s, rpm=458.0, rotor="blades", method="rcs")
    assert rel(got, fem.transfer(model, {"E1": 1.0}, ["H1"], s, rpm=458.0, rotor="blades")) < 1e-10
    with pytest.raises(RotortrainError, match="not used by the fem back-end"):
        b.response(model, {"E1": 1.0}, ["H1"], f, steps=10)
