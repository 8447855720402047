"""Issue #6 acceptance: rotating uniform cantilever and hinged beams against published
tables and closed forms, for BOTH blade solvers (TMM: rotortrain.tmm.blade, Magnus-Riccati
chain; FEM: rotortrain.fem.beam, Hermite cubics, Richardson-extrapolated by
tests/test_tmm_blade.py's fem_reference).

Non-dimensional form used throughout (uniform blade, EI = m = L = 1 unless stated):
speed eta = Omega sqrt(m L^4 / EI), frequency w sqrt(m L^4 / EI), hub radius (hinge offset)
delta = e / L. FLAP (out of plane, ``flap=True``) is the classical "centrifugally stiffened
beam" of the tables; LAG (in plane) adds the spin softening -m Omega^2 V, so
lag^2 = flap^2 - eta^2 (tests/test_tmm_blade.py checks that identity).

Sources (numbers below were READ in the retrieved texts named; nothing from memory):

* Bir, G. S., "Blades and Towers Modal Analysis Code (BModes): Verification of Blade Modal
  Analysis Capability", AIAA 2009-1035 (2009), Table 3a, "analytical" column, which
  transcribes Wright, Smith, Thresher & Wang, "Vibration modes of centrifugally stiffened
  beams", J. Appl. Mech. 49 (1982) 197-202. Bir's paper itself was not retrievable; its
  3-decimal table was read as transcribed in the public repository SMI-Lab-Inha/pybmodes,
  tests/fem/test_rotating_uniform_blade.py (commit ecf2a5f4ff57), parameters L = 31.623 m,
  m = 100 kg/m, EI = 1e8 N m^2, i.e. sqrt(m L^4/EI) = 1 s and Omega [rad/s] = eta.
* Hamza-Cherif, S. M. & Houmat, A., "Natural frequencies of rotating cantilever flexible
  beams by using the p-version of the finite element method", 24th ICAS Congress (2004),
  Table 2 (slenderness 70), flapwise and chordwise columns, read as transcribed in the
  public repository octave-user/mboct-fem-pkg, inst/fem_tests_060.tst (commit 59ce84a4f3e6).
* The spinning inextensible string (EI -> 0, pinned on the axis): w_k = Omega sqrt(k(2k-1)),
  modes the odd Legendre polynomials P_{2k-1} (Bir 2009, section III.B, eq. 8, as quoted in
  SMI-Lab-Inha/pybmodes tests/fem/test_rotating_cable.py; classical, derived again below).

Searched for and NOT found in any retrievable text (pages / docs / code / issues corpora of
the search tool; Banerjee 2000, Hodges & Rutkowski 1981, Wang & Wereley 2004, Ozdemir
Ozgumus & Kaya 2006, Yoo & Shin 1998, Naguleswaran 1994, Putter & Manor 1978, Chung & Yoo
2002, Lin & Hsiao, Yntema 1955, Wright 1982 itself): a TABLE for a nonzero hub radius or for
the hinged (pinned-free) rotating beam. Those cases are therefore checked here against
closed forms derived in this file (Southwell coefficients by quadrature of the exact
non-rotating modes, the string limit with Rayleigh-Ritz bounds, the rigid hinged blade), and
TMM against FEM, never against typed-in numbers.
"""
import math
from decimal import ROUND_HALF_UP, Decimal

import numpy as np
import pytest
import scipy.integrate
import scipy.optimize
from numpy.polynomial import legendre as leg
from numpy.polynomial import polynomial as poly

from rotortrain.fem import beam as fem_beam
from rotortrain.tmm import blade as tmm_blade

from conftest import uniform_blade_rotor
from test_tmm_blade import BETA_L, SOLVER, fem_reference

HALF_3 = 0.5e-3            # half a unit of a 3-decimal table
HALF_4 = 0.5e-4            # half a unit of a 4-decimal table
# SOLVER (2e-6): both solvers' absolute error on these O(1-100) values, << HALF_4; held
# TMM against converged FEM in test_tmm_blade.py (measured <= 2.8e-8 at speeds 0-12)


def tmm_flap(speed, count=3, **blade):
    return tmm_blade.blade_lag_frequencies(uniform_blade_rotor(**blade), float(speed),
                                           count=count, flap=True)


def fem_flap(speed, count=3, elements=64, **blade):
    return fem_reference(uniform_blade_rotor(**blade), float(speed), count,
                         elements=elements, flap=True)[0]


# ---------------------------------------------------------------------------------------
# Uniform cantilever, zero hub radius: Bir 2009 Table 3a (= Wright et al. 1982), 3 decimals
# ---------------------------------------------------------------------------------------
BIR_2009_TABLE_3A = {
    0: (3.516, 22.035, 61.697),
    1: (3.682, 22.181, 61.842),
    2: (4.137, 22.615, 62.273),
    3: (4.797, 23.320, 62.985),
    4: (5.585, 24.273, 63.967),
    5: (6.450, 25.446, 65.205),
    6: (7.360, 26.809, 66.684),
    7: (8.300, 28.334, 68.386),
    8: (9.257, 29.995, 70.293),
    9: (10.226, 31.771, 72.387),
    10: (11.202, 33.640, 74.649),
    11: (12.184, 35.589, 77.064),
    12: (13.170, 37.603, 79.615),
}
# Two entries are off the exact values by more than half a unit of their 3rd decimal: the
# exact 22.0344916 (= (beta_2 L)^2, the closed form) and 79.6144785 (both solvers) would
# round to 22.034 and 79.614; the table prints 22.035 and 79.615 (0.508 and 0.522 units).
# Both are what rounding the exact value first to 4 decimals (22.0345, 79.6145) and then
# half up to 3 gives, as a 3-decimal transcription of a 4-decimal table would (Wright's own
# table was not retrievable): asserted in the test from the computed values, which earns
# those two entries the extra HALF_4 of the first rounding, and nothing else.
BIR_DOUBLE_ROUNDED = {(0, 1), (12, 2)}


def _round_half_up(x, decimals):
    """Round the printed decimal (not its binary double) half up, as a table is rounded."""
    q = Decimal(str(x)).quantize(Decimal(1).scaleb(-decimals), rounding=ROUND_HALF_UP)
    return float(q)


@pytest.mark.parametrize("speed", sorted(BIR_2009_TABLE_3A))
def test_cantilever_flap_against_bir_2009_table_3a(speed):
    """Both solvers within half a unit of the table's 3rd decimal (plus the 4-decimal half
    unit on the two double-rounded entries, whose origin is asserted)."""
    table = np.array(BIR_2009_TABLE_3A[speed])
    tol = np.full(3, HALF_3 + SOLVER)
    double = [k for (s, k) in BIR_DOUBLE_ROUNDED if s == speed]
    tol[double] += HALF_4
    for w in (tmm_flap(speed), fem_flap(speed)):
        assert np.all(np.abs(w - table) <= tol), (speed, w, table)
        for k in double:       # single rounding misses the printed digit, double gives it
            assert _round_half_up(w[k], 3) != table[k]
            assert _round_half_up(_round_half_up(w[k], 4), 3) == table[k]


# ---------------------------------------------------------------------------------------
# Uniform cantilever, zero hub radius: Hamza-Cherif & Houmat 2004, Table 2 (p-version FEM)
# ---------------------------------------------------------------------------------------
HAMZA_CHERIF_2004_FLAP = {2: 4.1373, 4: 5.5850, 6: 7.3603, 8: 9.2568, 10: 11.2023,
                          50: 51.0805}


def test_cantilever_flap_against_hamza_cherif_2004():
    """First flap frequency. A conforming p-version FEM is a Rayleigh-Ritz upper bound, so
    the printed values can only lie above the exact ones, by their truncation unit:
    w <= printed + 1e-4 for every speed. Up to eta = 10 the p-FEM is converged and printed
    by TRUNCATION to 4 decimals: printed <= w < printed + 1e-4 (eta = 6: exact 7.360373,
    printed 7.3603, which rounding could not give and an upper bound could not undercut).
    At eta = 50 the printed 51.0805 lies 6.9e-4 above the exact 51.079808 (both solvers, to
    1e-7 relative): an unconverged upper bound at that speed. What the printed digits
    themselves bound is asserted there: the gap exceeds one unit of the last digit (1e-4,
    which truncation or rounding could account for) plus the solvers' 1e-6 relative
    contract, so it is the p-FEM's discretisation error; its size has no independent bound
    (their p-order at eta = 50 is not given), so no upper limit is asserted beyond the
    upper-bound property itself.

    Not reproducible here by design: their CHORDWISE column (3.6195 at eta = 2, ...,
    7.3362 at eta = 50) lies below sqrt(flap^2 - eta^2) of this inextensible theory (3.6218,
    ..., 10.46), increasingly with speed, as the Coriolis coupling of in-plane bending with
    axial stretching of a beam of finite slenderness (70) would make it; the seed's blade
    model (eq. 51) has no axial degree of freedom."""
    for speed, printed in HAMZA_CHERIF_2004_FLAP.items():
        w_t, w_f = tmm_flap(speed, count=1)[0], fem_flap(speed, count=1)[0]
        assert abs(w_t - w_f) < 1e-6 * w_t
        assert w_t <= printed + 1e-4 + SOLVER, speed
        if speed <= 10:
            assert printed - SOLVER <= w_t < printed + 1e-4 + SOLVER, (speed, w_t)
        else:                   # more than a printed unit above: not truncation/rounding
            assert printed - w_t > 1e-4 + 1e-6 * w_t, (speed, w_t)


# ---------------------------------------------------------------------------------------
# Non-rotating closed forms (the speed-0 rows of both root types)
# ---------------------------------------------------------------------------------------
def _pinned_free_roots(n):
    """beta_k L of the pinned-free beam: tan x = tanh x (as sin x - cos x tanh x = 0)."""
    f = lambda x: math.sin(x) - math.cos(x) * math.tanh(x)
    return [scipy.optimize.brentq(f, (k + 0.25) * math.pi - 0.3, (k + 0.25) * math.pi + 0.3,
                                  xtol=1e-15) for k in range(1, n + 1)]


def test_non_rotating_hinged_blade_is_the_pinned_free_beam():
    """Free hinge at rest: the rigid rotation at 0, then (beta_k L)^2, tan x = tanh x.

    The TMM roots carry a noise of ~5e-9 relative here (its sign changes with the number of
    steps and is the same for Magnus orders 4 and 6: not discretisation), against ~1e-13
    for the same blade rotating at eta = 2 or clamped: the free-hinge-at-rest frequency
    function is the ill-conditioned one. Still far inside the solver's 1e-6 contract."""
    expected = np.array([0.0] + [x * x for x in _pinned_free_roots(3)])
    w_t = tmm_blade.blade_lag_frequencies(uniform_blade_rotor(root="hinged"), 0.0, count=4,
                                          flap=True)
    np.testing.assert_allclose(w_t, expected, rtol=2e-8, atol=1e-12)
    w_f = fem_flap(0.0, count=4, root="hinged")
    np.testing.assert_allclose(w_f[1:], expected[1:], rtol=1e-6)


# ---------------------------------------------------------------------------------------
# Nonzero hub radius: Southwell coefficients derived from the exact non-rotating modes
# ---------------------------------------------------------------------------------------
def _cantilever_mode(beta):
    sig = (math.cosh(beta) + math.cos(beta)) / (math.sinh(beta) + math.sin(beta))
    phi = lambda x: (math.cosh(beta * x) - math.cos(beta * x)
                     - sig * (math.sinh(beta * x) - math.sin(beta * x)))
    dphi = lambda x: beta * (math.sinh(beta * x) + math.sin(beta * x)
                             - sig * (math.cosh(beta * x) - math.cos(beta * x)))
    return phi, dphi


def southwell_coefficients(k):
    """(K0, K1) of cantilever mode k: w^2 = beta^4 + (K0 + K1 delta) eta^2 + O(eta^4)
    (flap), by first-order perturbation of the non-rotating mode phi with the centrifugal
    tension P(x) = eta^2 [delta (1 - x) + (1 - x^2) / 2] (x = r/L from the root):
    K0 = int (1 - x^2)/2 phi'^2 / int phi^2, K1 = int (1 - x) phi'^2 / int phi^2."""
    phi, dphi = _cantilever_mode(BETA_L[k])
    q = lambda f: scipy.integrate.quad(f, 0.0, 1.0, epsabs=1e-14, epsrel=1e-13, limit=200)[0]
    norm = q(lambda x: phi(x) ** 2)
    return (q(lambda x: 0.5 * (1 - x * x) * dphi(x) ** 2) / norm,
            q(lambda x: (1 - x) * dphi(x) ** 2) / norm)


def test_southwell_coefficient_of_the_first_mode():
    """K0 of mode 1 by quadrature: the classical 1.193 (quoted with Wright 1982 in
    SMI-Lab-Inha/pybmodes); here to 1e-9 as the quadrature gives it."""
    k0, k1 = southwell_coefficients(0)
    assert k0 == pytest.approx(1.1933364, abs=1e-7)
    assert k1 == pytest.approx(1.5708782, abs=1e-7)


@pytest.mark.parametrize("delta", [0.0, 0.1, 0.5, 1.0])
def test_hub_radius_southwell_slope_tmm_and_fem(delta):
    """d(w^2)/d(eta^2) at eta -> 0 (Richardson of two speeds h, h/2: O(h^4) left) equals
    K0 + K1 delta for the first three flap modes, and K0 + K1 delta - 1 in lag, for both
    solvers: the hub radius enters the tension exactly as the theory says. The FEM is one
    48-element mesh at every speed (its own slope converges as h_e^4, < 1e-6 here) with
    h = 0.4: its eigenvalues carry ~1e-8..1e-7 of absolute rounding (more on finer meshes),
    which difference quotients over h^2 = 0.01 would blow up past 1e-5, and fem_reference's
    Richardson residual (~1e-7 relative, speed-dependent) does not cancel in a quotient."""
    expected = np.array([sum(c * d for c, d in zip(southwell_coefficients(k), (1.0, delta)))
                         for k in range(3)])
    blade = uniform_blade_rotor(e=delta)
    for flap, shift in ((True, 0.0), (False, 1.0)):
        def slopes(solve, h):
            lam0 = solve(0.0) ** 2
            s1, s2 = ((solve(x) ** 2 - lam0) / x ** 2 for x in (h, h / 2))
            return (4.0 * s2 - s1) / 3.0

        tmm = slopes(lambda x: tmm_blade.blade_lag_frequencies(blade, x, count=3, flap=flap),
                     0.1)
        np.testing.assert_allclose(tmm, expected - shift, rtol=2e-6, atol=2e-6)
        fem = slopes(lambda x: fem_beam.blade_lag_frequencies(blade, x, elements=48, count=3,
                                                              flap=flap), 0.4)
        np.testing.assert_allclose(fem, expected - shift, rtol=2e-6, atol=2e-6)


@pytest.mark.parametrize("root", ["hingeless", "hinged"])
@pytest.mark.parametrize("delta", [0.1, 0.5, 1.0])
def test_hub_radius_tmm_against_fem_to_12(root, delta):
    """No published hub-radius table was retrievable (module docstring): at R/L = 0.1, 0.5,
    1 and eta up to 12 the two independent solvers agree to 1e-6, flap and lag."""
    blade = uniform_blade_rotor(root=root, e=delta)
    for speed in (3.0, 12.0):
        for flap in (True, False):
            w_t = tmm_blade.blade_lag_frequencies(blade, speed, count=3, flap=flap)
            w_f = fem_reference(blade, speed, 3, flap=flap)[0]
            np.testing.assert_allclose(w_t, w_f, rtol=1e-6, err_msg=f"{speed} {flap}")


# ---------------------------------------------------------------------------------------
# Hinged blade, hinge on the axis: the spinning-string limit EI -> 0
# ---------------------------------------------------------------------------------------
def _legendre_on_unit(n):
    """P_n(x) on [0, 1] as power-series coefficients."""
    return leg.leg2poly(np.eye(n + 1)[n])


def _int01(c):
    return float(poly.polyval(1.0, poly.polyint(c)))


def string_bounds(count, ei):
    """(lower, upper) bounds on the first ``count`` flap eigenvalues w^2 (Omega = m = L = 1)
    of the free-hinged blade with bending stiffness ``ei``, hinge on the axis.

    Lower: the string alone, lam_k = k(2k-1) (adding EI int w''^2 >= 0 only raises the
    Rayleigh quotient; P_{2k-1} solves (P w')' + lam w = 0 with P = (1 - x^2)/2, w(0) = 0).
    Upper: Rayleigh-Ritz on span{P_1, P_3, ..., P_{2k-1}} (admissible: w(0) = 0), i.e. the
    eigenvalues of diag(lam) + ei G with G_ij = int P_i'' P_j'' / sqrt(int P_i^2 int P_j^2)
    (the string modes are orthogonal in int w^2 and in int P w'^2)."""
    lam = np.array([k * (2 * k - 1) for k in range(1, count + 1)], float)
    ps = [_legendre_on_unit(2 * k - 1) for k in range(1, count + 1)]
    norms = np.array([math.sqrt(_int01(poly.polymul(p, p))) for p in ps])
    g = np.array([[_int01(poly.polymul(poly.polyder(a, 2), poly.polyder(b, 2)))
                   for b in ps] for a in ps]) / np.outer(norms, norms)
    upper = np.linalg.eigvalsh(np.diag(lam) + ei * g)
    return lam, upper, np.diag(g)


def test_string_limit_is_legendre_and_bounded():
    """w_k^2 / Omega^2 -> k(2k-1) (Bir 2009 eq. 8) from above, inside the Ritz bound.
    Mode 1 is the rigid rotation about the hinge at exactly Omega for any EI (P_1'' = 0).
    The approach is first order in EI with slope int P''^2 / int P^2 (525 for mode 2), the
    deficit from that slope falling like EI^(1/3): the boundary layer at the tip, where the
    tension vanishes, has width (EI / (m Omega^2 L))^(1/3). Consecutive deficits at EI =
    1e-4, 1e-5, 1e-6 therefore shrink by ~10^(1/3) = 2.154."""
    eis = (1e-4, 1e-5, 1e-6)
    deficits, w = [], {}
    for ei in eis:
        lower, upper, slope = string_bounds(3, ei)
        assert slope[1] == pytest.approx(525.0, rel=1e-12)
        w[ei] = tmm_blade.blade_lag_frequencies(uniform_blade_rotor(root="hinged", ei=ei), 1.0,
                                                steps=1024, count=3, flap=True)
        lam = w[ei] ** 2
        assert lam[0] == pytest.approx(1.0, abs=1e-9)
        assert np.all(lam[1:] >= lower[1:]) and np.all(lam <= upper * (1 + 1e-12)), (ei, lam)
        deficits.append(slope[1] - (lam[1] - lower[1]) / ei)
    ratios = np.array(deficits[:-1]) / np.array(deficits[1:])
    assert np.all(np.array(deficits) > 0)
    assert ratios[-1] == pytest.approx(10 ** (1 / 3), rel=0.03), ratios
    # the FEM (Richardson, 128/256 elements resolve the 0.05-wide layer at EI = 1e-4)
    blade = uniform_blade_rotor(root="hinged", ei=1e-4)
    np.testing.assert_allclose(fem_reference(blade, 1.0, 3, elements=128, flap=True)[0],
                               w[1e-4], rtol=1e-6)     # the TMM roots of the loop's first EI


def test_string_limit_in_lag():
    """Lag = flap minus Omega^2: the string's in-plane frequencies Omega^2 (k(2k-1) - 1), so
    the hinge mode sits at 0 for every EI when the hinge is on the axis."""
    blade = uniform_blade_rotor(root="hinged", ei=1e-5)
    lam = tmm_blade.blade_lag_frequencies(blade, 1.0, steps=1024, count=3) ** 2
    lower, upper, _ = string_bounds(3, 1e-5)
    assert lam[0] == pytest.approx(0.0, abs=1e-9)
    assert np.all(lam[1:] >= lower[1:] - 1.0) and np.all(lam[1:] <= upper[1:] - 1.0 + 1e-9)


# ---------------------------------------------------------------------------------------
# Hinged blade with offset: the rigid-blade limit EI -> infinity
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("delta", [0.05, 0.2, 0.5])
def test_rigid_hinged_blade_with_offset(delta):
    """A rigid uniform blade hinged at e: I = m L^3/3 and S = m L^2/2 about the hinge, the
    centrifugal restoring moment Omega^2 (I + e S) beta in flap, Omega^2 e S in lag, so
    nu^2 = (w/Omega)^2 -> 1 + e S/I = 1 + 3 delta/2 (flap), 3 delta/2 (lag). The elastic
    blade lies below (the rigid rotation is a Rayleigh trial function) by an amount
    proportional to Omega^2 m L^4/EI (second-order perturbation through the elastic modes):
    halving eta divides the gap by 4 (ratio asserted to 1 %, on the TMM, whose gaps are
    resolved to 1e-9; the FEM agrees with the TMM to its own rounding)."""
    blade = uniform_blade_rotor(root="hinged", e=delta)
    for flap, rigid in ((True, 1.0 + 1.5 * delta), (False, 1.5 * delta)):
        gaps = []
        for eta in (0.4, 0.2, 0.1):
            nu2_t = (tmm_blade.blade_lag_frequencies(blade, eta, count=1, flap=flap)[0]
                     / eta) ** 2
            # FEM: one 24-element mesh (the near-rigid shape is all but cubic; its rounding,
            # ~eps EI/(m h_e^4), stays below 1e-9 absolute on lam = eta^2 nu^2 at this size)
            nu2_f = (fem_beam.blade_lag_frequencies(blade, eta, elements=24, count=1,
                                                    flap=flap)[0] / eta) ** 2
            assert abs(nu2_f - nu2_t) <= 2e-9 / eta ** 2, (eta, nu2_f, nu2_t)
            gaps.append(rigid - nu2_t)
        gaps = np.array(gaps)
        assert np.all(gaps > 0) and gaps[0] < 1e-3 * rigid
        np.testing.assert_allclose(gaps[:-1] / gaps[1:], 4.0, rtol=0.01)
