"""FEM forced response (issue 15): ``rotortrain.fem.response`` and ``rotortrain.fem.transfer``.

Steady state under T(t) = Re(F e^{s t}): the dynamic stiffness D(s) = s^2 M + s C + K of the
reduced matrices of ``fem.modes`` (fem/response_system.py) solved for D(s) q = E^T f, the
physical angles X = E q, the measured angles and torques (A + s B + s^2 G) X
(conventions: ``rotortrain.common.response``). One factorisation per frequency: dense LU
(LAPACK, batched) up to ``response_system.DENSE_MAX`` physical coordinates, else SuperLU
(scipy.sparse.linalg.splu, minimum-degree ordering: no fill on a tree).

Modal damping zeta: the undamped, conservative model's real modes phi_r (mass-normalised,
lambda_r = w_r^2, from ``scipy.linalg.eigh(K, M)``) superposed with zeta on every elastic
mode: q = sum_r phi_r phi_r^T E^T f / (lambda_r - w^2 + 2 i zeta w_r w) (rigid-body modes,
w_r = 0, undamped). With flexible blades or shafts with inertia, only the modes up to
MODAL_CUTOFF x the grid's top frequency are superposed (damped); the others enter by their
static residual flexibility sum_r phi_r phi_r^T / lambda_r (the same in both back-ends).
Refused for a model whose modes are not real: element dampers, or the gyroscopic 'mbc'
terms at speed.

Resonance: an undamped model (no dampers, no modal damping) at a grid point within RES_TOL
relative of a natural frequency has no steady state there: the point is flagged
``resonant`` (values NaN, JSON null). fem never calls tmm.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from rotortrain.common import RotortrainError
from rotortrain.common.response import (FrequencyResponse, check_frequencies,
                                        check_modal_damping, is_free, loads, probes)
from rotortrain.common.results import check_rpm

from . import distributed
from .beam import DEFAULT_ELEMENTS
from .response_modal import (MAX_MODAL, RES_TOL, _conservative, _modal,  # noqa: F401
                             _not_real, _resonant)
from .response_system import load_vector, probe_rows, rigid_split, system

RESIDUAL_TOL = 1e-8        # accepted relative backward error of a solve
SPLIT_RATIO = 0.5          # free models: rigid-body split where elastic < this x rigid
BAND_MAX = 8               # sparse systems of this bandwidth (reordered): banded LU
_CHUNK_BYTES = 32 << 20    # dense batched LU: frequencies per batch bounded by memory
_TWO_PI = 2.0 * math.pi


def response(model, excite, measure, frequencies_hz, rpm=0.0, rotor=None, blades="rigid",
             modal_damping=None, method="mcs", elements=DEFAULT_ELEMENTS,
             shaft_elements=None) -> FrequencyResponse:
    """Steady-state harmonic response by FEM (FrequencyResponse; Hz, N m, rad).

    excite: {ID: amplitude N m} (a disk id, ROTOR.lag, ROTOR.bladeK; see
    ``common.response.loads``); measure: disk ids (angle, rad), shaft or elastic mesh ids
    (torque, N m); frequencies_hz: increasing grid, Hz (0 Hz refused on a free model);
    rpm: rotor speed, rev/min; rotor: 'collective' | 'mbc' | 'blades' (None: default);
    blades: 'rigid' | 'flexible' (``elements`` Hermite elements per blade); modal_damping:
    zeta for every elastic mode (a model without dampers or gyroscopic terms); method:
    'mcs' | 'rcs'; shaft_elements: elements per shaft with inertia (fem.distributed)."""
    check_rpm(rpm)
    f = check_frequencies(model, frequencies_hz)
    zeta = check_modal_damping(modal_damping)
    lds, prs = loads(model, excite), probes(model, measure)
    sys_ = system(model, method, rpm, rotor, blades, elements, shaft_elements)
    s = 1j * _TWO_PI * f
    diag = _diagnostics(sys_, method)
    undamped = _conservative(sys_)
    if zeta is not None:
        if not undamped:
            raise RotortrainError(_not_real(model, sys_, rpm))
        values, extra = _modal(sys_, lds, prs, model, f, zeta)
        diag.update(extra)
        resonant = np.zeros(len(f), bool)
        if zeta == 0.0:
            resonant = _resonant(sys_, f, diag)
    else:
        resonant = _resonant(sys_, f, diag)          # (undamped, or gyroscopic only)
        values, resid, singular = _direct(sys_, lds, prs, model, s, ~resonant, diag)
        if np.any(singular):
            resonant |= singular
            diag["singular_hz"] = [float(x) for x in f[singular]]
        diag["solve"] = "direct: dynamic stiffness " + (
            diag.pop("_lu") if sys_.sparse else "dense LU (LAPACK)")
        diag["max_relative_residual"] = resid
    return FrequencyResponse.of(model, "fem", rpm, lds, prs, f, values, resonant=resonant,
                                diagnostics=diag)


def transfer(model, excite, measure, s, rpm=0.0, rotor=None, blades="rigid", method="mcs",
             elements=DEFAULT_ELEMENTS, shaft_elements=None) -> np.ndarray:
    """The response at complex Laplace values ``s`` (1/s): complex ndarray [len(s),
    measured] (rad or N m per unit load set); ``response`` is this at s = 2 pi i f. A pole
    (a singular D(s), e.g. s = 0 on a free model) is a RotortrainError."""
    check_rpm(rpm)
    s = np.asarray(s, dtype=complex).reshape(-1)
    if s.size == 0 or not np.all(np.isfinite(s)):
        raise RotortrainError("transfer: s must be one or more finite complex values (1/s)")
    lds, prs = loads(model, excite), probes(model, measure)
    sys_ = system(model, method, rpm, rotor, blades, elements, shaft_elements)
    if np.any(s == 0.0) and is_free(model):
        raise RotortrainError(f"transfer at s = 0: model {model.name!r} is free (no grounded "
                              "disk): s = 0 is its rigid-body pole")
    values, _, singular = _direct(sys_, lds, prs, model, s, np.ones(len(s), bool))
    if np.any(singular):
        raise RotortrainError(f"transfer: s = {complex(s[singular][0])} is a pole of "
                              f"{model.name!r} (the dynamic stiffness is singular there)")
    return values


# -- the direct solve -------------------------------------------------------------------
def _direct(sys_, lds, prs, model, s, solve_at, diag=None):
    """(values [len(s), m], max relative residual, singular [len(s)] bool). On a free model
    the points where the rigid-body motion dominates (the elastic part below SPLIT_RATIO of
    it: below ~ f1 / sqrt(2)) are solved again with it split off exactly
    (``response_system.rigid_split``); above, the elastic response dominates and the split
    would cancel instead."""
    f_phys = load_vector(sys_, lds)
    rows = probe_rows(sys_, prs, model)
    values = np.full((len(s), len(prs)), complex(np.nan, np.nan))
    singular = np.zeros(len(s), bool)
    idx = np.flatnonzero(solve_at)
    rhs = f_phys if sys_.phi is not None else sys_.E.T @ f_phys
    X, resid, bad = _solve_points(sys_, rhs, s[idx], diag)
    values[idx] = _probe(rows, X, s[idx])
    split = rigid_split(sys_, prs, rows, f_phys, s[idx])
    if split is not None:
        rhs_e, rigid, alpha, r = split[:4]
        elastic = np.max(np.abs(X - r[:, None] * alpha[None, :]), axis=0)
        use = _split_points(elastic < SPLIT_RATIO * np.abs(alpha) * np.max(np.abs(r)),
                            s[idx], split[4]) & ~bad
        use = np.flatnonzero(use)
        if use.size:
            Xe, res2, bad2 = _solve_points(sys_, rhs_e[use], s[idx[use]], None)
            values[idx[use]] = _probe(rows, Xe, s[idx[use]]) + rigid[use]
            resid, bad[use] = max(resid, res2), bad2
        if diag is not None:
            diag["rigid_body_split_points"] = int(use.size)
            if use.size:
                diag["rigid_body_split"] = (
                    "below the first elastic mode of this free model the rigid-body motion "
                    "is solved exactly (total inertia through the gear ratios) and the "
                    "elastic part with the self-equilibrated load")
    singular[idx[bad]] = True
    values[singular] = complex(np.nan, np.nan)
    return values, resid, singular


def _split_points(dominated, s, scale):
    """The points to split: those where the rigid motion dominates, every point below the
    highest of them (the dominance holds below ~ f1 / sqrt(2)), and those where the unsplit
    solve itself is too inaccurate to judge (its error along r, ~ eps k / (w^2 J) =
    ``scale`` / |s|^2, above 1e-3)."""
    use = dominated.copy()
    if np.any(dominated):
        use |= np.abs(s) <= np.max(np.abs(s[dominated]))
    return use | (scale / np.abs(s) ** 2 > 1e-3)


def _solve_points(sys_, rhs, s, diag):
    """(X [n_phys, len(s)] physical, max relative residual, bad [len(s)]) of D(s) q = rhs."""
    if sys_.phi is not None:                               # RCS, multipliers
        return _sparse_solve(sys_, rhs, s, sys_.phi, diag)
    if sys_.sparse:
        X, resid, bad = _sparse_solve(sys_, rhs, s, None, diag)
        return sys_.E @ X, resid, bad
    X, resid, bad = _dense_solve(sys_, rhs, s)
    return _mul(sys_.E, X), resid, bad


def _probe(rows, X, s):
    A, B, G = rows
    return (_mul(A, X) + s[None, :] * _mul(B, X) + s[None, :] ** 2 * _mul(G, X)).T


def _mul(a, b):
    """a @ b for a real (dense or sparse) matrix and a complex array, as two real products
    (numpy's complex matmul of small inner dimension runs ~100x slower than two real ones)."""
    if sp.issparse(a) and a.nnz == 0:
        return np.zeros((a.shape[0],) + b.shape[1:], dtype=complex)
    return (a @ b.real) + 1j * (a @ b.imag)


def _dense_solve(sys_, fq, s):
    """Q [n, len(s)]: batched LU of D(s) = s^2 M + s C + K (fq [n], or [len(s), n] one load
    per point)."""
    M, C, K = (np.asarray(x, dtype=float) for x in (sys_.M, sys_.C, sys_.K))
    n = K.shape[0]
    out = np.empty((n, len(s)), dtype=complex)
    bad = np.zeros(len(s), bool)
    resid = 0.0
    chunk = max(1, _CHUNK_BYTES // (16 * n * n + 1))
    for lo in range(0, len(s), chunk):
        sj = s[lo:lo + chunk, None, None]
        D = sj ** 2 * M + sj * C + K
        rhs = np.broadcast_to(fq, (len(s), n))[lo:lo + chunk]      # fq [n] or [len(s), n]
        try:
            Q = np.linalg.solve(D, rhs[..., None])[..., 0]
        except np.linalg.LinAlgError:
            Q = np.empty((len(sj), n), dtype=complex)
            for j in range(len(sj)):
                try:
                    Q[j] = np.linalg.solve(D[j], rhs[j])
                except np.linalg.LinAlgError:
                    Q[j] = np.nan
        ok = np.all(np.isfinite(Q), axis=1)
        bad[lo:lo + chunk] = ~ok
        if np.any(ok):
            r = np.einsum("fij,fj->fi", D[ok], Q[ok]) - rhs[ok]
            norm = np.abs(D[ok]).sum(axis=2).max(axis=1)
            scale = norm * np.abs(Q[ok]).max(axis=1) + np.abs(rhs[ok]).max(axis=1)
            resid = max(resid, float(np.max(np.abs(r).max(axis=1) / scale)))
        out[:, lo:lo + chunk] = Q.T
    _check_residual(resid)
    return out, resid, bad


def _pattern(*mats):
    """(indptr, indices, [data of each matrix], shape) on the matrices' common CSC
    pattern (D(s) is then built from its data arrays alone)."""
    S = sum(abs(sp.csc_matrix(x, dtype=float)) for x in mats).tocsc()
    S.sort_indices()
    return S.indptr, S.indices, [_on_pattern(x, S) for x in mats], S.shape


def _on_pattern(x, S):
    """The entries of x at S's (sorted CSC) positions."""
    x = sp.csc_matrix(x, dtype=float)
    cols = np.repeat(np.arange(S.shape[1]), np.diff(S.indptr))
    return np.asarray(x[S.indices, cols], dtype=float).reshape(-1)


def _norm_inf(x):
    return float(abs(sp.csr_matrix(x)).sum(axis=1).max()) if x.shape[0] else 0.0


def _sparse_solve(sys_, fq, s, phi=None, diag=None):
    """Q [n, len(s)]: one SuperLU factorisation of D(s) per point (fq [n] or [len(s), n]; ``phi``: constraint rows,
    the RCS Lagrange form [[D, phi^T], [phi, 0]] [X; l] = [f; 0])."""
    M, C, K = sys_.M, sys_.C, sys_.K
    n = K.shape[0]
    rhs = np.broadcast_to(fq, (len(s), n))                 # fq [n] or [len(s), n]
    if phi is not None:
        r = phi.shape[0]
        Z = sp.csc_matrix((r, r))
        M, C = (sp.bmat([[x, sp.csc_matrix((n, r))], [sp.csc_matrix((r, n)), Z]])
                for x in (M, C))
        K = sp.bmat([[K, phi.T], [phi, None]])
        rhs = np.concatenate([rhs, np.zeros((len(s), r), complex)], axis=1)
    indptr, indices, (m, c, k), shape = _pattern(M, C, K)
    norms = [_norm_inf(x) for x in (M, C, K)]
    band = _band(indptr, indices, shape[0])
    if diag is not None:
        diag["_lu"] = (f"banded LU (LAPACK, bandwidth {band[0]} after reverse Cuthill-McKee)"
                       if band is not None else "sparse LU (SuperLU)")
    out = np.empty((n, len(s)), dtype=complex)
    bad = np.zeros(len(s), bool)
    resid = 0.0
    for j, sj in enumerate(s):
        data = (sj * sj) * m + sj * c + k
        D = sp.csc_matrix((data, indices, indptr), shape=shape)
        scale = abs(sj) ** 2 * norms[0] + abs(sj) * norms[1] + norms[2]
        q, res = (_splu(D, np.array(rhs[j]), scale) if band is None else
                  _banded(band, D, data, rhs[j], scale))
        if q is None:
            bad[j] = True
            out[:, j] = np.nan
            continue
        out[:, j], resid = q[:n], max(resid, res)
    _check_residual(resid)
    return out, resid, bad


def _band(indptr, indices, n):
    """(bandwidth b, permutation, flat positions in the (2b + 1, n) LAPACK band storage of
    every stored entry) after reverse Cuthill-McKee, when b <= BAND_MAX (chains and
    near-chains: a banded LU per point, ~20x cheaper than SuperLU's set-up), else None."""
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    S = sp.csc_matrix((np.ones(len(indices)), indices, indptr), shape=(n, n))
    perm = np.asarray(reverse_cuthill_mckee(S.tocsr(), symmetric_mode=True))
    where = np.empty(n, int)
    where[perm] = np.arange(n)
    cols = np.repeat(np.arange(n), np.diff(indptr))
    i, j = where[indices], where[cols]
    b = int(np.max(np.abs(i - j), initial=0))
    if b > BAND_MAX:
        return None
    return b, perm, (b + i - j) * n + j


def _banded(band, D, data, rhs, norm):
    """(x, relative residual) of D x = rhs by LAPACK's banded LU with partial pivoting (zgbsv)
    in the reverse Cuthill-McKee order, or (None, 0) when D is singular."""
    b, perm, pos = band
    n = D.shape[0]
    ab = np.zeros((2 * b + 1) * n, dtype=complex)
    ab[pos] = data
    try:
        y = scipy.linalg.solve_banded((b, b), ab.reshape(2 * b + 1, n), rhs[perm],
                                      check_finite=False)
    except np.linalg.LinAlgError:
        return None, 0.0
    x = np.empty(n, dtype=complex)
    x[perm] = y
    if not np.all(np.isfinite(x)):
        return None, 0.0
    r = D @ x - rhs
    return x, float(np.abs(r).max() / (norm * np.abs(x).max() + np.abs(rhs).max()))


def _splu(D, rhs, norm):
    """(x, relative residual) of D x = rhs by SuperLU (``norm``: a bound of |D|_inf), or
    (None, 0) when D is singular."""
    try:
        lu = spla.splu(D, permc_spec="MMD_AT_PLUS_A")
        x = lu.solve(rhs)
    except RuntimeError:                       # "Factor is exactly singular"
        return None, 0.0
    if not np.all(np.isfinite(x)):
        return None, 0.0
    r = D @ x - rhs
    return x, float(np.abs(r).max() / (norm * np.abs(x).max() + np.abs(rhs).max()))


def _check_residual(resid):
    if resid > RESIDUAL_TOL:
        raise RotortrainError(f"numerical failure: the dynamic stiffness solve has a relative "
                              f"residual of {resid:.1e}, above {RESIDUAL_TOL:.0e} (are the "
                              "model's values within a sane range?)")


# -- undamped models: natural frequencies, resonance, modal damping ----------------------
def _diagnostics(sys_, method):
    return {"method": method, "rotor": sys_.representation, "blades":
            sys_.blades if sys_.model.rotors else None, "dof": sys_.dof,
            "assembly": "sparse" if sys_.sparse else "dense",
            **({"shaft_elements": sys_.n_el} if sys_.model is not None and any(
                distributed.MARK in d.id for d in sys_.model.disks) else {})}
