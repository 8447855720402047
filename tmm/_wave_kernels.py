"""Field layer of the TMM kernels: the exact transfer of a uniform shaft with inertia.

A uniform shaft of stiffness k = GJ/L (N m/rad) and total polar inertia J (kg m^2) obeys the
torsional wave equation; with beta^2 = u = lam J / k (lam = omega^2, rad^2/s^2; damped:
kappa = k + s c and u = -s^2 J / kappa) its dynamic stiffness on (theta_1, theta_2) is

    D = (kappa beta / sin beta) [[cos beta, -1], [-1, cos beta]]     (torques on the shaft, N m)

(the clamped-clamped shaft's natural frequencies beta = n pi are its poles). The kernels use
the entire functions c(u) = cos sqrt(u) and sig(u) = sin sqrt(u) / sqrt(u) (series below
|u| = 1, cosh / sinh for u < 0), so that D = (kappa / sig) [[c, -1], [-1, c]] and every
expression the recursion needs is pole-free once multiplied by sig:

* pivot of a station hung from its parent by the shaft (its subtree impedance z):
  d = kappa c / sig + z, carried as e = d sig = kappa c + z sig;
* what it passes to the parent: kappa c / sig - (kappa / sig)^2 / d
  = kappa (c z - kappa u sig) / e   (a^2 - b^2 = -kappa^2 u; massless: kappa z / (kappa + z));
* angle transfer (back-substitution): theta_child = (f + kappa theta_parent / sig) / d
  = (f sig + kappa theta_parent) / e;
* a shaft to a disk at rest adds kappa c / sig to its station, and its determinant factor
  sig (the clamped-clamped shaft) keeps the product of pivots entire.

Wittrick-Williams: the count of eigenvalues below lam gains J0 = number of n pi below beta
(``j0``, made consistent with the sign of the computed sig so the count is exact at the
poles too).
"""
from __future__ import annotations

import math

import numpy as np
from rotortrain.common.numba_cache import njit

kernel = njit(cache=True, error_model="numpy")
inlined = njit(cache=True, error_model="numpy", inline="always")
SERIES = 1.0        # |u| below this: the Taylor series of c, sig and their u-derivatives
TERMS = 14          # u^14 / 28! < 1e-30: the series is exact in double precision


@inlined
def _series(u):
    """(c, c', c'', sig, sig', sig'') by their Taylor series in u (|u| < SERIES)."""
    c = c1 = c2 = s = s1 = s2 = 0.0 * u
    p = 1.0 + 0.0 * u              # u^n
    pm1 = 0.0 * u                  # u^(n-1) (its coefficient n is 0 at n = 0)
    pm2 = 0.0 * u                  # u^(n-2) (coefficient n (n-1): 0 at n = 0, 1)
    f2 = 1.0                       # (2n)!
    sgn = 1.0
    for n in range(TERMS):
        f3 = f2 * (2 * n + 1)      # (2n+1)!
        c += sgn * p / f2
        s += sgn * p / f3
        c1 += sgn * n * pm1 / f2
        s1 += sgn * n * pm1 / f3
        c2 += sgn * n * (n - 1) * pm2 / f2
        s2 += sgn * n * (n - 1) * pm2 / f3
        pm2 = pm1
        pm1 = p
        p = p * u
        f2 = f3 * (2 * n + 2)
        sgn = -sgn
    return c, c1, c2, s, s1, s2


@inlined
def _derivatives(u, c, s):
    """(c', c'', sig', sig'') from c, sig at u (|u| >= SERIES): c' = -sig / 2,
    sig' = (c - sig) / (2u), 4u sig'' + 6 sig' + sig = 0, c'' = -sig' / 2."""
    s1 = (c - s) / (2.0 * u)
    return -0.5 * s, -0.5 * s1, s1, -(6.0 * s1 + s) / (4.0 * u)


@inlined
def csig(u):
    """(c, c', c'', sig, sig', sig'') at real u = beta^2 (' = d/du; u < 0: cosh, sinh)."""
    if abs(u) < SERIES:
        return _series(u)
    if u > 0.0:
        b = math.sqrt(u)
        c = math.cos(b)
        s = math.sin(b) / b
    else:
        b = math.sqrt(-u)
        c = math.cosh(b)
        s = math.sinh(b) / b
    c1, c2, s1, s2 = _derivatives(u, c, s)
    return c, c1, c2, s, s1, s2


@kernel
def csig_complex(u):
    """``csig`` at complex u (principal sqrt; c and sig are even in it)."""
    if abs(u) < SERIES:
        return _series(u)
    r = np.sqrt(u)
    c = np.cos(r)
    s = np.sin(r) / r
    c1, c2, s1, s2 = _derivatives(u, c, s)
    return c, c1, c2, s, s1, s2


@inlined
def j0(k, J, lam, sig):
    """Wittrick-Williams J0 of the clamped-clamped shaft: eigenvalues beta_n = n pi below
    beta = sqrt(lam J / k), with (-1)^J0 = sign(sig) (sig the computed sin beta / beta)."""
    if lam <= 0.0:
        return 0
    x = math.sqrt(lam * J / k) / math.pi
    n = int(math.floor(x))
    if (n % 2 == 1) != (sig < 0.0):          # rounding at a pole: the parity of sig decides
        n = n + 1 if x - n > 0.5 else n - 1
    return max(n, 0)


@inlined
def field_real(k, J, lam):
    """(c, c_lam, c_lamlam, sig, sig_lam, sig_lamlam): ``csig`` at u = lam J / k with its
    lam-derivatives (1/(rad^2/s^2), 1/(rad^2/s^2)^2)."""
    g = J / k
    c, c1, c2, s, s1, s2 = csig(lam * g)
    return c, c1 * g, c2 * g * g, s, s1 * g, s2 * g * g


@kernel
def field_complex(k, cs, J, s):
    """(kappa, kappa', c, c', sig, sig') at complex s (' = d/ds): u = -s^2 J / kappa."""
    kap = k + s * cs
    u = -s * s * J / kap
    du = -2.0 * s * J / kap + s * s * J * cs / (kap * kap)
    c, c1, _c2, sg, s1, _s2 = csig_complex(u)
    return kap, cs + 0j, c, c1 * du, sg, s1 * du


@kernel
def shaft_step_complex(k, cs, J, s, z, dz):
    """Elimination through a shaft with inertia at complex s: (e, de/ds, q, dq/ds, sig,
    kappa) with e = kappa c + z sig the pole-free pivot and q = kappa (c z - kappa u sig) / e
    what the parent sees (z, dz: the station's subtree impedance and its s-derivative)."""
    kap, dkap, c, dc, sg, dsg = field_complex(k, cs, J, s)
    ku = -s * s * J                           # kappa u
    dku = -2.0 * s * J
    e = kap * c + z * sg
    de = dkap * c + kap * dc + dz * sg + z * dsg
    if e == 0.0:
        e = complex(1e-300, 0.0)
    num = kap * (c * z - ku * sg)
    dnum = dkap * (c * z - ku * sg) + kap * (dc * z + c * dz - dku * sg - ku * dsg)
    q = num / e
    return e, de, q, (dnum - q * de) / e, sg, kap


@kernel
def ground_term_complex(k, cs, J, s):
    """(a, da/ds, sig, dsig/ds): a = kappa c / sig, a shaft with inertia to a disk at rest."""
    kap, dkap, c, dc, sg, dsg = field_complex(k, cs, J, s)
    if sg == 0.0:
        sg = complex(1e-300, 0.0)
    a = kap * c / sg
    return a, (dkap * c + kap * dc - a * dsg) / sg, sg, dsg


@kernel
def shaft_step_tangent(k, cd, J, s, z, zs, zp, kp, cdp, Jp):
    """``shaft_step_complex`` with two tangents, d/ds and d/dp (forward mode; kp, cdp, Jp:
    d k, d c, d J / dp; zs, zp: the subtree impedance's). Returns (e, e_s, e_p, q, q_s, q_p)
    with e = kappa c + z sig and q = kappa (c z - w sig) / e, w = kappa u = -s^2 J."""
    kap = k + s * cd
    kap_s = cd + 0j
    kap_p = kp + s * cdp
    w = -s * s * J
    w_s = -2.0 * s * J
    w_p = -s * s * Jp
    u = w / kap
    u_s = (w_s * kap - w * kap_s) / (kap * kap)
    u_p = (w_p * kap - w * kap_p) / (kap * kap)
    c, c1, _c2, sg, s1, _s2 = csig_complex(u)
    e = kap * c + z * sg
    if e == 0.0:
        e = complex(1e-300, 0.0)
    e_s = kap_s * c + kap * c1 * u_s + zs * sg + z * s1 * u_s
    e_p = kap_p * c + kap * c1 * u_p + zp * sg + z * s1 * u_p
    t = c * z - w * sg
    t_s = c1 * u_s * z + c * zs - w_s * sg - w * s1 * u_s
    t_p = c1 * u_p * z + c * zp - w_p * sg - w * s1 * u_p
    q = kap * t / e
    q_s = (kap_s * t + kap * t_s - q * e_s) / e
    q_p = (kap_p * t + kap * t_p - q * e_p) / e
    return e, e_s, e_p, q, q_s, q_p


@kernel
def ground_term_tangent(k, cd, J, s, kp, cdp, Jp):
    """(a, a_s, a_p, sig, sig_s, sig_p) of a shaft with inertia to a disk at rest: a =
    kappa c / sig, its determinant factor sig, with their d/ds and d/dp."""
    kap = k + s * cd
    kap_s = cd + 0j
    kap_p = kp + s * cdp
    w = -s * s * J
    u = w / kap
    u_s = (-2.0 * s * J * kap - w * kap_s) / (kap * kap)
    u_p = (-s * s * Jp * kap - w * kap_p) / (kap * kap)
    c, c1, _c2, sg, s1, _s2 = csig_complex(u)
    if sg == 0.0:
        sg = complex(1e-300, 0.0)
    a = kap * c / sg
    sg_s = s1 * u_s
    sg_p = s1 * u_p
    a_s = (kap_s * c + kap * c1 * u_s - a * sg_s) / sg
    a_p = (kap_p * c + kap * c1 * u_p - a * sg_p) / sg
    return a, a_s, a_p, sg, sg_s, sg_p


@kernel
def field_tangent(ground, k, cd, J, s, z, zs, zp, kp, cdp, Jp):
    """(f, f_s, f_p, q, q_s, q_p) of the shaft with inertia above a station, for the
    forward-mode sensitivities: its determinant factor f and the impedance q it passes to
    the parent, each with d/ds and d/dp. ground False (DSHAFT): ``shaft_step_tangent``, f =
    e; ground True (DGROUND, to a disk at rest; z unused): ``ground_term_tangent``, f = sig,
    q = kappa c / sig."""
    if ground:
        a, a_s, a_p, sg, sg_s, sg_p = ground_term_tangent(k, cd, J, s, kp, cdp, Jp)
        return sg, sg_s, sg_p, a, a_s, a_p
    return shaft_step_tangent(k, cd, J, s, z, zs, zp, kp, cdp, Jp)
