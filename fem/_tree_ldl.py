"""LDL^T of K - lam M on a tree of minimal coordinates, leaves first (``fem.large``), in Numba.

The tree: ``order`` (leaves first, each node after all its children), ``parent`` (-1 at a
root), per node its edge row u e_i + v e_parent as u2 = u^2, v2 = v^2, uv = u v (N m/rad),
g the springs to ground on the diagonal (N m/rad) and m the inertia (kg m^2). Eliminating a
child i with the eliminated diagonal z_i gives the pivot D_i = u2_i + z_i and adds
v2_i z_i / D_i to its parent's diagonal (series-spring form: no cancellation). No fill-in.
"""
from __future__ import annotations

import numpy as np
from rotortrain.common.numba_cache import njit

_TINY = 1e-300


@njit(cache=True, error_model="numpy")
def inertia_count(order, parent, u2, v2, g, m, lam):
    """Number of negative pivots of K - lam M = eigenvalues of (K, M) below lam (rad^2/s^2)."""
    n = order.shape[0]
    z = g - lam * m
    neg = 0
    for k in range(n):
        i = order[k]
        p = parent[i]
        if p < 0:
            if z[i] < 0.0:
                neg += 1
            continue
        d = u2[i] + z[i]
        if d == 0.0:
            d = _TINY
        if d < 0.0:
            neg += 1
        z[p] += v2[i] * z[i] / d
    return neg


@njit(cache=True, error_model="numpy")
def shifted_solve(order, parent, u2, v2, uv, g, m, sigma, b):
    """X [n, p] with (K - sigma M) X = b [n, p] (torques, N m) by the same elimination, then
    back-substitution from the roots (x_i = (f_i - uv_i x_parent) / D_i)."""
    n, p = b.shape
    z = g - sigma * m
    f = b.copy()
    piv = np.zeros(n)
    for k in range(n):
        i = order[k]
        q = parent[i]
        if q < 0:
            d = z[i]
            if abs(d) < _TINY:
                d = _TINY
            piv[i] = d
            continue
        d = u2[i] + z[i]
        if abs(d) < _TINY:
            d = _TINY
        piv[i] = d
        z[q] += v2[i] * z[i] / d
        for j in range(p):
            f[q, j] -= uv[i] * f[i, j] / d
    x = np.zeros((n, p))
    for k in range(n - 1, -1, -1):
        i = order[k]
        q = parent[i]
        for j in range(p):
            if q < 0:
                x[i, j] = f[i, j] / piv[i]
            else:
                x[i, j] = (f[i, j] - uv[i] * x[q, j]) / piv[i]
    return x
