"""Shape layer of the lumped TMM kernels: solves with D(s) on the tree (seed eq. 4-7).

``tree_solve`` (leaf-to-top elimination in impedance form, then back-substitution),
``inverse_iteration`` / ``eigenvectors`` (block inverse iteration x <- D(s)^-1 M x through the
same solve, m independent columns for a root of multiplicity m), ``residual`` (relative
backward error of a mode) and ``real_rows`` (L-infinity rows and shaft torques of real modes).
"""
from __future__ import annotations

import math

import numpy as np
from rotortrain.common.numba_cache import njit

from ._compile import BLADE, GEAR, SHAFT, TOP
from ._tree_kernels import GUARD, local_impedance


kernel = njit(cache=True, error_model="numpy")   # x/0 gives inf/nan, guarded where it matters
WIDE = 32       # a root of higher multiplicity: one LAPACK QR after the block iteration


@kernel
def tree_solve(tree, damp, s, b, x, z, f, piv, mag):
    """Solve D(s) x = b on the tree: b torques (N m) on the stations, x angles (rad).

    Leaf-to-top elimination in impedance form, then back-substitution top-to-leaves
    (theta_child = (F + kappa theta_parent) / d_child, or n theta_parent across a gear).
    z, f, piv, mag are complex/complex/complex/float work arrays of station length.
    """
    nf = tree.kind.shape[0]
    for i in range(nf):
        z[i] = local_impedance(tree, damp, i, s)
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
    if m > WIDE:
        _orthonormalise_wide(tree, blk)
    for j in range(m):
        for i in range(nf):
            out[i, col + j] = blk[i, j]


@kernel
def _orthonormalise_wide(tree, blk):
    """blk <- blk R^-1 with sqrt(J) blk = Q R (LAPACK QR): the columns orthonormal in the
    kinetic-energy inner product, as the Gram-Schmidt of ``inverse_iteration``, in O(n m^2)
    BLAS-level work instead of its O(n m^2) scalar loop at every step."""
    nf, m = blk.shape
    w = np.empty((nf, m), np.complex128)
    for i in range(nf):
        r = math.sqrt(tree.inertia[i])
        for j in range(m):
            w[i, j] = r * blk[i, j]
    R = np.linalg.qr(w)[1]
    blk[:, :] = blk @ np.linalg.inv(R)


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
def _rigid_parts(tree, damp, s, x, q, w, free):
    """Per free component c: q[c] = x_r^T (s M + C) x, w[c] the sum of |terms|, free[c]."""
    nf = tree.kind.shape[0]
    xr = np.zeros(nf)
    for c in range(q.shape[0]):
        q[c] = 0.0
        w[c] = 0.0
        free[c] = True
    for i in range(nf):
        kd = tree.kind[i]
        c = tree.comp[i]
        if kd == TOP:
            xr[i] = 1.0
        elif kd == SHAFT:
            xr[i] = xr[tree.parent[i]]
        elif kd == GEAR:
            xr[i] = tree.n_par[i] * xr[tree.parent[i]]
        if kd != BLADE:
            if tree.k_ground[i] != 0.0:
                free[c] = False
            q[c] += xr[i] * (s * tree.inertia[i] + damp.c_ground[i] + damp.c_disk[i]) * x[i]
            w[c] += abs(xr[i]) * (abs(s) * tree.inertia[i] + damp.c_ground[i]
                                  + damp.c_disk[i]) * abs(x[i])
        else:
            t = -s * tree.m_par[i] * xr[tree.parent[i]] * x[i]
            q[c] += t
            w[c] += abs(t)


@kernel
def rigid_defect(tree, damp, s, x):
    """Largest relative defect |x_r^T (s M + C) x| / sum |terms| over the free components.

    x_r is a component's rigid rotation (1 at its top, n across a gear, 0 on the blade
    coordinates, which are lag angles relative to the hub). For a root s != 0 of a free
    component (no ground spring on its disks) x_r^T D(s) x = s x_r^T (s M + C) x = 0
    exactly (K x_r = 0), so an eigenvector carries no part of the rigid rotation in this
    sense (angular momentum balance). A shape mixed with x_r reads O(1) here even when its
    residual is round-off: next to s = 0, where D(s) x_r = s^2 M x_r is below the rounding of
    the stiffness terms, inverse iteration cannot tell x_r from the mode (a slow damper root
    s ~ -k/c). Components with a ground spring count 0 (no rigid rotation), and so does a
    component whose entries are all below 1e-12 of the shape's largest (it carries none of
    the mode: e.g. the 'mbc' cyclic coordinates' own modes).
    """
    nc = tree.tops.shape[0]
    q = np.zeros(nc, np.complex128)
    w = np.zeros(nc)
    free = np.ones(nc, np.bool_)
    _rigid_parts(tree, damp, s, x, q, w, free)
    big = np.zeros(nc)          # a component carrying no part of the shape is not judged
    top = 0.0
    for i in range(x.shape[0]):
        big[tree.comp[i]] = max(big[tree.comp[i]], abs(x[i]))
        top = max(top, abs(x[i]))
    worst = 0.0
    for c in range(nc):
        if free[c] and w[c] > 0.0 and big[c] > 1e-12 * top:
            worst = max(worst, abs(q[c]) / w[c])
    return worst


@kernel
def rigid_moment(tree, damp, s, x):
    """x_r^T (s M + C) x of the first free component (0 if none): the linear form whose
    zero ``rigid_defect`` measures, to take the rigid rotation out of a block of shapes."""
    nc = tree.tops.shape[0]
    q = np.zeros(nc, np.complex128)
    w = np.zeros(nc)
    free = np.ones(nc, np.bool_)
    _rigid_parts(tree, damp, s, x, q, w, free)
    for c in range(nc):
        if free[c]:
            return q[c]
    return 0j


@kernel
def _nonzero(z):
    """z, or a complex 1e-300 where z is exactly 0 (a complex division by 0 raises)."""
    return z if z != 0 else complex(1e-300, 0.0)


POLE = 1e-6     # a blade pivot within 1e-6 of its rounding: at its own zero


@kernel
def _pole_blades(tree, damp, s, p, nch, kids, ct, zd, up_p, pole, done, x):
    """Angles of the blades of hub p that sit at their own pivot's zero (two or more):
    their mutual ratios from their rows (theta_c proportional to -b_c / zd_c, exact ratios
    for identical blades, whose zd are the same rounding), their common amplitude from the
    hub's balance zr theta_p + sum b_c theta_c = 0, zr the hub without them."""
    zr = local_impedance(tree, damp, p, s) + up_p
    big = 0.0
    for j in range(nch[p], nch[p + 1]):
        c = kids[j]
        if not pole[c]:
            zr += ct[c]
        else:
            big = max(big, abs(s * s * tree.m_par[c] / _nonzero(zd[c])))
    if not big > 0.0 or not math.isfinite(big):
        big = 1.0
    tot = 0j
    for j in range(nch[p], nch[p + 1]):
        c = kids[j]
        if pole[c]:
            b = -s * s * tree.m_par[c]
            x[c] = (-b / _nonzero(zd[c])) / big
            tot += b * x[c]
    alpha = -zr * x[p] / _nonzero(tot)
    for j in range(nch[p], nch[p + 1]):
        c = kids[j]
        if pole[c]:
            x[c] *= alpha
            done[c] = True


@kernel
def null_vector(tree, damp, s, x):
    """An eigenvector x at the simple root s by a two-pass (down and up) impedance sweep.

    Down: zd[i], the impedance of the subtree of station i seen at i (its own station and
    its children, as ``tree_solve`` eliminates them), with an absolute rounding estimate.
    Up: zr[i], the impedance at the parent of i of everything but the subtree of i (sums of
    the siblings' terms, never a difference). Then from the top (angle 1) each station's
    angle follows from its parent's by whichever of two exact relations at a root is better
    conditioned: the child's row (theta_i = kappa theta_p / (kappa + zd_i) through a shaft,
    -b theta_p / zd_i through a blade coupling b = -s^2 m), the parent's row with the rest of
    the tree (theta_p = kappa theta_i / (kappa + zr_i); zr_i theta_p + b theta_i = 0 through
    a blade) or, through a shaft, the sum of both rows (zr_i theta_p + zd_i theta_i = 0: no
    kappa). The child's row fails where the subtree is at its own root or kappa = k + s c is
    cancellation (a damper-locked shaft at its slow root s ~ -k/c), the parent's where the
    rest is at its root, the sum where either side is. Of the components, the one whose top
    impedance is nearest zero relative to its rounding carries the mode (the others 0).
    """
    nf = tree.kind.shape[0]
    eps = 2.220446049250313e-16
    zd = np.zeros(nf, np.complex128)
    ed = np.zeros(nf)
    ct = np.zeros(nf, np.complex128)      # term of station i in its parent's zd
    ce = np.zeros(nf)
    for i in range(nf):
        zd[i] = local_impedance(tree, damp, i, s)
        ed[i] = eps * (tree.k_ground[i] + abs(s) * (damp.c_ground[i] + damp.c_disk[i])
                       + abs(s) ** 2 * tree.inertia[i])
    for i in range(nf - 1, -1, -1):
        kd = tree.kind[i]
        if kd == TOP:
            continue
        if kd == GEAR:
            n2 = tree.n_par[i] ** 2
            ct[i] = n2 * zd[i]
            ce[i] = n2 * ed[i]
        elif kd == SHAFT:
            kap = tree.k_par[i] + s * damp.c_par[i]
            ek = eps * (tree.k_par[i] + abs(s) * damp.c_par[i])
            d = _nonzero(kap + zd[i])
            ct[i] = kap * zd[i] / d
            ce[i] = (abs(zd[i] / d) ** 2 * ek + abs(kap / d) ** 2 * ed[i]
                     + eps * abs(ct[i]))
            if ek + ed[i] >= 0.5 * abs(d):      # d may be 0: the term is unknown
                ce[i] = np.inf
        else:
            b = -s * s * tree.m_par[i]
            ct[i] = -b * b / _nonzero(zd[i])
            ce[i] = abs(b / _nonzero(zd[i])) ** 2 * ed[i] + eps * abs(ct[i])
            if ed[i] >= 0.5 * abs(zd[i]):       # the blade pivot is rounding: unknown
                ce[i] = np.inf
        p = tree.parent[i]
        zd[p] += ct[i]
        ed[p] += ce[i]
    # children of every station in CSR form (index order), for the sibling sums
    nch = np.zeros(nf + 1, np.int64)
    for i in range(nf):
        if tree.kind[i] != TOP:
            nch[tree.parent[i] + 1] += 1
    for i in range(nf):
        nch[i + 1] += nch[i]
    kids = np.zeros(max(nch[nf], 1), np.int64)
    fill = nch[:nf].copy()
    for i in range(nf):
        if tree.kind[i] != TOP:
            p = tree.parent[i]
            kids[fill[p]] = i
            fill[p] += 1
    up = np.zeros(nf, np.complex128)      # the rest of the tree seen at station i
    eu = np.zeros(nf)
    zr = np.zeros(nf, np.complex128)
    er = np.zeros(nf)
    pre = np.zeros(max(nch[nf], 1) + 1, np.complex128)
    pre_e = np.zeros(max(nch[nf], 1) + 1)
    for p in range(nf):
        a, e = nch[p], nch[p + 1]
        if p > 0 and tree.kind[p] != TOP:    # up[p] from zr[p] (set when its parent ran)
            kd = tree.kind[p]
            if kd == GEAR:
                n2 = tree.n_par[p] ** 2
                up[p] = zr[p] / n2
                eu[p] = er[p] / n2
            elif kd == SHAFT:
                kap = tree.k_par[p] + s * damp.c_par[p]
                ek = eps * (tree.k_par[p] + abs(s) * damp.c_par[p])
                d = _nonzero(kap + zr[p])
                up[p] = kap * zr[p] / d
                eu[p] = (abs(zr[p] / d) ** 2 * ek + abs(kap / d) ** 2 * er[p]
                         + eps * abs(up[p]))
                if ek + er[p] >= 0.5 * abs(d):
                    eu[p] = np.inf
            else:
                b = -s * s * tree.m_par[p]
                up[p] = -b * b / _nonzero(zr[p])
                eu[p] = abs(b / _nonzero(zr[p])) ** 2 * er[p] + eps * abs(up[p])
                if er[p] >= 0.5 * abs(zr[p]):
                    eu[p] = np.inf
        base = local_impedance(tree, damp, p, s) + up[p]
        base_e = (eps * (tree.k_ground[p] + abs(s) * (damp.c_ground[p] + damp.c_disk[p])
                         + abs(s) ** 2 * tree.inertia[p]) + eu[p])
        tot = 0j
        tot_e = 0.0
        for j in range(a, e):       # prefix sums of the children's terms
            pre[j - a] = tot
            pre_e[j - a] = tot_e
            tot += ct[kids[j]]
            tot_e += ce[kids[j]]
        suf = 0j
        suf_e = 0.0
        for j in range(e - 1, a - 1, -1):
            c = kids[j]
            zr[c] = base + pre[j - a] + suf
            er[c] = base_e + pre_e[j - a] + suf_e
            suf += ct[c]
            suf_e += ce[c]
    best = -1
    best_q = np.inf
    for t in range(tree.tops.shape[0]):
        top = tree.tops[t]
        qv = abs(zd[top]) / ed[top] if ed[top] > 0.0 else np.inf
        if qv < best_q or best < 0:
            best_q = qv
            best = t
    # blades at their own pivot's zero (err of the child's row > POLE), two or more on one
    # hub (identical blades, each locked by its damper): their common hub balance sets them
    pole = np.zeros(nf, np.bool_)
    npole = np.zeros(nf, np.int64)
    for i in range(nf):
        if tree.kind[i] == BLADE and ed[i] > POLE * abs(zd[i]):
            pole[i] = True
            npole[tree.parent[i]] += 1
    done = np.zeros(nf, np.bool_)
    for i in range(nf):
        kd = tree.kind[i]
        if tree.comp[i] != best:
            x[i] = 0.0
            continue
        if kd == TOP:
            x[i] = 1.0
            continue
        p = tree.parent[i]
        if kd == BLADE and pole[i] and npole[p] > 1:
            if not done[i]:
                _pole_blades(tree, damp, s, p, nch, kids, ct, zd, up[p], pole, done, x)
            continue
        if kd == GEAR:
            x[i] = tree.n_par[i] * x[p]
        elif kd == SHAFT:
            kap = tree.k_par[i] + s * damp.c_par[i]
            ek = eps * (tree.k_par[i] + abs(s) * damp.c_par[i])
            d = _nonzero(kap + zd[i])
            dr = _nonzero(kap + zr[i])
            err_child = ek / abs(kap) + (ek + ed[i]) / abs(d)
            err_sum = er[i] / abs(zr[i]) + ed[i] / abs(zd[i])
            err_parent = ek / abs(kap) + (ek + er[i]) / abs(dr)
            if err_child <= min(err_sum, err_parent) or not min(err_sum, err_parent) < np.inf:
                x[i] = kap * x[p] / d
            elif err_sum <= err_parent:
                x[i] = -zr[i] * x[p] / _nonzero(zd[i])
            else:
                x[i] = dr * x[p] / _nonzero(kap)
        else:
            b = -s * s * tree.m_par[i]
            err_child = ed[i] / abs(zd[i])
            err_parent = er[i] / abs(zr[i])
            if err_child <= err_parent or not err_parent < np.inf:
                x[i] = -b * x[p] / _nonzero(zd[i])
            else:
                x[i] = -zr[i] * x[p] / _nonzero(b)
        if not (math.isfinite(x[i].real) and math.isfinite(x[i].imag)):
            x[i] = 0.0
