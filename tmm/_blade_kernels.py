"""Numba kernels of the TMM flexible blade (seed eq. 51): Riccati sweep with the
Wittrick-Williams count, certified root search, hub impedance, shapes. The Magnus field
transfer of a step and the 2x2 algebra are the layer below, :mod:`rotortrain.tmm._blade_algebra`.

Every function is ``@njit(cache=True)`` nopython on flat float64/int64 arrays built by
:func:`rotortrain.tmm.blade.discretize` (one entry per integration step j):

    xa[j]  step start radius (m)        h[j]   step length (m)
    m[j]   mass per length (kg/m)       ei[j]  lag bending stiffness EI (N m^2)
    pc[j]  P(x) = Omega^2 (pc[j] - m[j] x^2 / 2) on the step (kg m), exact (quadratic in x)

plus ``om2`` = Omega^2, ``sigma`` = 1 (lag: spin softening -m Omega^2 V) or 0 (flap),
``root`` = 0 (hingeless: V = V' = 0) or 1 (hinged: V = 0, M = k V'), ``kroot`` = k (N m/rad),
``order`` = 2, 4 or 6 (Magnus order), ``rtip`` = tip radius (m, a scale only).

State and ODE
-------------
y = (V, theta = V', M = EI V'', Q = (EI V'')' - P V'):

    V' = theta,  theta' = M / EI,  M' = Q + P theta,  Q' = m (lam + sigma Omega^2) V + lam m x psi

(lam = omega^2). psi is the hub angle (the blade base moves with the rigid in-plane motion
x psi; V is measured from it, fem/beam.py's kinematics x psi + V): it only enters the forced
problem of the hub impedance. Free tip: M = Q = 0. A step is integrated on t in [0, 1]
(x = xa + h t) in a scaled state (V, l theta, l^2 M / EI, l^3 Q / EI), l = h / max(1,
kappa^(1/4)), kappa = h^4 m |lam + sigma Omega^2| / EI, so that the scaled matrix has entries
<= kappa^(1/4); the step transfer is exp(Magnus exponent) (scaling and squaring, Taylor;
``_blade_algebra.magnus_step``).
A(x) is Hamiltonian, so every Magnus step is exactly symplectic: the step's dynamic stiffness
is exactly symmetric, and the count below is exact for the discrete problem. Note that lam
and sigma Omega^2 enter the homogeneous problem only through their sum: w_lag^2 =
w_flap^2 - Omega^2 holds step for step, to rounding.

Riccati form and count (Wittrick-Williams)
------------------------------------------
u = (V, theta), g = (-Q, M) is the force conjugate to u at the outboard face of a cut
(the weak form's boundary term is [M dtheta - Q dV]). A step maps (u, g) -> (A u + B g,
C u + D g); its member dynamic stiffness is K_aa = B^-1 A, K_ab = -B^-1, K_bb = D B^-1.
The root part [root, x_k] has dynamic stiffness R_k (g_k = R_k u_k), propagated in transfer
form R_{k+1} = (C + D R_k)(A + B R_k)^-1 (no E/h^3 cancellation). Eliminating the nodal
DOFs root to tip is the block LDL^T of the assembled dynamic stiffness; node k's pivot is
P_k = R_k + K_aa = B^-1 (A + B R_k), the tip's is R_N (theta_N first, then V_N:
d = det R_N / R_N[1,1], the tip-deflection dynamic stiffness). By Wittrick-Williams,

    N(lam) = #{eigenvalues < lam} = sum_j J0_j + sum_k neg(P_k) + neg(R_N)

with J0_j the number of clamped-clamped eigenvalues of step j below lam. For a step of
constant m, EI (P >= 0 adds a positive term to the Rayleigh quotient) the lowest clamped-
clamped eigenvalue satisfies lam + sigma Omega^2 >= 500.564 EI / (m h^4), so J0_j = 0 while
kappa_j < 500.56; the discretisation keeps kappa_j <= KAPPA_MAX = 125 (a factor 4 margin for
the Magnus approximation of the member) at the largest lam searched, refining steps where
needed. Hence N = sum neg(P_k) + neg(R_N), an exact count; N_p = N - [d < 0] counts the
eigenvalues with the tip deflection pinned, the poles of d. Between two jumps of N_p, d is
continuous and decreasing in lam, with one simple zero per jump of N: the root search
bisects on N until one eigenvalue and no pole are bracketed, then refines by Brent on d.
Hinged root: node 0 keeps theta_0 with the root spring, pivot P_0 = k + K_aa[1,1]
(= -det W / det B below); hingeless: node 0 has no DOF.
"""
from __future__ import annotations

import math

import numpy as np
from rotortrain.common.numba_cache import njit

from ._blade_algebra import (HINGED, HINGELESS, NSLOTS, TINY, add2, blocks, det2, eliminate,
                             get2, hub_shape, inv2, magnus_step, mm2, mv2, neg_from, put2, sym2)
from ._search_kernels import zeroin_sides, zeroin_step

kernel = njit(cache=True, error_model="numpy")
inner = njit(cache=True, error_model="numpy", no_cpython_wrapper=True,
             no_cfunc_wrapper=True)   # called from kernels only: no Python wrapper

KAPPA_MAX = 125.0        # h^4 m (lam + sigma Omega^2) / EI per step: J0 = 0 with margin 4


@inner
def _root_w(a, b, c, d, root, kroot):
    """W, Z (u_1 = W c, g_1 = Z c) of the first step for the root parameters c:
    hingeless c = g_0; hinged c = (theta_0, g_0[0]) with u_0 = (0, theta_0),
    g_0 = (g_0[0], k theta_0)."""
    if root == HINGELESS:
        return b, d
    return ((a[1] + kroot * b[1], b[0], a[3] + kroot * b[3], b[2]),
            (c[1] + kroot * d[1], d[0], c[3] + kroot * d[3], d[2]))


# ---------------------------------------------------------------------------------------
# Riccati sweep: count and frequency function
# ---------------------------------------------------------------------------------------
@kernel
def sweep(lam, xa, h, m, ei, pc, om2, sigma, root, kroot, order, rtip, store):
    """(N, N_p, d): eigenvalues below lam, the same with the tip deflection pinned, and the
    tip-deflection dynamic stiffness d (N/m). store (nsteps + 1, 2, 2) receives R_k
    (store[0] unused) when it has that many rows. rtip (m) is not used (a scale kept in the
    blade's argument tuple)."""
    ns = xa.shape[0]
    keep = store.shape[0] == ns + 1
    w = np.zeros((NSLOTS, 4, 4))
    j0 = np.int64(0)       # an int64, not the literal 0 (which Numba compiles apart)
    a, b, c, d = blocks(magnus_step(j0, lam, xa, h, m, ei, pc, om2, sigma, order, w))
    wr, z = _root_w(a, b, c, d, root, kroot)
    n_neg = 0
    if root == HINGED:
        p0 = -det2(wr) / det2(b)
        if p0 < 0.0:
            n_neg += 1
    r = sym2(mm2(z, inv2(wr)))
    if keep:
        put2(store, j0 + 1, r)
    for j in range(1, ns):
        a, b, c, d = blocks(magnus_step(j, lam, xa, h, m, ei, pc, om2, sigma, order, w))
        s = add2(a, mm2(b, r))
        pk = sym2(mm2(inv2(b), s))
        n_neg += neg_from(det2(s) / det2(b), pk[0])
        r = sym2(mm2(add2(c, mm2(d, r)), inv2(s)))
        if keep:
            put2(store, j + 1, r)
    rtt = r[3]
    if rtt == 0.0:
        rtt = TINY
    if rtt < 0.0:
        n_neg += 1
    dtip = (r[0] * r[3] - r[1] * r[2]) / rtt
    n_pin = n_neg
    if dtip < 0.0:
        n_neg += 1
    return n_neg, n_pin, dtip


@kernel
def frequency_function(lams, xa, h, m, ei, pc, om2, sigma, root, kroot, order, rtip):
    """d(lam), N(lam), N_p(lam) at each lam (rad^2/s^2)."""
    nl = lams.shape[0]
    dd = np.empty(nl)
    nn = np.empty(nl, np.int64)
    npin = np.empty(nl, np.int64)
    dummy = np.empty((1, 2, 2))
    for i in range(nl):
        nn[i], npin[i], dd[i] = sweep(lams[i], xa, h, m, ei, pc, om2, sigma, root, kroot,
                                      order, rtip, dummy)
    return dd, nn, npin


# ---------------------------------------------------------------------------------------
# certified root search
# ---------------------------------------------------------------------------------------
@inner
def _split(lo, hi):
    if lo > 0.0 and hi > 4.0 * lo:
        return math.sqrt(lo * hi)
    return 0.5 * (lo + hi)


@kernel
def search(count, lam_lo, lam_hi, rtol, atol, xa, h, m, ei, pc, om2, sigma, root, kroot,
           order, rtip):
    """First ``count`` eigenvalues lam (rad^2/s^2) in (lam_lo, lam_hi).

    Requires N(lam_lo) = 0 <= count <= N(lam_hi) (checked by the caller). Per eigenvalue:
    bisection on N until [lo, hi] holds exactly one eigenvalue and no pole of d
    (N_p(lo) = N_p(hi)), then Brent on d (sign change kept: the root stays bracketed),
    to |hi - lo| <= rtol |lam| + atol; d = 0 exactly is on the N(lo) side. Returns (lam, lo, hi, evaluations, method) with
    method 1 = Brent, 2 = bisection only (cluster or a pole not separated at tolerance)."""
    dummy = np.empty((1, 2, 2))
    lams = np.empty(count)
    blo = np.full(count, lam_lo)
    bhi = np.full(count, lam_hi)
    out_lo = np.empty(count)
    out_hi = np.empty(count)
    nev = np.zeros(count, np.int64)
    meth = np.zeros(count, np.int64)
    for i in range(count):
        lo = blo[i]
        hi = bhi[i]
        nlo, plo, dlo = sweep(lo, xa, h, m, ei, pc, om2, sigma, root, kroot, order, rtip, dummy)
        nhi, phi_, dhi = sweep(hi, xa, h, m, ei, pc, om2, sigma, root, kroot, order, rtip,
                               dummy)
        ev = 2
        isolated = False
        while True:
            if nlo == i and nhi == i + 1 and plo == phi_ and dlo >= 0.0 and dhi < 0.0:
                isolated = True
                break
            if hi - lo <= rtol * max(abs(lo), abs(hi)) + atol:
                break
            mid = _split(lo, hi)
            nm, pm, dm = sweep(mid, xa, h, m, ei, pc, om2, sigma, root, kroot, order, rtip,
                               dummy)
            ev += 1
            for k in range(i, count):          # share brackets with the later eigenvalues
                if nm <= k:
                    blo[k] = max(blo[k], mid)
                else:
                    bhi[k] = min(bhi[k], mid)
            if nm <= i:
                lo, nlo, plo, dlo = mid, nm, pm, dm
            else:
                hi, nhi, phi_, dhi = mid, nm, pm, dm
        if isolated:
            # Brent (zeroin) on -d in [lo, hi]: -d(lo) <= 0 < -d(hi) (the sides of
            # zeroin_sides: -d > 0, i.e. d < 0, counts the root, as the count does)
            a_, fa = lo, -dlo
            b_, fb = hi, -dhi
            c_, fc = a_, fa
            e_ = b_ - a_
            dd = e_
            while True:
                a_, fa, b_, fb, c_, fc, dd, e_ = zeroin_sides(a_, fa, b_, fb, c_, fc, dd, e_)
                tol1 = 0.5 * (rtol * abs(b_) + atol)
                xm = 0.5 * (c_ - b_)
                if abs(xm) <= tol1:
                    break
                a_, fa, b_, dd, e_ = zeroin_step(a_, fa, b_, fb, c_, fc, dd, e_, tol1, xm)
                nb, pb, fb = sweep(b_, xa, h, m, ei, pc, om2, sigma, root, kroot, order, rtip,
                                   dummy)
                fb = -fb
                ev += 1
                if ev > 400:
                    break
            lams[i] = b_
            out_lo[i] = min(b_, c_)
            out_hi[i] = max(b_, c_)
            meth[i] = 1 if ev <= 400 else 2
        else:
            lams[i] = 0.5 * (lo + hi)
            out_lo[i] = lo
            out_hi[i] = hi
            meth[i] = 2
        nev[i] = ev
        for k in range(i + 1, count):
            blo[k] = max(blo[k], out_lo[i])
    return lams, out_lo, out_hi, nev, meth


# ---------------------------------------------------------------------------------------
# mode shapes and hub impedance
# ---------------------------------------------------------------------------------------
@kernel
def mode_shape(lam, xa, h, m, ei, pc, om2, sigma, root, kroot, order, rtip):
    """(V, theta) at every step end (nsteps, 2) of the blade-alone mode at lam: the null
    vector of R_N at the free tip, then u_k = (A + B R_k)^-1 u_{k+1} root-ward."""
    ns = xa.shape[0]
    store = np.zeros((ns + 1, 2, 2))
    sweep(lam, xa, h, m, ei, pc, om2, sigma, root, kroot, order, rtip, store)
    r = get2(store, ns)
    u = np.empty((ns, 2))
    if abs(r[0]) + abs(r[1]) >= abs(r[2]) + abs(r[3]):
        u[ns - 1, 0] = -r[1]
        u[ns - 1, 1] = r[0]
    else:
        u[ns - 1, 0] = r[3]
        u[ns - 1, 1] = -r[2]
    w = np.zeros((NSLOTS, 4, 4))
    for j in range(ns - 1, 0, -1):
        a, b, c, d = blocks(magnus_step(j, lam, xa, h, m, ei, pc, om2, sigma, order, w))
        v = mv2(inv2(add2(a, mm2(b, get2(store, j)))), (u[j, 0], u[j, 1]))
        u[j - 1, 0] = v[0]
        u[j - 1, 1] = v[1]
    return u


@kernel
def hub_impedance(lam, xa, h, m, ei, pc, om2, sigma, root, kroot, order, rtip, shape):
    """(Z, N_c) of one lag blade at trial lam = omega^2 (rad^2/s^2); sigma must be 1.

    Z (N m/rad): the blade's term in the hub's diagonal of the dynamic stiffness K - lam M
    on the hub angle psi once the blade's own DOFs are condensed (fem/beam.py kinematics:
    absolute in-plane motion W = x psi + V, V clamped/hinged to the hub), i.e.
        Z = -lam int m x^2 dx - lam int m x V_psi dx,
    V_psi the response to a unit psi. Computed without the forced problem: for lag,
    W = V + x psi satisfies the *homogeneous* eq. 51 (the -(P' + m Omega^2 x) psi forcing
    vanishes since P' = -Omega^2 m x), and multiplying eq. 51 by x and integrating by parts
    gives lam int m x W dx = M(e) - e Q_V(e): Z = e Q_V(e) - M(e), Q_V = Q_W + P psi, with
    the root reactions of W from the tip-to-root Riccati elimination g = T u of
    :func:`rotortrain.tmm._blade_algebra.eliminate` (T_N = 0 at the free tip,
    T_j = (D - T B)^-1 (T A - C)), root state u_0 = (e psi, theta): hingeless theta = psi;
    hinged M(e) = k (theta - psi). N_c: the blade's eigenvalues below lam with the hub at
    rest (forward sweep), to be added to the drive-train count. shape (nsteps, 2) receives
    (V, theta) of V_psi at the step ends when it has nsteps rows."""
    ns = xa.shape[0]
    keep = shape.shape[0] == ns
    n_c, _, _ = sweep(lam, xa, h, m, ei, pc, om2, sigma, root, kroot, order, rtip,
                      np.empty((1, 2, 2)))
    fwd = np.zeros((ns if keep else 1, 2, 2))
    z, th, _, _, _ = eliminate(lam, kroot, xa, h, m, ei, pc, om2, root, order,
                               np.zeros((NSLOTS, 4, 4)), fwd)
    if keep:
        hub_shape(fwd, xa[0], th, xa, h, shape)
    return z, n_c
