"""Load layer of the lumped TMM kernels: the forced response D(s) X = F over a grid of s.

The tree recursion with a load term: every subtree passes to its attachment its dynamic
stiffness z (N m/rad) and the torque f (N m) its loads put there (``_shape_kernels.eliminate``:
f_parent += n f across a gear, kappa f / d across a shaft, kappa f / e across a shaft with
inertia, -(-s^2 J_xipsi) f / d from a rigid blade); the root is solved and the angles are
back-substituted (``_shape_kernels.eliminate``, ``back_substitute``: the steps of
``tree_solve``). No matrix is formed.

``forced`` does this at every s of a grid (a ``prange`` over chunks of the grid: each point is
independent) and returns, at the selected stations, the angle X_i (rad) and the torque the
link above the station exerts on it, tau_i = z_i X_i - f_i (N m; z_i, f_i the condensed
subtree values: pole-free, massless shaft kappa (X_parent - X_i)); at a shaft with inertia
(DSHAFT) also its torque at the parent end, -c tau_i - s^2 J sig X_i (the transfer matrix
[[c, sig / kappa], [-kappa u sig, c]] of ``_wave_kernels``, entire in u); at a shaft with
inertia to a disk at rest (DGROUND, angle 0) its torques at the disk at rest, kappa X_p / sig,
and at the parent, -kappa c X_p / sig.
"""
from __future__ import annotations

import numpy as np
from numba import prange

from rotortrain.common.numba_cache import njit

from ._compile import DGROUND, DSHAFT
from ._shape_kernels import back_substitute, eliminate, impedances
from ._tree_kernels import count_real, unpack
from ._wave_kernels import field_complex

CHUNKS = 64         # grid chunks of the prange (each allocates its work arrays once)


inner = njit(cache=True, error_model="numpy", no_cpython_wrapper=True,
             no_cfunc_wrapper=True)   # called from kernels only: no Python wrapper


@njit(cache=True, parallel=True, error_model="numpy")
def forced(ints, flts, s, b, bl, cl, hubs, zh, bh, sel, x_out, tau_out, tp_out):
    """D(s_j) X = b + sum_p cl[j, p] bl[p] at every s_j (1/s, complex) on the tree of the packed rows ``ints`` /
    ``flts`` (``_compile.Compiled``); b [nf] complex station torques (N m), plus the
frequency-dependent load shapes bl [p, nf] (N m per unit) times cl [len(s), p] (p = 0:
none; the self-equilibrating rigid-body load of ``tmm.response``); frequency-dependent
    hub elements (flexible blades): zh[j, r] (N m/rad) added to the impedance and bh[j, r]
    (N m) to the load of station hubs[r] at s_j (hubs empty: none). Writes, at the
    stations ``sel`` [q]: x_out[j, k] the angle (rad), tau_out[j, k] the torque of the link
    above on the station (N m), tp_out[j, k] the parent-end torque of a shaft with inertia
    (see the module docstring; 0 at other stations). The grid points run on the Numba
    threads, in ``CHUNKS`` interleaved chunks."""
    chunks = min(s.shape[0], CHUNKS)
    for c in prange(chunks):
        _chunk(ints, flts, s, b, bl, cl, hubs, zh, bh, sel, x_out, tau_out, tp_out, c,
               chunks)


@inner
def _chunk(ints, flts, s, b, bl, cl, hubs, zh, bh, sel, x_out, tau_out, tp_out, first,
           step):
    """``forced`` at the points first, first + step, ... (one set of work arrays)."""
    tree, damp = unpack(ints, flts)
    nf = ints.shape[1]
    q = sel.shape[0]
    z = np.zeros(nf, np.complex128)
    f = np.zeros(nf, np.complex128)
    piv = np.zeros(nf, np.complex128)
    mag = np.zeros(nf)
    x = np.zeros(nf, np.complex128)
    for j in range(first, s.shape[0], step):
        sj = s[j]
        impedances(tree, damp, sj, z, mag)
        for i in range(nf):
            f[i] = b[i]
        for p in range(bl.shape[0]):
            for i in range(nf):
                f[i] += cl[j, p] * bl[p, i]
        for r in range(hubs.shape[0]):
            z[hubs[r]] += zh[j, r]
            mag[hubs[r]] += abs(zh[j, r])
            f[hubs[r]] += bh[j, r]
        eliminate(tree, damp, sj, z, f, piv, mag)
        back_substitute(tree, damp, sj, f, piv, x)
        for k in range(q):
            i = sel[k]
            kd = tree.kind[i]
            x_out[j, k] = x[i]
            tau_out[j, k] = z[i] * x[i] - f[i]
            tp_out[j, k] = 0.0
            if kd == DSHAFT or kd == DGROUND:
                kap, _dk, cu, _dc, sg, _ds = field_complex(tree.k_par[i], damp.c_par[i],
                                                           tree.m_par[i], sj)
                if kd == DSHAFT:
                    tp_out[j, k] = -cu * tau_out[j, k] - sj * sj * tree.m_par[i] * sg * x[i]
                else:
                    if sg == 0.0:
                        sg = complex(1e-300, 0.0)
                    xp = x[tree.parent[i]]
                    tau_out[j, k] = kap * xp / sg
                    tp_out[j, k] = -kap * cu * xp / sg


@njit(cache=True, parallel=True, error_model="numpy")
def counts(ints, flts, lams, out):
    """out[j] <- the number of eigenvalues of the undamped tree below lams[j] (rad^2/s^2):
    the Sturm / Wittrick-Williams count of ``_tree_kernels.count_real``, in parallel."""
    chunks = min(lams.shape[0], CHUNKS)
    for c in prange(chunks):
        _count_chunk(ints, flts, lams, out, c, chunks)


@inner
def _count_chunk(ints, flts, lams, out, first, step):
    tree, _damp = unpack(ints, flts)
    acc = np.zeros(ints.shape[1])
    tops = np.zeros(tree.tops.shape[0])
    for j in range(first, lams.shape[0], step):
        out[j] = count_real(tree, lams[j], acc, tops)[0]
