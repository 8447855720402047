"""The two forms of a damped lumped tree's quadratic pencil Q(s) = s^2 M + s C + K that
``fem.pencil`` refines and certifies: ``LumpedPencil`` in shaft-twist coordinates (or the
minimal coordinates when the twists are not independent) and ``MixedPencil`` with the group
angles and the shaft twists both unknown (seed eq. 4-7; fem never imports tmm)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rotortrain.common import rigid_body_shape, springs

from .twist import group_columns, twist_basis


def _batch_scaling(M, C, K, a):
    """D [p, n] = diag(1 / sqrt(|s|^2 M_ii + |s| C_ii + K_ii)) for every |s| in a [p]: D Q(s) D
    has a unit-size diagonal."""
    g = (a * a)[:, None] * np.diag(M) + a[:, None] * np.diag(C) + np.diag(K)
    return 1.0 / np.sqrt(np.where(g > 0, g, 1.0))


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
    links = springs(model)                   # shafts, then elastic gear meshes
    k = np.array([sh.stiffness for sh in links], float)
    c = np.array([sh.damping for sh in links], float)
    basis = twist_basis(model, 0)
    shape = rigid_body_shape(model)
    V = np.zeros((len(links), n))
    for j, sh in enumerate(links):
        for disk_id, sign in ((sh.between[1], sh.weight), (sh.between[0], -1.0)):
            g = group_of[disk_id]
            if g in col:
                V[j, col[g]] += sign * factor[disk_id]
    if basis is not None:
        W = np.zeros((len(links), basis.L.shape[1]))
        W[np.arange(len(links)), basis.shaft_slots] = 1.0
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
