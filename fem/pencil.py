"""Damped lumped trees in ``fem.modes``: every eigenpair refined on the quadratic pencil
Q(s) = s^2 M + s C + K itself (minimal coordinates q, seed eq. 4-7; eq. 10 is only the
source of the guesses) and certified mode by mode.

A first-order QZ is backward stable in norm only: on a graded tree (inertias, stiffnesses
and dampers over many decades) a root much smaller than the largest, or one next to a huge
damper, comes out with an absolute error ~ eps max|s| (wrong digits, a wrong sign of Re s,
spurious real roots). Here:

* guesses (``guesses``): the QZ of the first-order form in shaft-twist coordinates (rigid
  motion condensed, ``fem.eigen.damped_twist``), then, for what that leaves uncertified, its
  flexibility form mu = 1/s and the balanced companion forms of both, each accurate at
  another end of the spectrum (the damper-dominated fast and slow real roots and the
  oscillations between them);
* refinement (``refine``): per cluster of guesses (nearly equal s, or a complex guess near
  the real axis together with its conjugate), inverse iteration Y = Q(sigma)^-1 Q'(sigma) X
  on the symmetrically scaled Q (diagonal D Q D of order one: a graded tree is no harder than
  a uniform one), then Rayleigh-Ritz on span(Y): the projected pencil Y^T Q(s) Y (its
  coefficients summed from the physical terms J y^2, c t^2, k t^2 with t = V y the shaft
  twists), repeated to convergence;
* sign: M, C, K are symmetric and M > 0, C, K >= 0 (a passive tree), so the Hermitian form
  m s^2 + c s + k = 0 with m = sum J |x|^2, c = sum c |t|^2, k = sum k |t|^2 of the refined
  x gives Re s = -c / 2m <= 0 exactly, and real roots <= 0: a mode whose Re s is below its
  own accuracy never reads as unstable;
* certificate: the componentwise backward error eta = max_i |Q(s) x|_i / (|s|^2 J |x| +
  |s| |C| |x| + |K| |x|)_i (|C| |x|, |K| |x| summed over the shafts' |v| |t|: eta is the
  relative perturbation of every J, c and k that makes (s, x) exact, relative to the
  eigenvalue's own size), the condition kappa = (|s|^2 sum J |x|^2 + |s| sum c |t|^2 +
  sum k |t|^2) / (|s| |x^T Q'(s) x|) and the error estimate kappa eta (plus the gap between
  the Hermitian and the Ritz Re s); every root is certified to CERT_TOL and the roots are
  counted (2 n - the rigid-body zeros, a complex root counting twice), or ``solve`` refuses
  with a message naming the mode.

fem never imports tmm.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from rotortrain.common import RotortrainError, rigid_body_shape

from .twist import group_columns, twist_basis

CERT_TOL = 1e-9        # certified relative error of every eigenvalue (|ds| / |s|)
CLUSTER = 1e-9         # guesses this close (relative) are refined together (a multiple root)
NEAR_REAL = 1e-4       # a complex guess this near the real axis is refined with its conjugate
SAME = 1e-8            # two refined roots this close with parallel vectors are one root
ITERATIONS = 6
GOOD = 64 * np.finfo(float).eps   # a backward error this small needs no second form
FLOOR = np.finfo(float).eps ** 2   # backward-error floor relative to a mode's largest term
_EPS = np.finfo(float).eps


@dataclass
class LumpedPencil:
    """Q(s) = L^T (s^2 diag(m) + s diag(cd)) L + W^T diag(s c + k) W in coordinates t with
    q = L t (shaft-twist coordinates of a tree, ``fem.twist``: W picks each shaft's twist out
    of t exactly, so a stiff shaft's tiny twist is carried, not computed by cancellation; or
    t = q with W = V, the shafts' twist rows f_b q_B - f_a q_A, when the twists are not
    independent). m, cd: the disks' J f^2 and c f^2 summed per free group (kg m^2,
    N m s/rad); k, c [h]: the shafts (N m/rad, N m s/rad); rigid: the rigid-body vector of a
    free tree in t (else None)."""

    m: np.ndarray
    cd: np.ndarray
    L: np.ndarray
    W: np.ndarray
    k: np.ndarray
    c: np.ndarray
    rigid: np.ndarray | None
    V: np.ndarray | None = None      # the twist rows over q (W = V L)

    @property
    def rigid_damped(self) -> bool:
        return self.rigid is not None and bool(np.any(self.cd * (self.L @ self.rigid) != 0.0))

    @property
    def expected(self) -> int:
        """Number of non-zero roots (a complex pair counts twice)."""
        n = self.L.shape[1]
        if self.rigid is None:
            return 2 * n
        return 2 * n - (1 if self.rigid_damped else 2)

    def dense(self):
        """(M, C, K) in t as dense arrays (for the solves only; residuals and forms use the
        physical terms)."""
        L, W = self.L, self.W
        M = L.T @ (self.m[:, None] * L)
        C = L.T @ (self.cd[:, None] * L) + W.T @ (self.c[:, None] * W)
        K = W.T @ (self.k[:, None] * W)
        return M, C, K

    def split(self, X):
        """(group angles y = L t, shaft twists tau = W t) of the columns of X."""
        return self.L @ X, self.W @ X

    def to_q(self, X):
        return self.L @ X

    def left(self, s, X):
        """The left eigenvector (Q is symmetric: x itself)."""
        return X

    def from_q(self, Xq):
        return np.linalg.solve(self.L, Xq)

    def scaling(self, a):
        """(row, column) scalings [p, n] of Q(s) for |s| = a [p] (``_batch_scaling``)."""
        D = _batch_scaling(*self.dense(), a)
        return D, D

    def residuals(self, s, X):
        s = np.asarray(s, complex)
        a = np.abs(s)
        Y, T = self.split(X)
        R = self.L.T @ ((s * s) * (self.m[:, None] * Y) + s * (self.cd[:, None] * Y)) \
            + self.W.T @ ((s * self.c[:, None] + self.k[:, None]) * T)
        Ay, At = np.abs(Y), np.abs(T)
        scale = np.abs(self.L).T @ ((a * a) * (self.m[:, None] * Ay) + a * (self.cd[:, None] * Ay)) \
            + np.abs(self.W).T @ ((a * self.c[:, None] + self.k[:, None]) * At)
        return R, scale


@dataclass
class MixedPencil:
    """The same roots from the mixed form: unknowns z = (y, tau), the group angles AND the
    shaft twists, with the twists' definition as equations of their own,

        s^2 m y + s cd y + V^T ((k + s c) tau) = 0,    V y - tau = 0,

    so neither a stiff shaft's tiny twist (a difference of angles) nor a disk at rest far
    from the root (a sum of twists) is computed by cancellation; det of this pencil is
    det Q(s) (Schur complement of the -I block: no spurious root). The backward error of a
    twist row is relative to |V| |y| + |tau| (a perturbation of the twist's definition,
    i.e. of the gear factors, by eta)."""

    base: LumpedPencil

    def __post_init__(self):
        b = self.base
        self.nq, self.h = len(b.m), len(b.k)
        self.rigid = None if b.rigid is None else np.concatenate([b.L @ b.rigid, np.zeros(self.h)])
        self.m, self.cd, self.k, self.c, self.V = b.m, b.cd, b.k, b.c, b.V

    rigid_damped = property(lambda self: self.base.rigid_damped)
    expected = property(lambda self: self.base.expected)

    def dense(self):
        nq, h, V = self.nq, self.h, self.V
        n = nq + h
        M, C, K = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
        M[:nq, :nq] = np.diag(self.m)
        C[:nq, :nq] = np.diag(self.cd)
        C[:nq, nq:] = V.T * self.c
        K[:nq, nq:] = V.T * self.k
        K[nq:, :nq] = V
        K[nq:, nq:] = -np.eye(h)
        return M, C, K

    def split(self, X):
        return X[:self.nq], X[self.nq:]

    def to_q(self, X):
        return X[:self.nq]

    def left(self, s, X):
        """The left eigenvector w = (y, (k + s c) tau) of the mixed pencil."""
        return np.concatenate([X[:self.nq], (self.k[:, None] + np.asarray(s) * self.c[:, None])
                               * X[self.nq:]])

    def from_q(self, Xq):
        return np.concatenate([Xq, self.V @ Xq])

    def scaling(self, a):
        kq = np.abs(self.V).T @ self.k
        cq = self.cd + np.abs(self.V).T @ self.c
        g = (a * a)[:, None] * self.m + a[:, None] * cq + kq
        dy = 1.0 / np.sqrt(np.where(g > 0, g, 1.0))
        e = np.sqrt(self.k[None, :] + a[:, None] * self.c[None, :])
        e = np.where(e > 0, e, 1.0)
        return np.concatenate([dy, e], axis=1), np.concatenate([dy, 1.0 / e], axis=1)

    def residuals(self, s, X):
        s = np.asarray(s, complex)
        a = np.abs(s)
        Y, T = self.split(X)
        R1 = (s * s) * (self.m[:, None] * Y) + s * (self.cd[:, None] * Y) \
            + self.V.T @ ((s * self.c[:, None] + self.k[:, None]) * T)
        Ay, At, Va = np.abs(Y), np.abs(T), np.abs(self.V)
        S1 = (a * a) * (self.m[:, None] * Ay) + a * (self.cd[:, None] * Ay) \
            + Va.T @ ((a * self.c[:, None] + self.k[:, None]) * At)
        R2 = self.V @ Y - T
        S2 = Va @ Ay + At
        return np.concatenate([R1, R2]), np.concatenate([S1, S2])


def lumped_pencil(model) -> LumpedPencil:
    """The pencil of a lumped tree (disks, shafts with dampers, gears, grounded disks), in
    twist coordinates when at most one kinematic group is grounded."""
    free, col, group_of, factor = group_columns(model)
    n = len(free)
    m, cd = np.zeros(n), np.zeros(n)
    for d in model.disks:
        g = group_of[d.id]
        if g in col:
            m[col[g]] += d.inertia * factor[d.id] ** 2
            cd[col[g]] += d.damping * factor[d.id] ** 2
    k = np.array([sh.stiffness for sh in model.shafts], float)
    c = np.array([sh.damping for sh in model.shafts], float)
    basis = twist_basis(model, 0)
    shape = rigid_body_shape(model)
    V = np.zeros((len(model.shafts), n))
    for j, sh in enumerate(model.shafts):
        for disk_id, sign in ((sh.between[1], 1.0), (sh.between[0], -1.0)):
            g = group_of[disk_id]
            if g in col:
                V[j, col[g]] += sign * factor[disk_id]
    if basis is not None:
        W = np.zeros((len(model.shafts), basis.L.shape[1]))
        W[np.arange(len(model.shafts)), basis.shaft_slots] = 1.0
        rigid = None
        if basis.free_root:
            rigid = np.zeros(basis.L.shape[1])
            rigid[0] = 1.0
        return LumpedPencil(m=m, cd=cd, L=basis.L, W=W, k=k, c=c, rigid=rigid, V=V)
    rigid = None
    if shape is not None:
        rigid = np.zeros(n)
        for d in model.disks:
            rigid[col[group_of[d.id]]] = shape[d.id] / factor[d.id]
    return LumpedPencil(m=m, cd=cd, L=np.eye(n), W=V, k=k, c=c, rigid=rigid, V=V)


def residuals(P, s, X):
    """(R, eta): Q(s) x per column of X [n, p] (the form's coordinates) and its
    componentwise backward error eta [p] (see the module docstring), from the physical
    terms."""
    R, scale = P.residuals(s, X)
    # rows whose terms are below FLOOR (eps^2) of the mode's largest are the far tail of a
    # localised mode (1e-40 deep): they cannot move its eigenvalue by FLOOR relative
    scale = scale + FLOOR * np.max(scale, axis=0, initial=0.0)
    r = np.abs(R)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(scale > 0, r / np.where(scale > 0, scale, 1.0),
                         np.where(r > 0, np.inf, 0.0))
    return R, np.max(ratio, axis=0, initial=0.0)


def _forms(P, X):
    """Hermitian (m, c, k) >= 0 and bilinear (m, c, k) (x^T . x) forms per column of X."""
    Y, T = P.split(X)
    Ay2, At2 = np.abs(Y) ** 2, np.abs(T) ** 2
    herm = (P.m @ Ay2, P.cd @ Ay2 + P.c @ At2, P.k @ At2)
    Y2, T2 = Y * Y, T * T
    bil = (P.m @ Y2, P.cd @ Y2 + P.c @ T2, P.k @ T2)
    return herm, bil


def _projected(P, Y):
    """Y^T M Y, Y^T C Y, Y^T K Y from the physical terms."""
    G, T = P.split(Y)
    Mk = G.T @ (P.m[:, None] * G)
    Ck = G.T @ (P.cd[:, None] * G) + T.T @ (P.c[:, None] * T)
    Kk = T.T @ (P.k[:, None] * T)
    return Mk, Ck, Kk


def _scaled_solve(P, M, C, K, sigma, B):
    """Q(sigma)^-1 B on the scaled Q (``P.scaling``); None if singular."""
    Dr, Dc = (x[0] for x in P.scaling(np.array([abs(sigma)])))
    Q = (sigma * sigma) * M + sigma * C + K
    try:
        return Dc[:, None] * np.linalg.solve(Q * np.outer(Dr, Dc), Dr[:, None] * B)
    except np.linalg.LinAlgError:
        return None


def _small_qep(Mk, Ck, Kk, sigma, k):
    """The k eigenpairs closest to sigma of the projected pencil s^2 Mk + s Ck + Kk."""
    if k == 1:
        a, b, c = Mk[0, 0], Ck[0, 0], Kk[0, 0]
        disc = np.sqrt(b * b - 4.0 * a * c + 0j)
        q = -0.5 * (b + (disc if (np.conj(b) * disc).real >= 0 else -disc))
        roots = [q / a if a != 0 else np.inf, c / q if q != 0 else np.inf]
        r = min(roots, key=lambda z: abs(z - sigma))
        return np.array([r]), np.ones((1, 1), complex)
    A = np.block([[np.zeros((k, k)), np.eye(k)], [-Kk, -Ck]])
    B = np.block([[np.eye(k), np.zeros((k, k))], [np.zeros((k, k)), Mk]])
    w, Z = scipy.linalg.eig(A, B)
    ok = np.isfinite(w)
    w, Z = w[ok], Z[:k, ok]
    pick = np.argsort(np.abs(w - sigma), kind="stable")[:k]
    return w[pick], Z[:, pick]


def _clusters(s):
    """Index groups of guesses within CLUSTER of each other (single linkage on sorted |s|)."""
    order = np.argsort(np.abs(s), kind="stable")
    groups, current = [], []
    for i in order:
        if current and abs(s[i] - s[current[-1]]) > CLUSTER * max(abs(s[i]), abs(s[current[-1]])):
            groups.append(current)
            current = []
        current.append(int(i))
    if current:
        groups.append(current)
    return groups


def _deflate_rigid(P, Mr, X):
    """X less its rigid-body component (a root s != 0 of a tree whose rigid motion is
    undamped is M-orthogonal to it), removed only where it exceeds its own rounding level
    (64 eps sum |M r| |x| / |r^T M r|): a graded vector's tiny entries are left exact."""
    alpha = (Mr @ X) / (Mr @ P.rigid)
    noise = 64.0 * _EPS * (np.abs(Mr) @ np.abs(X)) / abs(Mr @ P.rigid)
    alpha = np.where(np.abs(alpha) > noise, alpha, 0.0)
    return X - np.outer(P.rigid, alpha)


def _batch_scaling(M, C, K, a):
    """``_scaling`` for every |s| in a [p]: D [p, n]."""
    g = (a * a)[:, None] * np.diag(M) + a[:, None] * np.diag(C) + np.diag(K)
    return 1.0 / np.sqrt(np.where(g > 0, g, 1.0))


def _batch_solve(A, b):
    """Solutions of the stacked systems A [p, n, n] z = b [p, n]; a singular one (sigma an
    exact eigenvalue) gets NaN."""
    try:
        return np.linalg.solve(A, b[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.full(b.shape, np.nan + 0j)
        for i in range(len(A)):
            try:
                out[i] = np.linalg.solve(A[i], b[i])
            except np.linalg.LinAlgError:
                pass
        return out


def _inverse_iteration(P, M, C, K, s, X):
    """Singleton guesses, all at once: y = Q(s)^-1 Q'(s) x on the scaled Q, then s = the
    root nearest s of the projected scalar quadratic y^T Q(s) y = 0, to convergence."""
    Mr = None if P.rigid is None or P.rigid_damped else M @ P.rigid
    s, X = s.copy(), X.copy()
    live = np.ones(len(s), bool)
    for _ in range(ITERATIONS):
        idx = np.flatnonzero(live)
        if not idx.size:
            break
        sg, Xc = s[idx], X[:, idx]
        Dr, Dc = P.scaling(np.abs(sg))
        Q = (sg * sg)[:, None, None] * M + sg[:, None, None] * C + K
        rhs = (2.0 * sg * (M @ Xc) + C @ Xc).T * Dr
        Y = (_batch_solve(Q * Dr[:, :, None] * Dc[:, None, :], rhs) * Dc).T
        if Mr is not None:
            Y = _deflate_rigid(P, Mr, Y)
        with np.errstate(all="ignore"):
            Y = Y / np.max(np.abs(Y), axis=0)
            _, (a, b, c) = _forms(P, Y)
            disc = np.sqrt(b * b - 4.0 * a * c + 0j)
            disc = np.where((np.conj(b) * disc).real >= 0, disc, -disc)
            q = -0.5 * (b + disc)
            r1, r2 = q / a, c / q
        w = np.where(np.abs(r1 - sg) <= np.abs(r2 - sg), r1, r2)
        ok = np.isfinite(w) & np.all(np.isfinite(Y), axis=0)
        done = ~ok | (np.abs(w - sg) <= 4.0 * _EPS * np.abs(w))
        s[idx[ok]], X[:, idx[ok]] = w[ok], Y[:, ok]
        live[idx[done]] = False
    return s, X


def _block_iteration(P, M, C, K, s_c, Xc):
    """A cluster of guesses (nearly equal s): block inverse iteration and Rayleigh-Ritz."""
    Mr = None if P.rigid is None or P.rigid_damped else M @ P.rigid
    kk = Xc.shape[1]
    for _ in range(ITERATIONS):
        sigma = complex(np.mean(s_c))
        Y = _scaled_solve(P, M, C, K, sigma, 2.0 * sigma * (M @ Xc) + C @ Xc)
        if Y is None or not np.all(np.isfinite(Y)):
            break
        if Mr is not None:
            Y = _deflate_rigid(P, Mr, Y)
        Y = _orthonormal(Y / np.max(np.abs(Y), axis=0))
        if Y.shape[1] < kk:
            break
        w, Z = _small_qep(*_projected(P, Y), sigma, kk)
        if not np.all(np.isfinite(w)):
            break
        new_X = Y @ Z
        done = np.all(np.abs(np.sort_complex(w) - np.sort_complex(s_c)) <= 4.0 * _EPS * np.abs(w))
        s_c, Xc = w, new_X / np.max(np.abs(new_X), axis=0)
        if done:
            break
    return s_c, Xc


def refine(P, s0, X0):
    """Refined (s [p], X [n, p]) from guesses s0 (Im >= 0) and their vectors X0 [n, p].

    Roots that leave Im >= 0 (a cluster's conjugate) are dropped; a root within 64 eps of
    the real axis is made real (with a real vector)."""
    M, C, K = P.dense()
    n = M.shape[0]
    s0 = np.asarray(s0, complex)
    single, out_s, out_X = [], [], []
    for group in _clusters(s0):
        sig = s0[group]
        if len(group) == 1 and not 0 < abs(sig[0].imag) <= NEAR_REAL * abs(sig[0]):
            single.append(group[0])
            continue
        Xc = X0[:, group].astype(complex)
        if len(group) == 1:                              # near the real axis: the pair
            Xc, sig = np.column_stack([Xc, Xc.conj()]), np.concatenate([sig, sig.conj()])
        s_c, Xc = _block_iteration(P, M, C, K, sig, Xc)
        out_s += list(s_c)
        out_X += list(Xc.T)
    if single:
        s1, X1 = _inverse_iteration(P, M, C, K, s0[single], X0[:, single].astype(complex))
        out_s += list(s1)
        out_X += list(X1.T)
    s = np.array(out_s, complex)
    X = np.array(out_X, complex).T.reshape(n, len(out_s))
    real = np.abs(s.imag) <= 64.0 * _EPS * np.abs(s)
    keep = real | (s.imag > 0)
    s, X, real = s[keep], X[:, keep], real[keep]
    if real.any():
        Xr = X[:, real]
        big = Xr[np.argmax(np.abs(Xr), axis=0), np.arange(Xr.shape[1])]
        X[:, real] = (Xr * np.exp(-1j * np.angle(big))).real
        s[real] = s[real].real
    return s, X


def newton(P, s, X, steps=4):
    """Newton steps on Q(s) x = 0, e_j^T x = 1 (j: the largest entry of the scaled x) from
    the refined pairs, the correction from the accurately summed residual (``residuals``):
    fixed-precision iterative refinement, which brings the small entries of a graded x (and
    so the componentwise backward error) to rounding level where the inverse iteration's
    solve is accurate only relative to the largest. Each column keeps its best iterate;
    all columns at once (stacked solves)."""
    M, C, K = P.dense()
    n = M.shape[0]
    Mr = None if P.rigid is None or P.rigid_damped else M @ P.rigid
    s, X = np.array(s, complex), np.array(X, complex)
    _, best = residuals(P, s, X)
    real = (s.imag == 0.0) & ~np.any(X.imag, axis=0)
    cur_s, cur_X = s.copy(), X.copy()
    for _ in range(steps):
        idx = np.flatnonzero(best > 4.0 * _EPS)
        if not idx.size:
            break
        sg, x = cur_s[idx], cur_X[:, idx]
        a = np.abs(sg)
        Dr, Dc = P.scaling(a)
        p = len(idx)
        A = np.zeros((p, n + 1, n + 1), complex)
        A[:, :n, :n] = ((sg * sg)[:, None, None] * M + sg[:, None, None] * C + K) \
            * Dr[:, :, None] * Dc[:, None, :]
        A[:, :n, n] = (2.0 * sg * (M @ x) + C @ x).T * Dr * a[:, None]
        j = np.argmax(np.abs(x).T / Dc, axis=1)
        A[np.arange(p), n, j] = Dc[np.arange(p), j] / np.abs(x[j, np.arange(p)])
        r = residuals(P, sg, x)[0]
        z = _batch_solve(A, np.concatenate([-(r.T * Dr), np.zeros((p, 1))], axis=1))
        x_new = x + (z[:, :n] * Dc).T
        if Mr is not None:                  # no rigid-body component (M-orthogonal to it)
            x_new = _deflate_rigid(P, Mr, x_new)
        s_new = sg + a * z[:, n]
        rr = real[idx]
        x_new[:, rr] = x_new[:, rr].real
        s_new[rr] = s_new[rr].real
        with np.errstate(all="ignore"):
            _, e = residuals(P, s_new, x_new)
        ok = np.isfinite(e)
        cur_s[idx[ok]], cur_X[:, idx[ok]] = s_new[ok], x_new[:, ok]
        better = ok & (e < best[idx])
        best[idx[better]] = e[better]
        s[idx[better]], X[:, idx[better]] = s_new[better], x_new[:, better]
        if not ok.any():
            break
    return s, X


def _orthonormal(Y):
    """A basis of span(Y) (columns scaled to unit max, dependent ones dropped)."""
    Qw, Rw = np.linalg.qr(Y)
    dmax = np.max(np.abs(np.diag(Rw)), initial=0.0)
    keep = np.abs(np.diag(Rw)) > 1e-10 * dmax
    return Qw[:, keep]


def polish(P, s, X):
    """(s, eta, err): the sign-safe eigenvalue from the Hermitian form of each refined x,
    its backward error as the eigenvalue sees it (the row-wise eta, or the residual weighted
    by the left vector where that is smaller: a localised mode's far tail barely moves s)
    and its error estimate (module docstring)."""
    (mh, ch, kh), (mb, cb, kb) = _forms(P, X)
    s = np.array(s, complex)
    ritz = s.copy()
    real = s.imag == 0.0
    # real roots: the nearer root of m s^2 + c s + k = 0 (real x), both <= 0
    disc = np.sqrt(np.maximum(ch * ch - 4.0 * mh * kh, 0.0))
    q = -0.5 * (ch + disc)
    with np.errstate(divide="ignore", invalid="ignore"):
        r1, r2 = q / mh, np.where(q != 0, kh / np.where(q != 0, q, 1.0), 0.0)
    near = np.where(np.abs(r1 - s.real) <= np.abs(r2 - s.real), r1, r2)
    s = np.where(real, near + 0j, -ch / (2.0 * mh) + 1j * s.imag)
    _, eta = residuals(P, s, X)
    a = np.abs(s)
    Y, T = P.split(X)
    # a perturbation of each twist's definition (gear factors) by eta: sum |k + s c| |tau| |V| |y|
    structure = ((P.k[:, None] + a * P.c[:, None]) * np.abs(T) * (np.abs(P.V) @ np.abs(Y))).sum(0)
    R, scale = P.residuals(s, X)
    Wa = np.abs(P.left(s, X))
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = a * np.abs(2.0 * s * mb + cb)
        kappa = (a * a * mh + a * ch + kh + structure) / denom
        # first-order error |w^T r| / |w^T Q' x| with the left vector w (x itself, or
        # (y, (k + s c) tau) in the mixed form), bounded by |w|^T |r|
        direct = np.sum(Wa * np.abs(R), axis=0) / denom
        err = np.maximum(np.minimum(kappa * eta, direct), np.abs(s - ritz) / a)
        # the backward error the eigenvalue sees: |w|^T |r| / |w|^T (|s|^2 |M| + |s| |C| +
        # |K|) |x| (a relative perturbation of every J, c, k by this much moves w^T Q x by
        # as much as the residual does)
        seen = np.sum(Wa * np.abs(R), axis=0) / np.sum(Wa * scale, axis=0)
    err = np.where(np.isfinite(err), err, np.inf)
    seen = np.where(np.isfinite(seen), seen, np.inf)
    return s, np.minimum(eta, seen), err


def _merge(found, s, X, eta, err):
    """Add the certified new roots to ``found`` (lists): a root equal (to SAME) to roots
    already found is added only if its vector is independent of theirs (a multiple root
    keeps one vector per multiplicity); a dependent one replaces a twin with a larger backward error."""
    for j in range(len(s)):
        if not err[j] <= CERT_TOL:
            continue
        x = X[:, j] / np.linalg.norm(X[:, j])
        same = [i for i, si in enumerate(found["s"]) if abs(si - s[j]) <= SAME * abs(s[j])]
        if same:
            B = np.array([found["X"][i] / np.linalg.norm(found["X"][i]) for i in same]).T
            coef = np.linalg.lstsq(B, x, rcond=None)[0]
            if np.linalg.norm(x - B @ coef) <= 1e-6:
                i = same[int(np.argmax(np.abs(coef)))]
                if len(same) == 1 and eta[j] < found["eta"][i]:
                    found["s"][i], found["X"][i] = s[j], X[:, j]
                    found["eta"][i], found["err"][i] = eta[j], err[j]
                continue
        for key, v in (("s", s[j]), ("X", X[:, j]), ("eta", eta[j]), ("err", err[j])):
            found[key].append(v)


def _count(s):
    return int(np.sum(np.where(np.asarray(s).imag > 0, 2, 1)))


def solve(P: LumpedPencil, guess_sources, model_name=""):
    """(s [p], X [n, p] in q, eta [p], err [p]) of every non-zero root, certified to CERT_TOL.

    guess_sources: callables, each returning (s, t) guesses (Im s >= 0, t in P's
    coordinates); the next is tried only while roots are missing. Each guess is refined in P
    and, where that does not certify, in the mixed form (``MixedPencil``). Refuses (RotortrainError
    naming the least accurate root) when the roots cannot be certified and counted."""
    found = {"s": [], "X": [], "eta": [], "err": []}
    worst = None
    forms = [P, MixedPencil(P)]
    for source in guess_sources:
        g = source()
        if g is None or not len(g[0]):
            continue
        s0, T0 = np.asarray(g[0], complex), np.asarray(g[1], complex)
        ok = np.isfinite(s0) & (s0 != 0) & (np.abs(s0) < 1e150) & np.all(np.isfinite(T0), axis=0)
        s0, Xq = s0[ok], P.to_q(T0[:, ok])                 # guesses in q
        for form in forms:
            s, X = refine(form, s0, form.from_q(Xq))
            s, X = newton(form, s, X)
            s, eta, err = polish(form, s, X)
            X = form.to_q(X)
            _merge(found, s, X, eta, err)
            bad = np.flatnonzero(~(err <= CERT_TOL))
            if bad.size:
                j = bad[np.argmax(np.where(np.isfinite(err[bad]), err[bad], np.inf))]
                if worst is None or not err[j] <= worst[1]:
                    worst = (s[j], err[j])
            if _count(found["s"]) >= P.expected and max(found["eta"], default=0.0) <= GOOD:
                break
        if _count(found["s"]) >= P.expected:
            break
    got = _count(found["s"])
    if got != P.expected:
        detail = ""
        if worst is not None:
            z = worst[0]
            detail = (f"; the least accurate root s = {z.real:.6g} {z.imag:+.6g}j 1/s "
                      f"({abs(z.imag) / (2 * np.pi):.6g} Hz) has an estimated relative error "
                      f"{worst[1]:.2g}")
        raise RotortrainError(
            f"fem: damped modes of model '{model_name}': {got} of {P.expected} eigenvalues "
            f"certified to {CERT_TOL:g} relative{detail}; the damped FEM refuses rather than "
            "report uncertified numbers (use --solver tmm)")
    s = np.array(found["s"], complex)
    X = np.array(found["X"], complex).T.reshape(len(P.m), len(s))
    return s, X, np.array(found["eta"]), np.array(found["err"])


def _twist_states(M, C, K, free_root, rigid_damped):
    """(A, B, first): s B z = A z of the first-order form in twist coordinates, the state
    z = (a', b, b') (rigid motion damped) or (b, b') (free root condensed: S the Schur
    complement), and the row where b starts in z."""
    off = 1 if free_root else 0
    m = M.shape[0] - off
    if free_root and rigid_damped:
        from .eigen import _rigid_damped_pencil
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
    lo, hi = int(np.floor(np.log10(sizes.min()))) - 1, int(np.ceil(np.log10(sizes.max()))) + 1
    out_s, out_X = [], []
    for j in range(max(lo, -300), min(hi, 300) + 1):
        sigma = 10.0 ** j
        Dr, Dc = (x[0] for x in F.scaling(np.array([sigma])))
        Q0 = (sigma * sigma * M + sigma * C + K) * np.outer(Dr, Dc)
        rhs = np.hstack([(2.0 * sigma * M + C) * Dr[:, None], M * Dr[:, None]])
        try:
            Z = np.linalg.solve(Q0, rhs) * Dc[:, None]
        except np.linalg.LinAlgError:
            continue
        A = np.zeros((2 * n, 2 * n))
        A[:n] = -Z
        A[n:, :n] = np.eye(n)
        with np.errstate(all="ignore"):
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
    if not out_s:
        return None
    return np.array(out_s), P.from_q(F.to_q(np.array(out_X).T))
