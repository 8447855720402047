"""Damped driver of the lumped TMM kernels: complex roots of det(s^2 M + s C + K) (eq. 4-7).

Continuation from the undamped skeleton (``_undamped_kernels.undamped_result``, called by the
driver first: its roots and station vectors are this kernel's input), Ehrlich-Aberth
corrector on the tree's log-derivative, argument-principle certificate (``winding``), shapes
by inverse iteration (the driver adds the 'mbc' cyclic pairs,
``_cyclic_kernels.cyclic_modes``).
"""
from __future__ import annotations

import math

import numpy as np
from rotortrain.common.numba_cache import njit

from ._compile import BLADE, DSHAFT, GEAR, SHAFT, TOP
from ._cyclic_kernels import blade_roots
from ._search_kernels import aberth_collapsed, aberth_sweep
from ._tree_kernels import EPS, log_derivative, winding


kernel = njit(cache=True, error_model="numpy")   # x/0 gives inf/nan, guarded where it matters
inner = njit(cache=True, error_model="numpy", no_cpython_wrapper=True,
             no_cfunc_wrapper=True)   # called from kernels only: no Python wrapper
NOISE_FLOOR = 1e-12  # damped: a stalled Aberth correction below this is rounding noise
CLUSTER = 1e-11     # damped: approximations closer than this (relative) are one multiple root


@kernel   # (called from Python by tmm.distributed)
def _rigid_vector(tree):
    """Rigid rotation on the stations: tops 1, shafts (massless or with inertia) carry no
    twist, gears scale by n."""
    nf = tree.kind.shape[0]
    x = np.zeros(nf)
    for i in range(nf):
        if tree.kind[i] == TOP:
            x[i] = 1.0
        elif tree.kind[i] == SHAFT or tree.kind[i] == DSHAFT:
            x[i] = x[tree.parent[i]]
        elif tree.kind[i] == GEAR:
            x[i] = tree.n_par[i] * x[tree.parent[i]]
    return x


@inner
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
def damped_modes(tree, damp, n_dof, n_zero, roots, mult, vec0, max_sweeps):
    """Complex roots s (1/s) of det(s^2 M + s C + K), kept with Im s >= 0, and their shapes.

    1. undamped skeleton: all roots (rad/s) with multiplicities and station vectors
       vec0[nf, entries] (``_undamped_kernels.undamped_result`` on the same tree, called
       by the driver: a second entry over the search layers here would have LLVM optimise
       them once more, issue 12 item 5);
    2. continuation predictor: each undamped mode gives m s^2 + c s + k = 0 with its modal
       mass, damping and stiffness (two starting points; a free model with a disk damper
       adds the real root -c/m of the rigid rotation);
    3. corrector: Ehrlich-Aberth iteration (simultaneous Newton with implicit deflation,
       ``_search_kernels.aberth_sweep``) on det D(s) through its log-derivative, the s = 0
       roots of the rigid motion divided out;
    4. approximations closer than CLUSTER (relative) form one multiple root (their mean);
    5. argument principle on a circle around every kept root and around s = 0: the
       winding numbers certify the multiplicities and, summed with the conjugates, the
       degree 2 n_dof (no root missed);
    6. shapes: the driver's, by ``_shape_kernels.eigenvectors`` (block inverse iteration,
       residuals) called per root, compiled once with ``undamped_result`` (a call here
       would have LLVM optimise the shape layer once more, issue 12 item 5).

    Returns (s[k], mult[k], wind[k], radius[k], stats) with stats = [sweeps, converged,
    evaluations, winding_zero, conjugates_ok, total_winding, max_correction].
    """
    nf = tree.kind.shape[0]
    n_app = 2 * n_dof - n_zero
    app = np.zeros(n_app, np.complex128)
    k = 0
    col = 0
    for j in range(roots.shape[0]):
        for q in range(mult[j]):
            x = vec0[:, col].real.copy()
            col += 1
            mm, cc = _modal_coefficients(tree, damp, x)
            # both roots of mm s^2 + cc s + kk to full relative accuracy (the textbook
            # (-cc + sqrt(cc^2 - 4 mm kk)) / 2mm cancels to exactly 0 once cc^2 >> 4 mm kk,
            # e.g. the slow root -k/c of a shaft damper of 1e16 N m s/rad, and the corrector
            # then divided by it); the slow / upper root first
            big, small = blade_roots(mm, cc, roots[j] ** 2 * mm)
            app[k], app[k + 1] = small, big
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
    ld = np.zeros(n_app, np.complex128)
    n_eval = 0
    sweeps = 0
    converged = 0.0
    worst = 0.0
    last = np.full(n_app, np.inf)   # previous relative correction of each approximation
    for sweep in range(max_sweeps):
        sweeps = sweep + 1
        aberth_collapsed(app, done, n_zero)
        for j in range(n_app):
            if not done[j]:
                ld[j] = log_derivative(tree, damp, app[j], z, dz)[0]
                n_eval += 1
        # done at 4 eps, or at the rounding floor of det D: a correction below 1e-12
        # that no longer decreases (Aberth converges cubically; a stalled one is noise,
        # e.g. 8e-15 on a lag-damped rotor, which used to sweep 500 times and read
        # 'not converged' on roots = FEM to 1e-14)
        worst = aberth_sweep(app, ld, done, last, n_zero, 0.0, 4.0 * EPS, NOISE_FLOOR, 1.0)
        if done.all():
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
    stats = np.zeros(7)
    stats[0], stats[1], stats[2], stats[3] = sweeps, converged, n_eval, w_zero
    stats[4] = 1.0 if upper == lower else 0.0
    stats[5], stats[6] = total_wind, max(worst, np.max(last) if n_app else 0.0)
    return s_out, m_out, w_out, r_out, stats
