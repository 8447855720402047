"""Frequencies-only flexible-blade speed sweeps (fem.flexible_frequencies,
tmm.flexible_frequencies, rotortrain.campbell_fast) against the per-point solvers they
replace (fem.modes, tmm.modes), against each other, and their certificates against
independent counts."""
import math

import numpy as np
import pytest
import scipy.linalg

import rotortrain
from rotortrain.common import RotortrainError, replace_element
from rotortrain.common.blade import rpm_to_rad_s

MODELS = ["xv15_config2_table7", "table7_blade_hinged", "leadlag_validation"]
SPEEDS = [0.0, 287.0, 600.0]
COUNT = 8


def close(a, b, rtol, floor=1e-9):
    """Element-wise |a - b| <= rtol |b| (b below floor Hz: |a - b| <= floor, i.e. 0 Hz)."""
    a, b = np.asarray(a), np.asarray(b)
    tol = np.where(np.abs(b) > floor, rtol * np.abs(b), floor)
    return bool(np.all(np.abs(a - b) <= tol)), float(np.max(np.abs(a - b) / np.maximum(
        np.abs(b), floor)))


# --- TMM: the same discrete problem as tmm.modes -------------------------------------------

@pytest.mark.parametrize("name", MODELS)
def test_tmm_fast_equals_tmm_modes(name):
    model = rotortrain.load(name)
    grid = np.linspace(0.0, 600.0, 21)
    f, info = rotortrain.tmm.flexible_frequencies(model, grid, COUNT, info=True)
    assert all(p == "fast" for p in info["path"]) and info["certified"].all()
    for i in (0, 9, 20):
        ref = rotortrain.tmm.modes(model, rpm=float(grid[i]), count=COUNT,
                                   blades="flexible").frequencies_hz
        ok, worst = close(f[i], ref, 1e-10)
        assert ok, (name, grid[i], worst)


def test_tmm_fast_blades_representation_multiple_roots():
    """'blades': the N_b - 1 blade-differential modes are double roots (count jump 2)."""
    model = rotortrain.load("leadlag_validation")
    grid = np.array([0.0, 150.0, 300.0])
    f, info = rotortrain.tmm.flexible_frequencies(model, grid, 7, representation="blades",
                                                  info=True)
    assert info["multiplicity"].max() == 2 and info["certified"].all()
    for i, r in enumerate(grid):
        ref = rotortrain.tmm.modes(model, rpm=float(r), count=7, blades="flexible",
                                   rotor="blades").frequencies_hz
        assert close(f[i], ref, 1e-10)[0]


def test_tmm_fast_counts_certified_by_the_existing_count():
    """Between consecutive roots, the count kernel of tmm.modes (flex_count, not used by
    the fast path) gives exactly the number of roots found below."""
    from rotortrain.tmm import _flex_setup as fs

    model = rotortrain.load("xv15_config2_table7")
    rpm = 450.0
    f, info = rotortrain.tmm.flexible_frequencies(model, [rpm], 10, info=True)
    lam = (2 * math.pi * f[0]) ** 2
    st = fs.setup(model, rpm, "collective", None)
    _, packed = fs.pack_blades(model, st, float(lam[-1]) * 2)
    probes = np.concatenate([[-1.0], 0.5 * (lam[1:] + lam[:-1])])
    counts = [fs.count(st, packed, float(x))[0] for x in probes]
    assert counts == list(range(0, 10))
    # and at both ends of every certified bracket (the rigid mode's straddles 0)
    for j, (lo, hi) in enumerate(info["lam_bracket"][0]):
        assert fs.count(st, packed, float(lo))[0] == j
        assert fs.count(st, packed, float(hi))[0] == j + 1
    widths = info["lam_bracket"][0, :, 1] - info["lam_bracket"][0, :, 0]
    assert np.all(widths[1:] <= 1e-13 * lam[1:] * (1 + 1e-9))


def test_blade_layer_one_source_for_real_and_complex():
    """tmm/_blade_algebra.py, the one source of the Magnus step and the blade elimination:
    every step transfer is symplectic in (u, g) (T^T J T = J: A(x) is Hamiltonian, so the
    Magnus exponential is exactly symplectic; orders 2, 4, 6); the complex128 compilation
    (the damped TMM) at lam + 0i equals the float64 one (the undamped TMM) to rounding; the
    elimination's clamped count N_c equals the forward sweep's count (two orderings of the
    Wittrick-Williams count) away from the clamped frequencies."""
    from rotortrain.tmm import _blade_algebra as ba, _blade_kernels as bk, blade

    J = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.eye(2), np.zeros((2, 2))]])
    for name in ("xv15_config2_table7", "table7_blade_hinged"):
        rotor = rotortrain.load(name).rotors[0]
        for order in (2, 4, 6):
            arr = blade.discretize(rotor, rpm_to_rad_s(500.0), 20, order=order, lam_max=4e6)
            w_c = blade.blade_lag_frequencies(rotor, rpm_to_rad_s(500.0), 20, count=4,
                                              order=order) ** 2
            for lam in (-100.0, 13.0, 5e3, 3e5, 3e6):
                for j in (0, 7, arr.xa.shape[0] - 1):
                    a, b, c, d = ba.blocks(ba.magnus_step(j, lam, arr.xa, arr.h, arr.m, arr.ei,
                                                          arr.pc, arr.om2, 1.0, order,
                                                          ba.workspace(lam)))
                    a, b, c, d = (np.reshape(x, (2, 2)) for x in (a, b, c, d))
                    t = np.block([[a, b], [c, d]])
                    scale = np.max(np.abs(t)) ** 2
                    assert np.max(np.abs(t.T @ J @ t - J)) <= 1e-13 * scale
                    tc = ba.magnus_step(j, complex(lam), arr.xa, arr.h, arr.m, arr.ei, arr.pc,
                                        arr.om2, 1.0, order, ba.workspace(0j))
                    ref = ba.magnus_step(j, lam, arr.xa, arr.h, arr.m, arr.ei, arr.pc,
                                         arr.om2, 1.0, order, ba.workspace(lam))
                    assert tc.dtype == np.complex128
                    assert np.max(np.abs(tc - ref)) <= 1e-14 * np.max(np.abs(ref))
                nofwd = np.zeros((0, 2, 2))
                z, th, n, mant, ex = ba.eliminate(lam, arr.kroot, arr.xa, arr.h, arr.m,
                                                  arr.ei, arr.pc, arr.om2, arr.root, order,
                                                  ba.workspace(lam), nofwd)
                zc, thc, _, mc, exc = ba.eliminate(complex(lam), complex(arr.kroot), arr.xa,
                                                   arr.h, arr.m, arr.ei, arr.pc, arr.om2,
                                                   arr.root, order, ba.workspace(0j),
                                                   nofwd.astype(complex))
                assert abs(zc - z) <= 1e-12 * abs(z) and abs(zc.imag) == 0.0
                assert abs(mc * 2.0 ** (exc - ex) - mant) <= 1e-12 * abs(mant)
                n_fwd = bk.sweep(lam, *arr.args(), np.empty((1, 2, 2)))[0]
                assert n == n_fwd
                if lam < w_c[-1]:
                    assert n == int(np.count_nonzero(w_c < lam))


def test_tmm_log_determinant_is_continuous_across_a_blade_pole():
    """det of the assembled dynamic stiffness has no pole at a clamped-blade frequency
    (where Z does): log|det| is smooth there, so Brent may cross it."""
    from rotortrain.tmm import _blade_algebra as ba, _flex_fast_kernels as fk, blade

    model = rotortrain.load("xv15_config2_table7")
    sweep = rotortrain.tmm.flexible_fast.FlexibleSweep(model, 10, rpm_max=300.0)
    rotor = model.rotors[0]
    w_c = blade.blade_lag_frequencies(rotor, rpm_to_rad_s(300.0), count=2)[1]
    lam_c = w_c ** 2
    st, t = sweep.st, sweep.st.cm.tree
    seg, xa, h, m, ei, pc, _, roots, kroots, order, _ = sweep.packed
    nr = len(model.rotors)
    vals = []
    xs = lam_c * (1 + np.array([-2e-6, -1e-6, 1e-6, 2e-6]))
    for x in xs:
        n, ld = fk.evaluate(x, rpm_to_rad_s(300.0) ** 2, t, st.hubs, st.wz, st.wc, sweep.share,
                            seg, xa, h, m, ei, pc, roots, kroots, order, np.zeros(len(t.kind)),
                            np.zeros(nr), np.zeros(nr, np.int64), np.zeros(nr),
                            ba.workspace(0.0))
        vals.append(ld)
    # second differences of a smooth function at this spacing are tiny
    assert abs(vals[3] - vals[2] - (vals[1] - vals[0])) < 1e-3
    assert abs(vals[2] - vals[1]) < 1e-2


# --- FEM: K(Omega) = K0 + Omega^2 K1, certified subspace iteration -------------------------

def test_fem_stiffness_is_linear_in_omega_squared():
    from rotortrain.fem import reduced_matrices

    model = rotortrain.load("xv15_config2_table7")
    K = [reduced_matrices(model, "mcs", r, None, "flexible", 24)[2] for r in (0.0, 300.0, 600.0)]
    w1, w2 = rpm_to_rad_s(300.0), rpm_to_rad_s(600.0)
    K1 = (K[1] - K[0]) / w1 ** 2
    assert np.max(np.abs(K[0] + w2 ** 2 * K1 - K[2])) <= 1e-12 * np.max(np.abs(K[2]))
    M = [reduced_matrices(model, "mcs", r, None, "flexible", 24)[0] for r in (0.0, 600.0)]
    assert np.array_equal(M[0], M[1])


@pytest.mark.parametrize("name", MODELS)
def test_fem_fast_equals_fem_modes_coarse_mesh(name):
    """12 elements per blade: fem.modes' own round-off there is ~2e-10 (its result moves by
    that much when its rigid-body vector is rescaled), so the brief's 1e-9 can be asserted;
    finer meshes: see the next test."""
    model = rotortrain.load(name)
    f, info = rotortrain.fem.flexible_frequencies(model, SPEEDS, COUNT, elements=12,
                                                  info=True)
    for i, r in enumerate(SPEEDS):
        ref = rotortrain.fem.modes(model, rpm=r, count=COUNT, blades="flexible",
                                   elements=12).frequencies_hz
        ok, worst = close(f[i], ref, 1e-9)
        assert ok, (name, r, worst, info["path"][i])


def test_fem_fast_equals_fem_modes_default_mesh():
    """96 elements per blade (the default): lam_max / lam_1 ~ 7e12 in the coupled pencil and
    fem.modes' dense flexibility-form solve is itself reproducible only to a few 1e-8 (its
    result moves by 3e-8 when its rigid-body vector is merely rescaled, and with the BLAS
    thread count; 8e-10 at 24 elements); the certified fast path agrees with it to that
    level, and its own Kato-Temple bound is <= 1e-11."""
    model = rotortrain.load("xv15_config2_table7")
    f, info = rotortrain.fem.flexible_frequencies(model, SPEEDS, 10, info=True)
    ref = rotortrain.fem.modes(model, rpm=600.0, count=10, blades="flexible").frequencies_hz
    ok, worst = close(f[2], ref, 2e-7)
    assert ok, worst
    sub = np.array([p == "subspace" for p in info["path"]])
    assert sub.all() and np.nanmax(info["bound"]) <= 1e-11
    assert np.nanmax(info["residual"]) <= 1e-8


def test_fem_inertia_count_equals_dense_count():
    """The SuperLU symmetric-mode inertia (used by the certificate) against the number of
    dense generalized eigenvalues below the shift."""
    from rotortrain.fem import flexible_fast as ff

    model = rotortrain.load("xv15_config2_table7")
    sweep = ff.FlexibleSweep(model, 10, elements=24)
    p = sweep.pencil
    omega = rpm_to_rad_s(400.0)
    lam = scipy.linalg.eigh(p.shifted(omega, 0.0).toarray(), p.M.toarray(), eigvals_only=True)
    lam[np.abs(lam) < 1e-6] = 0.0
    for sigma in (-5.0, 1.0, 0.5 * (lam[3] + lam[4]), 0.5 * (lam[9] + lam[10]), 1e6):
        assert ff.count_below(p, omega, sigma) == int(np.count_nonzero(lam < sigma))


def test_fem_fast_blades_representation_clusters():
    model = rotortrain.load("leadlag_validation")
    f, info = rotortrain.fem.flexible_frequencies(model, [0.0, 300.0], 7, elements=24,
                                                  representation="blades", info=True)
    assert info["path"] == ["subspace", "subspace"]
    for i, r in enumerate([0.0, 300.0]):
        ref = rotortrain.fem.modes(model, rpm=r, count=7, blades="flexible", elements=24,
                                   rotor="blades").frequencies_hz
        assert close(f[i], ref, 1e-9)[0]


# --- the two back-ends against each other ---------------------------------------------------

def test_fem_fast_equals_tmm_fast_over_the_speed_range():
    model = rotortrain.load("xv15_config2_table7")
    grid = np.linspace(0.0, 600.0, 31)
    ff = rotortrain.fem.flexible_frequencies(model, grid, 10)
    ft = rotortrain.tmm.flexible_frequencies(model, grid, 10)
    ok, worst = close(ff, ft, 1e-6)
    assert ok, worst


# --- Campbell without shapes ----------------------------------------------------------------

def test_campbell_fast_critical_speeds_both_solvers():
    from rotortrain.campbell_fast import campbell_flexible

    model = rotortrain.load("xv15_config2_table7")
    grid = np.linspace(0.0, 600.0, 41)
    ct = campbell_flexible(model, grid, "tmm", harmonics=3, count=6)
    cf = campbell_flexible(model, grid, "fem", harmonics=3, count=6)
    rt = np.array([c.rpm for c in ct.crossings])
    rf = np.array([c.rpm for c in cf.crossings])
    assert len(rt) == len(rf) >= 5
    np.testing.assert_allclose(rf, rt, rtol=1e-6)
    # a critical speed is where tmm.modes puts a frequency on the n/rev line
    c = ct.crossings[-1]
    f = rotortrain.tmm.modes(model, rpm=c.rpm, count=6, blades="flexible").frequencies_hz
    assert abs(f[c.mode - 1] - c.harmonic * c.rpm / 60.0) <= 1e-9 * c.frequency_hz
    assert ct.sweep.coordinates == [] and "sorted order" in ct.sweep.notes[0]
    d = ct.to_dict()
    assert len(d["critical_speeds"]) == len(rt) and len(d["modes"]) == 6
    with pytest.raises(RotortrainError, match="increasing"):
        campbell_flexible(model, grid[::-1], "tmm", count=6)
    with pytest.raises(RotortrainError, match="solver"):
        campbell_flexible(model, grid, "abc", count=6)


def test_campbell_fast_gives_the_critical_speeds_of_the_tracked_campbell():
    """README: with --fast 'the critical speeds are the same' as the shape-tracked Campbell
    (campbell(..., blades='flexible') on fem.modes). leadlag_validation, 12 elements per
    blade: measured 3.7e-14 relative (~1.5 s)."""
    from rotortrain.campbell import campbell
    from rotortrain.campbell_fast import campbell_flexible

    model = rotortrain.load("leadlag_validation")
    grid = np.linspace(0.0, 600.0, 13)
    tracked = campbell(model, grid, "fem", harmonics=3, count=5, blades="flexible",
                       elements=12)
    fast = campbell_flexible(model, grid, "fem", harmonics=3, count=5, elements=12)
    a = sorted(c.rpm for c in tracked.crossings)
    b = sorted(c.rpm for c in fast.crossings)
    assert len(a) == len(b) >= 2
    np.testing.assert_allclose(b, a, rtol=1e-10, atol=0.0)


def test_campbell_fast_flag_python_and_cli(capsys):
    """campbell(..., fast=True) and `rotortrain campbell --fast` are campbell_flexible; the
    flag is refused for rigid blades and together with workers (exit 2, no traceback)."""
    import json

    from rotortrain.campbell import campbell
    from rotortrain.campbell_fast import campbell_flexible
    from rotortrain.cli import main

    model = rotortrain.load("xv15_config2_table7")
    grid = np.linspace(0.0, 600.0, 21)
    direct = campbell_flexible(model, grid, "tmm", harmonics=2, count=5)
    via = campbell(model, grid, "tmm", harmonics=2, count=5, blades="flexible", fast=True)
    assert [c.rpm for c in via.crossings] == [c.rpm for c in direct.crossings]
    assert main(["campbell", "xv15_config2_table7", "--rpm", "0:600:21", "--blades",
                 "flexible", "--fast", "--solver", "tmm", "--count", "5", "--harmonics", "2",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose([c["rpm"] for c in out["critical_speeds"]],
                               [c.rpm for c in direct.crossings], rtol=1e-12)
    with pytest.raises(RotortrainError, match="flexible"):
        campbell(model, grid, "fem", fast=True)
    with pytest.raises(RotortrainError, match="workers"):
        campbell(model, grid, "fem", blades="flexible", fast=True, workers=2)
    assert main(["campbell", "xv15_config2", "--rpm", "0:600:5", "--fast"]) == 2
    assert "flexible" in capsys.readouterr().err


# --- bad input --------------------------------------------------------------------------------

@pytest.mark.parametrize("solver", ["fem", "tmm"])
def test_bad_input(solver):
    fast = getattr(rotortrain, solver).flexible_frequencies
    model = rotortrain.load("table7_blade_hingeless")
    cases = [(dict(rpm_values=[0.0, -1.0], count=3), "rpm"),
             (dict(rpm_values=[float("nan")], count=3), "rpm"),
             (dict(rpm_values=[], count=3), "rpm_values"),
             (dict(rpm_values=[[1.0]], count=3), "rpm_values"),
             (dict(rpm_values=[0.0], count=0), "count"),
             (dict(rpm_values=[0.0], count=2.5), "count")]
    for kwargs, word in cases:
        with pytest.raises(RotortrainError, match=word):
            fast(model, **kwargs)
    key = "elements" if solver == "fem" else "steps"
    with pytest.raises(RotortrainError, match=key):
        fast(model, [0.0], 3, **{key: 0})
    damped = replace_element(rotortrain.load("table7_blade_hinged"), "r1", lag_damper=(50.0,))
    with pytest.raises(RotortrainError, match="damper"):
        fast(damped, [0.0], 3)
    with pytest.raises(RotortrainError, match="no rotor"):
        fast(rotortrain.load("xv15_config2_drivetrain"), [0.0], 3)
    with pytest.raises(RotortrainError, match="representation"):
        fast(model, [0.0], 3, representation="nonsense")
