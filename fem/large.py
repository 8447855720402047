"""Selected modes of large undamped lumped trees (``fem.modes`` with count or fmax), O(n) memory.

Used by ``fem.modes`` for a lumped tree of more than SELECT_MIN minimal coordinates when
count or fmax is given, and for every mode of a tree (not a chain) of more than ALL_MIN
coordinates; no dense matrix is formed (a 50 000-disk chain takes a few MB besides
the listing). On the minimal coordinates q (``fem.lumped``: M = diag m, K = F^T F, one row of F
per shaft) the coordinates form a tree (one edge per shaft row, springs to ground on the
diagonal):

* the count N(lam) = number of eigenvalues of (K, M) below lam is the number of negative
  pivots of the LDL^T factorisation of K - lam M in leaves-first order (Sylvester's law of
  inertia), which on a tree has no fill-in. The Schur complements are formed in series-spring
  form: a child i joined to its parent by the row u e_i + v e_p with eliminated diagonal
  z_i (its ground spring, - lam m_i, and its own children's terms) has the pivot
  D_i = u^2 + z_i and adds v^2 z_i / D_i to its parent (no cancellation of u^2 against
  u^2 v^2 / D_i, so graded trees keep their relative accuracy); one O(n) pass in Numba
  (``fem._tree_ldl``, compiled once and cached);
* eigenvalues: a chain (``lumped.LumpedTree.e``) by bisection of its Golub-Kahan
  tridiagonal for the wanted indices (LAPACK dstebz, zero diagonal: high relative accuracy,
  as ``fem.frequencies``); any other tree by bisection on the count to a relative 1e-15 in
  lam, a cluster of m equal roots bisected once and listed m times (the count certifies
  every root, so no mode is missed: the count jumps by exactly the listed entries);
* shapes: block inverse iteration (the same elimination solves K - sigma M, sigma =
  lam (1 - 1e-9); graded trees keep accurate vectors, where a general sparse LU did not) with as
  many columns as entries of that root are listed (roots within GROUP_RTOL of each other:
  one block, split by Rayleigh-Ritz), M-orthonormalised (QR of M^1/2 X): a
  repeated root gets an orthonormal basis of its eigenspace in O(n m^2), m the entries
  listed (not the multiplicity). omega^2 of each shape's Rayleigh quotient |G y|^2 / |y|^2
  must agree with the certified root to RQ_CHECK, else RotortrainError names the mode.
fem never imports tmm.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from rotortrain.common import RotortrainError
from rotortrain.common.results import check_listing

SELECT_MIN = 200      # more minimal coordinates + count or fmax: this module
ALL_MIN = 1000        # more coordinates, no chain: every mode by this module too (dense
                      # eigh / Jacobi SVD are O(n^3): 33 s on a 1 000-branch hub, this 1 s)
RQ_CHECK = 1e-9       # Rayleigh quotient of a shape vs its certified root (relative)
GROUP_RTOL = 1e-6     # roots closer than this (relative, lam) share one inverse-iteration block
BISECT_RTOL = 1e-15   # bisection on the count stops at this relative width (lam)
_TINY_TOL = 4.0 * np.finfo(float).tiny
_ATTR = "_rotortrain_fem_large"


class TreeCount:
    """The tree of the minimal coordinates (``fem._tree_ldl``): parent [n] (-1 at a root),
    the edge row's entries u (at the node) and v (at the parent) as u2, v2, uv, the ground
    diagonal g, inertia m, the leaves-first order; built once per model."""

    __slots__ = ("n", "parent", "u2", "v2", "uv", "g", "m", "order")

    def __init__(self, c):
        F = c.F.tocsr() if scipy.sparse.issparse(c.F) else scipy.sparse.csr_matrix(c.F)
        n = self.n = c.n
        self.m = np.ascontiguousarray(c.m, float)
        g = np.zeros(n)
        nbr = [[] for _ in range(n)]
        for r in range(F.shape[0]):
            lo, hi = F.indptr[r], F.indptr[r + 1]
            cols, vals = F.indices[lo:hi], F.data[lo:hi]
            if len(cols) == 1:
                g[cols[0]] += vals[0] ** 2
            elif len(cols) == 2:
                a, b = int(cols[0]), int(cols[1])
                nbr[a].append((b, float(vals[0]), float(vals[1]), r))
                nbr[b].append((a, float(vals[1]), float(vals[0]), r))
        self.g = g
        parent = np.full(n, -1, np.int64)
        via = np.full(n, -1, np.int64)                              # the edge to the parent
        u2, v2, uv = np.zeros(n), np.zeros(n), np.zeros(n)
        seen = np.zeros(n, bool)
        order = []
        for start in range(n):
            if seen[start]:
                continue
            seen[start] = True
            queue = [start]
            for i in queue:                                   # breadth first
                for j, ui, uj, r in nbr[i]:
                    if r == via[i]:
                        continue
                    if seen[j]:
                        raise ValueError("not a tree")      # a loop or parallel shafts
                    seen[j], parent[j], via[j] = True, i, r
                    u2[j], v2[j], uv[j] = uj * uj, ui * ui, ui * uj
                    queue.append(j)
            order.extend(queue)
        self.parent, self.u2, self.v2, self.uv = parent, u2, v2, uv
        self.order = np.array(order[::-1], np.int64)               # leaves first

    def count(self, lam):
        """Number of eigenvalues of (K, M) below lam (rad^2/s^2), rigid mode included."""
        from ._tree_ldl import inertia_count

        return int(inertia_count(self.order, self.parent, self.u2, self.v2, self.g, self.m,
                                 float(lam)))

    def solve(self, sigma, b):
        """(K - sigma M)^-1 b, b [n, p] (N m) -> [n, p] (rad)."""
        from ._tree_ldl import shifted_solve

        return shifted_solve(self.order, self.parent, self.u2, self.v2, self.uv, self.g,
                             self.m, float(sigma), np.ascontiguousarray(b, float))


def tree_count(c):
    """The model's TreeCount (cached by ``compiled``), None when the coordinates are no tree."""
    try:
        return TreeCount(c)
    except ValueError:
        return None


def _upper(tc, want):
    """A lam with N(lam) >= want (Gershgorin bound of M^-1 K, doubled until it holds)."""
    rows = tc.g + tc.u2
    has = tc.parent >= 0
    np.add.at(rows, tc.parent[has], tc.v2[has])
    hi = 4.0 * float(np.max(rows / tc.m)) + 1.0
    while tc.count(hi) < want:
        hi *= 2.0
    return hi


def _bisect(tc, n_lo, want, lo, hi, c_lo, c_hi, out):
    """Fill out[(lam, multiplicity listed)] for the entries n_lo.. want-1 in (lo, hi]."""
    if c_lo >= want or c_hi <= max(c_lo, n_lo):
        return
    if hi <= lo * (1.0 + BISECT_RTOL) or hi - lo <= _TINY_TOL:
        out.append((math.sqrt(lo * hi), min(c_hi, want) - max(c_lo, n_lo), c_hi - c_lo))
        return
    mid = math.sqrt(lo * hi) if lo > 0.0 else 0.5 * hi
    c_mid = tc.count(mid)
    _bisect(tc, n_lo, want, lo, mid, c_lo, c_mid, out)
    _bisect(tc, n_lo, want, mid, hi, c_mid, c_hi, out)


def tree_eigenvalues(tc, n_rigid, want):
    """[(lam, entries listed, multiplicity)] of the entries n_rigid..want-1 (lam rad^2/s^2,
    ascending) by bisection on the count."""
    hi = _upper(tc, want)
    lo = hi
    for _ in range(2000):
        lo *= 1e-3
        if tc.count(lo) <= n_rigid:
            break
    out = []
    _bisect(tc, n_rigid, want, lo, hi, tc.count(lo), tc.count(hi), out)
    return out


def chain_eigenvalues(c, n_rigid, want):
    """[(lam, 1, 1)] of the entries n_rigid..want-1 of a chain: bisection of its Golub-Kahan
    tridiagonal (dstebz, zero diagonal, high relative accuracy)."""
    n_el = want - n_rigid
    if n_el <= 0:
        return []
    size = len(c.e) + 1
    first = size - (c.n - n_rigid)              # index of the smallest positive omega
    w = scipy.linalg.eigh_tridiagonal(np.zeros(size), np.abs(c.e), eigvals_only=True,
                                      select="i", select_range=(first, first + n_el - 1),
                                      lapack_driver="stebz", tol=_TINY_TOL)
    return [(float(x) ** 2, 1, 1) for x in np.sort(w)]


def _vectors(c, tc, lam, p):
    """p M-orthonormal vectors q [n, p] of the root lam by block inverse iteration with the
    tree solve (3 steps at sigma = lam (1 - 1e-9)), M-orthogonal to the rigid motion; the
    block is M-orthonormalised after every step, or (p > 32) after the last only."""
    n = c.n
    sigma = lam * (1.0 - 1e-9)
    i = np.arange(1, n + 1, dtype=float)[:, None]
    X = 1.0 + 0.5 * np.sin(1.7 * i * np.arange(1, p + 1) + 0.3 * np.arange(p))
    sqrt_m = np.sqrt(c.m)[:, None]
    rigid = c.rigid_q
    for step in range(3):
        X = tc.solve(sigma, c.m[:, None] * X)
        if rigid is not None:
            X -= np.outer(rigid, (c.m * rigid) @ X) / float(c.m @ rigid ** 2)
        if p <= 32 or step == 2:           # a wide block: one QR at the end (O(n p^2))
            X = np.linalg.qr(sqrt_m * X)[0] / sqrt_m
        else:                              # columns of one root stay independent
            X /= np.max(np.abs(X), axis=0)
    return X


def _groups(roots):
    """[(first, end)] runs of roots closer than GROUP_RTOL (relative in lam): one block each,
    so that the shapes of nearly equal roots come out M-orthogonal."""
    out, first = [], 0
    for j in range(1, len(roots) + 1):
        if j == len(roots) or roots[j][0] > roots[j - 1][0] * (1.0 + GROUP_RTOL):
            out.append((first, j))
            first = j
    return out


def selected_eigenvalues(c, tc, n_rigid, count, fmax, solver="fem.modes"):
    """[(lam, listed, multiplicity)] of the elastic entries wanted by count or fmax (the
    listing size checked before any shape is made)."""
    if count is not None or fmax is None:
        want = c.n if count is None else min(int(count), c.n)
    else:
        cap = (2.0 * math.pi * fmax * (1.0 + 1e-12)) ** 2 if math.isfinite(fmax) else math.inf
        want = c.n if not math.isfinite(cap) else min(tc.count(cap), c.n)
        if cap < math.inf and want < c.n and tc.count(cap * (1.0 + 1e-9)) > want:
            want = tc.count(cap * (1.0 + 1e-9))             # a root on the cap: keep it
    check_listing(want, len(c.col), solver)
    if c.chain is not None:
        return chain_eigenvalues(c, n_rigid, want)
    return tree_eigenvalues(tc, n_rigid, want)


def solve(model, c, count, fmax):
    """(s, Q [n, modes], n_rigid, R = (s^2 M + K) Q, solver name, diagnostics extras) of the
    selected modes of an undamped lumped tree, or None when its coordinates are no tree."""
    cached = model.__dict__.get(_ATTR)
    if cached is None:
        cached = tree_count(c)
        if cached is None:
            return None
        object.__setattr__(model, _ATTR, cached)
    tc = cached
    n_rigid = 0 if c.rigid_q is None else 1
    roots = selected_eigenvalues(c, tc, n_rigid, count, fmax)
    lam = np.array([r[0] for r in roots for _ in range(r[1])])
    F = c.F if scipy.sparse.issparse(c.F) else scipy.sparse.csr_matrix(c.F)
    K = (F.T @ F).tocsc()
    cols = [c.rigid_q[:, None]] if n_rigid else []
    for lo, hi in _groups(roots):
        listed = sum(r[1] for r in roots[lo:hi])
        X = _vectors(c, tc, roots[lo][0], listed)
        if hi - lo > 1:                 # close roots: one block, split by Rayleigh-Ritz
            X = X @ np.linalg.eigh(X.T @ (K @ X))[1]
        cols.append(X)
    Q = np.concatenate(cols, axis=1) if cols else np.zeros((c.n, 0))
    Qe = Q[:, n_rigid:]
    FQ = F @ Qe
    rq = np.einsum("ij,ij->j", FQ, FQ) / np.einsum("ij,ij->j", Qe * c.m[:, None], Qe)
    mismatch = np.abs(rq - lam) / lam if len(lam) else np.zeros(0)
    bad = np.flatnonzero(~(mismatch <= RQ_CHECK))
    if len(bad):
        j = int(bad[0])
        raise RotortrainError(
            f"fem.modes: the shape of mode {j + n_rigid + 1} ({math.sqrt(lam[j]) / 2 / math.pi:.9g}"
            f" Hz) does not reproduce its certified frequency (Rayleigh quotient off by "
            f"{mismatch[j]:.2g} relative, more than {RQ_CHECK:g}); use the tmm back-end")
    s = np.concatenate([np.zeros(n_rigid, complex), 1j * np.sqrt(lam)])
    name = ("Golub-Kahan bisection (dstebz)" if c.chain is not None else
            "bisection on the LDL^T inertia count of K - lam M") + \
        "; shapes by sparse block inverse iteration (O(n) memory)"
    extras = {"roots": [{"frequency_hz": math.sqrt(r[0]) / (2.0 * math.pi),
                         "multiplicity": int(r[2]), "listed": int(r[1])} for r in roots],
              "max_rayleigh_mismatch": float(mismatch.max()) if len(mismatch) else 0.0}
    R = K @ Q - (np.abs(s) ** 2)[None, :] * (c.m[:, None] * Q)
    return s, Q, n_rigid, R, name, extras
