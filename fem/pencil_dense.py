"""Certificate and certified fallback for the damped first-order path of rotor models (dense
M, C, K of seed eq. 7 with the blade coordinates, eq. 35-48; fem never imports tmm).

The QZ of the first-order form (eq. 10) is backward stable in norm only: a huge damper
(a disk or lag damper of 1e10 ... 1e30) makes its absolute error ~ eps c / J on every root,
so the slow roots come out wrong (or exactly 0). Here:

* ``errors``: every refined eigenpair (s, x) gets a first-order error estimate on the
  quadratic pencil Q(s) = s^2 M + s C + K itself, |w^T r| / |s| |w^T Q'(s) x| with the left
  vector w (x when Q is symmetric, else the left null vector of the scaled Q(s)), plus the
  rounding of r (n eps |w|^T (|s|^2 |M| + |s| |C| + |K|) |x|): relative to |s|;
* ``solve``: where a root fails CERT_TOL, every root is sought again: guesses from the
  QZ and from shift-and-invert sweeps a decade at a time (each root of size ~ sigma to a
  few eps), Newton on the bordered system with the diagonally scaled Q (unit diagonal at
  |s|), certified by ``errors`` and counted (2 n less the rigid-body zeros), or refused
  with a message naming the least accurate root.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from rotortrain.common import RotortrainError

from .pencil import CERT_TOL, _count, _merge, refuse
from .pencil_guesses import decade_sweep

_EPS = np.finfo(float).eps
STEPS = 10


def _scale(M, C, K, a):
    g = a * a * np.abs(np.diag(M)) + a * np.abs(np.diag(C)) + np.abs(np.diag(K))
    return 1.0 / np.sqrt(np.where(g > 0, g, 1.0))


def _symmetric(M, C, K):
    """Symmetric to rounding (the collective and blade forms; mbc's Coriolis terms are not)."""
    return all(np.linalg.norm(A - A.T) <= 1e-13 * np.linalg.norm(A) for A in (M, C, K))


def errors(M, C, K, s, X):
    """Estimated relative error |ds| / |s| of each eigenpair (s_j, X[:, j]) (inf where
    the estimate is not finite or s = 0)."""
    n = M.shape[0]
    symmetric = _symmetric(M, C, K)
    out = np.full(len(s), np.inf)
    aM, aC, aK = np.abs(M), np.abs(C), np.abs(K)
    with np.errstate(all="ignore"):
        for j, (z, x) in enumerate(zip(np.asarray(s, complex), np.asarray(X, complex).T)):
            a = abs(z)
            if not (np.isfinite(z) and a > 0 and np.all(np.isfinite(x))):
                continue
            x = x / np.max(np.abs(x))
            Q = z * z * M + z * C + K
            r = Q @ x
            scale = (a * a * aM + a * aC + aK) @ np.abs(x)
            if symmetric:
                w = x
            else:
                d = _scale(M, C, K, a)
                w = d * np.linalg.svd((Q * np.outer(d, d)).T)[2][-1].conj()
                w = w / np.max(np.abs(w))
            den = a * abs(w @ ((2.0 * z * M + C) @ x))
            e = (np.abs(w) @ np.abs(r) + n * _EPS * (np.abs(w) @ scale)) / den
            out[j] = e if np.isfinite(e) else np.inf
    return out


def _deflate(Mr, r, x):
    """x less its component along the undamped rigid motion r (a root s != 0 has
    r^T M x = 0), removed only above its rounding level."""
    if Mr is None:
        return x
    alpha = (Mr @ x) / (Mr @ r)
    return x - r * alpha if abs(alpha) > 64.0 * _EPS * (np.abs(Mr) @ np.abs(x)) / abs(Mr @ r) else x


def newton(M, C, K, s0, x0, smax, rigid=None):
    """(s, x) by Newton on Q(s) x = 0, x_j = 1 (j the largest scaled entry), scaled
    bordered system, x kept M-orthogonal to the undamped rigid motion ``rigid``; (nan, x)
    when it leaves |s| <= smax or fails."""
    n = M.shape[0]
    Mr = None if rigid is None else M @ rigid
    z, x = complex(s0), np.array(x0, complex)
    real = z.imag == 0.0
    if real:
        x = x.real.astype(complex) if np.any(x.real) else x
    with np.errstate(all="ignore"):
        for _ in range(STEPS):
            a = abs(z)
            d = _scale(M, C, K, a)
            x = _deflate(Mr, rigid, x)
            x = x / np.max(np.abs(x))
            j = int(np.argmax(np.abs(x) / d))
            b = 0 if Mr is None else 1          # border r^T M dx = -r^T M x (and its
            A = np.zeros((n + 1 + b, n + 1 + b), complex)   # multiplier): Q(s) is nearly
            A[:n, :n] = (z * z * M + z * C + K) * np.outer(d, d)   # singular along r at
            A[:n, n] = d * ((2.0 * z * M + C) @ x) * a             # a small s
            A[n, j] = d[j]
            r = (z * z) * (M @ x) + z * (C @ x) + K @ x
            rhs = np.concatenate([-d * r, [0.0]])
            if b:
                u = d * Mr
                nu = np.max(np.abs(u))
                A[:n, n + 1], A[n + 1, :n] = u / nu, u / nu
                rhs = np.concatenate([rhs, [-(Mr @ x) / nu]])
            try:
                dz = np.linalg.solve(A, rhs)
            except np.linalg.LinAlgError:
                break
            step = a * dz[n]
            x, z = x + d * dz[:n], z + step
            if real:
                x, z = x.real.astype(complex), complex(z.real)
            if not (np.isfinite(z) and abs(z) <= smax and np.all(np.isfinite(x))):
                return np.nan, x
            if abs(step) <= 4.0 * _EPS * abs(z):
                break
        x = _deflate(Mr, rigid, x)
    return z, x


def sweep_guesses(M, C, K, hint):
    """(s, x) from shift-and-invert sweeps a decade at a time (``decade_sweep``) over the
    diagonal ratios k / c, c / J, sqrt(k / J) and the sizes ``hint``, Q scaled to a unit
    diagonal at sigma."""
    n = M.shape[0]
    dm, dc, dk = (np.abs(np.diag(A)) for A in (M, C, K))
    with np.errstate(all="ignore"):
        sizes = np.concatenate([dk / dc, dc / dm, np.sqrt(dk / dm), np.abs(hint)])
    sizes = sizes[np.isfinite(sizes) & (sizes > 0)]
    if not sizes.size:
        return np.zeros(0, complex), np.zeros((n, 0), complex)
    return decade_sweep(M, C, K, sizes, lambda sigma: (_scale(M, C, K, sigma),) * 2)


def _sign_safe(M, C, K, s, X):
    """Symmetric M > 0, C, K >= 0: Re s = -x^H C x / 2 x^H M x (never > 0), real roots the
    nearer root of the Hermitian quadratic; otherwise s unchanged."""
    if not _symmetric(M, C, K):
        return s
    if min(float(np.min(scipy.linalg.eigvalsh(A), initial=0.0)) for A in (C, K)) < 0:
        return s
    out = np.array(s, complex)
    for j, x in enumerate(np.asarray(X, complex).T):
        x = x / np.max(np.abs(x))
        m, c, k = (float((x.conj() @ A @ x).real) for A in (M, C, K))
        if out[j].imag != 0 and m > 0:
            out[j] = -c / (2.0 * m) + 1j * out[j].imag
    return out


def passive(M, C, K):
    """M, K symmetric and the damping part (C + C^T) / 2 >= 0, each to rounding (the skew
    part of C is gyroscopic, mbc eq. 48): no root has Re s > 0."""
    D = 0.5 * (C + C.T)
    tol = 1e-12 * float(np.linalg.norm(C))         # the rounding of the mbc transform
    return (all(np.linalg.norm(A - A.T) <= 1e-12 * np.linalg.norm(A) for A in (M, K))
            and float(np.min(np.linalg.eigvalsh(D), initial=0.0)) >= -tol)


def stable_sign(M, C, K, s, err):
    """s with Re s = 0 where a complex root of a passive pencil has 0 < Re s <= err |s|
    (its Re s is below its own certified accuracy: it reads as stable, never unstable)."""
    s = np.array(s, complex)
    if not s.size or not passive(M, C, K):
        return s
    fix = (s.imag != 0) & (s.real > 0) & (s.real <= np.asarray(err) * np.abs(s))
    s[fix] = 1j * s[fix].imag
    return s


def solve(M, C, K, guesses, expected, smax, model_name="", rigid=None):
    """(s [p], X [n, p], err [p]) of every non-zero root (Im >= 0), certified to CERT_TOL
    from the guesses (s, X) and the decade sweeps, or RotortrainError naming the least
    accurate root. rigid: the undamped rigid-body vector (deflated in Newton) or None."""
    found = {"s": [], "X": [], "eta": [], "err": []}
    worst = None
    hint = np.concatenate([np.asarray(g[0], complex) for g in guesses] or [np.zeros(0)])
    for s0, X0 in list(guesses) + [sweep_guesses(M, C, K, hint)]:
        s0, X0 = np.asarray(s0, complex), np.asarray(X0, complex)
        ok = np.isfinite(s0) & (s0 != 0) & (np.abs(s0) <= smax) & np.all(np.isfinite(X0), axis=0)
        pairs = [newton(M, C, K, z, x, smax, rigid) for z, x in zip(s0[ok], X0[:, ok].T)]
        pairs = [(z if z.imag >= 0 else z.conjugate(), x if z.imag >= 0 else x.conj())
                 for z, x in pairs if np.isfinite(z) and z != 0]
        if not pairs:
            continue
        s = np.array([p[0] for p in pairs])
        X = np.array([p[1] for p in pairs]).T
        s = _sign_safe(M, C, K, s, X)
        err = errors(M, C, K, s, X)
        _merge(found, s, X, err, err)
        bad = np.flatnonzero(~(err <= CERT_TOL))
        if bad.size:
            j = bad[np.argmax(err[bad])]
            if worst is None or not err[j] <= worst[1]:
                worst = (s[j], err[j])
        if _count(found["s"]) >= expected:
            break
    if _count(found["s"]) != expected:
        refuse(_count(found["s"]), expected, worst, model_name)
    s = np.array(found["s"], complex)
    return s, np.array(found["X"], complex).T.reshape(M.shape[0], len(s)), np.array(found["err"])


def root_bound(M, C, K):
    """|s| bound of every root (x^H Q(s) x = 0 with M = L L^T, doubled for rounding), as
    ``fem.pencil.root_bound`` for a dense pencil; inf when M is not positive definite."""
    Ms = 0.5 * (M + M.T)
    try:
        Lc = np.linalg.cholesky(Ms)
    except np.linalg.LinAlgError:
        return np.inf
    lam = []
    for A in (C, K):          # |y^H L^-1 A L^-T y| <= ||L^-1 A L^-T||_2 (M = L L^T)
        B = scipy.linalg.solve_triangular(Lc, scipy.linalg.solve_triangular(
            Lc, A, lower=True).T, lower=True)
        lam.append(float(np.linalg.norm(B, 2)) if B.size else 0.0)
    # s^2 + b s + c = 0 with |b| <= lam[0], |c| <= lam[1]: |s| <= |b| + sqrt(|c|)
    return 2.0 * (lam[0] + np.sqrt(lam[1])) + np.finfo(float).tiny
