"""Frequencies-only FEM speed sweep with flexible blades: ``rotortrain.fem.flexible_frequencies``.

Structure used (fem/beam.py, seed eq. 51-52): M does not depend on the rotor speed and
K(Omega) = K0 + Omega^2 K1 exactly (the centrifugal force P(x) and the spin softening
-m Omega^2 V are both proportional to Omega^2; the root spring and the shafts are not);
undamped only (no Coriolis term in the lag equation). The reduced (MCS, eq. 4-7) matrices
are assembled once, at Omega = 0 and 100 rad/s (tests/test_flexible_fast.py checks the
linearity at a third speed); they are sparse (a banded beam per rotor, its hub row, the
drive train).

Per speed (ascending order), with T = (K - sigma M)^-1 M (sigma < 0 below the spectrum,
one sparse LU; T is self-adjoint in the M inner product and keeps the rigid motion R
invariant, so the search runs in R's M-orthogonal complement like ``fem.modes``):

1. subspace iteration on T from the previous speed's Ritz block V (k = count + extra
   vectors, M-orthonormal): H = V^T M T V, Ritz values nu (lam = sigma + 1/nu), vectors
   X = V Y, residual r_j = T x_j - nu_j x_j (T is well conditioned on the wanted modes, so r
   is accurate to about eps nu_1 where K x would carry eps lam_max);
2. certificate (a-posteriori, per point): every residual relative to nu_j <= RES_TOL (1e-8);
   Ritz values whose intervals [nu_j -+ |r_j|_M] overlap form a cluster (a multiple or
   close eigenvalue) with the spectral norm of its residual block as radius; the cluster
   intervals disjoint (each then holds as many eigenvalues as Ritz values, Kahan-Parlett-
   Jiang); the Sylvester inertia of K - sigma' M (SuperLU in symmetric mode: no row
   pivoting, so diag U is the LDL^T pivot of the symmetrically permuted matrix) counting
   exactly n_rigid + n_certified eigenvalues below sigma', placed between the last wanted
   cluster and the next Ritz value. Then the j-th Ritz value is the j-th eigenvalue and the
   Kato-Temple bound rho^2 / gap (plus the rounding of lam = sigma + 1/nu) bounds its
   error, required <= BOUND_TOL (1e-11) relative in lam. The certificate is exact
   arithmetic on the computed operator: the sparse LU is backward stable at eps |L| |U|,
   the level at which K itself is assembled;
3. a point that does not pass after MAX_ITER iterations (e.g. a zero-frequency elastic
   mode: a free hinge at rest) is solved in full by the same dense symmetric-pencil solver
   ``fem.modes`` uses (``fem.eigen.undamped_indefinite``). The first speed starts from a
   fixed pseudo-random block.

K1 = (K(w1) - K0) / w1^2 with w1 = 100 rad/s: its rounding, eps |K(w1)| / w1^2, adds
eps |K| (Omega / w1)^2 to K(Omega), the assembly's own rounding level up to ~1000 rpm.

A mode that spin softening drives below zero stiffness (divergence, lam < 0) is listed at
0 Hz, as ``fem.modes`` does. fem never imports tmm.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from rotortrain.common import RotortrainError, rigid_body_shape
from rotortrain.common.blade import (check_blade_model, choose_representation,
                                     flexible_mechanisms, rpm_to_rad_s)
from rotortrain.common.limits import MAX_ELEMENTS, check_size
from rotortrain.common.results import check_rpm

from .canonical import canonical
from .assemble import physical_matrices
from .beam import DEFAULT_ELEMENTS
from .constraints import mcs_projection
from .eigen import undamped_indefinite

RES_TOL = 1e-8        # residual of T x - nu x, relative to nu (M norm)
BOUND_TOL = 1e-11     # Kato-Temple bound on lam, relative
MAX_ITER = 12         # subspace iterations per speed before the full solve
MAX_FIRST = 60        # iterations at the first speed (from a fixed pseudo-random block)
_TWO_PI = 2.0 * math.pi


class _Pencil:
    """Reduced M, K0, K1 (sparse CSC on one common pattern), the rigid vector R
    (M-normalised, or None) and sizes of one model (MCS coordinates, eq. 4-7: the same
    matrices as ``fem.reduced_matrices``, projected sparse)."""

    def __init__(self, model, representation, elements):
        self.model, self.representation = model, representation
        w1 = 100.0                        # rad/s: K1 = (K(w1) - K0) / w1^2 (K is linear in w^2)
        M, _, K0 = physical_matrices(model, 0.0, representation, "flexible", elements)
        Kw1 = physical_matrices(model, w1, representation, "flexible", elements)[2]
        n_extra = M.shape[0] - len(model.disks)       # the blade DOFs follow the disks
        E, roots = mcs_projection(model, n_extra)
        Es = scipy.sparse.csr_matrix(E)

        def project(A):
            return (Es.T @ scipy.sparse.csr_matrix(A) @ Es).tocsc()

        self.M, self.K0 = project(M), project(K0)
        self.K1 = project((Kw1 - K0) / w1 ** 2)
        self.n = self.M.shape[0]
        # one CSC pattern for K0, K1 and M: K0 + w^2 K1 - sigma M is then a sum of data
        dense = [A.toarray() for A in (self.K0, self.K1, self.M)]
        mask = (dense[0] != 0.0) | (dense[1] != 0.0) | (dense[2] != 0.0)
        pattern = scipy.sparse.csc_matrix(mask.astype(float))
        pattern.sort_indices()
        self._indices, self._indptr = pattern.indices, pattern.indptr
        cols = np.repeat(np.arange(self.n), np.diff(pattern.indptr))
        self._data = [A[pattern.indices, cols].copy() for A in dense]
        rigid_phys = rigid_body_shape(model)
        self.R = None
        if rigid_phys is not None:
            r = np.array([rigid_phys[x] for x in roots] + [0.0] * n_extra)
            self.R = r / math.sqrt(float(r @ (self.M @ r)))
            self.MR = np.asarray(self.M @ self.R)
        self.n_rigid = 0 if self.R is None else 1

    def shifted(self, omega, sigma):
        """K0 + omega^2 K1 - sigma M (CSC)."""
        d0, d1, dm = self._data
        return scipy.sparse.csc_matrix((d0 + omega ** 2 * d1 - sigma * dm, self._indices,
                                        self._indptr), shape=(self.n, self.n))

    def deflate(self, X):
        """X with the rigid motion removed M-orthogonally (in place)."""
        if self.R is not None:
            X -= self.R[:, None] * (self.MR @ X)[None, :]
        return X


def _symmetric_lu(A):
    """SuperLU of symmetric A with diagonal pivots only (None if it breaks down)."""
    try:
        lu = scipy.sparse.linalg.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                      options={"SymmetricMode": True})
    except RuntimeError:
        return None
    if not np.array_equal(lu.perm_r, lu.perm_c):
        return None
    return lu


def _negatives(lu):
    return int(np.count_nonzero(lu.U.diagonal() < 0.0))


def count_below(pencil, omega, sigma):
    """Eigenvalues lam of (K0 + omega^2 K1, M) below sigma (Sylvester inertia), or -1 when
    the symmetric factorization breaks down."""
    lu = _symmetric_lu(pencil.shifted(omega, sigma))
    return -1 if lu is None else _negatives(lu)


def _full(pencil, omega, k):
    """All eigenvalues (ascending lam, rigid first) and the first k elastic vectors by the
    dense symmetric-pencil solver of fem.modes."""
    K = pencil.shifted(omega, 0.0).toarray()
    R = None if pencil.R is None else pencil.R.reshape(-1, 1)
    sol = undamped_indefinite(pencil.M.toarray(), K, R,
                              flexible_mechanisms(pencil.model, omega, pencil.representation))
    lam = np.where(np.abs(sol.s.imag) > 0, sol.s.imag ** 2, -sol.s.real ** 2)
    lam[sol.rigid] = 0.0
    elastic = np.flatnonzero(~sol.rigid)
    order = elastic[np.argsort(lam[elastic], kind="stable")]
    V = np.ascontiguousarray(sol.q[:, order[:k]].real)
    return np.concatenate([np.zeros(pencil.n_rigid), lam[order]]), V


def _m_orthonormal(pencil, X):
    """An M-orthonormal basis of span(X) (Cholesky QR; eigen-decomposition if rank-poor)."""
    G = X.T @ (pencil.M @ X)
    G = 0.5 * (G + G.T)
    try:
        L = np.linalg.cholesky(G)
    except np.linalg.LinAlgError:
        w, U = np.linalg.eigh(G)
        keep = w > 1e-14 * w[-1]
        return X @ (U[:, keep] / np.sqrt(w[keep]))
    return X @ np.linalg.inv(L).T


def _iterate(pencil, omega, V, n_el, shift, max_iter=MAX_ITER):
    """Subspace iteration at one speed: (lam[n_el], next block, info) or None (full solve)."""
    sigma = -(omega ** 2 + shift)
    lu = _symmetric_lu(pencil.shifted(omega, sigma))
    if lu is None or _negatives(lu) != 0:
        return None                      # sigma not below the spectrum
    M = pencil.M
    for it in range(1, max_iter + 1):
        S = pencil.deflate(lu.solve(np.asarray(M @ V)))
        H = V.T @ (M @ S)
        nu, Y = np.linalg.eigh(0.5 * (H + H.T))
        nu, Y = nu[::-1], Y[:, ::-1]
        X, TX = V @ Y, S @ Y
        Res = TX - X * nu
        V = _m_orthonormal(pencil, pencil.deflate(TX))
        cert = _certify(pencil, omega, sigma, nu, Res, n_el)
        if cert is not None:
            lam, res, bound = cert
            return lam, V, {"iterations": it, "residual": res, "bound": bound}
    return None


def _certify(pencil, omega, sigma, nu, Res, n_el):
    """(lam, max relative residual, max bound) of the first n_el Ritz values nu_j of T
    (descending; Res the M-residual block, column j for nu_j), or None when the
    certificate fails.

    Ritz values whose residual intervals [nu_j -+ rho] overlap form a cluster (a multiple
    or close eigenvalue, e.g. the blade-differential modes of 'blades'); a cluster's rho is
    the spectral M-norm of its residual block, so that its interval holds as many
    eigenvalues as Ritz values (Kahan-Parlett-Jiang), and its quadratic bound is
    rho^2 / gap (gap: to the other intervals). A cluster reaching past n_el extends the
    certified set. The count N(sigma') then proves that these are the lowest eigenvalues."""
    if n_el == 0:
        return np.zeros(0), 0.0, 0.0
    M = pencil.M
    gram = Res.T @ (M @ Res)
    rho = np.sqrt(np.maximum(np.diag(gram), 0.0))
    # clusters over all Ritz values (the last ones may be unconverged: only used as
    # separators, their intervals are not needed)
    starts = [0]
    for j in range(1, len(nu)):
        if nu[j - 1] - rho[j - 1] <= nu[j] + rho[j]:
            continue
        starts.append(j)
    starts.append(len(nu))
    clusters = []
    for c in range(len(starts) - 1):
        lo_i, hi_i = starts[c], starts[c + 1]
        g = gram[lo_i:hi_i, lo_i:hi_i]
        r_c = math.sqrt(max(float(np.linalg.eigvalsh(0.5 * (g + g.T))[-1]), 0.0)) \
            if hi_i - lo_i > 1 else float(rho[lo_i])
        clusters.append((lo_i, hi_i, r_c))
        if hi_i >= n_el:
            break
    last = clusters[-1]
    n_cert = last[1]
    if n_cert >= len(nu) or not nu[n_cert] > 0.0:
        return None
    lows, highs = [], []
    for lo_i, hi_i, r_c in clusters:
        if np.any(r_c > RES_TOL * nu[lo_i:hi_i]):
            return None
        lows.append(float(nu[hi_i - 1]) - r_c)
        highs.append(float(nu[lo_i]) + r_c)
    for c in range(1, len(clusters)):
        if not lows[c - 1] > highs[c]:
            return None
    if not nu[n_cert] < lows[-1]:
        return None
    nu_s = 0.5 * (lows[-1] + nu[n_cert])          # separator: sigma' = sigma + 1 / nu_s
    if count_below(pencil, omega, sigma + 1.0 / nu_s) != n_cert + pencil.n_rigid:
        return None
    lam = sigma + 1.0 / nu[:n_cert]
    bound = np.zeros(n_cert)
    res = np.zeros(n_cert)
    for c, (lo_i, hi_i, r_c) in enumerate(clusters):
        below = float(nu[hi_i - 1]) - (highs[c + 1] if c + 1 < len(clusters) else nu_s)
        above = lows[c - 1] - float(nu[lo_i]) if c > 0 else np.inf
        gap = min(below, above)
        nus = nu[lo_i:hi_i]
        # |d lam| = |d nu| / nu^2, plus the rounding of lam = sigma + 1 / nu, relative to
        # |lam| (a zero-frequency elastic mode, e.g. a free hinge at rest, thus fails and
        # takes the full solve, which lists it at 0 as fem.modes does)
        err = (r_c ** 2 / gap) / nus ** 2 + 4.0 * np.finfo(float).eps * (abs(sigma) + 1.0 / nus)
        bound[lo_i:hi_i] = err / np.maximum(np.abs(lam[lo_i:hi_i]), 1e-300)
        res[lo_i:hi_i] = r_c / nus
    if np.any(bound > BOUND_TOL):
        return None
    return lam[:n_el], float(np.max(res[:n_el])), float(np.max(bound[:n_el]))


def _check_args(model, rpm_values, count, elements):
    if not model.rotors:
        raise RotortrainError(f"fem.flexible_frequencies: model '{model.name}' has no rotor "
                              "(use rotortrain.fem.frequencies for lumped trees)")
    if model.damped:
        raise RotortrainError(f"fem.flexible_frequencies: model '{model.name}' has dampers "
                              "(complex modes); the fast path is undamped: use fem.modes")
    rpm = np.array([float(rpm_values)]) if isinstance(rpm_values, (int, float)) \
        else np.asarray(rpm_values, dtype=float)
    if rpm.ndim != 1 or rpm.size == 0:
        raise RotortrainError("fem.flexible_frequencies: rpm_values must be a non-empty 1-D "
                              "list of speeds (rev/min)")
    for r in rpm:
        check_rpm(float(r))
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise RotortrainError(f"count must be a whole number >= 1 (got {count!r})")
    if elements is not None:
        check_size("elements", elements, MAX_ELEMENTS, "--elements")
    return rpm


class FlexibleSweep:
    """The assembled pencil of one model for sweeps (``run``) and single speeds started
    from a nearby grid point's basis (``at``, used to refine Campbell crossings)."""

    def __init__(self, model, count, elements=None, representation=None):
        model = canonical(model)          # assembled in the canonical order, as fem.modes
        self.elements = DEFAULT_ELEMENTS if elements is None else int(elements)
        self.rep = choose_representation(model, representation)
        check_blade_model(model, "flexible", self.rep)
        self.pencil = _Pencil(model, self.rep, self.elements)
        self.count = int(count)
        if self.count > self.pencil.n:
            raise RotortrainError(f"count {self.count} exceeds the {self.pencil.n} degrees of "
                                  "freedom")
        self.n_el = self.count - self.pencil.n_rigid
        self.k = min(self.n_el + max(self.n_el, 8), self.pencil.n - self.pencil.n_rigid)
        self.bases = {}          # grid index -> (basis, shift) after ``run``

    def _solve(self, omega, V, V_old, shift):
        """(lam[n_el], basis, shift, path, details) at one speed."""
        p, n_el, k = self.pencil, self.n_el, self.k
        res = None
        if k > n_el:
            if V is None:
                # a fixed pseudo-random block of 2k vectors and sigma = -(Omega^2 + 1 rad^2/s^2)
                # (checked below the spectrum by inertia)
                shift = 1.0
                start = np.random.default_rng(12345).standard_normal((p.n, 2 * k))
                res = _iterate(p, omega, _m_orthonormal(p, p.deflate(start)), n_el, shift,
                               MAX_FIRST)
            else:
                # the previous block and the wanted vectors of the one before: their span
                # holds the linear extrapolation of the wanted modes
                # (re-orthonormalised: a full solve's vectors are K-, not M-normalised)
                start = _m_orthonormal(p, V if V_old is None else np.hstack([V, V_old[:, :n_el]]))
                res = _iterate(p, omega, start, n_el, shift)
        if res is None:
            lam_all, V = _full(p, omega, k)
            pos = lam_all[p.n_rigid:][lam_all[p.n_rigid:] > 0]
            shift = 0.5 * float(pos[0]) if pos.size else 1.0
            return lam_all[p.n_rigid:self.count], V, shift, "full", None
        lam, V, d = res
        if lam.size and lam[0] > 0.0:
            shift = 0.5 * float(lam[0])
        return lam, V[:, :k], shift, "subspace", d

    def _hz(self, lam):
        out = np.zeros(self.count)
        out[self.pencil.n_rigid:] = np.sort(np.sqrt(np.maximum(lam, 0.0)) / _TWO_PI)
        return out

    def run(self, rpm):
        """(frequencies [point, count] Hz, diagnostics) over the grid (solved ascending)."""
        out = np.zeros((len(rpm), self.count))
        paths = [""] * len(rpm)
        iters = np.zeros(len(rpm), np.int64)
        resid = np.full(len(rpm), np.nan)
        bounds = np.full(len(rpm), np.nan)
        V = V_old = None
        shift = None
        self.bases = {}
        for i in np.argsort(rpm, kind="stable"):
            lam, V_new, shift, paths[i], d = self._solve(rpm_to_rad_s(float(rpm[i])), V, V_old,
                                                         shift)
            V_old, V = V, V_new
            self.bases[int(i)] = (V, shift)
            if d is not None:
                iters[i], resid[i], bounds[i] = d["iterations"], d["residual"], d["bound"]
            out[i] = self._hz(lam)
        return out, {"path": paths, "iterations": iters, "residual": resid, "bound": bounds,
                     "dof": self.pencil.n, "basis": self.k, "representation": self.rep,
                     "elements": self.elements}

    def at(self, rpm, near):
        """Frequencies (Hz) at one speed from the basis of grid point ``near`` of the last
        ``run`` (cold start if there is none)."""
        V, shift = self.bases.get(int(near), (None, None))
        lam = self._solve(rpm_to_rad_s(float(rpm)), V, None, shift)[0]
        return self._hz(lam)


def flexible_frequencies(model, rpm_values, count, elements=None, representation=None,
                         info=False):
    """Natural frequencies (Hz, ascending, rigid and divergent modes as 0) of ``model`` with
    flexible blades at every rotor speed of ``rpm_values`` (rev/min): ndarray
    [len(rpm_values), count], per point the frequencies of ``fem.modes(model, rpm,
    count=count, blades='flexible', elements=elements, rotor=representation)``.

    elements: Hermite elements per blade (default fem.beam.DEFAULT_ELEMENTS);
    representation: 'collective' or 'blades' (None: as fem.modes). Undamped models only.
    info=True returns (frequencies, diagnostics) with per-point 'path' ('subspace' or
    'full'), 'iterations', 'residual' (max relative), 'bound' (Kato-Temple, relative in lam).
    """
    rpm = _check_args(model, rpm_values, count, elements)
    out, diag = FlexibleSweep(model, count, elements, representation).run(rpm)
    return (out, diag) if info else out
