"""Numba kernels of the TMM back-end: every loop over stations or frequencies lives here.

Contract: ``@njit(cache=True, error_model="numpy")`` nopython leaf functions on the C-contiguous float64/int64
arrays of :class:`~rotortrain.tmm._compile.FlatTree` / ``FlatDamping`` (0-based station
indices, ``parent[i] < i``). No Python objects, no closures, no allocation of model size
inside the frequency loops except work arrays created once per call.

Riccati (impedance) form of the branched transfer matrices
-----------------------------------------------------------
Per station the state is (angle theta, torque T). The transfer matrices are the disk point
matrix [[1, 0], [s^2 J + s c, 1]] (undamped: s^2 = -omega^2), the shaft field matrix
[[1, 1/kappa], [0, 1]] with kappa = k + s c, and the ideal gear [[n, 0], [0, 1/n]]
(seed eq. 2-3, angle x n, torque / n). Instead of multiplying 2x2 matrices, which
overflows on long chains and loses the small modes next to stiff shafts, the kernels carry
the impedance Z = T / theta of every subtree from the leaves to the top:

* disk:            Z = k_ground + s c_ground + s^2 J + s c_disk + sum(children)
* through a gear:  the child's Z is seen by the parent as n^2 Z            (eq. 3)
* through a shaft: the child's Z is seen by the parent as kappa Z / (kappa + Z)

This is exactly the leaf-first Gaussian elimination of the dynamic stiffness
D(s) = s^2 M + s C + K on the minimal coordinates (seed eq. 4-7) without forming it: the
pivot of a shaft-hung station is d = kappa + Z, the pivot of a component top is Z. Hence
det D(s) = product of pivots (a polynomial: no poles), and for real omega the number of
negative pivots is the number of eigenvalues below omega^2 (Sylvester's law of inertia,
the Wittrick-Williams count with J0 = 0 for massless shafts). The *clamped count* (all
pivots but the tops) counts the eigenvalues of the system with every top held: those are
the poles of the top pivot, the frequency function of the sweep.
"""
from __future__ import annotations

import cmath
import math

import numpy as np
from numba import njit

from ._compile import FlatDamping, FlatTree
from ._root_kernels import (COUNT, DONE, FULL, LAGUERRE, S_NBAD, S_NBIS, S_NEVAL, S_NREC,
                            laguerre_next, laguerre_right, laguerre_start, laguerre_state,
                            laguerre_take)

TOP, SHAFT, GEAR, BLADE = 0, 1, 2, 3
EPS = 2.220446049250313e-16
GUARD = 1e-30          # a pivot smaller than GUARD x its scale is replaced by +-GUARD x scale
BRENT, BISECTION, LAGUERRE_ROOT = 0, 1, 2
# numpy error model: x/0 gives inf/nan (guarded where it matters) instead of raising
kernel = njit(cache=True, error_model="numpy")
NOISE_FLOOR = 1e-12  # damped: a stalled Aberth correction below this is rounding noise
CLUSTER = 1e-11     # damped: approximations closer than this (relative) are one multiple root


# ---------------------------------------------------------------------------------------
# real frequency axis: count and frequency function
# ---------------------------------------------------------------------------------------
@kernel
def count_real(tree, lam, acc, tops):
    """Negative pivots of K - lam M (lam = omega^2, rad^2/s^2).

    Returns (N, C): N = eigenvalues below lam, C = the same with every component top
    clamped. ``tops[c]`` receives the top pivot of component c (N m/rad), ``acc`` is work.
    """
    nf = tree.kind.shape[0]
    for i in range(nf):
        acc[i] = 0.0
    n_all = 0
    n_top = 0
    for i in range(nf - 1, -1, -1):
        z = tree.k_ground[i] - lam * tree.inertia[i] + acc[i]
        kd = tree.kind[i]
        if kd == GEAR:
            n = tree.n_par[i]
            acc[tree.parent[i]] += n * n * z
        elif kd == SHAFT:
            k = tree.k_par[i]
            d = k + z
            if abs(d) < GUARD * k:
                d = GUARD * k if d >= 0.0 else -GUARD * k
            if d < 0.0:
                n_all += 1
            acc[tree.parent[i]] += k * z / d
        elif kd == BLADE:
            # blade clamped at the hub: pivot z (the J0 of Wittrick-Williams), coupling
            # -s^2 J_xipsi = lam m to the hub, condensed: -(lam m)^2 / z
            scale = tree.k_ground[i] + lam * tree.inertia[i]
            d = z
            if abs(d) < GUARD * scale:
                d = GUARD * scale if d >= 0.0 else -GUARD * scale
            if d < 0.0:
                n_all += 1
            b = lam * tree.m_par[i]
            acc[tree.parent[i]] -= b * b / d
        else:
            if z < 0.0:
                n_all += 1
                n_top += 1
            tops[tree.comp[i]] = z
    return n_all, n_all - n_top


@kernel
def frequency_function(tree, omegas):
    """Sweep for plots: (sign, log10 |F|, N, C) at each omega (rad/s).

    F is the product of the component top pivots (N m/rad; one factor per free
    component), the function whose sign changes are the roots and the poles.
    """
    nf = tree.kind.shape[0]
    m = omegas.shape[0]
    acc = np.zeros(nf)
    tops = np.zeros(tree.tops.shape[0])
    sign = np.zeros(m)
    mag = np.zeros(m)
    n_all = np.zeros(m, np.int64)
    n_clamped = np.zeros(m, np.int64)
    for j in range(m):
        n_all[j], n_clamped[j] = count_real(tree, omegas[j] * omegas[j], acc, tops)
        sg = 1.0
        lg = 0.0
        for c in range(tops.shape[0]):
            t = tops[c]
            if t < 0.0:
                sg = -sg
            lg += math.log10(abs(t)) if t != 0.0 else -300.0
        sign[j] = sg
        mag[j] = lg
    return sign, mag, n_all, n_clamped


@kernel
def clamped_jumps(tree, lo, hi, rtol):
    """Poles of the frequency function in (lo, hi] rad/s: jumps of the clamped count.

    Returns (omega, size) arrays, omega located by bisection to ``rtol`` relative.
    """
    nf = tree.kind.shape[0]
    acc = np.zeros(nf)
    tops = np.zeros(tree.tops.shape[0])
    c_lo = count_real(tree, lo * lo, acc, tops)[1]
    c_hi = count_real(tree, hi * hi, acc, tops)[1]
    where = np.zeros(max(c_hi - c_lo, 0))
    size = np.zeros(max(c_hi - c_lo, 0), np.int64)
    found = 0
    stack = [(lo, hi, c_lo, c_hi)]
    while len(stack) > 0:
        a, b, ca, cb = stack.pop()
        if cb == ca:
            continue
        if b - a <= rtol * b:
            where[found] = 0.5 * (a + b)
            size[found] = cb - ca
            found += 1
            continue
        m = math.sqrt(a * b) if b > 4.0 * a else 0.5 * (a + b)
        cm = count_real(tree, m * m, acc, tops)[1]
        stack.append((m, b, cm, cb))
        stack.append((a, m, ca, cm))
    return where[:found], size[:found]


@kernel
def lam_eval(tree, lam, work):
    """(N, C, G, H) at lam = omega^2 (rad^2/s^2) for the Laguerre search (undamped tree).

    N, C: the counts of ``count_real``; G = d log|det(K - lam M)| / dlam and
    H = -d2 log|det| / dlam2: every pivot carries its first and second lam-derivative
    forward (shaft: the child seen as k Z / (k + Z); gear: n^2 Z; blade: the condensed
    coupling -(lam m)^2 / d). ``work`` (float64[3, nf]) is returned to zeros.
    """
    a0 = work[0]
    a1 = work[1]
    a2 = work[2]
    n_all = 0
    n_top = 0
    g_sum = 0.0
    h_sum = 0.0
    for i in range(tree.kind.shape[0] - 1, -1, -1):
        jj = tree.inertia[i]
        z = tree.k_ground[i] - lam * jj + a0[i]
        z1 = a1[i] - jj
        z2 = a2[i]
        a0[i] = 0.0
        a1[i] = 0.0
        a2[i] = 0.0
        kd = tree.kind[i]
        p = tree.parent[i]
        if kd == GEAR:
            n2 = tree.n_par[i] * tree.n_par[i]
            a0[p] += n2 * z
            a1[p] += n2 * z1
            a2[p] += n2 * z2
            continue
        if kd == SHAFT:
            k = tree.k_par[i]
            d = k + z
            if abs(d) < GUARD * k:
                d = GUARD * k if d >= 0.0 else -GUARD * k
        elif kd == BLADE:
            scale = tree.k_ground[i] + lam * jj
            d = z
            if abs(d) < GUARD * scale:
                d = GUARD * scale if d >= 0.0 else -GUARD * scale
        else:
            d = z
        if d < 0.0:
            n_all += 1
            if kd == TOP:
                n_top += 1
        r = 1.0 / d
        g = z1 * r
        g_sum += g
        h_sum += g * g - z2 * r
        if kd == SHAFT:
            kr = k * r
            kr2 = kr * kr
            a0[p] += kr * z
            a1[p] += kr2 * z1
            a2[p] += kr2 * (z2 - 2.0 * z1 * g)
        elif kd == BLADE:
            # q = -b^2 / d with b = lam m: q' = -2 b m / d + b^2 d' / d^2,
            # q'' = -2 m^2 / d + 4 b m d' / d^2 + b^2 d'' / d^2 - 2 b^2 d'^2 / d^3
            m = tree.m_par[i]
            b = lam * m
            br = b * r
            a0[p] -= b * br
            a1[p] += -2.0 * m * br + br * br * z1
            a2[p] += (-2.0 * m * m * r + 4.0 * m * br * g + br * br * z2
                      - 2.0 * br * br * z1 * g)
    return n_all, n_all - n_top, g_sum, h_sum


@kernel
def tree_roots(tree, n_dof, n_zero, omega_lo, omega_hi, omega_cap, want, rtol_mult):
    """Natural frequencies (rad/s) of the undamped tree, certified by the count.

    want: number of entries wanted counting the n_zero zero-frequency ones (<= n_dof).
    omega_cap > 0: only roots below omega_cap; else widen the range until ``want`` are in.
    The search range [wl, wh] (rad/s): wl = omega_lo / 1000^j until N(wl) <= n_zero, wh =
    omega_cap or omega_hi x 2^j until N(wh) >= want. Roots: the Laguerre search of
    ``_root_kernels`` on the pole-free log-determinant (``lam_eval``), clusters bisected on
    the count to ``rtol_mult`` relative in omega. Certificate: fresh counts just below and
    above every root (1e-9 relative, or the midpoint to a neighbour), which must jump by the
    multiplicity and nowhere else; the clamped count there tells a root on a pole (a
    cancelled root: the clamped count jumps within 1e-13 of it too).

    Returns (roots, mult, method, evals, br_lo, br_hi, cert_lo, cert_hi, cert_jump,
    stats) with stats = [evaluations, Laguerre roots, poles in range not on a root,
    cancelled, clusters (count-bisection roots), certificate_evaluations, staircase_ok,
    omega_lo, omega_hi].
    """
    nf = tree.kind.shape[0]
    acc = np.zeros(nf)
    tops = np.zeros(tree.tops.shape[0])
    work = np.zeros((3, nf))
    n_eval = 0
    wl = omega_lo
    nl, cl, gl, hl = lam_eval(tree, wl * wl, work)
    n_eval += 1
    for _ in range(200):
        if nl <= n_zero:
            break
        wl *= 1e-3
        nl, cl, gl, hl = lam_eval(tree, wl * wl, work)
        n_eval += 1
    if omega_cap > 0.0:
        wh = omega_cap
        nh, ch = count_real(tree, wh * wh, acc, tops)
        n_eval += 1
    else:
        wh = max(omega_hi, 2.0 * wl)
        nh, ch = count_real(tree, wh * wh, acc, tops)
        n_eval += 1
        for _ in range(2000):
            if nh >= want:
                break
            wh *= 2.0
            nh, ch = count_real(tree, wh * wh, acc, tops)
            n_eval += 1
    want = min(want, nh)
    st, lam_roots, ring, rec = laguerre_state(n_dof)
    laguerre_start(st, lam_roots, n_dof, n_zero, want, wh * wh, 2.0 * rtol_mult)
    if want > n_zero and wh > wl:
        laguerre_take(st, lam_roots, ring, rec, wl * wl, FULL, nl, gl, hl)
        laguerre_right(st, ring, wh * wh, nh)
        for _ in range(1 << 20):
            x, req = laguerre_next(st, lam_roots, ring, rec)
            if req == DONE:
                break
            if req == COUNT:
                n = count_real(tree, x, acc, tops)[0]
                g = h = 0.0
            else:
                n, c, g, h = lam_eval(tree, x, work)
            laguerre_take(st, lam_roots, ring, rec, x, req, n, g, h)
    if st[S_NEVAL] > 0:
        n_eval += int(st[S_NEVAL]) - 1      # the point wl was counted above
    nroot = int(st[S_NREC])
    roots = np.zeros(nroot)
    mult = np.zeros(nroot, np.int64)
    method = np.zeros(nroot, np.int64)
    evals = np.zeros(nroot, np.int64)
    br_lo = np.zeros(nroot)
    br_hi = np.zeros(nroot)
    for j in range(nroot):
        roots[j] = math.sqrt(rec[j, 0])
        mult[j] = int(rec[j, 1])
        method[j] = LAGUERRE_ROOT if rec[j, 6] == LAGUERRE else BISECTION
        evals[j] = int(rec[j, 4])
        br_lo[j], br_hi[j] = math.sqrt(rec[j, 2]), math.sqrt(rec[j, 3])
    if nroot > 0:                           # the search range: charged to the first root
        evals[0] += n_eval - int(st[S_NEVAL])

    # certificate: fresh counts just below and above every root (1e-9 relative, or the
    # midpoint to a neighbour), which must jump by the multiplicity and nowhere else
    cert_lo = np.zeros(nroot)
    cert_hi = np.zeros(nroot)
    cert_jump = np.zeros(nroot, np.int64)
    stair_ok = 1.0 if int(st[S_NBAD]) == 0 else 0.0
    below = n_zero
    n_cert = 0
    cancelled = 0
    on_roots = 0
    for j in range(nroot):
        r = roots[j]
        lo = r * (1.0 - 1e-9)
        hi = r * (1.0 + 1e-9)
        if j > 0:
            lo = max(lo, 0.5 * (roots[j - 1] + r))
        if j < nroot - 1:
            hi = min(hi, 0.5 * (r + roots[j + 1]))
        n_lo, c_lo = count_real(tree, lo * lo, acc, tops)
        n_hi, c_hi = count_real(tree, hi * hi, acc, tops)
        n_cert += 2
        if c_hi > c_lo:                 # a pole nearby: on the root itself?
            t_lo = r * (1.0 - 5e-14)
            t_hi = r * (1.0 + 5e-14)
            c_tight = (count_real(tree, t_hi * t_hi, acc, tops)[1]
                       - count_real(tree, t_lo * t_lo, acc, tops)[1])
            n_cert += 2
            cancelled += min(mult[j], c_tight)
            on_roots += c_tight
        cert_lo[j], cert_hi[j], cert_jump[j] = lo, hi, n_hi - n_lo
        if n_lo != below or n_hi - n_lo != mult[j]:
            stair_ok = 0.0
        below += mult[j]
    stats = np.zeros(9)
    n_cluster = 0
    for j in range(nroot):
        if method[j] == BISECTION:
            n_cluster += 1
    stats[0], stats[1] = n_eval, nroot - n_cluster
    stats[2], stats[3] = max(ch - cl - on_roots, 0), cancelled
    stats[4], stats[5], stats[6], stats[7], stats[8] = n_cluster, n_cert, stair_ok, wl, wh
    return (roots, mult, method, evals, br_lo, br_hi, cert_lo, cert_hi, cert_jump, stats)

# ---------------------------------------------------------------------------------------
# complex s: forced solve, inverse iteration, residual, log-derivative of det D(s)
# ---------------------------------------------------------------------------------------
@kernel
def _local(tree, damp, i, s):
    """Impedance of station i alone (N m/rad): ground spring/damper, disk inertia/damper."""
    return (tree.k_ground[i] + s * damp.c_ground[i] + s * s * tree.inertia[i]
            + s * damp.c_disk[i])


@kernel
def tree_solve(tree, damp, s, b, x, z, f, piv, mag):
    """Solve D(s) x = b on the tree: b torques (N m) on the stations, x angles (rad).

    Leaf-to-top elimination in impedance form, then back-substitution top-to-leaves
    (theta_child = (F + kappa theta_parent) / d_child, or n theta_parent across a gear).
    z, f, piv, mag are complex/complex/complex/float work arrays of station length.
    """
    nf = tree.kind.shape[0]
    for i in range(nf):
        z[i] = _local(tree, damp, i, s)
        mag[i] = (tree.k_ground[i] + abs(s) * (damp.c_ground[i] + damp.c_disk[i])
                  + abs(s) ** 2 * tree.inertia[i])
        f[i] = b[i]
    for i in range(nf - 1, -1, -1):
        kd = tree.kind[i]
        p = tree.parent[i]
        if kd == GEAR:
            n = tree.n_par[i]
            z[p] += n * n * z[i]
            mag[p] += n * n * mag[i]
            f[p] += n * f[i]
        elif kd == SHAFT:
            kap = tree.k_par[i] + s * damp.c_par[i]
            d = kap + z[i]
            if abs(d) < GUARD * abs(kap):
                d = GUARD * abs(kap)
            piv[i] = d
            r = kap * z[i] / d
            z[p] += r
            mag[p] += abs(r)
            f[p] += kap * f[i] / d
        elif kd == BLADE:
            d = z[i]
            if abs(d) < GUARD * mag[i]:
                d = GUARD * mag[i]
            piv[i] = d
            cpl = -s * s * tree.m_par[i]
            r = cpl * cpl / d
            z[p] -= r
            mag[p] += abs(r)
            f[p] -= cpl * f[i] / d
        else:
            d = z[i]
            if abs(d) < GUARD * mag[i]:
                d = GUARD * mag[i]
            piv[i] = d
    for i in range(nf):
        kd = tree.kind[i]
        if kd == TOP:
            x[i] = f[i] / piv[i]
        elif kd == SHAFT:
            kap = tree.k_par[i] + s * damp.c_par[i]
            x[i] = (f[i] + kap * x[tree.parent[i]]) / piv[i]
        elif kd == BLADE:
            x[i] = (f[i] + s * s * tree.m_par[i] * x[tree.parent[i]]) / piv[i]
        else:
            x[i] = tree.n_par[i] * x[tree.parent[i]]


@kernel
def _mass_times(tree, x, b):
    """b = M x on the stations (inertias and the blade-hub couplings -J_xipsi)."""
    nf = tree.kind.shape[0]
    for i in range(nf):
        b[i] = tree.inertia[i] * x[i]
    for i in range(nf):
        if tree.kind[i] == BLADE:
            p = tree.parent[i]
            b[i] -= tree.m_par[i] * x[p]
            b[p] -= tree.m_par[i] * x[i]


@kernel
def inverse_iteration(tree, damp, s, m, iters, out, col):
    """m independent eigenvectors at the (possibly multiple) root s into out[:, col:col+m].

    Block inverse iteration x <- D(s)^-1 M x with the tree solve, columns orthonormalised
    in the kinetic-energy inner product sum J conj(x) y after every step. For a root of
    multiplicity m every direction of its eigenspace is amplified alike, so the m columns
    span it; for a simple root one column converges to the mode.
    """
    nf = tree.kind.shape[0]
    z = np.zeros(nf, np.complex128)
    f = np.zeros(nf, np.complex128)
    piv = np.zeros(nf, np.complex128)
    mag = np.zeros(nf)
    b = np.zeros(nf, np.complex128)
    x = np.zeros(nf, np.complex128)
    blk = np.zeros((nf, m), np.complex128)
    for j in range(m):
        for i in range(nf):
            blk[i, j] = 1.0 + 0.5 * math.sin(1.7 * (i + 1) * (j + 1) + 0.3 * j)
    for _ in range(iters):
        for j in range(m):
            _mass_times(tree, blk[:, j], b)
            tree_solve(tree, damp, s, b, x, z, f, piv, mag)
            big = 0.0
            for i in range(nf):
                big = max(big, abs(x[i]))
            if not big > 0.0 or not math.isfinite(big):
                big = 1.0
            for i in range(nf):
                blk[i, j] = x[i] / big
        for j in range(m):
            for q in range(j):
                dot = 0j
                for i in range(nf):
                    dot += tree.inertia[i] * blk[i, q].conjugate() * blk[i, j]
                for i in range(nf):
                    blk[i, j] -= dot * blk[i, q]
            nrm = 0.0
            for i in range(nf):
                nrm += tree.inertia[i] * abs(blk[i, j]) ** 2
            nrm = math.sqrt(nrm)
            if nrm > 0.0:
                for i in range(nf):
                    blk[i, j] /= nrm
    for j in range(m):
        for i in range(nf):
            out[i, col + j] = blk[i, j]


@kernel
def eigenvectors(tree, damp, s, m, out, col):
    """m eigenvectors at the root s into out[:, col:col+m]; returns their worst residual.

    The shift is moved off the root by a relative 1e-12 (then +-1e-10, 1e-14, 0 if the
    residual stays above 1e-12): at a shift within rounding of the root, two pivots of a
    junction at rest can both be rounding noise and their ratio, which sets the mix of
    the branches, would be noise too. Off by 1e-12 the amplification is still 1e12.
    """
    nf = tree.kind.shape[0]
    trial = np.zeros((nf, m), np.complex128)
    best = np.inf
    offsets = (1e-12, -1e-12, 1e-10, -1e-10, 1e-14, 0.0)
    for k in range(len(offsets)):
        inverse_iteration(tree, damp, s * (1.0 + offsets[k]), m, 3, trial, 0)
        worst = 0.0
        for q in range(m):
            worst = max(worst, residual(tree, damp, s, trial[:, q]))
        if worst < best:
            best = worst
            out[:, col:col + m] = trial
        if best <= 1e-12:
            break
    return best


@kernel
def residual(tree, damp, s, x):
    """Relative residual of D(s) x = 0 on the degrees of freedom (dimensionless).

    Torque balance of every station, summed over each geared group (weights n, eq. 6),
    divided by the largest sum of the magnitudes of the terms: a relative backward error,
    about the unit roundoff for an exact root and shape. Every term counts apart (k x,
    |s| c x, |s|^2 J x): a station alone at its own root (a clamped blade coordinate, a
    cyclic coordinate at rest) has k - J w^2 = rounding, and weighting by that difference
    made the residual read 1.0 on a correct mode.
    """
    nf = tree.kind.shape[0]
    e = np.zeros(nf, np.complex128)
    w = np.zeros(nf)
    for i in range(nf):
        loc = _local(tree, damp, i, s)
        e[i] += loc * x[i]
        w[i] += (tree.k_ground[i] + abs(s) * (damp.c_ground[i] + damp.c_disk[i])
                 + abs(s) ** 2 * tree.inertia[i]) * abs(x[i])
        if tree.kind[i] == SHAFT:
            p = tree.parent[i]
            kap = tree.k_par[i] + s * damp.c_par[i]
            t = kap * (x[i] - x[p])
            e[i] += t
            e[p] -= t
            mk = tree.k_par[i] + abs(s) * damp.c_par[i]
            w[i] += mk * (abs(x[i]) + abs(x[p]))
            w[p] += mk * (abs(x[i]) + abs(x[p]))
        elif tree.kind[i] == BLADE:
            p = tree.parent[i]
            cpl = -s * s * tree.m_par[i]
            e[i] += cpl * x[p]
            e[p] += cpl * x[i]
            w[i] += abs(cpl) * abs(x[p])
            w[p] += abs(cpl) * abs(x[i])
    for i in range(nf - 1, -1, -1):
        if tree.kind[i] == GEAR:
            n = tree.n_par[i]
            e[tree.parent[i]] += n * e[i]
            w[tree.parent[i]] += n * w[i]
    worst = 0.0
    scale = 0.0
    for i in range(nf):
        if tree.kind[i] != GEAR:
            worst = max(worst, abs(e[i]))
            scale = max(scale, w[i])
    return worst / scale if scale > 0.0 else 0.0


@kernel
def log_derivative(tree, damp, s, z, dz):
    """(d/ds log det D(s), arg det D(s) mod 2 pi) from the pivots and their derivatives."""
    nf = tree.kind.shape[0]
    for i in range(nf):
        z[i] = _local(tree, damp, i, s)
        dz[i] = (damp.c_ground[i] + 2.0 * s * tree.inertia[i] + damp.c_disk[i])
    ld = 0j
    phase = 0.0
    for i in range(nf - 1, -1, -1):
        kd = tree.kind[i]
        p = tree.parent[i]
        if kd == GEAR:
            n2 = tree.n_par[i] ** 2
            z[p] += n2 * z[i]
            dz[p] += n2 * dz[i]
        elif kd == SHAFT:
            c = damp.c_par[i]
            kap = tree.k_par[i] + s * c
            d = kap + z[i]
            if abs(d) < GUARD * abs(kap):
                d = GUARD * abs(kap)
            dd = c + dz[i]
            ld += dd / d
            phase += math.atan2(d.imag, d.real)
            z[p] += kap * z[i] / d
            dz[p] += (c * z[i] + kap * dz[i]) / d - kap * z[i] * dd / (d * d)
        elif kd == BLADE:
            d = z[i]
            if d == 0.0:
                d = complex(1e-300, 0.0)
            dd = dz[i]
            ld += dd / d
            phase += math.atan2(d.imag, d.real)
            cpl = -s * s * tree.m_par[i]
            dcpl = -2.0 * s * tree.m_par[i]
            z[p] -= cpl * cpl / d
            dz[p] -= 2.0 * cpl * dcpl / d - cpl * cpl * dd / (d * d)
        else:
            d = z[i]
            if d == 0.0:
                d = complex(1e-300, 0.0)    # s is a root to the last bit
            ld += dz[i] / d
            phase += math.atan2(d.imag, d.real)
    return ld, phase


@kernel
def winding(tree, damp, center, radius, points, z, dz):
    """Zeros of det D(s) inside the circle |s - center| = radius (argument principle)."""
    total = 0.0
    prev = log_derivative(tree, damp, center + radius, z, dz)[1]
    for p in range(1, points + 1):
        t = 2.0 * math.pi * p / points
        s = center + radius * complex(math.cos(t), math.sin(t))
        ph = log_derivative(tree, damp, s, z, dz)[1]
        step = (ph - prev + math.pi) % (2.0 * math.pi) - math.pi
        total += step
        prev = ph
    return int(round(total / (2.0 * math.pi)))


# ---------------------------------------------------------------------------------------
# drivers: one call = one solve
# ---------------------------------------------------------------------------------------
@kernel
def undamped_modes(tree, skel, n_dof, n_rigid, omega_lo, omega_hi, omega_cap, want,
                   rtol_bisect, shapes):
    """Roots (search_roots) plus, if ``shapes``, one eigenvector column per entry.

    Returns search_roots(...) + (vectors[nf, entries] complex, residual[entries]).
    """
    out = tree_roots(tree, n_dof, n_rigid, omega_lo, omega_hi, omega_cap, want, rtol_bisect)
    roots, mult = out[0], out[1]
    nf = tree.kind.shape[0]
    entries = 0
    for j in range(mult.shape[0]):
        entries += mult[j]
    vec = np.zeros((nf, entries if shapes else 0), np.complex128)
    res = np.zeros(entries if shapes else 0)
    if shapes:
        col = 0
        for j in range(roots.shape[0]):
            worst = eigenvectors(tree, skel, complex(0.0, roots[j]), mult[j], vec, col)
            res[col:col + mult[j]] = worst
            col += mult[j]
    return out + (vec, res)


@kernel
def _rigid_vector(tree):
    """Rigid rotation on the stations: tops 1, shafts carry no twist, gears scale by n."""
    nf = tree.kind.shape[0]
    x = np.zeros(nf)
    for i in range(nf):
        if tree.kind[i] == TOP:
            x[i] = 1.0
        elif tree.kind[i] == SHAFT:
            x[i] = x[tree.parent[i]]
        elif tree.kind[i] == GEAR:
            x[i] = tree.n_par[i] * x[tree.parent[i]]
    return x


@kernel
def _modal_coefficients(tree, damp, x):
    """(m, c) = kinetic-energy and dissipation quadratic forms of a real shape x."""
    m = 0.0
    c = 0.0
    for i in range(tree.kind.shape[0]):
        a2 = abs(x[i]) ** 2
        m += tree.inertia[i] * a2
        c += (damp.c_disk[i] + damp.c_ground[i]) * a2
        if tree.kind[i] == SHAFT:
            c += damp.c_par[i] * abs(x[i] - x[tree.parent[i]]) ** 2
        elif tree.kind[i] == BLADE:
            m -= 2.0 * tree.m_par[i] * (x[i] * x[tree.parent[i]]).real
    return m, c


@kernel
def damped_modes(tree, damp, skel, n_dof, n_rigid, n_zero, omega_lo, omega_hi, rtol_bisect,
                 max_sweeps):
    """Complex roots s (1/s) of det(s^2 M + s C + K), kept with Im s >= 0, and their shapes.

    1. undamped skeleton: all roots and shapes (undamped_modes);
    2. continuation predictor: each undamped mode gives m s^2 + c s + k = 0 with its modal
       mass, damping and stiffness (two starting points; a free model with a disk damper
       adds the real root -c/m of the rigid rotation);
    3. corrector: Ehrlich-Aberth iteration (simultaneous Newton with implicit deflation)
       on det D(s) through its log-derivative, the s = 0 roots of the rigid motion
       divided out;
    4. approximations closer than CLUSTER (relative) form one multiple root (their mean);
    5. argument principle on a circle around every kept root and around s = 0: the
       winding numbers certify the multiplicities and, summed with the conjugates, the
       degree 2 n_dof (no root missed);
    6. shapes by block inverse iteration, residuals.

    Returns (s[k], mult[k], wind[k], radius[k], vectors[nf, entries], residual[entries],
    skeleton_stats, stats) with stats = [sweeps, converged, evaluations, winding_zero,
    conjugates_ok, total_winding, max_correction].
    """
    nf = tree.kind.shape[0]
    und = undamped_modes(tree, skel, n_dof, n_rigid, omega_lo, omega_hi, -1.0, n_dof,
                         rtol_bisect, True)
    roots, mult, vec0 = und[0], und[1], und[10]
    n_app = 2 * n_dof - n_zero
    app = np.zeros(n_app, np.complex128)
    k = 0
    col = 0
    for j in range(roots.shape[0]):
        for q in range(mult[j]):
            x = vec0[:, col].real.copy()
            col += 1
            mm, cc = _modal_coefficients(tree, damp, x)
            kk = roots[j] ** 2 * mm
            disc = cmath.sqrt(complex(cc * cc - 4.0 * mm * kk, 0.0))
            app[k] = (-cc + disc) / (2.0 * mm)
            app[k + 1] = (-cc - disc) / (2.0 * mm)
            k += 2
    if n_zero == 1:
        mm, cc = _modal_coefficients(tree, damp, _rigid_vector(tree))
        app[k] = -cc / mm
        k += 1
    for j in range(n_app):          # break exact ties (identical branches) and symmetry
        t = 2.399963 * (j + 1)
        app[j] *= 1.0 + 1e-6 * complex(math.cos(t), math.sin(t))

    z = np.zeros(nf, np.complex128)
    dz = np.zeros(nf, np.complex128)
    done = np.zeros(n_app, np.bool_)
    n_eval = 0
    sweeps = 0
    converged = 0.0
    worst = 0.0
    last = np.full(n_app, np.inf)   # previous relative correction of each approximation
    for sweep in range(max_sweeps):
        sweeps = sweep + 1
        worst = 0.0
        for j in range(n_app):
            if done[j]:
                continue
            sj = app[j]
            ld = log_derivative(tree, damp, sj, z, dz)[0]
            if n_zero > 0:
                ld -= n_zero / sj
            n_eval += 1
            sigma = 0j
            for q in range(n_app):
                if q != j and app[q] != sj:
                    sigma += 1.0 / (sj - app[q])
            den = ld - sigma
            w = 1.0 / den if den != 0.0 else 0j
            if not (math.isfinite(w.real) and math.isfinite(w.imag)):
                w = 0j                      # s_j is a root to the last bit (a zero pivot)
            app[j] = sj - w
            rel = abs(w) / max(abs(app[j]), 1e-300)
            # done at 4 eps, or at the rounding floor of det D: a correction below 1e-12
            # that no longer decreases (Aberth converges cubically; a stalled one is noise,
            # e.g. 8e-15 on a lag-damped rotor, which used to sweep 500 times and read
            # 'not converged' on roots = FEM to 1e-14)
            if rel <= 4.0 * EPS or (rel <= NOISE_FLOOR and rel >= last[j]):
                done[j] = True
            else:
                worst = max(worst, rel)
            last[j] = rel
        if worst <= 4.0 * EPS:
            converged = 1.0
            break

    # clusters of approximations = multiple roots
    label = np.arange(n_app)
    for j in range(n_app):
        for q in range(j):
            if abs(app[j] - app[q]) <= CLUSTER * max(abs(app[j]), abs(app[q])):
                old, new = label[j], label[q]
                for r in range(n_app):
                    if label[r] == old:
                        label[r] = new
    centers = np.zeros(n_app, np.complex128)
    sizes = np.zeros(n_app, np.int64)
    ncl = 0
    for j in range(n_app):
        if label[j] == j:
            tot = 0j
            cnt = 0
            for q in range(n_app):
                if label[q] == j:
                    tot += app[q]
                    cnt += 1
            c = tot / cnt
            if abs(c.imag) <= 1e-9 * abs(c):
                c = complex(c.real, 0.0)
            centers[ncl] = c
            sizes[ncl] = cnt
            ncl += 1
    upper = 0
    lower = 0
    keep = np.zeros(ncl, np.bool_)
    for j in range(ncl):
        if centers[j].imag > 0.0:
            upper += sizes[j]
            keep[j] = True
        elif centers[j].imag < 0.0:
            lower += sizes[j]
        else:
            keep[j] = True
    nk = 0
    for j in range(ncl):
        if keep[j]:
            nk += 1
    s_out = np.zeros(nk, np.complex128)
    m_out = np.zeros(nk, np.int64)
    w_out = np.zeros(nk, np.int64)
    r_out = np.zeros(nk)
    smallest = 1e300
    for j in range(ncl):
        smallest = min(smallest, abs(centers[j]))
    total_wind = 0
    kk = 0
    for j in range(ncl):
        if not keep[j]:
            continue
        c = centers[j]
        near = abs(c) if n_zero > 0 else 1e300
        for q in range(ncl):
            if q != j:
                near = min(near, abs(c - centers[q]))
        if c.imag != 0.0:
            near = min(near, 2.0 * abs(c.imag))
        rad = min(0.25 * near, 1e-3 * abs(c))
        wd = winding(tree, damp, c, rad, 64, z, dz)
        n_eval += 64
        total_wind += wd if c.imag == 0.0 else 2 * wd
        s_out[kk], m_out[kk], w_out[kk], r_out[kk] = c, sizes[j], wd, rad
        kk += 1
    w_zero = 0
    if n_zero > 0:
        w_zero = winding(tree, damp, 0j, 0.25 * smallest, 64, z, dz)
        n_eval += 64
        total_wind += w_zero
    entries = 0
    for j in range(nk):
        entries += m_out[j]
    vec = np.zeros((nf, entries), np.complex128)
    res = np.zeros(entries)
    col = 0
    for j in range(nk):
        res[col:col + m_out[j]] = eigenvectors(tree, damp, s_out[j], m_out[j], vec, col)
        col += m_out[j]
    stats = np.zeros(7)
    stats[0], stats[1], stats[2], stats[3] = sweeps, converged, n_eval, w_zero
    stats[4] = 1.0 if upper == lower else 0.0
    stats[5], stats[6] = total_wind, max(worst, np.max(last) if n_app else 0.0)
    return s_out, m_out, w_out, r_out, vec, res, und[9], stats


# ---------------------------------------------------------------------------------------
# 'mbc' cyclic pairs: gyroscopic, decoupled from the hub (isotropic rotor)
# ---------------------------------------------------------------------------------------
@kernel
def _pair_det(row, s):
    """det of the cyclic pair's dynamic stiffness over (xi_kc, xi_ks), from the mbc matrices
    (eq. 46): (N/2)^2 (a^2 + b^2), a = J s^2 + c s + k~ - J w^2, b = w (2 J s + c), w = k W."""
    jx, c, kt, w, half = row[0], row[1], row[2], row[3], row[4]
    a = jx * s * s + c * s + kt - jx * w * w
    b = w * (2.0 * jx * s + c)
    return half * half * (a * a + b * b)


@kernel
def _pair_winding(row, center, radius, points):
    """Zeros of the pair determinant inside |s - center| = radius (argument principle)."""
    total = 0.0
    z0 = _pair_det(row, center + radius)
    prev = math.atan2(z0.imag, z0.real)
    for p in range(1, points + 1):
        t = 2.0 * math.pi * p / points
        z = _pair_det(row, center + radius * complex(math.cos(t), math.sin(t)))
        ph = math.atan2(z.imag, z.real)
        total += (ph - prev + math.pi) % (2.0 * math.pi) - math.pi
        prev = ph
    return int(round(total / (2.0 * math.pi)))


@kernel
def blade_roots(jx, c, kt):
    """The two roots (1/s) of the clamped blade J s^2 + c s + k~ = 0 (no cancellation)."""
    disc = complex(c * c - 4.0 * jx * kt, 0.0)
    sq = cmath.sqrt(disc)
    if c == 0.0:
        return sq / (2.0 * jx), -sq / (2.0 * jx)
    q = -0.5 * (c + sq)              # c > 0: same sign as -c, no cancellation
    return q / jx, kt / q


@kernel
def cyclic_modes(cyc):
    """Roots, shapes and certificate of every gyroscopic cyclic pair (rows of ``cyc``).

    The pair's determinant factors as (N/2)^2 d(s + i w) d(s - i w) with d the clamped
    blade: its roots are the rotating-frame (blade) roots shifted by -+ i k W, with shapes
    (xi_kc, xi_ks) = (1, i) and (1, -i). Only those with Im s >= 0 are kept (the others are
    their conjugates). Certificate: winding of the pair determinant, evaluated from the
    mbc matrices, around every kept root and its conjugate, and on a circle holding all
    four (degree 4). Also returns the number of negative eigenvalues of the Hermitian
    D(i w) at w -> 0+, which the symmetric (Sturm) count would take for roots below 0+:
    2 for a soft in-plane rotor (rotating lag frequency below k W), where that count fails.
    Returns (s[k], row[k], shape_sin[k] (xi_ks / xi_kc), winding[k], radius[k],
    residual[k], stats) with stats[j] = [total winding, negative at 0+] per pair.
    """
    ncyc = cyc.shape[0]
    s_out = np.zeros(2 * ncyc + 4 * ncyc, np.complex128)
    r_out = np.zeros(s_out.shape[0], np.int64)
    x_out = np.zeros(s_out.shape[0], np.complex128)
    w_out = np.zeros(s_out.shape[0], np.int64)
    rad_out = np.zeros(s_out.shape[0])
    res_out = np.zeros(s_out.shape[0])
    stats = np.zeros((ncyc, 2), np.int64)
    k = 0
    for j in range(ncyc):
        row = cyc[j]
        jx, c, kt, w, half = row[0], row[1], row[2], row[3], row[4]
        r1, r2 = blade_roots(jx, c, kt)
        cand = np.zeros(4, np.complex128)
        sgn = np.zeros(4)
        cand[0], cand[1] = r1 - 1j * w, r2 - 1j * w
        cand[2], cand[3] = r1 + 1j * w, r2 + 1j * w
        sgn[0], sgn[1], sgn[2], sgn[3] = 1.0, 1.0, -1.0, -1.0
        big = 0.0
        for q in range(4):
            big = max(big, abs(cand[q]))
        stats[j, 0] = _pair_winding(row, 0j, 2.0 * big + 1e-300, 256)
        a0 = kt - jx * w * w                 # D(i 0+) = (N/2) [[a0, i w c], [-i w c, a0]]
        lo = a0 - abs(w * c)
        hi = a0 + abs(w * c)
        stats[j, 1] = (1 if lo < 0.0 else 0) + (1 if hi < 0.0 else 0)
        for q in range(4):
            z = cand[q]
            if z.imag < 0.0:
                continue
            near = 1e300
            for u in range(4):
                if u != q:
                    near = min(near, abs(z - cand[u]))
            rad = min(0.25 * near, 1e-3 * abs(z)) if near > 0.0 else 1e-3 * abs(z)
            s_out[k], r_out[k], x_out[k] = z, j, complex(0.0, sgn[q])
            w_out[k] = _pair_winding(row, z, rad, 64)
            rad_out[k] = rad
            # residual of D_pair(z) (1, x) over the magnitudes of the terms
            a = jx * z * z + c * z + kt - jx * w * w
            b = w * (2.0 * jx * z + c)
            xs = x_out[k]
            e1, e2 = a + b * xs, -b + a * xs
            scale = abs(jx) * abs(z) ** 2 + abs(c) * abs(z) + abs(kt) + abs(jx) * w * w \
                + abs(w) * (2.0 * abs(jx) * abs(z) + abs(c))
            res_out[k] = max(abs(e1), abs(e2)) / scale if scale > 0.0 else 0.0
            k += 1
    return (s_out[:k], r_out[:k], x_out[:k], w_out[:k], rad_out[:k], res_out[:k], stats)


@kernel
def solve_undamped(tree, skel, n_dof, n_rigid, omega_lo, omega_hi, omega_cap, want,
                   rtol_bisect, shapes, cyc):
    """One solve: undamped_modes(...) of the tree plus cyclic_modes(cyc)."""
    out = undamped_modes(tree, skel, n_dof, n_rigid, omega_lo, omega_hi, omega_cap, want,
                         rtol_bisect, shapes)
    return out, cyclic_modes(cyc)


@kernel
def solve_damped(tree, damp, skel, n_dof, n_rigid, n_zero, omega_lo, omega_hi, rtol_bisect,
                 max_sweeps, cyc):
    """One solve: damped_modes(...) of the tree plus cyclic_modes(cyc)."""
    out = damped_modes(tree, damp, skel, n_dof, n_rigid, n_zero, omega_lo, omega_hi,
                       rtol_bisect, max_sweeps)
    return out, cyclic_modes(cyc)


# ---------------------------------------------------------------------------------------
# eigen-sensitivities: forward-mode derivatives through the impedance recursion
# ---------------------------------------------------------------------------------------
# tangent stack D[f, key, station], f = the fields below (d field / dp)
T_KPAR, T_NPAR, T_J, T_KG, T_M, T_CPAR, T_CD, T_CG = 0, 1, 2, 3, 4, 5, 6, 7


@kernel
def log_derivatives(tree, damp, D, key, s, z, zs, zp):
    """(d/ds log det D(s, p), d/dp log det D(s, p)) for the parameter ``key``.

    The pivots of the leaf-to-top elimination carry two tangents, d/ds and d/dp (forward
    mode through the same recursion as ``log_derivative``); log det = sum of log pivots.
    """
    nf = tree.kind.shape[0]
    for i in range(nf):
        z[i] = _local(tree, damp, i, s)
        zs[i] = damp.c_ground[i] + 2.0 * s * tree.inertia[i] + damp.c_disk[i]
        zp[i] = (D[T_KG, key, i] + s * D[T_CG, key, i] + s * s * D[T_J, key, i]
                 + s * D[T_CD, key, i])
    lds = 0j
    ldp = 0j
    for i in range(nf - 1, -1, -1):
        kd = tree.kind[i]
        p = tree.parent[i]
        if kd == GEAR:
            n = tree.n_par[i]
            dn = D[T_NPAR, key, i]
            z[p] += n * n * z[i]
            zs[p] += n * n * zs[i]
            zp[p] += n * n * zp[i] + 2.0 * n * dn * z[i]
        elif kd == SHAFT:
            c = damp.c_par[i]
            kap = tree.k_par[i] + s * c
            kap_p = D[T_KPAR, key, i] + s * D[T_CPAR, key, i]
            d = kap + z[i]
            if abs(d) < GUARD * abs(kap):
                d = GUARD * abs(kap)
            ds_ = c + zs[i]
            dp_ = kap_p + zp[i]
            lds += ds_ / d
            ldp += dp_ / d
            r = kap * z[i]
            z[p] += r / d
            zs[p] += (c * z[i] + kap * zs[i]) / d - r * ds_ / (d * d)
            zp[p] += (kap_p * z[i] + kap * zp[i]) / d - r * dp_ / (d * d)
        elif kd == BLADE:
            d = z[i]
            if d == 0.0:
                d = complex(1e-300, 0.0)
            lds += zs[i] / d
            ldp += zp[i] / d
            m = tree.m_par[i]
            b = -s * s * m
            b_s = -2.0 * s * m
            b_p = -s * s * D[T_M, key, i]
            z[p] -= b * b / d
            zs[p] -= 2.0 * b * b_s / d - b * b * zs[i] / (d * d)
            zp[p] -= 2.0 * b * b_p / d - b * b * zp[i] / (d * d)
        else:
            d = z[i]
            if d == 0.0:
                d = complex(1e-300, 0.0)
            lds += zs[i] / d
            ldp += zp[i] / d
    return lds, ldp


@kernel
def _bilinear(tree, damp, D, key, s, x, y, what):
    """x^T A y over the stations (bilinear, no conjugate) with A = D(s) (what 0), dD/ds
    (what 1) or dD/dp at fixed station angles (what 2; the gear part is added apart)."""
    nf = tree.kind.shape[0]
    tot = 0j
    for i in range(nf):
        if what == 0:
            loc = _local(tree, damp, i, s)
        elif what == 1:
            loc = damp.c_ground[i] + 2.0 * s * tree.inertia[i] + damp.c_disk[i]
        else:
            loc = (D[T_KG, key, i] + s * D[T_CG, key, i] + s * s * D[T_J, key, i]
                   + s * D[T_CD, key, i])
        tot += loc * x[i] * y[i]
        kd = tree.kind[i]
        if kd == SHAFT:
            p = tree.parent[i]
            if what == 0:
                kap = tree.k_par[i] + s * damp.c_par[i]
            elif what == 1:
                kap = complex(damp.c_par[i], 0.0)
            else:
                kap = D[T_KPAR, key, i] + s * D[T_CPAR, key, i]
            tot += kap * (x[i] - x[p]) * (y[i] - y[p])
        elif kd == BLADE:
            p = tree.parent[i]
            if what == 0:
                b = -s * s * tree.m_par[i]
            elif what == 1:
                b = -2.0 * s * tree.m_par[i]
            else:
                b = -s * s * D[T_M, key, i]
            tot += b * (x[i] * y[p] + x[p] * y[i])
    return tot


@kernel
def cluster_forms(tree, damp, D, s, X):
    """Qs = X^T (dD/ds) X and Qp[key] = X^T (dD/dp) X at s for the m columns of X (the
    eigenvectors of a cluster): the branch derivatives are the eigenvalues of
    -Qs^-1 Qp[key]. A gear ratio also moves the geared angles at fixed coordinates:
    dx_i = dn_i x_parent + n_i dx_parent on geared stations, 0 elsewhere."""
    nf = tree.kind.shape[0]
    m = X.shape[1]
    nkeys = D.shape[1]
    qs = np.zeros((m, m), np.complex128)
    qp = np.zeros((nkeys, m, m), np.complex128)
    for a in range(m):
        for b in range(m):
            qs[a, b] = _bilinear(tree, damp, D, 0, s, X[:, a], X[:, b], 1)
    dX = np.zeros((nf, m), np.complex128)
    for key in range(nkeys):
        geared = False
        for a in range(m):
            for i in range(nf):
                if tree.kind[i] == GEAR:
                    p = tree.parent[i]
                    dX[i, a] = D[T_NPAR, key, i] * X[p, a] + tree.n_par[i] * dX[p, a]
                    if D[T_NPAR, key, i] != 0.0:
                        geared = True
                else:
                    dX[i, a] = 0.0
        for a in range(m):
            for b in range(m):
                v = _bilinear(tree, damp, D, key, s, X[:, a], X[:, b], 2)
                if geared:
                    v += _bilinear(tree, damp, D, key, s, dX[:, a], X[:, b], 0)
                    v += _bilinear(tree, damp, D, key, s, X[:, a], dX[:, b], 0)
                qp[key, a, b] = v
    return qs, qp


@kernel
def _pair_partials(row, drow, s):
    """(dF/ds, dF/dp) of the cyclic pair determinant (N/2)^2 (a^2 + b^2), forward mode."""
    jx, c, kt, w, half = row[0], row[1], row[2], row[3], row[4]
    djx, dc, dkt, dw = drow[0], drow[1], drow[2], drow[3]
    a = jx * s * s + c * s + kt - jx * w * w
    b = w * (2.0 * jx * s + c)
    a_s = 2.0 * jx * s + c
    b_s = 2.0 * jx * w
    a_p = djx * s * s + dc * s + dkt - djx * w * w - 2.0 * jx * w * dw
    b_p = dw * (2.0 * jx * s + c) + w * (2.0 * djx * s + dc)
    h2 = half * half
    return 2.0 * h2 * (a * a_s + b * b_s), 2.0 * h2 * (a * a_p + b * b_p)


MEAN_POINTS = 16


@kernel
def sensitivities(tree, damp, D, s_tree, radius, cyc, dcyc, s_cyc, row_cyc):
    """ds/dp = -(dF/dp)/(dF/ds) for every root and parameter key: one call.

    s_tree: roots of the tree (F = det D(s) from the impedance recursion, both partials
    forward-propagated). At a simple root s0, -F_p/F_s = -(d log F/dp)/(d log F/ds) is
    analytic (a removable singularity of the two log-derivatives), but at s0 itself the
    pivots are rounding noise, and where a subtree's clamped frequency coincides with the
    root (a pole-zero cancellation, e.g. a symmetric drive train with its centre at rest)
    the noise does not cancel. So the value is taken by Cauchy's integral formula on
    MEAN_POINTS points of the circle |s - c| = radius around the computed root c (well
    inside the distance to any other root; trapezoidal rule, error ~ (radius /
    distance)^MEAN_POINTS): the first moment of d log F/ds on the circle refines the root
    to s0 (a near-degenerate pair makes ds/dp sensitive to the root's last digits), and
    g(s0) = mean of g(s) (s - c)/(s - s0) with g = -F_p/F_s.
    s_cyc / row_cyc: roots of the 'mbc' cyclic pairs and their rows (F = the pair
    determinant, no cancellation: evaluated at the root), dcyc[key, row, :] the tangents
    of the pair rows. Returns (ds_tree[roots, keys], ds_cyc[roots, keys]).
    """
    nf = tree.kind.shape[0]
    nkeys = D.shape[1]
    z = np.zeros(nf, np.complex128)
    zs = np.zeros(nf, np.complex128)
    zp = np.zeros(nf, np.complex128)
    out = np.zeros((s_tree.shape[0], nkeys), np.complex128)
    pts = np.zeros(MEAN_POINTS, np.complex128)
    g = np.zeros((MEAN_POINTS, nkeys), np.complex128)
    for j in range(s_tree.shape[0]):
        c = s_tree[j]
        moment = 0j
        for q in range(MEAN_POINTS):
            t = 2.0 * math.pi * (q + 0.5) / MEAN_POINTS
            pts[q] = c + radius[j] * complex(math.cos(t), math.sin(t))
            for key in range(nkeys):
                lds, ldp = log_derivatives(tree, damp, D, key, pts[q], z, zs, zp)
                g[q, key] = -ldp / lds
            moment += (pts[q] - c) ** 2 * lds / MEAN_POINTS
        s0 = c + moment if abs(moment) < 0.5 * radius[j] else c   # root refined (1st moment)
        for q in range(MEAN_POINTS):
            w = (pts[q] - c) / (pts[q] - s0) / MEAN_POINTS        # Cauchy's formula at s0
            for key in range(nkeys):
                out[j, key] += g[q, key] * w
    out_c = np.zeros((s_cyc.shape[0], nkeys), np.complex128)
    for j in range(s_cyc.shape[0]):
        for key in range(nkeys):
            fs, fp = _pair_partials(cyc[row_cyc[j]], dcyc[key, row_cyc[j]], s_cyc[j])
            out_c[j, key] = -fp / fs
    return out, out_c


# ---------------------------------------------------------------------------------------
# undamped results: L-infinity rows and shaft torques (the rules of linf_normalise_rows)
# ---------------------------------------------------------------------------------------
@kernel
def real_rows(x, first, ends, k, torque):
    """Normalise the rows first.. of x [m, n] in place as ``common.results.linf_normalise``
    does for a real vector (largest |entry| 1, the first entry tied with it within 1e-10
    positive) and set torque[r, h] = k[h] (x[r, ends[h, 1]] - x[r, ends[h, 0]]) (N m);
    rows before ``first`` (exact zero-frequency shapes) are taken as they are."""
    m, n = x.shape
    for r in range(m):
        if r >= first:
            big = 0.0
            j = 0
            for i in range(n):
                a = abs(x[r, i])
                if a > big:
                    big = a
                    j = i
            thr = (1.0 - 1e-10) * big
            kk = 0
            for i in range(n):
                if abs(x[r, i]) >= thr:
                    kk = i
                    break
            f = abs(x[r, kk]) / x[r, kk]
            for i in range(n):
                x[r, i] = x[r, i] * f / big
            x[r, j] = x[r, j] / abs(x[r, j])
            for i in range(n):
                if abs(x[r, i]) > 1.0:
                    x[r, i] = x[r, i] / abs(x[r, i])
            x[r, kk] = min(abs(x[r, kk]), 1.0)
            for i in range(n):
                x[r, i] += 0.0
        for h in range(ends.shape[0]):
            torque[r, h] = k[h] * (x[r, ends[h, 1]] - x[r, ends[h, 0]]) if r >= first else 0.0


@kernel
def unpack(ints, flts):
    """(FlatTree, FlatDamping) from the packed rows of ``Compiled.ints`` / ``flts`` (an
    entry kernel takes two arrays: a NamedTuple of nine costs ~5 us to dispatch)."""
    nf = ints.shape[1]
    ncomp = 0
    for i in range(nf):
        if ints[1, i] == TOP:
            ncomp += 1
    tree = FlatTree(ints[0], ints[1], flts[0], flts[1], flts[2], flts[3], ints[2],
                    ints[3, :ncomp], flts[4])
    return tree, FlatDamping(flts[5], flts[6], flts[7])


@kernel
def undamped_result(ints, flts, n_dof, n_zero, omega_lo, omega_hi, omega_cap, want,
                    rtol_bisect, lead, n_rigid, disk_of, n_names, ends, k, keep_max, fmax):
    """One undamped solve mapped to the listing: (x[keep, n_names], torque[keep, h],
    omega[keep - len(lead)] rad/s, table[roots, 9], stats, residual[entries], total).

    The rows are the zero-frequency ``lead`` rows (exact shapes: the first ``n_rigid``
    rigid), then every root entry in ascending order, its station vector on the
    coordinates ``disk_of`` (0 elsewhere), L-inf normalised (``real_rows``); kept: the first
    ``keep_max`` rows and, fmax >= 0, those with omega / 2 pi <= fmax Hz. table columns:
    omega, multiplicity, method, evaluations, bracket lo, hi, certificate lo, hi, count
    jump (rad/s, as ``tree_roots`` returns them)."""
    tree, damp = unpack(ints, flts)
    nf = tree.kind.shape[0]
    zero = np.zeros(nf)
    skel = FlatDamping(zero, zero, zero)
    out = undamped_modes(tree, skel, n_dof, n_zero, omega_lo, omega_hi, omega_cap, want,
                         rtol_bisect, True)
    roots, mult = out[0], out[1]
    vec, res = out[10], out[11]
    n_lead = lead.shape[0]
    entries = vec.shape[1]
    total = n_lead + entries
    keep = min(total, keep_max)
    om = np.zeros(entries)
    e = 0
    for j in range(roots.shape[0]):
        for _ in range(mult[j]):
            om[e] = roots[j]
            e += 1
    if fmax >= 0.0:
        for e in range(entries):
            if n_lead + e < keep and om[e] / (2.0 * math.pi) > fmax:
                keep = n_lead + e
                break
    x = np.zeros((keep, n_names))
    for r in range(min(n_lead, keep)):
        for i in range(n_names):
            x[r, i] = lead[r, i]
    for r in range(n_lead, keep):
        for i in range(nf):
            x[r, disk_of[i]] = vec[i, r - n_lead].real
    torque = np.empty((keep, ends.shape[0]))
    real_rows(x, n_rigid, ends, k, torque)
    table = np.zeros((roots.shape[0], 9))
    for j in range(roots.shape[0]):
        table[j, 0], table[j, 1], table[j, 2], table[j, 3] = roots[j], mult[j], out[2][j], out[3][j]
        table[j, 4], table[j, 5], table[j, 6], table[j, 7] = out[4][j], out[5][j], out[6][j], out[7][j]
        table[j, 8] = out[8][j]
    return x, torque, om[:max(keep - n_lead, 0)], table, out[9], res, total
