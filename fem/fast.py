"""Frequencies-only fast path of the FEM back-end: ``rotortrain.fem.frequencies``.

Undamped lumped trees only (disks, shafts, gears, grounded disks), from the minimal-coordinate
matrices of :func:`rotortrain.fem.reduced_matrices` (eq. 4-7), in which M is diagonal, so
the pencil is the symmetric A = M^-1/2 K M^-1/2 with K = F^T F exactly
(:func:`rotortrain.fem.twist.stiffness_factor`, one row sqrt(k)(f_b e_B - f_a e_A) per
shaft) and omega = the singular values of B = F M^-1/2. The matrices are built once and
cached on the model object (a private attribute, as ``tmm.frequencies`` does). LAPACK path:

* ``dense`` (n <= DENSE_MAX): ``numpy.linalg.eigvalsh(A)`` (dsyevd). Its error is at most
  about n eps lambda_max, so when that bound exceeds 1e-11 of the smallest elastic lambda
  wanted (data over several decades) the Jacobi SVD of B (dgejsv, high relative accuracy,
  as ``fem.modes``) is used instead (``dense-jacobi``);
* ``tgk`` (a chain of n > CHAIN_MIN coordinates, springs to ground at its ends only): B is
  bidiagonal in chain order, and the Golub-Kahan tridiagonal [[0, B], [B^T, 0]] (zero
  diagonal, eigenvalues +-omega) is bisected by ``eigh_tridiagonal(..., 'stebz')`` for the
  wanted indices only, with an absolute tolerance at the underflow level: zero-diagonal
  bisection keeps high relative accuracy (Demmel-Kahan), so the lowest modes of a 10^4
  chain are as accurate as the highest; when more than n/8 modes (by count) are wanted,
  ``tgk-dqds``: every singular value of the bidiagonal B by LAPACK dlasq1 (dqds, also high
  relative accuracy, O(n^2)) from scipy's cython_lapack table;
* ``sparse`` (any other tree with n > DENSE_MAX and a count or fmax): ARPACK
  ``eigsh`` in shift-invert mode about a negative shift, on the sparse A.
fem never imports tmm.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from rotortrain.common import RotortrainError
from rotortrain.common.results import check_rpm, check_selection

from .canonical import canonical
from .lumped import chain_order, golub_kahan_singular_values, minimal_factor
from .modes import reduced_matrices
from .twist import stiffness_factor

DENSE_MAX = 200
CHAIN_MIN = 32        # longer chains take the Golub-Kahan path at any size
LARGE = 2000          # more disks: the minimal-coordinate factor is assembled sparse
_ATTR = "_rotortrain_fem_fast"
_TWO_PI = 2.0 * math.pi
_EPS = np.finfo(float).eps
_TINY_TOL = 4.0 * np.finfo(float).tiny


class _Compiled:
    __slots__ = ("n", "n_rigid", "path", "A", "B", "e", "zeros", "order_lo", "last", "sp")

    def __init__(self):
        self.last = ""
        self.sp = None


def _refuse(model):
    if model.rotors:
        raise RotortrainError(
            f"fem.frequencies: model '{model.name}' has rotors; the frequencies-only fast path "
            "covers undamped lumped trees (disks, shafts, gears): use rotortrain.fem.modes")
    if model.damped:
        raise RotortrainError(
            f"fem.frequencies: model '{model.name}' has dampers (complex modes); the "
            "frequencies-only fast path covers undamped lumped trees: use rotortrain.fem.modes")


def _compile(model):
    _refuse(model)
    c = _Compiled()
    c.n_rigid = 0 if any(d.grounded for d in model.disks) else 1
    if len(model.disks) <= LARGE:
        M, _, K = reduced_matrices(model)[:3]
        n = M.shape[0]
        d = 1.0 / np.sqrt(np.diag(M))
        F = stiffness_factor(model, 0, K)
        F = F[np.any(F != 0.0, axis=1)]
        c.A = np.ascontiguousarray(K * np.outer(d, d))
        rows = [{int(j): float(r[j]) for j in np.flatnonzero(r)} for r in F]
    else:
        m, rows = minimal_factor(model)
        n = len(m)
        d = 1.0 / np.sqrt(m)
        F = None
        c.A = None
    c.n = n
    order = chain_order(rows, n) if n > CHAIN_MIN else None
    if n <= DENSE_MAX and order is None:
        if F is None:
            F = np.zeros((len(rows), n))
            for i, r in enumerate(rows):
                for j, v in r.items():
                    F[i, j] = v
            c.A = np.ascontiguousarray((F.T @ F) * np.outer(d, d))
        c.B = F * d                          # omega = singular values of B
        c.path = "dense"
        object.__setattr__(model, _ATTR, c)
        return c
    import scipy.sparse

    ri = [i for i, r in enumerate(rows) for _ in r]
    ci = [j for r in rows for j in r]
    vals = [v * d[j] for r in rows for j, v in r.items()]
    c.B = scipy.sparse.csr_matrix((vals, (ri, ci)), shape=(len(rows), n))
    c.sp = (c.B.T @ c.B).tocsc()
    if order is not None:
        c.path = "tgk"
        pos = {j: i for i, j in enumerate(order)}
        first, last = order[0], order[-1]
        g_first = g_last = 0.0
        shaft = {}
        for r in rows:
            if len(r) == 1:
                (j, v), = r.items()
                if j == first:
                    g_first += (v * d[j]) ** 2
                else:
                    g_last += (v * d[j]) ** 2
            else:
                a_, b_ = sorted(r, key=pos.get)
                shaft[pos[a_]] = (abs(r[a_]) * d[a_], abs(r[b_]) * d[b_])
        # Golub-Kahan path: (ground row) - col - shaft row - col - ... - col - (ground row)
        e = [math.sqrt(g_first)] if g_first else []
        for i in range(n - 1):
            e.extend(shaft[i])
        if g_last:
            e.append(math.sqrt(g_last))
        c.e = np.array(e)
        size = len(e) + 1
        c.zeros = np.zeros(size)
        c.order_lo = size - (n - c.n_rigid)  # index of the smallest positive eigenvalue
    else:
        c.path = "sparse"
    object.__setattr__(model, _ATTR, c)
    return c


def _dense(c, want):
    lam = np.linalg.eigvalsh(c.A)
    lam_max = float(lam[-1]) if lam.size else 0.0
    lam[:c.n_rigid] = 0.0
    elastic = lam[c.n_rigid:want]
    if elastic.size and (not elastic[0] > 0.0 or c.n * _EPS * lam_max > 1e-11 * elastic[0]):
        c.last = "dense-jacobi"
        return _jacobi(c)[:want]
    c.last = "dense"
    return np.sqrt(lam[:want]) / _TWO_PI


def _jacobi(c):
    """All frequencies (Hz) by the Jacobi SVD of B (dgejsv, high relative accuracy)."""
    B = c.B.toarray() if hasattr(c.B, "toarray") else c.B     # sparse above SPARSE_MIN
    if B.shape[0] < B.shape[1]:
        B = np.vstack([B, np.zeros((B.shape[1] - B.shape[0], B.shape[1]))])
    sva, _, _, work, _, info = scipy.linalg.lapack.dgejsv(np.asfortranarray(B), joba=3,
                                                           jobu=3, jobv=3)
    if info != 0:
        raise RotortrainError(f"fem.frequencies: dgejsv failed (info = {info})")
    w = np.sort(sva * (work[0] / work[1]))
    w[:c.n_rigid] = 0.0
    return w / _TWO_PI


def _tgk(c, want, w_cap):
    n_el = want - c.n_rigid
    out = np.zeros(c.n_rigid)
    if w_cap is None and 8 * n_el > c.n:
        # many modes wanted: dqds for all of them beats bisecting each one (n^2 vs n_el n log)
        w = golub_kahan_singular_values(c.e)
        if w is not None:
            c.last = "tgk-dqds"
            w = w[len(w) - (c.n - c.n_rigid):][:max(n_el, 0)]
            return np.concatenate([out, w]) / _TWO_PI
    if w_cap is not None:
        w = scipy.linalg.eigh_tridiagonal(c.zeros, c.e, eigvals_only=True, select="v",
                                          select_range=(0.0, w_cap), lapack_driver="stebz",
                                          tol=_TINY_TOL)
        w = w[w > 1e-100 * float(np.max(c.e))]
    elif n_el > 0:
        w = scipy.linalg.eigh_tridiagonal(c.zeros, c.e, eigvals_only=True, select="i",
                                          select_range=(c.order_lo, c.order_lo + n_el - 1),
                                          lapack_driver="stebz", tol=_TINY_TOL)
    else:
        w = np.zeros(0)
    c.last = "tgk"
    return np.concatenate([out, np.sort(w)[:max(n_el, 0)] if w_cap is None else np.sort(w)]) \
        / _TWO_PI


def _sparse(c, want, w_cap):
    import scipy.sparse
    import scipy.sparse.linalg

    A = c.sp
    diag_mean = float(np.mean(A.diagonal()))
    sigma = -1e-6 * diag_mean
    k = want
    while True:
        k = min(k, c.n - 1)
        lam = scipy.sparse.linalg.eigsh(A, k=k, sigma=sigma, which="LM", tol=0.0,
                                        return_eigenvectors=False)
        lam = np.sort(lam)
        if w_cap is None or lam[-1] > w_cap ** 2 or k >= c.n - 1:
            break
        k *= 2
    lam[:c.n_rigid] = 0.0
    c.last = "sparse"
    w = np.sqrt(np.maximum(lam, 0.0))
    return w / _TWO_PI if w_cap is None else w[w <= w_cap] / _TWO_PI


def frequencies(model, rpm=0.0, count=None, fmax=None) -> np.ndarray:
    """Natural frequencies (Hz, ascending, the rigid-body mode as 0) of an undamped lumped
    tree from the FEM matrices; same contract as ``rotortrain.tmm.frequencies``.

    count: the first N modes; fmax: the modes with f <= fmax Hz (to 1e-12 relative, the
    accuracy of the roots); neither: all modes.
    Models with rotors or dampers raise RotortrainError (use ``fem.modes``).
    ``path(model)`` names the LAPACK path the last solve took.
    """
    from . import distributed

    if distributed.has_inertia(model):    # shafts with inertia: the default mesh
        if count is None and fmax is None:
            distributed.refuse(model, "fem.frequencies without count or fmax")
        model = distributed.meshed(model, distributed.DEFAULT_SHAFT_ELEMENTS)
    c = model.__dict__.get(_ATTR)
    if c is None:                         # assembled in the canonical order, as fem.modes
        c = _compile(canonical(model))
        object.__setattr__(model, _ATTR, c)
    if rpm != 0.0 or rpm.__class__ not in (float, int):
        check_rpm(rpm)
    if count is not None or fmax is not None:
        check_selection(count, fmax)
    want = c.n if count is None else min(int(count), c.n)
    w_cap = None if fmax is None or not math.isfinite(fmax) else _TWO_PI * fmax * (1 + 1e-12)
    if c.path == "tgk":
        out = _tgk(c, want, w_cap)
    elif c.path == "sparse" and (count is not None or w_cap is not None) and want < c.n // 2:
        out = _sparse(c, want, w_cap)
    elif c.A is not None:
        out = _dense(c, want)
    else:
        raise RotortrainError(f"fem.frequencies: all {c.n} modes of a {c.n}-coordinate tree "
                              "that is not a chain: give count or fmax")
    if fmax is not None:
        out = out[out <= fmax * (1.0 + 1e-12)]
    return out


def path(model) -> str:
    """The LAPACK path of the last ``frequencies`` solve of ``model``."""
    c = model.__dict__.get(_ATTR)
    return "" if c is None else c.last
