"""Shape layer of the lumped TMM kernels: solves with D(s) on the tree (seed eq. 4-7).

``tree_solve`` (leaf-to-top elimination in impedance form, ``eliminate``, then
back-substitution),
``inverse_iteration`` / ``eigenvectors`` (block inverse iteration x <- D(s)^-1 M x through the
same solve, m independent columns for a root of multiplicity m), ``residual`` (relative
backward error of a mode) and ``real_rows`` (L-infinity rows and shaft torques of real modes).
"""
from __future__ import annotations

import math

import numpy as np
from rotortrain.common.numba_cache import njit

from ._compile import BLADE, DGROUND, DSHAFT, GEAR, SHAFT, TOP
from ._tree_kernels import GUARD, local_impedance
from ._wave_kernels import field_complex, ground_term_complex


kernel = njit(cache=True, error_model="numpy")   # x/0 gives inf/nan, guarded where it matters
inner = njit(cache=True, error_model="numpy", no_cpython_wrapper=True,
             no_cfunc_wrapper=True)   # called from kernels only: no Python wrapper
inlined = njit(cache=True, error_model="numpy", inline="always")   # no tree passed by value
WIDE = 32       # a root of higher multiplicity: one LAPACK QR after the block iteration


@inlined
def impedances(tree, damp, s, z, mag):
    """z[i] <- the impedance of station i alone (N m/rad, ``local_impedance``), mag[i] <- its
    scale k_ground + |s| (c_ground + c_disk) + |s|^2 J (the guards' reference)."""
    for i in range(tree.kind.shape[0]):
        z[i] = local_impedance(tree, damp, i, s)
        mag[i] = (tree.k_ground[i] + abs(s) * (damp.c_ground[i] + damp.c_disk[i])
                  + abs(s) ** 2 * tree.inertia[i])


@inlined
def eliminate(tree, damp, s, z, f, piv, mag):
    """Leaf-to-top elimination of D(s) in impedance form: every station's impedance z[i],
    scale mag[i] and torque f[i] (as the caller set them) condensed onto its parent, piv[i]
    <- the pivot of every station but a gear (a shaft-hung one kappa + Z, a blade and a top
    Z; smaller than GUARD x its scale: GUARD x scale). det D(s) = the product of the pivots.
    The one elimination of ``tree_solve`` and of the flexible-blade characteristic function
    (``_flex_damped_kernels.value``)."""
    for i in range(tree.kind.shape[0] - 1, -1, -1):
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
        elif kd == DSHAFT:
            # e = d sig (pole-free pivot, ``_wave_kernels``): the parent sees
            # kap (c z - kap u sig) / e and the torque kap f / e; theta = (f sig + kap theta_p) / e
            kap, _dk, c, _dc, sg, _ds = field_complex(tree.k_par[i], damp.c_par[i],
                                                      tree.m_par[i], s)
            e = kap * c + z[i] * sg
            if abs(e) < GUARD * abs(kap):
                e = GUARD * abs(kap)
            piv[i] = e
            r = kap * (c * z[i] + s * s * tree.m_par[i] * sg) / e
            z[p] += r
            mag[p] += abs(r)
            f[p] += kap * f[i] / e
        elif kd == DGROUND:
            a = ground_term_complex(tree.k_par[i], damp.c_par[i], tree.m_par[i], s)[0]
            z[p] += a
            mag[p] += abs(a)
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


@inner
def tree_solve(tree, damp, s, b, x, z, f, piv, mag):
    """Solve D(s) x = b on the tree: b torques (N m) on the stations, x angles (rad).

    Leaf-to-top elimination in impedance form (``eliminate``), then back-substitution
    (``back_substitute``). z, f, piv, mag are complex/complex/complex/float work arrays of
    station length; on return z[i] and f[i] hold the condensed impedance and load of the
    subtree of station i.
    """
    nf = tree.kind.shape[0]
    impedances(tree, damp, s, z, mag)
    for i in range(nf):
        f[i] = b[i]
    eliminate(tree, damp, s, z, f, piv, mag)
    back_substitute(tree, damp, s, f, piv, x)


@inlined
def back_substitute(tree, damp, s, f, piv, x):
    """Top-to-leaves angles x (rad) after ``eliminate``: theta_child = (F + kappa
    theta_parent) / d_child, or n theta_parent across a gear."""
    nf = tree.kind.shape[0]
    for i in range(nf):
        kd = tree.kind[i]
        if kd == TOP:
            x[i] = f[i] / piv[i]
        elif kd == SHAFT:
            kap = tree.k_par[i] + s * damp.c_par[i]
            x[i] = (f[i] + kap * x[tree.parent[i]]) / piv[i]
        elif kd == DSHAFT:
            kap, _dk, _c, _dc, sg, _ds = field_complex(tree.k_par[i], damp.c_par[i],
                                                       tree.m_par[i], s)
            x[i] = (f[i] * sg + kap * x[tree.parent[i]]) / piv[i]
        elif kd == DGROUND:
            x[i] = 0.0
        elif kd == BLADE:
            x[i] = (f[i] + s * s * tree.m_par[i] * x[tree.parent[i]]) / piv[i]
        else:
            x[i] = tree.n_par[i] * x[tree.parent[i]]


@inner
def _mass_times(tree, x, b):
    """b = M x on the stations (inertias and the blade-hub couplings -J_xipsi; a shaft with
    inertia J: its static consistent mass (J / 6) [[2, 1], [1, 2]], -dD/dlam at lam = 0)."""
    nf = tree.kind.shape[0]
    for i in range(nf):
        b[i] = tree.inertia[i] * x[i]
    for i in range(nf):
        if tree.kind[i] == BLADE:
            p = tree.parent[i]
            b[i] -= tree.m_par[i] * x[p]
            b[p] -= tree.m_par[i] * x[i]
        elif tree.kind[i] >= DSHAFT:
            p = tree.parent[i]
            jj = tree.m_par[i]
            b[p] += jj / 3.0 * x[p]
            if tree.kind[i] == DSHAFT:
                b[i] += jj / 3.0 * x[i] + jj / 6.0 * x[p]
                b[p] += jj / 6.0 * x[i]


@kernel
def station_weights(tree):
    """Kinetic-energy weights of the stations (kg m^2) for the inner products: the inertia,
    plus half of every shaft with inertia on each of its ends (a DGROUND station: 0)."""
    nf = tree.kind.shape[0]
    w = tree.inertia.copy()
    for i in range(nf):
        if tree.kind[i] >= DSHAFT:
            w[tree.parent[i]] += 0.5 * tree.m_par[i]
            if tree.kind[i] == DSHAFT:
                w[i] += 0.5 * tree.m_par[i]
    return w


@inner
def inverse_iteration(tree, damp, s, m, iters, out, col):
    """m independent eigenvectors at the (possibly multiple) root s into out[:, col:col+m].

    Block inverse iteration x <- D(s)^-1 M x with the tree solve, columns orthonormalised
    in the kinetic-energy inner product sum J conj(x) y after every step (m > WIDE: once,
    after the last step, by ``_orthonormalise_wide``; the columns of one root stay
    independent). For a root of multiplicity m every direction of its eigenspace is
    amplified alike, so the m columns span it; for a simple root one column converges to
    the mode.
    """
    nf = tree.kind.shape[0]
    z = np.zeros(nf, np.complex128)
    f = np.zeros(nf, np.complex128)
    piv = np.zeros(nf, np.complex128)
    mag = np.zeros(nf)
    b = np.zeros(nf, np.complex128)
    x = np.zeros(nf, np.complex128)
    wt = station_weights(tree)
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
        if m > WIDE:
            continue
        for j in range(m):
            for q in range(j):
                dot = 0j
                for i in range(nf):
                    dot += wt[i] * blk[i, q].conjugate() * blk[i, j]
                for i in range(nf):
                    blk[i, j] -= dot * blk[i, q]
            nrm = 0.0
            for i in range(nf):
                nrm += wt[i] * abs(blk[i, j]) ** 2
            nrm = math.sqrt(nrm)
            if nrm > 0.0:
                for i in range(nf):
                    blk[i, j] /= nrm
    if m > WIDE:
        _orthonormalise_wide(wt, blk)
    for j in range(m):
        for i in range(nf):
            out[i, col + j] = blk[i, j]


@inner
def _orthonormalise_wide(wt, blk):
    """blk <- blk R^-1 with sqrt(J) blk = Q R (LAPACK QR): the columns orthonormal in the
    kinetic-energy inner product, as the Gram-Schmidt of ``inverse_iteration``, in O(n m^2)
    BLAS-level work instead of its O(n m^2) scalar loop at every step."""
    nf, m = blk.shape
    w = np.empty((nf, m), np.complex128)
    for i in range(nf):
        r = math.sqrt(wt[i])
        for j in range(m):
            w[i, j] = r * blk[i, j]
    R = np.linalg.qr(w)[1]
    t = blk @ np.linalg.inv(R)
    for i in range(nf):         # element loops, not blk[:, :] = t: a slice assignment from
        for j in range(m):      # an array compiles Numba's formatted shape-mismatch error
            blk[i, j] = t[i, j]  # (str/repr/join, ~3 s cold) into every caller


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
            for q in range(m):          # element loops (see _orthonormalise_wide)
                for i in range(nf):
                    out[i, col + q] = trial[i, q]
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
        loc = local_impedance(tree, damp, i, s)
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
        elif tree.kind[i] >= DSHAFT:
            # dynamic stiffness (kap / sig) [[c, -1], [-1, c]] (``_wave_kernels``)
            p = tree.parent[i]
            kap, _dk, c, _dc, sg, _ds = field_complex(tree.k_par[i], damp.c_par[i],
                                                      tree.m_par[i], s)
            if sg == 0.0:
                sg = complex(1e-300, 0.0)
            a = kap * c / sg
            b = kap / sg
            xi = x[i] if tree.kind[i] == DSHAFT else 0.0
            e[p] += a * x[p] - b * xi
            w[p] += abs(a) * abs(x[p]) + abs(b) * abs(xi)
            if tree.kind[i] == DSHAFT:
                e[i] += a * xi - b * x[p]
                w[i] += abs(a) * abs(xi) + abs(b) * abs(x[p])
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


@inner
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
