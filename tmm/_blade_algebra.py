"""Small-matrix layer of the flexible-blade TMM (seed eq. 51): the Magnus step transfer of
one integration step and the tip-to-root Riccati elimination of one blade, written once for
real (float64: lam = omega^2) and complex (complex128: lam = -s^2, dampers) arithmetic.

Every function is ``@njit(cache=True)`` nopython; Numba compiles it for the argument types
it meets (lam float64 or complex128), so both back-ends of the blade run the same source.
Flat step arrays as :func:`rotortrain.tmm.blade.discretize` builds them (one entry per step
j): ``xa`` start radius (m), ``h`` length (m), ``m`` mass per length (kg/m), ``ei`` lag
bending stiffness (N m^2), ``pc`` (kg m) with P(x) = Omega^2 (pc - m x^2 / 2); ``om2`` =
Omega^2 (rad^2/s^2), ``sigma`` = 1 (lag, spin softening) or 0 (flap), ``order`` = 2, 4 or 6.

State y = (V, theta, M, Q) and ODE V' = theta, theta' = M / EI, M' = Q + P theta,
Q' = m (lam + sigma Omega^2) V (derivation: :mod:`rotortrain.tmm._blade_kernels`). A step is
integrated on t in [0, 1] (x = xa + h t) in the scaled state (V, l theta, l^2 M / EI,
l^3 Q / EI), l = h / max(1, kappa^(1/4)), kappa = h^4 m |lam + sigma Omega^2| / EI; its
transfer is exp(Magnus exponent), order 2 (midpoint), 4 (two Gauss points, one commutator)
or 6 (three Gauss points; Blanes, Casas & Ros 2000), the exponential by scaling and squaring
with a Taylor series. The work array ``w`` (NSLOTS, 4, 4) of lam's dtype (``workspace``)
holds the intermediate matrices, so a step allocates nothing.

In (u, g) = (V, theta, -Q, M) coordinates a step is (u, g) -> (A u + B g, C u + D g). The
tip-to-root elimination (``eliminate``: T_N = 0 at the free tip, T_j = (D - T B)^-1 (T A - C),
g = T u) gives one blade's hub impedance Z (N m/rad: its condensed term of K - lam M on the
hub angle, rigid int m x^2 inertia included), the negative pivots of that elimination
(real lam: the clamped-blade count N_c of Wittrick-Williams) and the product of its pivots
det(D - T B) / det B (x (k - T_0[1,1]) for a hinged root) as (mantissa, binary exponent):
the determinant of the clamped blade's dynamic stiffness.
"""
from __future__ import annotations

import math

import numpy as np
from rotortrain.common.numba_cache import njit

kernel = njit(cache=True, error_model="numpy")
inner = njit(cache=True, error_model="numpy", no_cpython_wrapper=True,
             no_cfunc_wrapper=True)   # called from kernels only: no Python wrapper

HINGELESS, HINGED = 0, 1
TINY = 1e-300
# Gauss-Legendre nodes on [0, 1]
_G2 = 0.5 - math.sqrt(3.0) / 6.0
_G3 = 0.5 - math.sqrt(15.0) / 10.0
# scratch slots of w (NSLOTS, 4, 4)
_OM, _RES, _TERM, _TMP = range(4)
NSLOTS = 4


# ---------------------------------------------------------------------------------------
# 4x4: Magnus step
# ---------------------------------------------------------------------------------------
@kernel
def workspace(lam):
    """Work array (NSLOTS, 4, 4) of lam's dtype for ``magnus_step``."""
    return np.full((NSLOTS, 4, 4), 0.0 * lam)


@inner
def _mm4(a, b, out):
    for i in range(4):
        for k in range(4):
            acc = 0.0
            for q in range(4):
                acc += a[i, q] * b[q, k]
            out[i, k] = acc


@kernel
def _alpha(t, j, xa, h, m, ei, pc, om2, r, ell):
    """Entry (2, 1) of the scaled system matrix of step j at t in [0, 1]: r P(x) l^2 / EI."""
    x = xa[j] + h[j] * t
    p = om2 * (pc[j] - 0.5 * m[j] * x * x)
    return r * p * ell * ell / ei[j]


@kernel
def _exponent(j, xa, h, m, ei, pc, om2, order, ell, r):
    """The real entries of the Magnus exponent of step j (order 2, 4 or 6), those that do
    not involve lam: (E01, E02, E11, E12, E13, E21, E22, E23, k20, k31) with E_ik the entry
    (i, k) and E20 = -(k20 (-20 g)) / 240, E31 = ((-20 g) k31) / 240 (``magnus_step``; g =
    E30 is the only entry of lam's dtype). float64 whatever lam is: compiled once.

    The scaled system matrix (eq. 51 as a first-order system) is A(t) = N + alpha(t) E21:
    N = r (E01 + E12 + E23) + g E30 is constant on the step (r = h / l, g = r m l^4
    (lam + sigma Omega^2) / EI; Eik the unit matrix of entry (i, k)), only alpha = r P(x)
    l^2 / EI varies. Order 2: A(1/2); order 4 (Gauss points t1, t2): (A1 + A2) / 2 +
    (sqrt 3 / 12) [A2, A1]; order 6 (Blanes, Casas & Ros 2000): b1 = A(1/2), b2 = (sqrt 15
    / 3) (A3 - A1), b3 = (10 / 3) (A3 - 2 A2 + A1), c1 = [b1, b2], c2 = -[b1, 2 b3 + c1] /
    60, exponent b1 + b3 / 12 + [-20 b1 - b3 + c1, b2 + c2] / 240. Written out entry by
    entry: the dense 4x4 evaluation with its structural zeros dropped -- the same products
    and sums in the same order, so every entry equals the dense one to the last bit (the
    constant entries of A cancel exactly in b2 and b3, which are nonzero at (2, 1) only).
    Names: matrix_ik for entry (i, k) of b2, b3, c1, c2, t = 2 b3 + c1, x = -20 b1 - b3 +
    c1, y = b2 + c2, w = [x, y]."""
    if order == 2:
        a = _alpha(0.5, j, xa, h, m, ei, pc, om2, r, ell)
        return r, 0.0, 0.0, r, 0.0, a, 0.0, r, 0.0, 0.0
    if order == 4:
        a1 = _alpha(_G2, j, xa, h, m, ei, pc, om2, r, ell)
        a2 = _alpha(1.0 - _G2, j, xa, h, m, ei, pc, om2, r, ell)
        c = math.sqrt(3.0) / 12.0
        return (r, 0.0, c * ((r * a1) - (r * a2)), r, 0.0, 0.5 * (a1 + a2),
                c * ((a2 * r) - (a1 * r)), r, 0.0, 0.0)
    a1 = _alpha(_G3, j, xa, h, m, ei, pc, om2, r, ell)
    a2 = _alpha(0.5, j, xa, h, m, ei, pc, om2, r, ell)
    a3 = _alpha(1.0 - _G3, j, xa, h, m, ei, pc, om2, r, ell)
    f2 = math.sqrt(15.0) / 3.0
    k60 = -(1.0 / 60.0)
    b2_21 = f2 * (a3 - a1)
    b3_21 = (10.0 / 3.0) * (a3 - 2.0 * a2 + a1)
    c1_11 = r * b2_21
    c1_22 = -(b2_21 * r)
    t_21 = 2.0 * b3_21
    c2_01 = (r * c1_11) * k60
    c2_11 = (r * t_21) * k60
    c2_12 = ((r * c1_22) - (c1_11 * r)) * k60
    c2_21 = ((a2 * c1_11) - (c1_22 * a2)) * k60
    c2_22 = (-(t_21 * r)) * k60
    c2_23 = (-(c1_22 * r)) * k60
    xr = -20.0 * r                  # x_01 = x_12 = x_23 (x_30 = -20 g: in magnus_step)
    x_21 = -20.0 * a2 - b3_21
    y_21 = b2_21 + c2_21
    w_01 = (xr * c2_11) - (c2_01 * c1_11)
    w_02 = (xr * c2_12) - (c2_01 * xr)
    w_11 = (c1_11 * c2_11 + xr * y_21) - (c2_11 * c1_11 + c2_12 * x_21)
    w_12 = (c1_11 * c2_12 + xr * c2_22) - (c2_11 * xr + c2_12 * c1_22)
    w_13 = (xr * c2_23) - (c2_12 * xr)
    w_21 = (x_21 * c2_11 + c1_22 * y_21) - (y_21 * c1_11 + c2_22 * x_21)
    w_22 = (x_21 * c2_12 + c1_22 * c2_22) - (y_21 * xr + c2_22 * c1_22)
    w_23 = (c1_22 * c2_23) - (c2_22 * xr)
    f = 1.0 / 240.0
    return (r + f * w_01, f * w_02, f * w_11, r + f * w_12, f * w_13,
            a2 + b3_21 / 12.0 + f * w_21, f * w_22, r + f * w_23, c2_23, c2_01)


@kernel
def magnus_step(j, lam, xa, h, m, ei, pc, om2, sigma, order, w):
    """Physical transfer matrix (4x4 over (V, theta, M, Q)) of step j, returned as the slot
    w[_RES] of the work array (valid until the next call with the same w)."""
    kap = h[j] ** 4 * m[j] * abs(lam + sigma * om2) / ei[j]
    ell = h[j] / max(1.0, kap ** 0.25)
    om = w[_OM]
    r = h[j] / ell
    g = r * m[j] * ell ** 4 * (lam + sigma * om2) / ei[j]
    e01, e02, e11, e12, e13, e21, e22, e23, k20, k31 = _exponent(j, xa, h, m, ei, pc, om2,
                                                                 order, ell, r)
    for i in range(4):
        for k in range(4):
            om[i, k] = 0.0
    om[0, 1] = e01
    om[0, 2] = e02
    om[1, 1] = e11
    om[1, 2] = e12
    om[1, 3] = e13
    om[2, 1] = e21
    om[2, 2] = e22
    om[2, 3] = e23
    om[3, 0] = g
    if order != 2 and order != 4:
        x_30 = -20.0 * g
        om[2, 0] = (1.0 / 240.0) * -(k20 * x_30)
        om[3, 1] = (1.0 / 240.0) * (x_30 * k31)
    # exp(om): scaling and squaring with a Taylor series (||x|| <= 1/2, 18 terms)
    nrm = 0.0
    for i in range(4):
        sr = 0.0
        for k in range(4):
            sr += abs(om[i, k])
        nrm = max(nrm, sr)
    sq = 0
    while nrm > 0.5:
        nrm *= 0.5
        sq += 1
    fac = 0.5 ** sq
    res = w[_RES]
    term = w[_TERM]
    tmp = w[_TMP]
    for i in range(4):
        for k in range(4):
            om[i, k] *= fac
            v = 1.0 if i == k else 0.0
            res[i, k] = v
            term[i, k] = v
    for q in range(1, 19):
        _mm4(term, om, tmp)
        big = 0.0
        for i in range(4):
            for k in range(4):
                v = tmp[i, k] / q
                term[i, k] = v
                res[i, k] += v
                big = max(big, abs(v))
        if big < 1e-18:
            break
    for _ in range(sq):
        _mm4(res, res, tmp)
        for i in range(4):
            for k in range(4):
                res[i, k] = tmp[i, k]
    e = ei[j]
    d0 = 1.0
    d1 = 1.0 / ell
    d2 = e / ell ** 2
    d3 = e / ell ** 3
    for i in range(4):
        di = d0 if i == 0 else (d1 if i == 1 else (d2 if i == 2 else d3))
        for k in range(4):
            dk = d0 if k == 0 else (d1 if k == 1 else (d2 if k == 2 else d3))
            res[i, k] *= di / dk
    return res


# ---------------------------------------------------------------------------------------
# 2x2 algebra on tuples (a00, a01, a10, a11) and 2-vectors (v0, v1): no allocation
# ---------------------------------------------------------------------------------------
@kernel
def blocks(phi):
    """A, B, C, D (2x2 tuples) of a step transfer in (u, g) = (V, theta, -Q, M)."""
    return ((phi[0, 0], phi[0, 1], phi[1, 0], phi[1, 1]),
            (-phi[0, 3], phi[0, 2], -phi[1, 3], phi[1, 2]),
            (-phi[3, 0], -phi[3, 1], phi[2, 0], phi[2, 1]),
            (phi[3, 3], -phi[3, 2], -phi[2, 3], phi[2, 2]))


@inner
def det2(a):
    return a[0] * a[3] - a[1] * a[2]


@inner
def inv2(a):
    dt = det2(a)
    if dt == 0.0:
        dt = TINY
    return (a[3] / dt, -a[1] / dt, -a[2] / dt, a[0] / dt)


@inner
def mm2(a, b):
    return (a[0] * b[0] + a[1] * b[2], a[0] * b[1] + a[1] * b[3],
            a[2] * b[0] + a[3] * b[2], a[2] * b[1] + a[3] * b[3])


@inner
def add2(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3])


@inner
def sub2(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3])


@inner
def mv2(a, v):
    return (a[0] * v[0] + a[1] * v[1], a[2] * v[0] + a[3] * v[1])


@inner
def sym2(a):
    o = 0.5 * (a[1] + a[2])
    return (a[0], o, o, a[3])


@inner
def put2(arr, j, a):
    """arr[j] (2x2) = a."""
    arr[j, 0, 0] = a[0]
    arr[j, 0, 1] = a[1]
    arr[j, 1, 0] = a[2]
    arr[j, 1, 1] = a[3]


@inner
def get2(arr, j):
    return (arr[j, 0, 0], arr[j, 0, 1], arr[j, 1, 0], arr[j, 1, 1])


@inner
def neg_from(det_p, p00):
    """Negative eigenvalues of a symmetric 2x2 with this determinant and (0,0) entry."""
    if det_p < 0.0:
        return 1
    if p00 < 0.0:
        return 2
    return 0


@inner
def times(mant, ex, f):
    """(mant, ex) x f, renormalised so that 1/2 <= |mant| < 1 (value mant 2^ex)."""
    mant = mant * f
    a = abs(mant)
    if a == 0.0 or not math.isfinite(a):
        return mant, ex
    fr, e = math.frexp(a)
    return mant * math.ldexp(1.0, -e), ex + e


@inner
def log_abs(mant, ex):
    """log |mant 2^ex| (-inf for a zero mantissa)."""
    a = abs(mant)
    if a == 0.0:
        return -math.inf
    return math.log(a) + ex * math.log(2.0)


# ---------------------------------------------------------------------------------------
# one blade: tip-to-root elimination
# ---------------------------------------------------------------------------------------
@kernel
def eliminate(lam, kroot, xa, h, m, ei, pc, om2, root, order, w, fwd):
    """(Z, theta_0, N_c, mantissa, exponent) of one lag blade (sigma = 1) at lam.

    kroot: root spring k (N m/rad; complex k + s c with a root damper), used when root is
    HINGED. Z (N m/rad) = e Q_V(e) - M(e) from the root reactions of the absolute deflection
    W = V + x psi per unit hub angle (homogeneous eq. 51; see
    ``_blade_kernels.hub_impedance``), root state u_0 = (e, theta_0): hingeless theta_0 = 1,
    hinged M(e) = k (theta_0 - 1). N_c (real lam): negative pivots of this elimination, node
    k's pivot (D - T_k B) B^-1, a hinged root's k - T_0[1,1] -- the poles of Z and the jumps
    of N_c coincide to the last bit. Pivot product det(D - T B) / det B (x (k - T_0[1,1])
    hinged) as (mantissa, exponent). fwd (nsteps, 2, 2) receives A + B T_j (the outward
    map of u) when it has nsteps rows (``hub_shape``)."""
    ns = xa.shape[0]
    keep = fwd.shape[0] == ns
    z0 = 0.0 * lam
    t = (z0, z0, z0, z0)
    n_c = 0
    mant = z0 + 1.0
    ex = np.int64(0)       # not the literal 0: one compiled ``times`` per dtype
    for j in range(ns - 1, -1, -1):
        a, b, c, d = blocks(magnus_step(j, lam, xa, h, m, ei, pc, om2, 1.0, order, w))
        s = sub2(d, mm2(t, b))
        det_p = det2(s) / det2(b)
        n_c += neg_from(det_p.real, mm2(s, inv2(b))[0].real)
        mant, ex = times(mant, ex, det_p)
        t = sym2(mm2(inv2(s), sub2(mm2(t, a), c)))
        if keep:
            put2(fwd, j, add2(a, mm2(b, t)))
    e = xa[0]
    pe = om2 * (pc[0] - 0.5 * m[0] * e * e)
    if root == HINGELESS:
        th = z0 + 1.0
    else:
        piv = kroot - t[3]
        mant, ex = times(mant, ex, piv)
        if piv.real < 0.0:
            n_c += 1
        if piv == 0.0:
            piv = z0 + TINY
        th = (kroot + e * t[2]) / piv
    q_w = -(t[0] * e + t[1] * th)
    moment = t[2] * e + t[3] * th
    return e * (q_w + pe) - moment, th, n_c, mant, ex


@inner
def hub_shape(fwd, e, th, xa, h, shape):
    """(V, theta) of the blade per unit hub angle at every step end into shape (nsteps, 2),
    from the outward maps ``fwd`` of ``eliminate`` and its root slope theta_0 = th."""
    u0 = 0.0 * th + e
    u1 = th
    for j in range(xa.shape[0]):
        v0 = fwd[j, 0, 0] * u0 + fwd[j, 0, 1] * u1
        v1 = fwd[j, 1, 0] * u0 + fwd[j, 1, 1] * u1
        u0 = v0
        u1 = v1
        shape[j, 0] = u0 - (xa[j] + h[j])
        shape[j, 1] = u1 - 1.0
