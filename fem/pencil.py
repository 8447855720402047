"""Damped lumped trees in ``fem.modes``: every eigenpair refined on the quadratic pencil
Q(s) = s^2 M + s C + K itself (minimal coordinates q, seed eq. 4-7; eq. 10 is only the
source of the guesses) and certified mode by mode.

A first-order QZ is backward stable in norm only: on a graded tree (inertias, stiffnesses
and dampers over many decades) a root much smaller than the largest, or one next to a huge
damper, comes out with an absolute error ~ eps max|s| (wrong digits, a wrong sign of Re s,
spurious real roots). Here:

* guesses (``fem.pencil_guesses``): the QZ of the first-order form of the chosen method,
  then, while roots are missing, shift-and-invert sweeps of the mixed form a decade at a
  time (every root of size ~ sigma to a few eps) and the balanced stiffness and
  flexibility forms;
* forms (``fem.pencil_forms``): shaft-twist coordinates (a stiff shaft's tiny twist is an
  unknown, not a difference of angles) and the mixed form with angles and twists both
  unknown (a resting disk far from the root is not a sum of twists either); each guess is
  refined in the twist form and, where that leaves a backward error above GOOD, in the
  mixed form, keeping the smaller;
* refinement (``refine``, ``newton``): inverse iteration y = Q(s)^-1 Q'(s) x on the scaled
  Q (unit diagonal: a graded tree is no harder than a uniform one) with s the nearest root
  of y^T Q(s) y = 0 (a cluster of equal guesses: block iteration and Rayleigh-Ritz), then
  Newton steps on the bordered system with the residual summed from the physical terms
  (J y, c tau, k tau): fixed-precision iterative refinement down to rounding level;
* sign: M, C, K are symmetric and M > 0, C, K >= 0 (a passive tree), so the Hermitian form
  m s^2 + c s + k = 0 with m = sum J |y|^2, c = sum c |tau|^2, k = sum k |tau|^2 of the
  refined x gives Re s = -c / 2m <= 0 exactly, and real roots <= 0: a mode whose Re s is
  below its own accuracy never reads as unstable;
* certificate (``polish``): the componentwise backward error eta = max_i |Q(s) x|_i /
  (|s|^2 J |x| + |s| |C| |x| + |K| |x|)_i (the physical terms at the eigenvalue's own |s|;
  rows below eps^2 of the largest floored), or, where smaller, the same residual weighted by
  the left vector w (what the eigenvalue sees); the condition kappa = (|s|^2 sum J |y|^2 +
  |s| sum c |tau|^2 + sum k |tau|^2 + the gear-factor term) / (|s| |x^T Q'(s) x|); the
  error estimate min(kappa eta, |w|^T |r| / |w^T Q' x|), plus the gap between the
  Hermitian and the Ritz s. Every root is certified to CERT_TOL and the roots are counted
  (2 n - the rigid-body zeros, a complex root counting twice; equal roots by the rank of
  their vectors), or ``solve`` refuses with a message naming the least accurate root.

fem never imports tmm.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from rotortrain.common import RotortrainError

from .pencil_forms import LumpedPencil, MixedPencil, _batch_scaling, lumped_pencil  # noqa: F401

CERT_TOL = 1e-9        # certified relative error of every eigenvalue (|ds| / |s|)
CLUSTER = 1e-9         # guesses this close (relative) are refined together (a multiple root)
NEAR_REAL = 1e-4       # a complex guess this near the real axis is refined with its conjugate
SAME = 1e-8            # two refined roots this close with parallel vectors are one root
ITERATIONS = 6
GOOD = 64 * np.finfo(float).eps   # a backward error this small needs no second form
FLOOR = np.finfo(float).eps ** 2   # backward-error floor relative to a mode's largest term
_EPS = np.finfo(float).eps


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


def root_bound(P):
    """An upper bound (1/s) on |s| of every root: for an eigenpair of the passive pencil
    x^H Q(s) x = m s^2 + c s + k = 0 with m, c, k >= 0 the Rayleigh quotients of M, C, K,
    so |s| <= c/m + sqrt(k/m) <= lam_max(M^-1 C) + sqrt(lam_max(M^-1 K)) (doubled for
    rounding). An iterate beyond it is divergence (a wrong root of a near-zero projected
    quadratic), not a refinement: it is dropped before s^2 M can overflow."""
    b = getattr(P, "base", P)
    if not len(b.m) or not np.all(b.m > 0):
        return np.inf
    d = 1.0 / np.sqrt(b.m)
    Vd = b.V * d
    Cs = Vd.T @ (b.c[:, None] * Vd) + np.diag(b.cd * d * d)
    Ks = Vd.T @ (b.k[:, None] * Vd)
    lam = [float(np.max(scipy.linalg.eigvalsh(A), initial=0.0)) for A in (Cs, Ks)]
    return 2.0 * (max(lam[0], 0.0) + np.sqrt(max(lam[1], 0.0))) + np.finfo(float).tiny


def _inverse_iteration(P, M, C, K, s, X):
    """Singleton guesses, all at once: y = Q(s)^-1 Q'(s) x on the scaled Q, then s = the
    root nearest s of the projected scalar quadratic y^T Q(s) y = 0, to convergence (an
    iterate beyond ``root_bound`` or not finite ends its column)."""
    Mr = None if P.rigid is None or P.rigid_damped else M @ P.rigid
    s, X = s.copy(), X.copy()
    smax = root_bound(P)
    live = np.abs(s) <= smax
    for _ in range(ITERATIONS):
        idx = np.flatnonzero(live)
        if not idx.size:
            break
        sg, Xc = s[idx], X[:, idx]
        Dr, Dc = P.scaling(np.abs(sg))
        Q = (sg * sg)[:, None, None] * M + sg[:, None, None] * C + K
        rhs = (2.0 * sg * (M @ Xc) + C @ Xc).T * Dr
        with np.errstate(all="ignore"):         # a near-singular Q(s): large, not inf
            Y = (_batch_solve(Q * Dr[:, :, None] * Dc[:, None, :], rhs) * Dc).T
            Y = Y / np.max(np.abs(Y), axis=0)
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
        ok = np.isfinite(w) & np.all(np.isfinite(Y), axis=0) & (np.abs(w) <= smax)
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
    smax = root_bound(P)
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
        with np.errstate(all="ignore"):     # a diverging step is dropped below, not inf
            z = _batch_solve(A, np.concatenate([-(r.T * Dr), np.zeros((p, 1))], axis=1))
            x_new = x + (z[:, :n] * Dc).T
            if Mr is not None:              # no rigid-body component (M-orthogonal to it)
                x_new = _deflate_rigid(P, Mr, x_new)
            s_new = sg + a * z[:, n]
        rr = real[idx]
        x_new[:, rr] = x_new[:, rr].real
        s_new[rr] = s_new[rr].real
        ok = np.isfinite(s_new) & (np.abs(s_new) <= smax) & np.all(np.isfinite(x_new), axis=0)
        s_new, x_new = np.where(ok, s_new, sg), np.where(ok, x_new, x)
        with np.errstate(all="ignore"):
            _, e = residuals(P, s_new, x_new)
        ok &= np.isfinite(e)
        cur_s[idx[ok]], cur_X[:, idx[ok]] = s_new[ok], x_new[:, ok]
        better = ok & (e < best[idx])
        best[idx[better]] = e[better]
        s[idx[better]], X[:, idx[better]] = s_new[better], x_new[:, better]
        if not ok.any():
            break
    return s, X


def _unit_columns(X):
    """X with each column scaled to a largest entry of 1 (a zero or non-finite column left
    as it is): the forms m, c, k of a column then cannot overflow."""
    X = np.array(X, complex)
    big = np.max(np.abs(X), axis=0, initial=0.0)
    ok = np.isfinite(big) & (big > 0)
    X[:, ok] /= big[ok]
    return X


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
    X = _unit_columns(X)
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
        # (mh = 0: a vector without angles, from a failed refinement; not certified below)
        s = np.where(real, near + 0j, -ch / np.where(mh > 0, 2.0 * mh, np.nan) + 1j * s.imag)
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
    return np.where(np.isfinite(s), s, ritz), np.minimum(eta, seen), err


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


def refuse(got, expected, worst, model_name):
    """RotortrainError: got of expected roots certified, naming the least accurate root
    ``worst`` = (s, estimated relative error) or None."""
    detail = ""
    if worst is not None:
        z = worst[0]
        detail = (f"; the least accurate root s = {z.real:.6g} {z.imag:+.6g}j 1/s "
                  f"({abs(z.imag) / (2 * np.pi):.6g} Hz) has an estimated relative error "
                  f"{worst[1]:.2g}")
    raise RotortrainError(
        f"fem: damped modes of model '{model_name}': {got} of {expected} eigenvalues "
        f"certified to {CERT_TOL:g} relative{detail}; the damped FEM refuses rather than "
        "report uncertified numbers (use --solver tmm)")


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
        s0, Xq = s0[ok], P.to_q(_unit_columns(T0[:, ok]))  # guesses in q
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
    if _count(found["s"]) != P.expected:
        refuse(_count(found["s"]), P.expected, worst, model_name)
    s = np.array(found["s"], complex)
    X = np.array(found["X"], complex).T.reshape(len(P.m), len(s))
    return s, X, np.array(found["eta"]), np.array(found["err"])
