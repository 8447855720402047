"""Numba kernels of the drive-train tree with flexible blades (seed eq. 51 on the hubs).

The drive train is the lumped FlatTree of :mod:`rotortrain.tmm._compile` compiled *without*
its rotors; every flexible rotor r adds, at the trial lam = omega^2, ``wz[r] Z_r(lam)`` to
the diagonal of its hub station (Z_r: one blade's condensed term of K - lam M on the hub
angle, rigid int m x^2 inertia included, :func:`rotortrain.tmm._blade_algebra.eliminate`)
and ``wc[r] N_c,r(lam)`` clamped-blade eigenvalues to the count (the J0 of
Wittrick-Williams for the condensed blade DOFs: 1 x for 'collective', N_b x for 'blades').
A rotor on a hub at rest (``hubs[r] < 0``) only adds its count.

Blade r's integration steps are ``xa[lo:hi]`` etc. with lo, hi = ``seg[r]``, ``seg[r + 1]``.
"""
from __future__ import annotations

import math

import numpy as np
from rotortrain.common.numba_cache import njit

from ._blade_algebra import NSLOTS, eliminate
from ._blade_kernels import sweep
from ._compile import DGROUND, DSHAFT
from ._tree_kernels import shaft_j0, station_pivot
from ._wave_kernels import field_real

kernel = njit(cache=True, error_model="numpy")
inner = njit(cache=True, error_model="numpy", no_cpython_wrapper=True,
             no_cfunc_wrapper=True)   # called from kernels only: no Python wrapper


@inner
def tree_count(lam, tree, acc):
    """(negative pivots, log|det|) of the drive-train tree's dynamic stiffness at lam
    (rad^2/s^2), eliminated leaf first by :func:`rotortrain.tmm._tree_kernels.station_pivot`
    (gears as constraints); acc (nf) holds the terms already on each station's diagonal
    (blade impedances, N m/rad) and is consumed. A shaft with inertia (kinds DSHAFT /
    DGROUND) adds its Wittrick-Williams J0 (``shaft_j0``, as ``count_real``); logdet is then
    that of the pole-free pivots (e = d sig; a DGROUND adds log|sig|), an entire function
    of sign (-1)^N."""
    n_all = 0
    logdet = 0.0
    for i in range(tree.kind.shape[0] - 1, -1, -1):
        d, pivot = station_pivot(tree, i, lam, acc)
        if tree.kind[i] >= DSHAFT:
            n_all += shaft_j0(tree, i, lam)
            if tree.kind[i] == DGROUND:     # its determinant factor sig: the product entire
                sg = field_real(tree.k_par[i], tree.m_par[i], lam)[3]
                logdet += math.log(abs(sg)) if sg != 0.0 else -math.inf
        if pivot:
            if d < 0.0:
                n_all += 1
            logdet += math.log(abs(d)) if d != 0.0 else -math.inf
    return n_all, logdet


@kernel
def blade_terms(lam, hubs, seg, xa, h, m, ei, pc, om2, roots, kroots, order, rtips, z_out):
    """z_out[r] = Z_r(lam) (0 on a hub at rest); returns the clamped counts (int64[nr]):
    on a free hub those of the same tip-to-root elimination as Z
    (:func:`rotortrain.tmm._blade_algebra.eliminate`: its poles and the count's jumps
    coincide to the last bit), on a hub at rest the forward sweep's."""
    nr = hubs.shape[0]
    nc = np.zeros(nr, np.int64)
    dummy = np.empty((1, 2, 2))
    w = np.zeros((NSLOTS, 4, 4))
    for r in range(nr):
        lo = seg[r]
        hi = seg[r + 1]
        if hubs[r] >= 0:
            z, _, n, _, _ = eliminate(lam, kroots[r], xa[lo:hi], h[lo:hi], m[lo:hi],
                                      ei[lo:hi], pc[lo:hi], om2, roots[r], order, w, dummy)
            z_out[r] = z
            nc[r] = n
        else:
            n, _, _ = sweep(lam, xa[lo:hi], h[lo:hi], m[lo:hi], ei[lo:hi], pc[lo:hi], om2, 1.0,
                            roots[r], kroots[r], order, rtips[r], dummy)
            z_out[r] = 0.0
            nc[r] = n
    return nc


@kernel
def flex_count(lam, tree, hubs, wz, wc, seg, xa, h, m, ei, pc, om2, roots, kroots, order,
               rtips, acc, z_blade):
    """Eigenvalues of the coupled system below lam: tree pivots + clamped-blade counts.

    acc (nf) is work, z_blade[r] receives one blade's Z_r. Returns (N, N_clamped_blades)."""
    nc = blade_terms(lam, hubs, seg, xa, h, m, ei, pc, om2, roots, kroots, order, rtips,
                     z_blade)
    n_blade = 0
    for i in range(tree.kind.shape[0]):
        acc[i] = 0.0
    for r in range(hubs.shape[0]):
        n_blade += wc[r] * nc[r]
        if hubs[r] >= 0:
            acc[hubs[r]] += wz[r] * z_blade[r]
    n_tree, _ = tree_count(lam, tree, acc)
    return n_tree + n_blade, n_blade


@kernel
def bisect_roots(want, lam_lo, lam_hi, rtol, atol, tree, hubs, wz, wc, seg, xa, h, m, ei, pc,
                 om2, roots, kroots, order, rtips):
    """Eigenvalues lam in (lam_lo, lam_hi] by bisection on the certified count N(lam).

    Requires N(lam_lo) = 0. Every eigenvalue below the ``want``-th is bracketed to
    |hi - lo| <= rtol |lam| + atol; a bracket whose count jumps by k > 1 is a root of
    multiplicity k (or a cluster closer than the tolerance). Returns
    (lo, hi, jump, n_blade_lo, n_blade_hi, evaluations): one row per distinct root."""
    nf = tree.kind.shape[0]
    acc = np.zeros(nf)
    zb = np.zeros(hubs.shape[0])
    out_lo = np.zeros(want)
    out_hi = np.zeros(want)
    jump = np.zeros(want, np.int64)
    nb_lo = np.zeros(want, np.int64)
    nb_hi = np.zeros(want, np.int64)
    n_hi, b_hi = flex_count(lam_hi, tree, hubs, wz, wc, seg, xa, h, m, ei, pc, om2, roots,
                            kroots, order, rtips, acc, zb)
    n_lo, b_lo = flex_count(lam_lo, tree, hubs, wz, wc, seg, xa, h, m, ei, pc, om2, roots,
                            kroots, order, rtips, acc, zb)
    evals = 2
    found = 0
    # stack of brackets (lo, hi, N(lo), N(hi), Nb(lo), Nb(hi)), lowest on top
    st_lo = [lam_lo]
    st_hi = [lam_hi]
    st_nlo = [n_lo]
    st_nhi = [n_hi]
    st_blo = [b_lo]
    st_bhi = [b_hi]
    while len(st_lo) > 0 and found < want:
        a = st_lo.pop()
        b = st_hi.pop()
        na = st_nlo.pop()
        nb = st_nhi.pop()
        ba = st_blo.pop()
        bb = st_bhi.pop()
        if nb == na or na >= want:
            continue
        if b - a <= rtol * max(abs(a), abs(b)) + atol:
            out_lo[found] = a
            out_hi[found] = b
            jump[found] = nb - na
            nb_lo[found] = ba
            nb_hi[found] = bb
            found += 1
            continue
        if a > 0.0 and b > 4.0 * a:
            c = np.sqrt(a * b)
        else:
            c = 0.5 * (a + b)
        nc, bc = flex_count(c, tree, hubs, wz, wc, seg, xa, h, m, ei, pc, om2, roots, kroots,
                            order, rtips, acc, zb)
        evals += 1
        # upper half first so that the lower half is popped next
        st_lo.append(c)
        st_hi.append(b)
        st_nlo.append(nc)
        st_nhi.append(nb)
        st_blo.append(bc)
        st_bhi.append(bb)
        st_lo.append(a)
        st_hi.append(c)
        st_nlo.append(na)
        st_nhi.append(nc)
        st_blo.append(ba)
        st_bhi.append(bc)
    return (out_lo[:found], out_hi[:found], jump[:found], nb_lo[:found], nb_hi[:found], evals)
