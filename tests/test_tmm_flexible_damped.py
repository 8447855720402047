"""TMM flexible blades WITH dampers (tmm/flexible_damped.py) against converged FEM damped
flexible modes (fem.modes(..., blades="flexible") on 24 and 48 Hermite elements per blade,
each QZ eigenvalue refined by Newton on the FEM's own det(s^2 M + s C + K), Richardson-
extrapolated in h^4; the root damper's far real roots on 96 and 192 elements, or 192 and
384, which resolve its boundary layer), two closed-form limits (no damper: the undamped flexible TMM roots;
EI -> infinity: the rigid-blade damped TMM), the root damper's boundary-layer asymptote, and
the argument-principle / inertia-count certificates.
"""
import math
from dataclasses import replace

import numpy as np
import pytest

import rotortrain
from rotortrain.common import RotortrainError
from rotortrain.tmm import flexible, flexible_damped

RTOL = 1e-6


def fem_roots(model, rpm, rotor, elements, smax=math.inf, imax=math.inf):
    """The FEM's discrete eigenvalues (Im s >= 0): its QZ values (fem.modes) refined by
    Newton on det(s^2 M + s C + K) of the FEM's own reduced matrices (nonlinear inverse
    iteration, quadratic like Newton on det). The first-order QZ has an absolute error
    ~ eps ||M^-1 K|| (~1e-3 1/s at 96 elements: 5e-6 relative on the low modes); the
    second-order Newton removes it (the FEM's eigenvalues, not an approximation of them).
    Only the roots with |s| <= smax and Im s <= imax are refined (the others are returned as
    QZ gives them)."""
    import scipy.linalg

    from rotortrain.fem.modes import reduced_matrices

    qz = rotortrain.fem.modes(model, rpm=rpm, blades="flexible", elements=elements,
                              rotor=rotor).eigenvalues
    M, C, K, _, _ = reduced_matrices(model, "mcs", rpm, rotor, "flexible", elements)
    out = []
    rng = np.random.default_rng(1)
    for s in qz:
        if s != 0 and abs(s) <= smax and s.imag <= imax:
            # Newton on det Q in the nonlinear inverse iteration form (Ruhe 1973):
            # Q(s) y = Q'(s) x, s <- s - u.x / u.y, x <- y / |y|
            lu = scipy.linalg.lu_factor(s * s * M + s * C + K)
            x = scipy.linalg.lu_solve(lu, rng.standard_normal(M.shape[0]) + 0j)
            x /= np.linalg.norm(x)
            u = x.conj()
            for _ in range(8):
                y = scipy.linalg.lu_solve(lu, (2 * s * M + C) @ x)
                ds = (u @ x) / (u @ y)
                s = s - ds
                x = y / np.linalg.norm(y)
                if abs(ds) <= 1e-14 * abs(s):
                    break
                lu = scipy.linalg.lu_factor(s * s * M + s * C + K)
            if abs(s.imag) <= 1e-12 * abs(s):
                s = complex(s.real, 0.0)
        out.append(s)
    return np.array(out)


def fem_all(model, rpm, rotor=None, elements=(24, 48), smax=math.inf, imax=math.inf):
    """Every FEM root (Im s >= 0) of the finer mesh, extrapolated with its nearest root of
    the coarser one: s = s2 + (s2 - s1) / 15 (Hermite elements: h^4)."""
    s1, s2 = (fem_roots(model, rpm, rotor, e, smax, imax) for e in elements)
    out = []
    for z in s2:
        near = s1[np.argmin(np.abs(s1 - z))]
        out.append(z + (z - near) / 15.0 if abs(near - z) < 1e-2 * max(abs(z), 1.0) else z)
    return np.array(out)


def band(res):
    """The FEM roots worth refining: up to the TMM's farthest root and top frequency."""
    return {"smax": 1.05 * max(abs(z) for z in res.eigenvalues),
            "imax": 1.05 * max(z.imag for z in res.eigenvalues)}


def assert_matches_fem(res, fem, rtol=RTOL):
    """Every TMM root inside the contour has an FEM root within rtol (relative); every FEM
    root below the listed band's top frequency inside the TMM contour is one of them:
    nothing missed, nothing spurious. The real roots beyond the contour (the root damper's
    boundary layer, which these coarse meshes do not resolve) are left to
    assert_far_real_roots_match_fem."""
    d = res.diagnostics
    radius = d["contour_radius"]
    tmm = res.eigenvalues
    for z in tmm:
        if z == 0:
            assert np.min(np.abs(fem)) < 1e-9
            continue
        if abs(z) >= radius:
            assert z.imag == 0, z            # only real roots are searched out there
            continue
        err = np.min(np.abs(fem - z)) / abs(z)
        assert err <= rtol, (z, fem[np.argmin(np.abs(fem - z))], err)
    top = max(z.imag for z in tmm)        # the listed band (selection by frequency)
    wanted = [z for z in fem if z.imag < top * (1 - 1e-9) and abs(z) < 0.98 * radius]
    wanted = [z for z in wanted if abs(z) > 1e-9 or any(t == 0 for t in tmm)]
    for z in wanted:
        assert np.min(np.abs(tmm - z)) <= rtol * max(abs(z), 1e-9), z


def fem_real_root(mats, s0, group):
    """The FEM's real eigenvalue next to s0 < 0, mats = (M, C, K) its reduced matrices on a
    fine mesh: Newton (the nonlinear inverse iteration of fem_roots, in real arithmetic) on
    Q(s) = s^2 M + s C + K started at s0, no QZ (which costs O(n^3) per eigenvalue set on
    the fine meshes the boundary layer needs). Certificate: Q(s) is real symmetric for real
    s, and the number of its negative eigenvalues jumps by `group` (the TMM roots in the
    bracket, 2 for two identical rotors) across s0 (1 -+ 1e-3): the FEM has exactly that
    many real roots there, so the one Newton finds is the FEM's own, not a spurious mesh
    root (those, sigma ~ c / (m h^3), lie far outside the bracket)."""
    import scipy.linalg

    M, C, K = mats
    neg = [int(np.sum(np.linalg.eigvalsh(f * f * s0 * s0 * M + f * s0 * C + K) < 0))
           for f in (1 - 1e-3, 1 + 1e-3)]
    assert abs(neg[1] - neg[0]) == group, (s0, neg, group)
    s = s0
    x = scipy.linalg.lu_solve(scipy.linalg.lu_factor(s * s * M + s * C + K),
                              np.random.default_rng(1).standard_normal(M.shape[0]))
    x /= np.linalg.norm(x)
    for _ in range(20):
        lu = scipy.linalg.lu_factor(s * s * M + s * C + K)
        y = scipy.linalg.lu_solve(lu, (2 * s * M + C) @ x)
        ds = (x @ x) / (x @ y)
        s -= ds
        x = y / np.linalg.norm(y)
        # stop at 1e-8 (rtol / 100): the rounding floor is 1e-13 (96 elements) .. 2e-12 (192),
        # and inside a pair of identical rotors' roots (split ~1e-9) Newton alternates
        # between the two at ~3e-9 instead of converging to either
        if abs(ds) <= 1e-8 * abs(s):
            return s
    raise AssertionError(f"Newton did not converge from {s0}")


def assert_far_real_roots_match_fem(res, model, rpm, rotor, elements, rtol=RTOL):
    """The real roots beyond the contour (the root damper's boundary layer, width
    1/a = sqrt 2 (EI / (m sigma^2))^(1/4) = 0.1-0.4 m on these blades) against the FEM on
    two fine meshes `elements` = (e, 2e), each root by fem_real_root, Richardson-
    extrapolated in h^4. Measured: the FEM error falls x 11-15 per halving between 96 and
    192 (192 and 384 for the blade alone), and the TMM is within 6e-8 .. 3.2e-7 of the
    extrapolation (2e-8 with the observed ratio instead of 16)."""
    from rotortrain.fem.modes import reduced_matrices

    radius = res.diagnostics["contour_radius"]
    far = [z.real for z in res.eigenvalues if z.imag == 0 and abs(z) >= radius]
    assert far
    mats = {}
    for e in elements:
        M, C, K, _, _ = reduced_matrices(model, "mcs", rpm, rotor, "flexible", e)
        for A in (M, C, K):
            np.testing.assert_array_equal(A, A.T)
        mats[e] = (M, C, K)
    for s0 in far:
        group = sum(abs(t / s0 - 1) < 1e-3 for t in far)
        s1, s2 = (fem_real_root(mats[e], s0, group) for e in elements)
        ref = s2 + (s2 - s1) / 15.0
        assert abs(ref / s0 - 1) <= rtol, (s0, s1, s2, ref)


def hinged(model, spring, dampers):
    r = model.rotors[0]
    return replace(model, rotors=(replace(r, root="hinged", lag_spring=spring,
                                          lag_damper=tuple(dampers)),))


@pytest.fixture(scope="module")
def blade_alone():
    m = rotortrain.load("table7_blade_hinged")
    return hinged(m, 2.0e5, [2.0e3])


@pytest.fixture(scope="module")
def blade_alone_modes(blade_alone):
    """The TMM solve both blade-alone tests check (one solve, two sets of assertions)."""
    return rotortrain.tmm.modes(blade_alone, rpm=300.0, blades="flexible", count=6)


def test_blade_alone_root_damper_equals_fem(blade_alone, blade_alone_modes):
    res = blade_alone_modes
    d = res.diagnostics
    assert d["certificate_ok"] and d["aberth_converged"]
    assert all(m.damped for m in res)
    assert set(res.modes[1].shape) == {"hub"} | {f"r1.V{j}" for j in range(1, 7)}
    assert res.modes[1].shape["hub"] == 0
    # the clamped group's winding on |s| = R is the number of roots found inside
    (f,) = d["functions"]
    n_inside = d["modes_total"] - d["real_axis"]["roots"]      # all complex here
    assert f["contour_winding"] == 2 * n_inside == f["winding_total"]
    fem = fem_all(blade_alone, 300.0, **band(res))
    osc = [m for m in res if m.eigenvalue.imag > 0]
    for m in osc[:5]:
        z = m.eigenvalue
        assert np.min(np.abs(fem - z)) / abs(z) <= RTOL


def test_blade_alone_boundary_layer_root(blade_alone, blade_alone_modes):
    """The hinged root damper adds one real root far out: near the root the blade is a beam
    on the 'foundation' m sigma^2 (s = -sigma), V = e^{-ax} sin(ax), a = (m sigma^2/EI)^(1/4)
    / sqrt 2, and the root condition EI V'' = (k - sigma c) V' gives c u^2 - A u - k = 0,
    u = sqrt(sigma), A = sqrt 2 (EI^3 m)^(1/4) (root segment; the asymptote neglects the
    tension and the layer's reach into the next segment, hence 5e-3). The FEM approaches the
    TMM root as the mesh resolves the layer; its other real roots (mass on the root slope,
    sigma ~ c / (m h^3)) run off with the mesh. Converged (Richardson of 192 and 384
    elements, which resolve the 0.1 m layer) the FEM is within 1e-6 of the TMM (6.4e-8
    measured)."""
    res = blade_alone_modes
    real = [m.eigenvalue.real for m in res if m.eigenvalue.imag == 0]
    assert len(real) == 1 and res.diagnostics["real_axis"]["roots"] == 1
    sig = -real[0]
    seg = blade_alone.rotors[0].segments[0]
    c, k = 2.0e3, 2.0e5
    a = math.sqrt(2.0) * (seg.lag_stiffness ** 3 * seg.mass) ** 0.25
    u = (a + math.sqrt(a * a + 4 * c * k)) / (2 * c)
    assert abs(sig / u ** 2 - 1) < 5e-3
    errs, spurious = [], []
    for e in (32, 64, 96):
        ev = fem_roots(blade_alone, 300.0, None, e, smax=2 * sig, imax=0.0)
        re = np.sort(-ev[ev.imag == 0].real)
        errs.append(np.min(np.abs(re / sig - 1)))
        spurious.append(re.max())
    assert errs[0] > errs[1] > errs[2] and errs[2] < 3e-4
    assert spurious[0] < spurious[1] < spurious[2] and spurious[0] > 10 * sig
    assert_far_real_roots_match_fem(res, blade_alone, 300.0, None, (192, 384))


def test_leadlag_collective_lag_dampers_equals_fem():
    model = hinged(rotortrain.load("leadlag_validation"), 2.4e5, [5.0e3] * 3)
    res = rotortrain.tmm.modes(model, rpm=458.0, blades="flexible", count=8)
    d = res.diagnostics
    assert d["certificate_ok"] and d["rotor"] == "collective"
    assert res.modes[0].rigid_body and res.modes[0].eigenvalue == 0
    assert d["roots_at_zero"] == {"expected": 2, "winding": 2}
    assert_matches_fem(res, fem_all(model, 458.0, elements=(32, 64), **band(res)))


def test_one_damper_inoperative_blades_equals_fem():
    model = hinged(rotortrain.load("leadlag_validation"), 2.4e5, [5.0e3, 5.0e3, 0.0])
    res = rotortrain.tmm.modes(model, rpm=458.0, blades="flexible", count=10)
    d = res.diagnostics
    assert d["certificate_ok"] and d["rotor"] == "blades"
    assert_matches_fem(res, fem_all(model, 458.0, rotor="blades", **band(res)))
    assert_far_real_roots_match_fem(res, model, 458.0, "blades", (96, 192))
    # the two damped blades' differential modes: hub and engine at rest, blade 3 at rest,
    # blades 1 and 2 opposite (a root of the damped blade's clamped determinant alone)
    sep = [c for c in d["winding_certificate"] if c["function"] != "coupled"]
    assert sep
    for c in sep:
        s = complex(*c["s"])
        (m,) = [m for m in res if m.eigenvalue == s] or [None]
        if m is None:
            continue
        assert m.shape["hub"] == 0 and m.shape["engine"] == 0
        for j in range(1, 7):
            assert m.shape[f"r1.blade3.V{j}"] == 0
            assert m.shape[f"r1.blade1.V{j}"] == -m.shape[f"r1.blade2.V{j}"]


def test_xv15_config2_table7_with_dampers_equals_fem():
    xv = rotortrain.load("xv15_config2_table7")
    model = replace(xv, shafts=tuple(replace(s, damping=1e-3 * s.stiffness) for s in xv.shafts),
                    rotors=tuple(replace(r, root="hinged", lag_spring=2.4e5,
                                         lag_damper=(3.0e3,) * r.blades) for r in xv.rotors))
    res = rotortrain.tmm.modes(model, rpm=565.0, blades="flexible", count=14)
    d = res.diagnostics
    assert d["certificate_ok"]
    assert_matches_fem(res, fem_all(model, 565.0, **band(res)))
    assert_far_real_roots_match_fem(res, model, 565.0, None, (96, 192))


def test_drive_train_dampers_hingeless_equals_fem():
    """Disk and shaft dampers on the hingeless leadlag rotor (its lag_damper would not act:
    a clamped root): the damped rigid rotation is the real root next to s = 0."""
    ll = rotortrain.load("leadlag_validation")
    model = replace(ll, shafts=(replace(ll.shafts[0], damping=50.0),),
                    disks=(replace(ll.disks[0], damping=20.0), ll.disks[1]))
    res = rotortrain.tmm.modes(model, rpm=300.0, blades="flexible", count=6)
    d = res.diagnostics
    assert d["certificate_ok"] and d["roots_at_zero"] == {"expected": 1, "winding": 1}
    assert res.modes[1].eigenvalue.imag == 0 and res.modes[1].eigenvalue.real < 0
    fem = fem_all(model, 300.0, **band(res))
    for m in res.modes[1:]:
        z = m.eigenvalue
        assert np.min(np.abs(fem - z)) / abs(z) <= RTOL, z


def test_no_damper_recovers_the_undamped_flexible_roots():
    """Closed form: with every damper zero the damped machinery (complex Magnus-Riccati,
    contour winding, Aberth) returns s = i omega of the count-certified undamped search."""
    model = hinged(rotortrain.load("leadlag_validation"), 2.4e5, [0.0] * 3)
    s, _, _, _, diag = flexible_damped.damped_flexible_modes(model, 458.0, 8, None, "blades",
                                                             None)
    assert diag["certificate_ok"]
    und = flexible.flexible_modes(model, 458.0, 20, None, "blades", None)[0]
    w_und = np.sort(np.abs(und))
    s = np.array(sorted(s, key=abs))
    assert np.all(np.abs(s.real) <= 1e-11 * np.maximum(np.abs(s), 1.0))
    w = np.sort(s.imag)
    np.testing.assert_allclose(w, w_und[:len(w)], rtol=1e-11, atol=1e-9)


def test_rigid_blade_limit_as_ei_goes_to_infinity():
    """Closed-form limit: a hinged blade with root spring and damper, EI x f, tends to the
    rigid blade (eq. 31-34 inertias from the same segments, J_xixi s^2 + c s + k~ = 0,
    k~ = k + e Omega^2 S_xi: the lumped damped TMM) with an O(1/f) error; Richardson in 1/f
    on f = 1e3, 1e4 recovers it."""
    b = rotortrain.load("table7_blade_hinged")
    rotor = replace(b.rotors[0], lag_spring=2e5, lag_damper=(2e4,))
    model = replace(b, rotors=(rotor,))
    (rigid,) = rotortrain.tmm.modes(model, rpm=300.0, blades="rigid").eigenvalues
    lag = {}
    for f in (1e2, 1e3, 1e4):
        stiff = replace(rotor, segments=tuple(replace(sg, lag_stiffness=sg.lag_stiffness * f)
                                              for sg in rotor.segments))
        res = rotortrain.tmm.modes(replace(model, rotors=(stiff,)), rpm=300.0,
                                   blades="flexible", count=3)
        assert res.diagnostics["certificate_ok"]
        (lag[f],) = [z for z in res.eigenvalues if z.imag > 0 and abs(z) < 2 * abs(rigid)]
    err = [abs(lag[f] - rigid) for f in (1e2, 1e3, 1e4)]
    assert 8 < err[0] / err[1] < 12 and 8 < err[1] / err[2] < 12
    limit = lag[1e4] + (lag[1e4] - lag[1e3]) / 9.0
    assert abs(limit - rigid) / abs(rigid) < 1e-6


def test_hingeless_lag_damper_does_not_act():
    """Both back-ends clamp a hingeless root: its lag_damper has no effect (undamped modes)."""
    ll = rotortrain.load("leadlag_validation")
    model = replace(ll, rotors=(replace(ll.rotors[0], lag_damper=(1e4,) * 3),))
    res = rotortrain.tmm.modes(model, rpm=300.0, blades="flexible", count=4)
    ref = rotortrain.tmm.modes(ll, rpm=300.0, blades="flexible", count=4)
    assert not any(m.damped for m in res)
    np.testing.assert_array_equal(res.frequencies_hz, ref.frequencies_hz)


def test_free_hinge_at_rest_with_damper_is_refused():
    model = hinged(rotortrain.load("table7_blade_hinged"), 0.0, [1e3])
    with pytest.raises(RotortrainError, match="free hinge at rest"):
        rotortrain.tmm.modes(model, rpm=0.0, blades="flexible", count=3)


def damped_leadlag_toml(tmp_path):
    """The bundled leadlag_validation file with hinged roots and lag dampers."""
    from pathlib import Path

    import rotortrain.models as pkg

    text = (Path(pkg.__file__).parent / "leadlag_validation.toml").read_text()
    for old, new in (('root = "hingeless"', 'root = "hinged"'),
                     ("lag_spring = 2.4318e6", "lag_spring = 2.4e5"),
                     ("lag_damper = 0.0", "lag_damper = 5.0e3"),
                     ('name = "leadlag_validation"', 'name = "leadlag_damped"')):
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "leadlag_damped.toml"
    path.write_text(text)
    return path


def test_fmax_selection_and_cli(tmp_path, capsys):
    import json

    from rotortrain.cli import main

    model = hinged(rotortrain.load("leadlag_validation"), 2.4e5, [5.0e3] * 3)
    res = rotortrain.tmm.modes(model, rpm=458.0, blades="flexible", fmax=100.0)
    assert res.diagnostics["certificate_ok"]
    assert all(m.frequency_hz <= 100.0 for m in res)
    assert res.diagnostics["contour_radius_hz"] > 100.0
    ref = rotortrain.tmm.modes(model, rpm=458.0, blades="flexible", count=12)
    assert len(res) == sum(1 for m in ref if m.frequency_hz <= 100.0)
    path = damped_leadlag_toml(tmp_path)
    code = main(["modes", str(path), "--solver", "tmm", "--blades", "flexible", "--rpm", "458",
                 "--count", "4", "--json"])
    out = capsys.readouterr()
    assert code == 0, out.err
    data = json.loads(out.out)
    assert data["diagnostics"]["certificate_ok"] and len(data["modes"]) == 4
    np.testing.assert_allclose([m["eigenvalue"][1] for m in data["modes"]],
                               ref.eigenvalues.imag[:4], rtol=1e-12)
    assert data["modes"][1]["shape"]["r1.V6"] != 0


@pytest.mark.parametrize("rpm", [0.0, 565.0])
def test_fem_default_mesh_damped_equals_tmm_without_refinement(rpm):
    """fem.modes itself (96 elements, no test-side Newton) on a damped hinged blade: the
    flexibility form of the damped eigenproblem (fem.eigen.damped_flexibility) keeps the low
    modes' relative accuracy, so the first 5 oscillatory modes are within 1e-6 of the TMM
    (the stiffness-form QZ was 1.5e-6..2.6e-6 off here)."""
    m = hinged(rotortrain.load("table7_blade_hinged"), 2.0e4, [500.0])
    fem = [s for s in rotortrain.fem.modes(m, rpm=rpm, blades="flexible", count=12).eigenvalues
           if s.imag > 0][:5]
    tmm = [s for s in rotortrain.tmm.modes(m, rpm=rpm, blades="flexible", count=12).eigenvalues
           if s.imag > 0][:5]
    assert len(fem) == len(tmm) == 5
    np.testing.assert_allclose(fem, tmm, rtol=1e-6)


def test_fem_default_mesh_with_a_damper_on_the_rigid_motion_equals_tmm():
    """A disk damper on the free drive train damps the rigid motion (state (a', b, b')): the
    FEM's flexibility form covers it too (the stiffness-form QZ was 5.5e-5 off on the
    97 rad/s mode at the default 96 elements, more than its 48-element mesh error)."""
    base = rotortrain.load("leadlag_validation")
    rot = replace(base.rotors[0], root="hinged", lag_spring=2.4e5, lag_damper=(5e3, 5e3, 0.0))
    disks = tuple(replace(d, damping=20.0) if d.id == "engine" else d for d in base.disks)
    m = replace(base, disks=disks, rotors=(rot,), name="engine_damped")

    def oscillatory(res):
        e = np.asarray(res.eigenvalues)
        return np.sort_complex(e[(e.imag > 1e-6) & (e.imag < 2 * np.pi * 150)])

    fem = oscillatory(rotortrain.fem.modes(m, rpm=300, blades="flexible", fmax=150))
    tmm = oscillatory(rotortrain.tmm.modes(m, rpm=300, blades="flexible", fmax=150))
    assert len(fem) == len(tmm) == 9
    np.testing.assert_allclose(fem, tmm, rtol=1e-6)
