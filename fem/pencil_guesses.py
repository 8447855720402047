"""Guesses for ``fem.pencil`` (damped lumped trees): the first-order QZ in shaft-twist
coordinates (seed eq. 10), its balanced standard and flexibility forms, and shift-and-invert
sweeps of the mixed form a decade at a time; each returns (s [p], t [n, p]) with Im s >= 0
in the coordinates of the ``LumpedPencil`` (fem never imports tmm)."""
from __future__ import annotations

import numpy as np
import scipy.linalg

from .eigen import _rigid_damped_pencil
from .pencil_forms import MixedPencil


def _twist_states(M, C, K, free_root, rigid_damped):
    """(A, B, first): s B z = A z of the first-order form in twist coordinates, the state
    z = (a', b, b') (rigid motion damped) or (b, b') (free root condensed: S the Schur
    complement), and the row where b starts in z."""
    off = 1 if free_root else 0
    m = M.shape[0] - off
    if free_root and rigid_damped:
        A, B = _rigid_damped_pencil(M, C, K)
        return A, B, 1
    S = M[off:, off:]
    if free_root:
        S = S - np.outer(M[off:, 0], M[0, off:]) / M[0, 0]
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-K[off:, off:], -C[off:, off:]]])
    B = np.block([[np.eye(m), np.zeros((m, m))], [np.zeros((m, m)), 0.5 * (S + S.T)]])
    return A, B, 0


def qz_guesses(M, C, K, free_root, rigid_damped):
    """Guesses (s, t) from the QZ (LAPACK dggev) of the first-order pencil s B z = A z in t
    (seed eq. 10; the free root angle condensed unless its motion is damped)."""
    A, B, first = _twist_states(M, C, K, free_root, rigid_damped)
    if not A.shape[0]:
        return None
    with np.errstate(all="ignore"):
        w, Y = scipy.linalg.eig(A, B, check_finite=False)
    keep = np.isfinite(w) & (w.imag >= 0) & (w != 0)
    w, Y = w[keep], Y[:, keep]
    return w, _state_to_t(M, Y, w, free_root, first)


def balanced_guesses(M, C, K, free_root, rigid_damped, flexibility):
    """Guesses (s, t) from the balanced standard form (LAPACK dgeev balances) of the
    first-order pencil in t: B^-1 A (stiffness form) or A^-1 B (flexibility form,
    mu = 1/s); None when the matrix to invert is singular."""
    A, B, first = _twist_states(M, C, K, free_root, rigid_damped)
    if not A.shape[0]:
        return None
    lhs, rhs = (A, B) if flexibility else (B, A)
    with np.errstate(all="ignore"):
        try:
            X = np.linalg.solve(lhs, rhs)
        except np.linalg.LinAlgError:                    # exactly singular
            return None
        if not np.all(np.isfinite(X)):
            return None
        try:
            w, Y = np.linalg.eig(X)
        except np.linalg.LinAlgError:
            return None
        if flexibility:
            ok = w != 0
            w, Y = 1.0 / w[ok], Y[:, ok]
    keep = np.isfinite(w) & (w.imag >= 0) & (w != 0)
    w, Y = w[keep], Y[:, keep]
    return w, _state_to_t(M, Y, w, free_root, first)


def _state_to_t(M, Y, s, free_root, first):
    """t of first-order eigenvectors Y (state as in ``_twist_states``)."""
    off = 1 if free_root else 0
    m = M.shape[0] - off
    b = Y[first:first + m, :]
    T = np.zeros((M.shape[0], Y.shape[1]), complex)
    T[off:] = b
    if free_root:
        T[0] = Y[0] / s if first else -(M[0, off:] @ b) / M[0, 0]
    return T


def shifted_guesses(P, s_hint=()):
    """Guesses (s, t) from shift-and-invert sweeps of the mixed form: for each decade sigma = 10^j > 0 (no root
    lies on the positive real axis, so Q(sigma) is definite and its scaled factorisation
    accurate), theta = 1/(s - sigma) are the eigenvalues of
    [[-Q(sigma)^-1 Q'(sigma), -Q(sigma)^-1 M], [I, 0]] (dgeev, balanced): every |theta| <=
    1/sigma, so the roots of size ~ sigma come out to a few eps relative; each sweep keeps
    those with sigma / sqrt(10) < |s| <= sigma sqrt(10). The decades span the diagonal
    ratios k / c, c / J, sqrt(k / J) of every group (its own and its shafts') and the sizes
    ``s_hint``, widened by a decade at each end."""
    F = MixedPencil(P)                  # angles and twists: no cancellation in either
    M, C, K = F.dense()
    n = M.shape[0]
    if not n:
        return None
    Va = np.abs(P.V)
    dm, dc, dk = P.m, P.cd + Va.T @ P.c, Va.T @ P.k           # per group (q)
    with np.errstate(all="ignore"):
        sizes = np.concatenate([dk / dc, dc / dm, np.sqrt(dk / dm), np.abs(np.asarray(s_hint))])
    sizes = sizes[np.isfinite(sizes) & (sizes > 0)]
    if not sizes.size:
        return None
    s, X = decade_sweep(M, C, K, sizes,
                        lambda sigma: tuple(x[0] for x in F.scaling(np.array([sigma]))))
    if not len(s):
        return None
    return s, P.from_q(F.to_q(X))


def decade_sweep(M, C, K, sizes, scaling):
    """(s [p], x [n, p]) from shift-and-invert at sigma = 10^j over the decades of
    ``sizes`` (a decade wider each side): theta = 1 / (s - sigma) are the eigenvalues of
    [[-Q(sigma)^-1 Q'(sigma), -Q(sigma)^-1 M], [I, 0]] with Q(sigma) scaled by
    ``scaling(sigma)`` = (Dr, Dc); kept for sigma / sqrt(10) < |s| <= sigma sqrt(10)."""
    n = M.shape[0]
    lo, hi = int(np.floor(np.log10(sizes.min()))) - 1, int(np.ceil(np.log10(sizes.max()))) + 1
    out_s, out_X = [], []
    for j in range(max(lo, -300), min(hi, 300) + 1):
        sigma = 10.0 ** j
        Dr, Dc = scaling(sigma)
        with np.errstate(all="ignore"):
            Q0 = (sigma * sigma * M + sigma * C + K) * np.outer(Dr, Dc)
            rhs = np.hstack([(2.0 * sigma * M + C) * Dr[:, None], M * Dr[:, None]])
            try:
                Z = np.linalg.solve(Q0, rhs) * Dc[:, None]
            except np.linalg.LinAlgError:
                continue
            A = np.zeros((2 * n, 2 * n), Z.dtype)
            A[:n] = -Z
            A[n:, :n] = np.eye(n)
            if not np.all(np.isfinite(A)):
                continue
            try:
                theta, V = np.linalg.eig(A)
            except np.linalg.LinAlgError:
                continue
            s = sigma + 1.0 / theta
        keep = (np.isfinite(s) & (theta != 0) & (s.imag >= 0)
                & (np.abs(s) > sigma / np.sqrt(10.0)) & (np.abs(s) <= sigma * np.sqrt(10.0)))
        out_s += list(s[keep])
        out_X += list(V[n:, keep].T)
    return np.array(out_s, complex), np.array(out_X, complex).T.reshape(n, len(out_s))
