"""Eigen-solutions of M q'' + C q' + K q = 0 in reduced coordinates, rigid modes exact.

* undamped (``undamped_svd``): w are the singular values of F C^-T with K = F^T F assembled
  exactly from the shafts and M = C C^T, by the Jacobi SVD (high relative accuracy);
* damped, MCS (``damped_twist``): the first-order form (seed eq. 10) in shaft-twist
  coordinates, where the rigid angle's stiffness row is exactly zero and is condensed;
* damped, RCS (``damped``): the first-order form with the rigid motion R (K R = 0, known
  from the topology) split off M-orthogonally, q = R a + W b.
In every case the rigid-body mode is s = 0 exactly, one entry per rigid degree of freedom.
The first-order solvers take ``residual=False`` where the caller refines the pairs and
computes the residual of the refined ones (``fem.modes``): the residual is then NaN.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg


@dataclass
class EigenSolution:
    """Eigenvalues s (1/s, Im >= 0) and reduced eigenvectors q (columns)."""

    s: np.ndarray
    q: np.ndarray
    rigid: np.ndarray  # bool per column
    residual: float


def _sym(a):
    return 0.5 * (a + a.T)


def _split_rigid(M, R):
    """W: orthonormal basis of {x : R^T M x = 0}."""
    if R is None:
        return np.eye(M.shape[0])
    return scipy.linalg.null_space((M @ R).T)


def damped(M, C, K, R=None, residual=True) -> EigenSolution:
    """First-order (state-space) eigenproblem with the rigid mode split off exactly.

    C and K need not be symmetric (Coriolis terms of the multiblade coordinates, eq. 48).
    """
    n = M.shape[0]
    W = _split_rigid(M, R)
    m = W.shape[1]
    Mb, Cb, Kb = _sym(W.T @ M @ W), W.T @ C @ W, W.T @ K @ W
    rigid_damped = R is not None and float(R[:, 0] @ C @ R[:, 0]) > 0.0
    if rigid_damped:
        # state (u = a', b, b'):  M_aa u' + C_aa u + C_ab b' + K_ab b = 0
        #                         M_bb b'' + C_ba u + C_bb b' + K_bb b = 0
        r = R[:, 0]
        A = np.zeros((1 + 2 * m, 1 + 2 * m))
        B = np.eye(1 + 2 * m)
        A[0, 0] = -float(r @ C @ r)
        A[0, 1:1 + m] = -(r @ K @ W)
        A[0, 1 + m:] = -(r @ C @ W)
        A[1:1 + m, 1 + m:] = np.eye(m)
        A[1 + m:, 0] = -(W.T @ C @ r)
        A[1 + m:, 1:1 + m] = -Kb
        A[1 + m:, 1 + m:] = -Cb
        B[0, 0] = float(r @ M @ r)
        B[1 + m:, 1 + m:] = Mb
    else:
        A = np.block([[np.zeros((m, m)), np.eye(m)], [-Kb, -Cb]])
        B = np.block([[np.eye(m), np.zeros((m, m))], [np.zeros((m, m)), Mb]])
    if A.shape[0]:
        s_all, Y = scipy.linalg.eig(A, B)
    else:
        s_all, Y = np.zeros(0, complex), np.zeros((0, 0), complex)
    keep = s_all.imag >= 0.0  # real LAPACK QZ: real roots have Im exactly 0, pairs conjugate
    s_all, Y = s_all[keep], Y[:, keep]
    off = 1 if rigid_damped else 0
    q = W @ Y[off:off + m, :]
    if rigid_damped:
        q = q + np.outer(R[:, 0], Y[0, :] / s_all)
    s, q, rigid = _with_rigid(s_all, q.astype(complex).reshape(n, len(s_all)),
                              None if R is None else R[:, :1])
    return EigenSolution(s=s, q=q, rigid=rigid,
                         residual=_residual(M, C, K, s, q) if residual else math.nan)


def undamped_indefinite(M, K, R=None, mechanisms=0) -> EigenSolution:
    """Symmetric pencil K q = lam M q for flexible blades, whose stiffness has no exact
    factor (spin softening). When K (rigid motion split off) is positive definite (its
    Cholesky factor exists) and has no mechanism, the flexibility pencil M q = (1/lam) K q is
    solved: it keeps the low modes accurate however fine the beam mesh (the stiffness pencil
    loses eps lam_max / lam on them), a very soft lag mode included. Otherwise the stiffness
    pencil: ``mechanisms`` (the exact zero-stiffness modes the model has, e.g. free hinges
    at rest: :func:`rotortrain.common.blade.flexible_mechanisms`) smallest |lam| are set to
    0, and lam < 0 is a divergence, reported as the real root s = +sqrt(-lam)."""
    n = M.shape[0]
    W = _split_rigid(M, R)
    Kw, Mw = _sym(W.T @ K @ W), _sym(W.T @ M @ W)
    definite = False
    if Kw.size and mechanisms == 0:
        try:
            scipy.linalg.cholesky(Kw, check_finite=False)
            definite = True
        except np.linalg.LinAlgError:
            definite = False
    lam = None
    if definite:
        try:
            mu, V = scipy.linalg.eigh(Mw, Kw)
            lam, V = 1.0 / mu[::-1], V[:, ::-1]
        except np.linalg.LinAlgError:
            lam = None
    if lam is None:
        lam, V = scipy.linalg.eigh(Kw, Mw)
        if mechanisms and lam.size:
            zero = np.argsort(np.abs(lam))[:int(mechanisms)]
            lam[zero] = 0.0
    s = np.where(lam >= 0, 1j * np.sqrt(np.abs(lam)), np.sqrt(np.abs(lam)) + 0j)
    s, q, rigid = _with_rigid(s, (W @ V).reshape(n, V.shape[1]),
                              None if R is None else R[:, :1])
    return EigenSolution(s=s, q=q, rigid=rigid, residual=_residual(M, None, K, s, q))


def _norm2(a) -> float:
    """Spectral norm: the largest |eigenvalue| of a symmetric matrix (Lanczos above 200
    rows), else the largest singular value; 0 for an empty or zero matrix."""
    if not a.size or not np.any(a):
        return 0.0
    if np.array_equal(a, a.T):
        if a.shape[0] > 200:           # Lanczos (ARPACK, fixed start vector) to 1e-12
            from scipy.sparse.linalg import ArpackError, eigsh
            try:
                return float(abs(eigsh(a, k=1, which="LM", tol=1e-12, v0=np.ones(a.shape[0]),
                                       return_eigenvectors=False)[0]))
            except ArpackError:
                pass
        lam = _eigvalsh(a)
        return float(max(abs(lam[0]), abs(lam[-1])))
    return float(np.linalg.norm(a, 2))


@functools.lru_cache(maxsize=64)
def _syevr_work(n):
    """(dsyevr, its lwork and liwork for order n) as scipy.linalg.eigvalsh computes them."""
    drv, drvlw = scipy.linalg.get_lapack_funcs(("syevr", "syevr_lwork"), (np.zeros(1),))
    lwork, liwork = scipy.linalg.lapack._compute_lwork(drvlw, n=n, lower=True)
    return drv, lwork, liwork


def _eigvalsh(a):
    """The eigenvalues of the real symmetric a (float64, finite), ascending: the LAPACK
    call of ``scipy.linalg.eigvalsh(a, check_finite=False)`` (dsyevr, lower, same
    workspace) without its per-call checks and workspace query (same numbers)."""
    if a.dtype != np.float64:
        return scipy.linalg.eigvalsh(a, check_finite=False)
    drv, lwork, liwork = _syevr_work(a.shape[0])
    w, _, m, _, info = drv(a=a, overwrite_a=False, lower=True, compute_v=0, lwork=lwork,
                           liwork=liwork)
    if info != 0:
        return scipy.linalg.eigvalsh(a, check_finite=False)    # its error message
    return w[:m]


def _residual(M, C, K, s, q, norms=None):
    """max over modes of |(s^2 M + s C + K) q| / ((|s|^2 |M| + |s| |C| + |K|) |q|), all modes
    at once (C None or zero: undamped); ``norms``: the spectral norms (|M|, |K|) if known."""
    if q.shape[1] == 0:
        return 0.0
    s = np.asarray(s, complex)
    s2 = s * s
    if not np.iscomplexobj(q) and not np.any(s2.imag):
        s2 = s2.real                                  # undamped: real arithmetic
    R = s2 * (M @ q) + K @ q
    nC = 0.0 if C is None else _norm2(C)
    if nC:
        R = R + s * (C @ q)
    mag2 = s.real ** 2 + s.imag ** 2
    nM, nK = (_norm2(M), _norm2(K)) if norms is None else norms
    scale = (mag2 * nM + np.sqrt(mag2) * nC + nK) * np.sqrt(np.einsum("ij,ij->j", q.conj(),
                                                                      q).real)
    r = np.sqrt(np.einsum("ij,ij->j", R.conj(), R).real)
    ok = scale > 0
    return float(np.max(r[ok] / scale[ok], initial=0.0))


def _with_rigid(s, q, R):
    """(s, q, rigid mask) with the exact rigid-body column R [n, 1] (s = 0) put first."""
    s = np.asarray(s, complex)
    rigid = np.zeros(len(s) + (0 if R is None else 1), bool)
    if R is None:
        return s, q, rigid
    rigid[0] = True
    return (np.concatenate([np.zeros(1, complex), s]),
            np.concatenate([np.asarray(R).reshape(-1, 1).astype(q.dtype), q], axis=1), rigid)


# --- twist coordinates (minimal coordinate set of a tree, see twist.py) -----------------

@dataclass
class SvdFactor:
    """What ``undamped_svd`` derives from (F, M) alone: M = C C^T, A = G = F C^-T (or G^T,
    Fortran order, the dgejsv input), K = F^T F and the spectral norms of M and K; a caller
    that solves one model repeatedly keeps it (fem/lumped.py)."""

    M: np.ndarray
    C: np.ndarray
    A: np.ndarray
    tall: bool
    K: np.ndarray
    norms: tuple


def svd_factor(F, M, cholesky=None, norm_m=None) -> SvdFactor:
    """The SvdFactor of (F, M); ``cholesky`` (= np.linalg.cholesky(M)) and ``norm_m``
    (= _norm2(M)) if already known (a speed sweep: M does not depend on the speed)."""
    C = np.linalg.cholesky(M) if cholesky is None else cholesky
    G = _solve_lower(C, F.T).T                                    # F C^-T
    tall = G.shape[0] >= G.shape[1]
    K = F.T @ F
    return SvdFactor(M=M, C=C, A=np.asfortranarray(G if tall else G.T), tall=tall, K=K,
                     norms=(_norm2(M) if norm_m is None else norm_m, _norm2(K)))


def _solve_lower(L, B):
    """L^-1 B for a lower-triangular L: the LAPACK call (dtrtrs) of
    ``scipy.linalg.solve_triangular(L, B, lower=True)`` without its per-call checks (same
    numbers); anything but two non-empty float64 arrays goes to scipy itself."""
    if L.dtype != np.float64 or B.dtype != np.float64 or B.size == 0 or L.ndim != 2:
        return scipy.linalg.solve_triangular(L, B, lower=True)
    if L.flags.f_contiguous:
        X, info = scipy.linalg.lapack.dtrtrs(L, B, lower=1, trans=0)
    else:                                  # the transposed system, as scipy solves it
        X, info = scipy.linalg.lapack.dtrtrs(L.T, B, lower=0, trans=1)
    if info != 0:
        return scipy.linalg.solve_triangular(L, B, lower=True)    # its error
    return X


def undamped_svd(F, M, rigid=None, factor=None) -> EigenSolution:
    """Undamped modes from the stiffness factor K = F^T F (F: one row per shaft twist, with
    sqrt(k) and the gear factors, then the blade-coordinate rows) and M = C C^T.

    w_j are the singular values of G = F C^-T, computed by the preconditioned Jacobi SVD
    (LAPACK dgejsv), which keeps high relative accuracy for graded G = D1 X D2 (a stiffness
    ratio of 1e12, inertias over 12 decades); q = C^-T y with y the right singular vectors.
    rigid: the exact rigid-body vector in q (then G has one row fewer than columns).
    factor: ``svd_factor(F, M)`` if already known (F and M are then not read).
    """
    f = svd_factor(F, M) if factor is None else factor
    n, A = f.M.shape[0], f.A
    if A.size == 0:
        sv, Y = np.zeros(0), np.zeros((n, 0))
    else:
        sva, U, V, work, _, info = scipy.linalg.lapack.dgejsv(
            A, joba=3, jobu=0, jobv=0 if f.tall else 3)
        if info != 0:
            raise RuntimeError(f"dgejsv failed (info = {info})")
        sv = sva * (work[0] / work[1])
        Y = V if f.tall else U[:, :A.shape[1]]       # right singular vectors of G
    order = np.argsort(sv, kind="stable")
    sv, Y = sv[order], Y[:, order]
    # q = C^-T y: LAPACK dtrtrs on the F-ordered C^T, as scipy.linalg.solve_triangular calls it
    Q, info = (scipy.linalg.lapack.dtrtrs(f.C.T, Y, lower=0, trans=0) if Y.size
               else (np.zeros((n, len(sv))), 0))
    if info != 0:
        raise RuntimeError(f"dtrtrs failed (info = {info})")
    s, q, rigid_mask = _with_rigid(1j * sv, Q.reshape(n, len(sv)),
                                   None if rigid is None else np.reshape(rigid, (-1, 1)))
    return EigenSolution(s=s, q=q, rigid=rigid_mask,
                         residual=_residual(f.M, None, f.K, s, q, f.norms))


def _rigid_damped_pencil(M, C, K):
    """s B z = A z for the state z = (a', b, b') of a free root angle a whose rigid motion is
    damped (twist coordinates: K has no row or column for a)."""
    n = M.shape[0]
    m = n - 1
    A = np.zeros((1 + 2 * m, 1 + 2 * m))
    B = np.zeros((1 + 2 * m, 1 + 2 * m))
    A[0, 0], A[0, 1 + m:] = -C[0, 0], -C[0, 1:]
    A[1:1 + m, 1 + m:] = np.eye(m)
    A[1 + m:, 0], A[1 + m:, 1:1 + m], A[1 + m:, 1 + m:] = -C[1:, 0], -K[1:, 1:], -C[1:, 1:]
    B[0, 0], B[0, 1 + m:] = M[0, 0], M[0, 1:]
    B[1:1 + m, 1:1 + m] = np.eye(m)
    B[1 + m:, 0], B[1 + m:, 1 + m:] = M[1:, 0], M[1:, 1:]
    return A, B


def _twist_solution(M, C, K, s_all, Y, free_root, velocity_state,
                    residual=True) -> EigenSolution:
    """EigenSolution from first-order eigenpairs in twist coordinates: Y holds (a', b, b')
    (velocity_state) or (b, b'); a free root angle gets a = a'/s, or its condensation
    a = -M_ab b / M_aa, and the rigid mode s = 0 is put first."""
    n = M.shape[0]
    off = 1 if free_root else 0
    m = n - off
    first = 1 if velocity_state else 0
    b = Y[first:first + m, :]
    T = np.zeros((n, len(s_all)), complex)
    T[off:, :] = b
    if free_root:
        with np.errstate(divide="ignore", invalid="ignore"):   # s = 0 from the QZ: not
            T[0, :] = Y[0, :] / s_all if velocity_state else -(M[0, off:] @ b) / M[0, 0]
    e0 = None                                                  # finite, refused or redone
    if free_root:
        e0 = np.zeros((n, 1), complex)
        e0[0] = 1.0
    s, T, rigid = _with_rigid(s_all, T, e0)
    return EigenSolution(s=s, q=T, rigid=rigid,
                         residual=_residual(M, C, K, s, T) if residual else math.nan)


def damped_flexibility(M, C, K, free_root, rigid_damped=False,
                       residual=True) -> EigenSolution | None:
    """Damped modes in flexibility form, for stiff pencils (flexible blades): with the free
    root angle condensed (no damper on the rigid motion) as in :func:`damped_twist`,
    mu = 1/s are the eigenvalues of [[0, I], [-K_bb^-1 S, -K_bb^-1 C_bb]]. Its norm is
    ~ 1/|s_1|, so the low modes get a small relative error, where the stiffness form's QZ
    error is absolute, ~ eps ||M^-1 K|| (1e-6 relative on the first lag modes of a
    96-element blade). With a damper on the rigid motion (rigid_damped) the state is
    (a', b, b') as in :func:`damped_twist` and mu are the eigenvalues of A^-1 B of its pencil
    s B z = A z (A holds C_aa and K_bb, so it is invertible when both are). None when K_bb
    is singular (a free hinge at rest): use damped_twist."""
    n = M.shape[0]
    off = 1 if free_root else 0
    m = n - off
    if m == 0:
        return None
    Mbb, Cbb, Kbb = M[off:, off:], C[off:, off:], K[off:, off:]
    S = Mbb - np.outer(M[off:, 0], M[0, off:]) / M[0, 0] if free_root else Mbb
    try:
        lu = scipy.linalg.lu_factor(Kbb, check_finite=False)
    except (np.linalg.LinAlgError, ValueError):
        return None
    piv = np.abs(np.diag(lu[0]))
    if not np.all(np.isfinite(lu[0])) or piv.min() <= 1e-13 * piv.max():
        return None
    first = 0
    if free_root and rigid_damped:
        if not C[0, 0] > 0.0:
            return None
        A, B = _rigid_damped_pencil(M, C, K)
        try:
            X = scipy.linalg.lu_solve(scipy.linalg.lu_factor(A, check_finite=False), B,
                                      check_finite=False)
        except (np.linalg.LinAlgError, ValueError):
            return None
        if not np.all(np.isfinite(X)):
            return None
        first = 1
    else:
        X = np.zeros((2 * m, 2 * m))
        X[:m, m:] = np.eye(m)
        X[m:, :m] = -scipy.linalg.lu_solve(lu, _sym(S), check_finite=False)
        X[m:, m:] = -scipy.linalg.lu_solve(lu, Cbb, check_finite=False)
    mu, Y = scipy.linalg.eig(X)
    ok = mu != 0
    s_all = 1.0 / mu[ok]
    Y = Y[:, ok]
    keep = s_all.imag >= 0.0
    s_all, Y = s_all[keep], Y[:, keep]
    real = np.abs(s_all.imag) <= 1e-14 * np.abs(s_all)
    s_all[real] = s_all[real].real
    return _twist_solution(M, C, K, s_all, Y, free_root, bool(first), residual)


def damped_twist(M, C, K, free_root, rigid_damped, residual=True) -> EigenSolution:
    """First-order problem in twist coordinates (C, K may be non-symmetric: mbc Coriolis).

    With a free root angle a: if no damper acts on the rigid motion (rigid_damped False),
    a is condensed as in ``undamped_twist`` (S b'' + C_bb b' + K_bb b = 0); otherwise the
    state is (a', b, b') and the rigid motion decays at its own real rate.
    """
    n = M.shape[0]
    off = 1 if free_root else 0
    m = n - off
    Mbb, Cbb, Kbb = M[off:, off:], C[off:, off:], K[off:, off:]
    if free_root and rigid_damped:
        A, B = _rigid_damped_pencil(M, C, K)
    else:
        S = Mbb
        if free_root:
            S = Mbb - np.outer(M[off:, 0], M[0, off:]) / M[0, 0]
        A = np.block([[np.zeros((m, m)), np.eye(m)], [-Kbb, -Cbb]])
        B = np.block([[np.eye(m), np.zeros((m, m))], [np.zeros((m, m)), _sym(S)]])
    if A.shape[0]:
        s_all, Y = scipy.linalg.eig(A, B)
    else:
        s_all, Y = np.zeros(0, complex), np.zeros((0, 0), complex)
    keep = s_all.imag >= 0.0  # real LAPACK QZ: real roots have Im exactly 0, pairs conjugate
    s_all, Y = s_all[keep], Y[:, keep]
    return _twist_solution(M, C, K, s_all, Y, free_root, bool(free_root and rigid_damped),
                           residual)
