"""Numba kernel of the flexible-blade TMM sensitivities: the mode's full blade state along
the span, from the Riccati transfer chain of :mod:`rotortrain.tmm._blade_algebra`.

Same flat step arrays and state as there: (V, theta, M, Q) with u = (V, theta),
g = (-Q, M), and the blade measured in the absolute in-plane deflection W = x psi + V,
which satisfies the homogeneous eq. 51 (see ``_blade_kernels.hub_impedance``). The root
conditions are affine in the hub angle psi:

    hingeless: u_0 = psi (e, 1), g_0 = c;
    hinged:    u_0 = (e psi, theta_0), g_0 = (g_00, k (theta_0 - psi)), c = (theta_0, g_00).

A root-to-tip Riccati sweep keeps the affine relation g_k = R_k u_k + f_k psi of the part
[root, x_k] (R as in ``sweep``; f_{k+1} = (D - R_{k+1} B) f_k = S_k^-T f_k, symplectic, so it
decays where S grows). At the free tip g_N = 0: a mode that turns the hub (psi = 1) has
u_N = -R_N^-1 f_N; a mode with the hub at rest (psi = 0) has u_N the null vector of R_N.
Back-substitution u_k = S_k^-1 (u_{k+1} - B_k f_k psi) (S_k = A_k + B_k R_k) is the stable
direction; inside each step the state is carried from the step start over a sub-step by the
same Magnus transfer (``_blade_algebra.magnus_step`` on a one-step array). Every function is
``@njit(cache=True)`` nopython.
"""
from __future__ import annotations

import numpy as np
from rotortrain.common.numba_cache import njit

from ._blade_algebra import (HINGELESS, NSLOTS, add2, blocks, get2, inv2, magnus_step, mm2,
                             mv2, put2, sym2)

kernel = njit(cache=True, error_model="numpy")
inner = njit(cache=True, error_model="numpy", no_cpython_wrapper=True,
             no_cfunc_wrapper=True)   # called from kernels only: no Python wrapper


@inner
def _vadd(a, b):
    return (a[0] + b[0], a[1] + b[1])


@inner
def _vsub(a, b):
    return (a[0] - b[0], a[1] - b[1])


@inner
def _vscale(a, c):
    return (a[0] * c, a[1] * c)


@inner
def _root_maps(a, b, c, d, root, kroot, e):
    """(W, w, Z, z): u_1 = W c + w psi, g_1 = Z c + z psi after step 0, and the root maps
    (U, u_psi, G, g_psi): u_0 = U c + u_psi psi, g_0 = G c + g_psi psi (2x2 and 2-vector
    tuples)."""
    if root == HINGELESS:
        U = (0.0, 0.0, 0.0, 0.0)
        G = (1.0, 0.0, 0.0, 1.0)
        up = (e, 1.0)
        gp = (0.0, 0.0)
    else:
        U = (0.0, 0.0, 1.0, 0.0)
        G = (0.0, 1.0, kroot, 0.0)
        up = (e, 0.0)
        gp = (0.0, -kroot)
    W = add2(mm2(a, U), mm2(b, G))
    Z = add2(mm2(c, U), mm2(d, G))
    w = _vadd(mv2(a, up), mv2(b, gp))
    z = _vadd(mv2(c, up), mv2(d, gp))
    return W, w, Z, z, U, up, G, gp


@inner
def _physical(u, g):
    """(V, theta, M, Q) from (u, g) = (V, theta, -Q, M)."""
    y = np.empty(4)
    y[0] = u[0]
    y[1] = u[1]
    y[2] = g[1]
    y[3] = -g[0]
    return y


@kernel
def blade_state(lam, psi, xa, h, m, ei, pc, om2, root, kroot, order, rtip, tq):
    """State of the RELATIVE deflection V (V = W - x psi) of one lag blade in the mode at
    lam (rad^2/s^2): psi = 1 (hub-coupled mode, per unit hub angle) or 0 (hub at rest,
    scale arbitrary). tq: points t in [0, 1] of every step. Returns (ys, y0): ys (nsteps,
    len(tq), 4) = (V, V', M = EI V'', Q) at x = xa + t h, and y0 (4) the root state."""
    ns = xa.shape[0]
    nq = tq.shape[0]
    Rs = np.zeros((ns + 1, 2, 2))
    fs = np.zeros((ns + 1, 2))
    Ss = np.zeros((ns, 2, 2))
    Bs = np.zeros((ns, 2, 2))
    e = xa[0]
    ws = np.zeros((NSLOTS, 4, 4))
    j0 = np.int64(0)       # an int64, not the literal 0 (which Numba compiles apart)
    a, b, c, d = blocks(magnus_step(j0, lam, xa, h, m, ei, pc, om2, 1.0, order, ws))
    W, w, Z, z, U, up, G, gp = _root_maps(a, b, c, d, root, kroot, e)
    Winv = inv2(W)
    r = sym2(mm2(Z, Winv))
    f = _vsub(z, mv2(r, w))
    put2(Rs, j0 + 1, r)
    fs[1, 0], fs[1, 1] = f
    for j in range(1, ns):
        a, b, c, d = blocks(magnus_step(j, lam, xa, h, m, ei, pc, om2, 1.0, order, ws))
        s = add2(a, mm2(b, r))
        put2(Ss, j, s)
        put2(Bs, j, b)
        r = sym2(mm2(add2(c, mm2(d, r)), inv2(s)))
        f = _vsub(mv2(d, f), mv2(r, mv2(b, f)))
        put2(Rs, j + 1, r)
        fs[j + 1, 0], fs[j + 1, 1] = f
    us = np.zeros((ns + 1, 2))
    gs = np.zeros((ns + 1, 2))
    if psi != 0.0:
        v = mv2(inv2(r), f)
        us[ns, 0] = -v[0] * psi
        us[ns, 1] = -v[1] * psi
    elif abs(r[0]) + abs(r[1]) >= abs(r[2]) + abs(r[3]):
        us[ns, 0] = -r[1]
        us[ns, 1] = r[0]
    else:
        us[ns, 0] = r[3]
        us[ns, 1] = -r[2]
    for j in range(ns - 1, 0, -1):
        fj = (fs[j, 0], fs[j, 1])
        v = mv2(inv2(get2(Ss, j)), _vsub((us[j + 1, 0], us[j + 1, 1]),
                                         _vscale(mv2(get2(Bs, j), fj), psi)))
        us[j, 0], us[j, 1] = v
    for j in range(1, ns + 1):
        v = _vadd(mv2(get2(Rs, j), (us[j, 0], us[j, 1])), _vscale((fs[j, 0], fs[j, 1]), psi))
        gs[j, 0], gs[j, 1] = v
    cc = mv2(Winv, _vsub((us[1, 0], us[1, 1]), _vscale(w, psi)))
    us[0, 0], us[0, 1] = _vadd(mv2(U, cc), _vscale(up, psi))
    gs[0, 0], gs[0, 1] = _vadd(mv2(G, cc), _vscale(gp, psi))
    ys = np.zeros((ns, nq, 4))
    one_x = np.empty(1)
    one_h = np.empty(1)
    one_m = np.empty(1)
    one_e = np.empty(1)
    one_p = np.empty(1)
    for j in range(ns):
        y = _physical(us[j], gs[j])
        one_x[0] = xa[j]
        one_m[0] = m[j]
        one_e[0] = ei[j]
        one_p[0] = pc[j]
        for q in range(nq):
            if tq[q] <= 0.0:
                yq = y.copy()
            else:
                one_h[0] = tq[q] * h[j]
                sub = magnus_step(j0, lam, one_x, one_h, one_m, one_e, one_p, om2, 1.0,
                                  order, ws)
                yq = np.zeros(4)
                for i in range(4):
                    for k in range(4):
                        yq[i] += sub[i, k] * y[k]
            x = xa[j] + tq[q] * h[j]
            p = om2 * (pc[j] - 0.5 * m[j] * x * x)
            # W -> V: V = W - x psi, V' = W' - psi, M unchanged, Q_V = Q_W + P psi
            ys[j, q, 0] = yq[0] - x * psi
            ys[j, q, 1] = yq[1] - psi
            ys[j, q, 2] = yq[2]
            ys[j, q, 3] = yq[3] + p * psi
    y0 = _physical(us[0], gs[0])
    pe = om2 * (pc[0] - 0.5 * m[0] * e * e)
    y0[0] -= e * psi
    y0[1] -= psi
    y0[3] += pe * psi
    return ys, y0

