"""Balance layer of the lumped TMM kernels: shapes of damped roots next to s = 0 (issue 13).

``rigid_defect`` / ``rigid_moment`` measure how much of the rigid rotation x_r a shape carries
(x_r^T (s M + C) x, zero for every eigenvector of a root s != 0 of a free component: angular
momentum balance); ``null_vector`` computes the eigenvector of a simple root by a two-pass
(down and up) impedance sweep that picks, edge by edge, the better-conditioned of the exact
relations at a root, for the slow damper roots whose inverse-iteration shape (``_shape_kernels``)
is mixed with x_r. Driver: :mod:`rotortrain.tmm.slow_shapes`.
"""
from __future__ import annotations

import math

import numpy as np
from rotortrain.common.numba_cache import njit

from ._compile import BLADE, GEAR, SHAFT, TOP
from ._tree_kernels import local_impedance


kernel = njit(cache=True, error_model="numpy")   # x/0 gives inf/nan, guarded where it matters
inner = njit(cache=True, error_model="numpy", no_cpython_wrapper=True,
             no_cfunc_wrapper=True)   # called from kernels only: no Python wrapper
EPS = 2.220446049250313e-16


@inner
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


@inner
def _nonzero(z):
    """z, or a complex 1e-300 where z is exactly 0 (a complex division by 0 raises)."""
    return z if z != 0 else complex(1e-300, 0.0)


@inner
def _through_shaft(tree, damp, i, s, z, e):
    """(kappa z / (kappa + z), its rounding) for an impedance z (rounding e) seen through the
    shaft of station i, kappa = k + s c; infinite rounding (unknown) where the rounding of
    kappa + z reaches half of it (it may be 0)."""
    kap = tree.k_par[i] + s * damp.c_par[i]
    ek = EPS * (tree.k_par[i] + abs(s) * damp.c_par[i])
    d = _nonzero(kap + z)
    term = kap * z / d
    err = abs(z / d) ** 2 * ek + abs(kap / d) ** 2 * e + EPS * abs(term)
    if ek + e >= 0.5 * abs(d):
        err = np.inf
    return term, err


@inner
def _through_blade(tree, i, s, z, e):
    """(-b^2 / z, its rounding) through the blade-hub coupling b = -s^2 m of station i;
    unknown where z is within twice its rounding (a blade pivot that is rounding)."""
    b = -s * s * tree.m_par[i]
    term = -b * b / _nonzero(z)
    err = abs(b / _nonzero(z)) ** 2 * e + EPS * abs(term)
    if e >= 0.5 * abs(z):
        err = np.inf
    return term, err


POLE = 1e-6     # a blade pivot within 1e-6 of its rounding: at its own zero


@inner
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
    zd = np.zeros(nf, np.complex128)
    ed = np.zeros(nf)
    ct = np.zeros(nf, np.complex128)      # term of station i in its parent's zd
    ce = np.zeros(nf)
    for i in range(nf):
        zd[i] = local_impedance(tree, damp, i, s)
        ed[i] = EPS * (tree.k_ground[i] + abs(s) * (damp.c_ground[i] + damp.c_disk[i])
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
            ct[i], ce[i] = _through_shaft(tree, damp, i, s, zd[i], ed[i])
        else:
            ct[i], ce[i] = _through_blade(tree, i, s, zd[i], ed[i])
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
                up[p], eu[p] = _through_shaft(tree, damp, p, s, zr[p], er[p])
            else:
                up[p], eu[p] = _through_blade(tree, p, s, zr[p], er[p])
        base = local_impedance(tree, damp, p, s) + up[p]
        base_e = (EPS * (tree.k_ground[p] + abs(s) * (damp.c_ground[p] + damp.c_disk[p])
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
            ek = EPS * (tree.k_par[i] + abs(s) * damp.c_par[i])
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
