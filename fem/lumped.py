"""Undamped lumped trees (disks, shafts, gears, grounded disks) in ``fem.modes``, MCS.

The minimal coordinates q (one per free kinematic group, seed eq. 4-7) are assembled in
O(n) (``minimal_factor``: M diagonal, K = F^T F with one row sqrt(k)(f_b e_B - f_a e_A) per
shaft) and cached on the model; omega are the singular values of G = F M^-1/2 and
q = M^-1/2 y with y the right singular vectors. Solver by size and shape (``solve``):

* n <= JACOBI_MAX: the one-sided Jacobi SVD (LAPACK dgejsv, high relative accuracy; at
  this size about as fast as a symmetric solver) of the same dense matrices as every other
  undamped rigid-blade model (``fem.eigen.undamped_svd``), so small models' numbers are
  those of the general path to the last bit;
* a chain (coordinates in a row, springs to ground at its ends only): A = G^T G is
  tridiagonal; its eigenvectors by divide and conquer (dstevd), or MRRR (dstemr, which
  keeps graded chains) when those fail the certificate; omega^2 = the Rayleigh quotient
  |G y|^2 / |y|^2 with the exact bidiagonal G, certified mode by mode against the singular
  values of G by dqds (LAPACK dlasq1, high relative accuracy) to RQ_TOL; a chain that
  fails with both goes to the Jacobi SVD of G;
* any other tree: dense ``eigh`` of A (dsyevr) and the same Rayleigh quotients, accepted
  when the predicted error of every quotient, sum_i min(1, d/|l_i - l_j|)^2 |l_i - l_j| / l_j
  with d = n eps l_max (eigh's backward error), is below RQ_TOL; else the Jacobi SVD.
The rigid-body mode of a free tree is exact (s = 0, the gear-ratio vector), as elsewhere.
fem never imports tmm.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from rotortrain.common import kinematic_groups, rigid_body_shape, springs

from .constraints import mcs_projection
from .eigen import svd_factor, undamped_svd
from .twist import group_columns, stiffness_factor

JACOBI_MAX = 40       # up to this many coordinates: the Jacobi SVD (cheap at this size)
SPARSE_MIN = 200      # more coordinates: F and G are kept sparse
RQ_TOL = 1e-12        # accepted error of a Rayleigh quotient (relative, omega^2)
_EPS = np.finfo(float).eps
_ATTR = "_rotortrain_fem_lumped"


def minimal_factor(model):
    """(diag M [n], rows): the minimal coordinates' inertia (J f^2 summed per free group,
    kg m^2) and the rows of F (K = F^T F), each a dict column -> sqrt(k) (w f_b, -f_a) per
    shaft (w = 1) or elastic gear mesh (w = 1 / ratio), springs between two grounded groups
    dropped; O(n), no dense matrix."""
    free, col, group_of, factor = group_columns(model)
    m = np.zeros(len(free))
    for dsk in model.disks:
        g = group_of[dsk.id]
        if g in col:
            m[col[g]] += dsk.inertia * factor[dsk.id] ** 2
    rows = []
    for sh in springs(model):                 # shafts, then elastic gear meshes
        row = {}
        root_k = math.sqrt(sh.stiffness)
        for disk_id, sign in ((sh.between[1], sh.weight), (sh.between[0], -1.0)):
            g = group_of[disk_id]
            if g in col:
                row[col[g]] = row.get(col[g], 0.0) + sign * root_k * factor[disk_id]
        if row:
            rows.append(row)
    return m, rows


def chain_order(rows, n):
    """Coordinates in chain order, or None if the rows of F are not a chain (degree <= 2,
    springs to ground only at the two ends)."""
    edges = [tuple(r) for r in rows if len(r) == 2]
    ground = {next(iter(r)) for r in rows if len(r) == 1}
    nbr = [[] for _ in range(n)]
    for a, b in edges:
        nbr[a].append(b)
        nbr[b].append(a)
    if n < 2 or any(len(x) > 2 for x in nbr) or len(edges) != n - 1:
        return None
    order, prev = [next(i for i in range(n) if len(nbr[i]) == 1)], -1
    while len(order) < n:
        nxt = [j for j in nbr[order[-1]] if j != prev]
        prev = order[-1]
        order.append(nxt[0])
    if len(ground) > 2 or any(g not in (order[0], order[-1]) for g in ground):
        return None
    if len(ground) == 2 and order[0] == order[-1]:
        return None
    return order


_DLASQ1 = []


def dlasq1():
    """LAPACK dlasq1 (dqds: all singular values of a bidiagonal, high relative accuracy) from
    scipy's public ``scipy.linalg.cython_lapack`` table, called through ctypes; None when
    that table does not carry it."""
    if not _DLASQ1:
        fn = None
        try:
            import ctypes

            import scipy.linalg.cython_lapack as cython_lapack
            capsule = cython_lapack.__pyx_capi__["dlasq1"]
            api = ctypes.pythonapi
            api.PyCapsule_GetName.restype = ctypes.c_char_p
            api.PyCapsule_GetName.argtypes = [ctypes.py_object]
            api.PyCapsule_GetPointer.restype = ctypes.c_void_p
            api.PyCapsule_GetPointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
            pointer = api.PyCapsule_GetPointer(capsule, api.PyCapsule_GetName(capsule))
            dbl, i32 = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
            fn = ctypes.CFUNCTYPE(None, i32, dbl, dbl, dbl, i32)(pointer)
        except (ImportError, KeyError, AttributeError, ValueError, TypeError):
            fn = None
        _DLASQ1.append(fn)
    return _DLASQ1[0]


def golub_kahan_singular_values(e):
    """Every singular value (ascending) of the bidiagonal whose Golub-Kahan tridiagonal
    [[0, B], [B^T, 0]] (zero diagonal) has off-diagonal ``e`` (B interleaved: diagonal e[0],
    e[2], ...; superdiagonal e[1], e[3], ...; a zero last diagonal when the tridiagonal has
    odd size), by dlasq1 (O(n^2)); None when dlasq1 is unavailable or fails."""
    import ctypes

    fn = dlasq1()
    if fn is None:
        return None
    p = (len(e) + 2) // 2
    d = np.zeros(p)
    d[:len(e[0::2])] = np.abs(e[0::2])
    f = np.ascontiguousarray(np.abs(e[1::2]), dtype=float)
    work = np.zeros(4 * p)
    n, info = ctypes.c_int(p), ctypes.c_int(0)
    dbl = ctypes.POINTER(ctypes.c_double)
    fn(ctypes.byref(n), d.ctypes.data_as(dbl), f.ctypes.data_as(dbl), work.ctypes.data_as(dbl),
       ctypes.byref(info))
    if info.value != 0:
        return None
    return np.sort(d)


class LumpedTree:
    """The cached minimal-coordinate data of one lumped model (see module docstring):
    m [n] (kg m^2), F and G = F M^-1/2 (dense up to SPARSE_MIN coordinates, else CSR),
    the exact rigid vector, the expansion to disk angles (angle = fac q[col], col -1 for a
    grounded disk) and, for a chain, its Golub-Kahan off-diagonal and tridiagonal A."""

    __slots__ = ("n", "m", "F", "G", "knorm", "rigid_q", "col", "fac", "identity", "chain",
                 "e", "ground", "tri", "small", "shafts")

    def __init__(self, model):
        m, rows = minimal_factor(model)
        n = self.n = len(m)
        self.m = m
        ri = np.array([i for i, r in enumerate(rows) for _ in r], int)
        ci = np.array([j for r in rows for j in r], int)
        vals = np.array([v for r in rows for v in r.values()], float)
        import scipy.sparse

        self.F = scipy.sparse.csr_matrix((vals, (ri, ci)), shape=(len(rows), n))
        self.G = scipy.sparse.csr_matrix((vals / np.sqrt(m)[ci], (ri, ci)),
                                         shape=(len(rows), n))
        if n <= SPARSE_MIN:
            self.F, self.G = self.F.toarray(), np.asfortranarray(self.G.toarray())
        self.knorm = None
        self.shafts = None        # (file model ref, coordinates, shaft arrays, rows), fem.modes
        rigid = rigid_body_shape(model)
        groups = [g for g in kinematic_groups(model) if not g.grounded]
        self.rigid_q = None if rigid is None else np.array([rigid[g.root] for g in groups])
        where = {}
        for j, g in enumerate(groups):
            for disk_id, f in g.factor.items():
                where[disk_id] = (j, f)
        self.col = np.array([where.get(d.id, (-1, 0.0))[0] for d in model.disks], int)
        self.fac = np.array([where.get(d.id, (-1, 0.0))[1] for d in model.disks], float)
        self.identity = bool(len(self.col) == n and np.array_equal(self.col, np.arange(n))
                             and np.all(self.fac == 1.0))
        self.small = None
        if n <= JACOBI_MAX:
            # the dense M^ = T^T M T and F of fem.modes' general path, the same BLAS calls,
            # so that a small model's numbers do not move by an ulp (the goldens)
            T = mcs_projection(model)[0]
            Mr = T.T @ np.diag([d.inertia for d in model.disks]) @ T
            self.small = svd_factor(stiffness_factor(model, 0, None), Mr)
        order = chain_order(rows, n) if n > JACOBI_MAX else None
        self.chain = None if order is None else np.array(order, int)
        if order is not None:
            self._chain_bidiagonal(rows, order)

    def _chain_bidiagonal(self, rows, order):
        """G in chain order: the Golub-Kahan off-diagonal e (signed entries of G along
        (ground row) - col - shaft row - col - ... - col - (ground row); several springs to
        ground at one end make one row, their root-sum-square) and A = G^T G tridiagonal."""
        d = 1.0 / np.sqrt(self.m)
        pos = {j: i for i, j in enumerate(order)}
        g_first = g_last = 0.0
        a, b = np.zeros(self.n - 1), np.zeros(self.n - 1)
        for r in rows:
            if len(r) == 1:
                (j, v), = r.items()
                if j == order[0]:
                    g_first += (v * d[j]) ** 2
                else:
                    g_last += (v * d[j]) ** 2
            else:
                lo, hi = sorted(r, key=pos.get)
                a[pos[lo]], b[pos[lo]] = r[lo] * d[lo], r[hi] * d[hi]
        inner = np.empty(2 * (self.n - 1))
        inner[0::2], inner[1::2] = a, b
        self.e = np.concatenate([[math.sqrt(g_first)] if g_first else [], inner,
                                 [math.sqrt(g_last)] if g_last else []])
        self.ground = (g_first, g_last)               # squared ground entries of G
        diag = np.zeros(self.n)
        diag[:-1] += a * a
        diag[1:] += b * b
        diag[0] += g_first
        diag[-1] += g_last
        self.tri = (diag, a * b, a, b)


def compiled(model) -> LumpedTree:
    """The model's LumpedTree, built once and cached on the model (a private attribute)."""
    c = model.__dict__.get(_ATTR)
    if c is None:
        if any(s.inertia > 0 for s in model.shafts):
            from .distributed import refuse

            refuse(model, "the FEM's lumped-tree solver (mesh it first: fem.distributed)")
        c = LumpedTree(model)
        object.__setattr__(model, _ATTR, c)
    return c


def _jacobi(c):
    """(omega [n_el], Y): every elastic mode by the Jacobi SVD of G (dgejsv)."""
    G = c.G.toarray() if not isinstance(c.G, np.ndarray) else c.G
    tall = G.shape[0] >= G.shape[1]
    A = G if tall else G.T
    if A.size == 0:
        return np.zeros(0), np.zeros((c.n, 0))
    sva, U, V, work, _, info = scipy.linalg.lapack.dgejsv(
        np.asfortranarray(A), joba=3, jobu=0, jobv=0 if tall else 3)
    if info != 0:
        raise RuntimeError(f"dgejsv failed (info = {info})")
    sv = sva * (work[0] / work[1])
    Y = V if tall else U[:, :A.shape[1]]
    order = np.argsort(sv, kind="stable")
    return sv[order], Y[:, order]


def _chain_products(c, Y):
    """(|G y|^2, A y) per column of Y (chain order), from the bidiagonal G."""
    diag, off, a, b = c.tri
    GY = a[:, None] * Y[:-1] + b[:, None] * Y[1:]
    g_first, g_last = c.ground
    norm2 = np.einsum("ij,ij->j", GY, GY) + g_first * Y[0] ** 2 + g_last * Y[-1] ** 2
    AY = diag[:, None] * Y
    AY[:-1] += off[:, None] * Y[1:]
    AY[1:] += off[:, None] * Y[:-1]
    return norm2, AY


def _chain(c, n_rigid):
    """(omega, Y in chain order, A Y, driver) by a tridiagonal solver with vectors and the
    Rayleigh quotients, each certified against dqds to RQ_TOL: divide and conquer (dstevd),
    then MRRR (dstemr, keeps graded chains); None when neither passes."""
    n_el = c.n - n_rigid
    w_ref = golub_kahan_singular_values(c.e)
    if w_ref is None or n_el <= 0:
        return None
    w_ref2 = w_ref[len(w_ref) - n_el:] ** 2
    diag, off = c.tri[:2]
    for driver in ("dstevd", "dstemr"):
        try:
            if driver == "dstevd":
                _, Y, info = scipy.linalg.lapack.dstevd(diag, off, compute_v=1)
                if info != 0:
                    continue
            else:
                Y = scipy.linalg.eigh_tridiagonal(diag, off, lapack_driver="stemr")[1]
        except (np.linalg.LinAlgError, ValueError):
            continue
        Y = np.ascontiguousarray(Y[:, n_rigid:])
        norm2, AY = _chain_products(c, Y)
        w2 = norm2 / np.einsum("ij,ij->j", Y, Y)
        if np.all(np.abs(w2 - w_ref2) <= RQ_TOL * w_ref2):
            return np.sqrt(w2), Y, AY, driver
    return None


def _dense(c, n_rigid):
    """(omega, Y) of a tree by dense eigh + Rayleigh quotients, or None when the predicted
    error of a quotient exceeds RQ_TOL."""
    G = c.G if isinstance(c.G, np.ndarray) else c.G.toarray()
    lam, Y = scipy.linalg.eigh(G.T @ G, driver="evr")
    lam_max = float(lam[-1]) if lam.size else 0.0
    Y = np.ascontiguousarray(Y[:, n_rigid:])
    GY = c.G @ Y
    w2 = np.einsum("ij,ij->j", GY, GY) / np.einsum("ij,ij->j", Y, Y)
    if w2.size and not w2[0] > 0.0:
        return None
    delta = c.n * _EPS * lam_max
    gaps = np.abs(w2[:, None] - np.concatenate([np.zeros(n_rigid), w2])[None, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        theta = np.where(gaps > 0.0, np.minimum(1.0, delta / gaps), 0.0)
    predicted = (theta ** 2 * gaps).sum(axis=1) / w2
    if not np.all(predicted <= RQ_TOL):
        return None
    return np.sqrt(w2), Y


def solve(model):
    """(s [modes], Q [n, modes] in q, rigid mask, residual, solver name) of an undamped
    lumped tree; the rigid-body mode first when the tree is free."""
    c = compiled(model)
    n_rigid = 0 if c.rigid_q is None else 1
    sqrt_m = np.sqrt(c.m)
    got = None
    if c.n > JACOBI_MAX and c.chain is not None:
        got = _chain(c, n_rigid)
        if got is not None:
            w, Yc, AY, driver = got
            s = _with_rigid(1j * w, n_rigid)
            sm = sqrt_m[c.chain][:, None]
            # (s^2 M + K) q = M^1/2 (A y + s^2 y) with q = M^-1/2 y, in chain order
            R = sm * (AY - (w * w)[None, :] * Yc)
            Qc = Yc / sm
            Q = np.empty((c.n, len(s)))
            Q[c.chain, n_rigid:] = Qc
            if n_rigid:
                Q[:, 0] = c.rigid_q
            res = residual_max(c, s[n_rigid:], R, Qc)
            name = ("tridiagonal divide and conquer (dstevd)" if driver == "dstevd" else
                    "tridiagonal MRRR (dstemr)") + ", Rayleigh quotients certified by dqds"
            return s, Q, _rigid_mask(len(s), n_rigid), res, name
    name = "Jacobi SVD (dgejsv)"
    if c.small is not None:
        sol = undamped_svd(None, None, c.rigid_q, factor=c.small)
        return sol.s, sol.q, sol.rigid, sol.residual, name
    if c.chain is None:
        got, name = _dense(c, n_rigid), "dense eigh (dsyevr) + Rayleigh quotients"
    if got is None:
        got, name = _jacobi(c), "Jacobi SVD (dgejsv)"
    w, Y = got
    s = _with_rigid(1j * w, n_rigid)
    Q = Y / sqrt_m[:, None]
    if n_rigid:
        Q = np.concatenate([c.rigid_q[:, None], Q], axis=1)
    R = (s * s).real[None, :] * (c.m[:, None] * Q) + c.F.T @ (c.F @ Q)
    return s, Q, _rigid_mask(len(s), n_rigid), residual_max(c, s, R, Q), name


def _with_rigid(s_el, n_rigid):
    return np.concatenate([np.zeros(n_rigid, complex), np.asarray(s_el, complex)])


def _rigid_mask(count, n_rigid):
    rigid = np.zeros(count, bool)
    rigid[:n_rigid] = True
    return rigid


def _knorm(c):
    """||K||_2 (N m/rad), the largest eigenvalue of K = F^T F: bisection on the
    tridiagonal K of a chain, dense for small trees, else Lanczos (ARPACK, fixed start)."""
    if c.knorm is None:
        if c.n == 0:
            c.knorm = 0.0
        elif c.chain is not None:
            diag, off = c.tri[:2]
            mc = c.m[c.chain]
            c.knorm = float(scipy.linalg.eigh_tridiagonal(
                diag * mc, off * np.sqrt(mc[:-1] * mc[1:]), eigvals_only=True, select="i",
                select_range=(c.n - 1, c.n - 1), lapack_driver="stebz")[0])
        elif isinstance(c.F, np.ndarray):
            c.knorm = float(np.linalg.eigvalsh(c.F.T @ c.F)[-1])
        else:
            from scipy.sparse.linalg import eigsh

            c.knorm = float(eigsh(
                (c.F.T @ c.F).tocsr(), k=1, which="LA", tol=1e-8, v0=np.ones(c.n),
                return_eigenvectors=False)[0])
    return c.knorm


def residual_max(c, s, R, Q):
    """max over columns of |R| / ((|s|^2 |M| + |K|) |q|) (2-norms), R = (s^2 M + K) q."""
    if Q.shape[1] == 0:
        return 0.0
    scale = (np.abs(s) ** 2 * float(np.max(c.m)) + _knorm(c)) * np.linalg.norm(Q, axis=0)
    r = np.linalg.norm(R, axis=0)
    ok = scale > 0
    return float(np.max(r[ok] / scale[ok], initial=0.0))


def expand(model, Q):
    """Physical disk angles X [n_disks, modes] = T q (eq. 4), grounded disks exactly 0."""
    c = compiled(model)
    if c.identity:
        return Q
    if c.n == 0:
        return np.zeros((len(c.col), Q.shape[1]))
    X = c.fac[:, None] * Q[np.maximum(c.col, 0)]
    X[c.col < 0] = 0.0
    return X
