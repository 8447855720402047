"""TMM flexible blade (tmm/blade.py, seed eq. 51): Magnus-Riccati transfer chain checked
against converged FEM (fem/beam.py matrices), closed forms and the literature; count
certificate on the first 20 modes; integrator convergence rates; hub impedance for the
drive-train coupling."""
import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg

import rotortrain
from rotortrain.fem import beam as fem_beam
from rotortrain.tmm import blade as tmm_blade

from conftest import uniform_blade_rotor

BETA_L = (1.875104068711961, 4.694091132974175, 7.854757438237613, 10.99554073487547)
RPMS = (0.0, 150.0, 300.0, 458.0, 600.0)


def rad_s(rpm):
    return rpm * math.pi / 30.0


def table7(root):
    return rotortrain.load(f"table7_blade_{root}").rotors[0]


def uniform_blade(root="hingeless", ei=1.0, m=1.0, e=0.0, length=1.0, spring=0.0):
    return uniform_blade_rotor(root=root, ei=ei, m=m, e=e, length=length, spring=spring, segments=1)


def _fem_pencil(rotor, omega, count, elements, flap):
    M, K, _ = fem_beam.beam_matrices(rotor, omega, elements, flap)
    if rotor.root == "hingeless":
        keep = slice(2, None)
    else:
        K[1, 1] += rotor.lag_spring
        keep = slice(1, None)
    M, K = M[keep, keep], K[keep, keep]
    shift = 1.0 + (0.0 if flap else omega ** 2)
    mu = scipy.linalg.eigh(M, K + shift * M, eigvals_only=True)[::-1][:count]
    return 1.0 / mu - shift


def fem_reference(rotor, omega, count, elements=64, flap=False):
    """Converged FEM eigenvalues from fem.beam's matrices: the shifted flexibility pencil
    (M, K + s M), mu = 1 / (lam + s), on `elements` and 2 x `elements`, Richardson-
    extrapolated in h^4 (fem's own h^4 rate, tests/test_fem_beam.py). Fine meshes do not
    converge FEM further: its lowest lam carries a rounding error ~ eps EI / (m h^4) that
    reaches 1e-6 relative for the hinged blade beyond ~200 elements.
    Returns (frequencies rad/s, lam)."""
    coarse = _fem_pencil(rotor, omega, count, elements, flap)
    fine = _fem_pencil(rotor, omega, count, 2 * elements, flap)
    lam = fine + (fine - coarse) / 15.0
    return np.sqrt(np.clip(lam, 0.0, None)), lam


# ---------------------------------------------------------------------------------------
# TMM versus FEM, blade alone
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("root", ["hingeless", "hinged"])
def test_converged_tmm_and_fem_agree_to_1e_6_on_five_lag_modes(root):
    """Default steps (<= 1e-6 by the issue) against converged FEM."""
    blade = table7(root)
    for rpm in RPMS:
        om = rad_s(rpm)
        w, diag = tmm_blade.lag_search(blade, om, count=5)
        assert diag["certified"] and not diag["divergent"].any()
        ref, lam = fem_reference(blade, om, 5)
        if root == "hinged" and rpm == 0.0:
            # free hinge at rest: the rigid rotation about the hinge, listed at 0 rad/s (the
            # FEM pencil leaves ~1e-3 rad^2/s^2 of rounding on it, as fem's own test allows)
            assert w[0] == 0.0 and diag["lam"][0] ** 2 < 1e-16 and abs(lam[0]) < 1e-2
            w, ref = w[1:], ref[1:]
        np.testing.assert_allclose(w, ref, rtol=1e-6, err_msg=f"{root} {rpm} rpm")


@pytest.mark.parametrize("root", ["hingeless", "hinged"])
def test_default_steps_within_1e_6_of_the_converged_tmm(root):
    blade = table7(root)
    for rpm in (0.0, 600.0):
        om = rad_s(rpm)
        w = tmm_blade.blade_lag_frequencies(blade, om)
        ref = tmm_blade.blade_lag_frequencies(blade, om, steps=512)
        np.testing.assert_allclose(w, ref, rtol=1e-6, atol=1e-9)


def test_hinged_blade_with_root_spring_tmm_vs_fem():
    blade = dataclasses.replace(table7("hinged"), lag_spring=2.4318e6)
    om = rad_s(458.0)
    w = tmm_blade.blade_lag_frequencies(blade, om, count=5)
    np.testing.assert_allclose(w, fem_reference(blade, om, 5)[0], rtol=1e-6)


@pytest.mark.parametrize("root", ["hingeless", "hinged"])
def test_lag_squared_is_flap_squared_minus_omega_squared(root):
    """-m Omega^2 V is the only difference: lam and sigma Omega^2 enter the transfer
    matrices as one sum, so the identity holds to the root tolerance."""
    blade = table7(root)
    for rpm in (300.0, 600.0):
        om = rad_s(rpm)
        lag = tmm_blade.blade_lag_frequencies(blade, om, count=5)
        flap = tmm_blade.blade_lag_frequencies(blade, om, count=5, flap=True)
        assert np.all(flap > lag)
        np.testing.assert_allclose(lag ** 2, flap ** 2 - om ** 2, rtol=1e-11)


def test_non_rotating_uniform_cantilever_closed_form():
    """w_n = (beta_n L)^2 sqrt(EI / (m L^4)); constant coefficients: Magnus is exact."""
    ei, m, L = 2.0e6, 10.0, 4.0
    blade = uniform_blade(ei=ei, m=m, e=0.5, length=L)
    w = tmm_blade.blade_lag_frequencies(blade, 0.0, count=4)
    np.testing.assert_allclose(w, np.array(BETA_L) ** 2 * math.sqrt(ei / (m * L ** 4)),
                               rtol=1e-11)


# Rotating uniform cantilever, zero hub radius, flapwise bending (EI = m = L = 1, so speed
# and frequency are the non-dimensional Omega sqrt(m L^4 / EI), w sqrt(m L^4 / EI)). The
# published values (Bir 2009 Table 3a, transcribing Wright et al. 1982, to 3 decimals) are
# checked in tests/test_published_beams.py at half a unit of their last digit, which needs
# both solvers within SOLVER of the exact value. That is asserted here against the other
# solver (independent discretisations: Magnus steps versus Hermite elements, Richardson-
# extrapolated). Measured: at most 2.8e-8 absolute (1e-8 relative) at speeds 0-12, i.e. a
# margin of ~70 under SOLVER (2e-6, which is < HALF_4 = 5e-5 of a 4-decimal table).
SOLVER = 2e-6


@pytest.mark.parametrize("speed", range(13))
def test_rotating_uniform_cantilever_tmm_against_converged_fem(speed):
    blade = uniform_blade()                      # EI = m = L = 1, root on the axis
    w = tmm_blade.blade_lag_frequencies(blade, float(speed), count=3, flap=True)
    ref = fem_reference(blade, float(speed), 3, flap=True)[0]
    assert np.all(np.abs(w - ref) <= SOLVER), (w, ref, w - ref)


# ---------------------------------------------------------------------------------------
# count certificate: 20 modes, no missed or spurious roots
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("root", ["hingeless", "hinged"])
def test_first_20_modes_certified_by_the_count(root):
    blade = table7(root)
    om = rad_s(600.0)
    w, diag = tmm_blade.lag_search(blade, om, count=20)
    assert diag["certified"]
    np.testing.assert_array_equal(diag["count_lo"], np.arange(20))
    np.testing.assert_array_equal(diag["count_hi"], np.arange(1, 21))
    assert list(diag["method"]) == ["brent"] * 20
    assert np.all(np.diff(w) > 0)
    # the count between consecutive roots is the number of roots found below
    mids = np.concatenate([[0.5 * w[0]], 0.5 * (w[1:] + w[:-1]), [1.02 * w[-1]]])
    for i, x in enumerate(mids):
        assert tmm_blade.count_below(blade, om, x) == i
    # an independent discretisation (order 4, other steps) finds the same 20 roots ...
    # (order 4 at 400 steps: h^4 error <= 3e-8 on mode 20)
    w4 = tmm_blade.blade_lag_frequencies(blade, om, steps=400, count=20, order=4)
    np.testing.assert_allclose(w4, w, rtol=1e-7)
    # ... and so does converged FEM (Richardson of 100 and 200 elements)
    np.testing.assert_allclose(w, fem_reference(blade, om, 20, elements=100)[0], rtol=1e-6)
    # the frequency function changes sign exactly at the roots (no spurious zero): along a
    # fine sweep, the jumps of N are the sign changes of d not at a pole (N_p constant)
    ws = np.linspace(1.0, 1.01 * w[-1], 4001)
    d, n, npin = tmm_blade.frequency_function(blade, om, ws, steps=diag["steps"])
    zero = (np.sign(d[1:]) != np.sign(d[:-1])) & (npin[1:] == npin[:-1])
    assert zero.sum() == 20 and np.all(np.diff(n)[zero] == 1)


# ---------------------------------------------------------------------------------------
# convergence of the integrator
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("order,steps,lo,hi", [(4, (16, 32, 64), 3.8, 4.2),
                                               (6, (8, 16, 32), 5.7, 6.3)])
def test_magnus_convergence_rate(order, steps, lo, hi):
    """A fast-rotating uniform blade (Omega sqrt(m L^4/EI) = 10): the only variable
    coefficient is P(x); the error falls as steps^-order."""
    conv = tmm_blade.convergence(uniform_blade(), 10.0, steps, count=3, flap=True, order=order)
    assert lo < conv["rate"] < hi, conv
    assert np.all(np.diff(np.log(conv["error"])) < 0)


def test_convergence_helper_on_table7_reaches_1e_6_by_default_steps():
    conv = tmm_blade.convergence(table7("hingeless"), rad_s(600.0), (4, 8, 16, 32))
    assert conv["error"][-1] < 1e-6 and conv["error"][0] > conv["error"][-1]


# ---------------------------------------------------------------------------------------
# hub impedance (coupling to the drive-train tree) and shapes
# ---------------------------------------------------------------------------------------
def _fem_schur_mesh(rotor, omega, w, elements):
    M, _, K, names = fem_beam.flexible_rotor_matrices(rotor, "collective", omega, elements)
    D = K - w * w * M
    z = D[0, 0] - D[0, 1:] @ np.linalg.solve(D[1:, 1:], D[1:, 0])
    neg = int(np.sum(np.linalg.eigvalsh(D[1:, 1:]) < 0))        # Sylvester: clamped count
    v = np.linalg.solve(D[1:, 1:], -D[1:, 0])
    shape = {k: v[i] for i, k in enumerate(names) if not fem_beam.is_internal(k)}
    return z, neg, shape, M, K


def _fem_schur(rotor, omega, w, elements=64):
    """FEM condensation of the blade onto the hub angle (fem.beam.flexible_rotor_matrices),
    Richardson-extrapolated in h^4 from `elements` and 2 x `elements`."""
    z1, _, s1, _, _ = _fem_schur_mesh(rotor, omega, w, elements)
    z2, neg, s2, M, K = _fem_schur_mesh(rotor, omega, w, 2 * elements)
    shape = {k: s2[k] + (s2[k] - s1[k]) / 15.0 for k in s2}
    return z2 + (z2 - z1) / 15.0, neg, shape, M, K


@pytest.mark.parametrize("root", ["hingeless", "hinged"])
def test_hub_impedance_matches_fem_condensation(root):
    blade = dataclasses.replace(table7(root), lag_spring=2.4318e6)
    om = rad_s(458.0)
    for w in (5.0, 80.0, 300.0, 1000.0, 2500.0):
        z_f, n_f, shape_f, _, _ = _fem_schur(blade, om, w)
        z, n = tmm_blade.hub_impedance(blade, om, w)
        assert n == n_f
        assert z == pytest.approx(z_f, rel=1e-6)
        shape = tmm_blade.hub_forced_shape(blade, om, w)
        # shapes at 1e-5: near the 5th mode (2500 vs 2254 rad/s) the FEM shape entries
        # are resolved to ~1e-6 only
        for key, v in shape_f.items():
            assert shape[key] == pytest.approx(v, rel=1e-5)


def test_impedance_count_adds_to_the_coupled_count():
    """A blade on a free hub disk J_h: the coupled eigen count below w is the clamped-blade
    count plus the sign of the hub pivot -w^2 J_h + Z (what the tree search will add)."""
    blade = dataclasses.replace(table7("hinged"), lag_spring=2.4318e6)
    om, j_hub = rad_s(300.0), 10.0
    _, _, _, M, K = _fem_schur(blade, om, 1.0)
    M = M.copy()
    M[0, 0] += j_hub
    lam_fem = scipy.linalg.eigh(K, M, eigvals_only=True)
    for w in (3.0, 30.0, 100.0, 400.0, 900.0, 2000.0):
        if np.min(np.abs(np.sqrt(np.abs(lam_fem)) / w - 1)) < 1e-3:
            continue
        z, n = tmm_blade.hub_impedance(blade, om, w)
        assert n + int(-w * w * j_hub + z < 0) == int(np.sum(lam_fem < w * w))


def test_mode_shape_matches_fem_eigenvector():
    blade = table7("hingeless")
    om = rad_s(600.0)
    w = tmm_blade.blade_lag_frequencies(blade, om, count=3)
    M, K, x = fem_beam.beam_matrices(blade, om, 128)
    lam, vec = scipy.linalg.eigh(K[2:, 2:], M[2:, 2:])
    ends = [np.argmin(np.abs(x - s.span[1])) for s in blade.segments]
    for k in range(3):
        shape = tmm_blade.mode_shape(blade, om, w[k])
        v = vec[:, k][[2 * i - 2 for i in ends]]
        v = v / v[np.argmax(np.abs(v))]
        got = np.array([shape[f"r1.V{j}"] for j in range(1, 7)])
        np.testing.assert_allclose(got, v, atol=1e-6)


def test_free_hinge_on_the_axis_keeps_a_zero_mode_when_rotating():
    blade = uniform_blade(root="hinged", e=0.0, ei=2.0e6, m=10.0, length=4.0)
    w, diag = tmm_blade.lag_search(blade, 30.0, count=2)
    assert w[0] < 1e-6 * w[1] and diag["certified"] and not diag["divergent"].any()


def test_blade_tmm_does_not_import_fem_and_rotortrain_not_numba():
    code = ("import sys, rotortrain\n"
            "assert 'numba' not in sys.modules\n"
            "from rotortrain.tmm import blade\n"
            "blade.blade_lag_frequencies(rotortrain.load('table7_blade_hinged').rotors[0], 30.0)\n"
            "assert 'rotortrain.fem' not in sys.modules, 'fem imported'\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_bad_arguments_are_refused():
    blade = table7("hinged")
    with pytest.raises(rotortrain.common.RotortrainError):
        tmm_blade.blade_lag_frequencies(blade, 0.0, steps=0)
    with pytest.raises(rotortrain.common.RotortrainError):
        tmm_blade.blade_lag_frequencies(blade, 0.0, order=5)
    with pytest.raises(rotortrain.common.RotortrainError):
        tmm_blade.blade_lag_frequencies(blade, 0.0, root="teetering")
