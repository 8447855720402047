"""Sensitivity layer of the lumped TMM kernels: forward-mode derivatives (seed eq. 10-14).

``log_derivatives`` carries d/ds and d/dp through the impedance recursion, ``sensitivities``
takes ds/dp = -F_p / F_s by Cauchy's formula around every root, ``cluster_forms`` the
projected forms of a cluster of roots.
"""
from __future__ import annotations

import math

import numpy as np
from rotortrain.common.numba_cache import njit

from ._compile import BLADE, DGROUND, DSHAFT, GEAR, SHAFT
from ._cyclic_kernels import pair_partials
from ._tree_kernels import GUARD, local_impedance
from ._wave_kernels import field_tangent


kernel = njit(cache=True, error_model="numpy")   # x/0 gives inf/nan, guarded where it matters
inner = njit(cache=True, error_model="numpy", no_cpython_wrapper=True,
             no_cfunc_wrapper=True)   # called from kernels only: no Python wrapper
# tangent stack D[f, key, station], f = the fields below (d field / dp)
T_KPAR, T_NPAR, T_J, T_KG, T_M, T_CPAR, T_CD, T_CG = 0, 1, 2, 3, 4, 5, 6, 7
MEAN_POINTS = 16


@kernel
def log_derivatives(tree, damp, D, key, s, z, zs, zp):
    """(d/ds log det D(s, p), d/dp log det D(s, p)) for the parameter ``key``.

    The pivots of the leaf-to-top elimination carry two tangents, d/ds and d/dp (forward
    mode through the same recursion as ``log_derivative``); log det = sum of log pivots.
    """
    nf = tree.kind.shape[0]
    for i in range(nf):
        z[i] = local_impedance(tree, damp, i, s)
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
        elif kd >= DSHAFT:       # shaft with inertia: its factor f, the pole-free pivot e
            #                      (DSHAFT) or sig (DGROUND), and what it passes up
            f, f_s, f_p, q, q_s, q_p = field_tangent(
                kd == DGROUND, tree.k_par[i], damp.c_par[i], tree.m_par[i], s, z[i], zs[i],
                zp[i], D[T_KPAR, key, i], D[T_CPAR, key, i], D[T_M, key, i])
            lds += f_s / f
            ldp += f_p / f
            z[p] += q
            zs[p] += q_s
            zp[p] += q_p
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


@inner
def _bilinear(tree, damp, D, key, s, x, y, what):
    """x^T A y over the stations (bilinear, no conjugate) with A = D(s) (what 0), dD/ds
    (what 1) or dD/dp at fixed station angles (what 2; the gear part is added apart)."""
    nf = tree.kind.shape[0]
    tot = 0j
    for i in range(nf):
        if what == 0:
            loc = local_impedance(tree, damp, i, s)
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
            fs, fp = pair_partials(cyc[row_cyc[j]], dcyc[key, row_cyc[j]], s_cyc[j])
            out_c[j, key] = -fp / fs
    return out, out_c
