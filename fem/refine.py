"""Refinement of first-order eigenpairs on the quadratic pencil Q(s) = s^2 M + s C + K.

The first-order (QZ) solve of seed eq. 10 is backward stable for the linearisation
[[0, I], [-K, -C]], whose scale is set by the stiffest coordinate: on the gyroscopic mbc
representation (eq. 46-48) of the XV-15 drive trains it left relative errors of up to 2.4e-10
in the frequencies and spurious Re s ~ 1e-10 (so results moved by that much when the model
file listed its elements in another order). Per cluster of roots, ITERATIONS steps of inverse
iteration with Q(sigma) followed by a Rayleigh-Ritz step on Q itself bring every eigenpair
to the rounding of Q: the bundled mbc models then equal the independent TMM to 2.2e-13
(MCS twist coordinates, whose matrices carry that much rounding) and 1.3e-14 (RCS), with
|Re s| <= 1e-13 |s| (tests/test_fem_refine.py). Cost: a complex LU per cluster; pencils of
more than MAX_DOF coordinates are left as the QZ gave them (xv15_config2 mbc: 2.4 -> 9.5 ms
CPU per solve).
"""
from __future__ import annotations

import numpy as np

EPS = np.finfo(float).eps
MAX_MOVE = 1e-6        # a correction above this (relative to |s|) is not a refinement
ITERATIONS = 2         # inverse-iteration + Rayleigh-Ritz steps from the QZ start (within
                       # ~1e-9): the second still gains on close roots (xv15_config1_table7
                       # mbc 458 rpm: 4.6e-13 -> 2.2e-13 from the TMM)
MAX_DOF = 64           # larger pencils are left as the QZ gave them: one LU per cluster
                       # costs O(n^4) in all (n = 150: 1.9 s CPU, 4x the QZ itself)


def _backward_error(M, C, K, norms, s, x):
    """||Q(s) x|| / ((|s|^2 |M| + |s| |C| + |K|) ||x||), Frobenius norms."""
    r = (s * s) * (M @ x) + s * (C @ x) + K @ x
    a = abs(s)
    return np.linalg.norm(r) / ((a * a * norms[0] + a * norms[1] + norms[2])
                                * np.linalg.norm(x))


def _clusters(s, rigid, tol):
    """Index lists of the non-rigid eigenvalues, grouped where they lie within tol |s| of
    each other (a repeated root and its numerical neighbours)."""
    idx = [j for j in np.argsort(np.abs(s), kind="stable") if not rigid[j] and s[j] != 0]
    out = []
    for j in idx:
        for c in out:
            if abs(s[j] - s[c[0]]) <= tol * abs(s[c[0]]):
                c.append(j)
                break
        else:
            out.append([j])
    return out


def _orth(V):
    q, _ = np.linalg.qr(V)
    return q


def _ritz(M, C, K, W, sigma, k):
    """The k eigenpairs nearest sigma of the projected pencil W^H Q(s) W y = 0."""
    if k == 1:                                   # a w^2 + b w + c = 0, the root nearest sigma
        w = W[:, 0]
        wh = w.conj()
        a, b, c = wh @ (M @ w), wh @ (C @ w), wh @ (K @ w)
        root = np.sqrt(b * b - 4.0 * a * c + 0j)
        q = -0.5 * (b + root if (np.conj(b) * root).real >= 0 else b - root)
        cand = [z for z in (q / a if a != 0 else np.inf, c / q if q != 0 else np.inf)
                if np.isfinite(z)]
        if not cand:
            return np.array([np.nan]), W
        z = min(cand, key=lambda z: abs(z - sigma))
        return np.array([z]), W
    Mw, Cw, Kw = (W.conj().T @ A @ W for A in (M, C, K))
    n = Mw.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Kw, -Cw]])
    B = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), Mw]])
    import scipy.linalg
    lam, Y = scipy.linalg.eig(A, B)
    ok = np.isfinite(lam)
    lam, Y = lam[ok], Y[:, ok]
    near = np.argsort(np.abs(lam - sigma), kind="stable")[:k]
    return lam[near], W @ Y[:n, near]


def refine_pencil(M, C, K, s, X, rigid):
    """(s, X): the non-rigid eigenpairs (s_j, X[:, j]) of Q(s) x = 0 refined, cluster by
    cluster (roots within 1e-8 relative of each other form one cluster: a repeated root is
    refined as a subspace), by inverse iteration with Q(sigma) at the cluster's mean sigma
    followed by a Rayleigh-Ritz step on the quadratic pencil projected on that subspace.

    A cluster's refinement is kept only when every one of its backward errors drops and no
    root moves by more than MAX_MOVE |s| or by a tenth of the distance to the nearest root
    outside the cluster (so separate roots never merge). Real roots of real data stay real.
    Pencils of more than MAX_DOF coordinates are returned unrefined.
    """
    s = np.array(s, complex)
    X = np.array(X, complex)
    rigid = np.asarray(rigid, bool)
    if M.shape[0] > MAX_DOF:
        return s, X
    norms = (np.linalg.norm(M), np.linalg.norm(C), np.linalg.norm(K))
    for c in _clusters(s, rigid, 1e-8):
        s0, V = s[c], X[:, c]
        if not np.all(np.isfinite(V)) or not np.all(np.abs(V).max(axis=0) > 0):
            continue
        rest = np.delete(s, c)
        rest = np.concatenate([rest, rest.conj(), s0.conj()[s0.imag != 0]])
        gap = np.min(np.abs(rest[:, None] - s0[None, :])) if rest.size else np.inf
        bound = np.minimum(MAX_MOVE * np.abs(s0), 0.1 * gap)
        real = bool(np.all(s0.imag == 0) and not np.any(V.imag))
        err0 = np.array([_backward_error(M, C, K, norms, a, v) for a, v in zip(s0, V.T)])
        lam, W = s0, V
        for _ in range(ITERATIONS):
            sigma = lam.mean()
            try:
                Z = np.linalg.solve(sigma * sigma * M + sigma * C + K,
                                    (2.0 * sigma * M + C) @ W)
            except np.linalg.LinAlgError:
                break
            if not np.all(np.isfinite(Z)):
                break
            if real:
                Z = Z.real
            lam, W = _ritz(M, C, K, _orth(Z), sigma, len(c))
            if real:
                lam, W = lam.real, W.real
        if len(lam) != len(c) or not np.all(np.isfinite(lam)):
            continue
        # pair the refined roots with the cluster's in the order of their frequencies
        mine, theirs = np.lexsort((s0.real, s0.imag)), np.lexsort((lam.real, lam.imag))
        slot = np.empty(len(c), int)
        slot[mine] = theirs
        lam, W = lam[slot], W[:, slot]
        err = np.array([_backward_error(M, C, K, norms, a, v) for a, v in zip(lam, W.T)])
        if np.all(err < err0) and np.all(np.abs(lam - s0) <= bound):
            s[c], X[:, c] = lam, W
    return s, X
