"""FEM forced response, the modal side (issue 15): the undamped model's real modes (the
shifted flexibility form of the symmetric pencil), modal damping by their superposition (with
a cut-off and the static remainder for flexible blades and shafts with inertia), the natural
frequencies behind the resonance flag and the flag itself, and why a model has no real modes.
``fem.response`` calls these; see its docstring for the conventions."""
from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from rotortrain.common import RotortrainError
from rotortrain.common.response import MODAL_CUTOFF

from . import distributed
from .response_system import load_vector, probe_rows

RES_TOL = 1e-9             # relative distance of a grid point to a natural frequency
MAX_MODAL = 4000           # coordinates of the dense eigen-solve behind modal damping
_TWO_PI = 2.0 * math.pi


def _conservative(sys_) -> bool:
    """True when the reduced damping is zero (no dampers, no gyroscopic terms)."""
    C = sys_.C
    return (C.count_nonzero() == 0 or not np.any(C.data)) if sp.issparse(C) else \
        not np.any(C)


def _dense(x):
    return x.toarray() if sp.issparse(x) else np.asarray(x, dtype=float)


def _modes(sys_, vectors=True):
    """(lambda [r] = w_r^2 (1/s^2), phi [n, r] mass-normalised) of the undamped model in
    the solve's coordinates (RCS sparse: on the constraints' null space)."""
    if sys_.phi is not None:
        Z = scipy.linalg.null_space(_dense(sys_.phi))
        M, K, E = Z.T @ _dense(sys_.M) @ Z, Z.T @ _dense(sys_.K) @ Z, Z
    else:
        M, K, E = _dense(sys_.M), _dense(sys_.K), None
    if M.shape[0] > MAX_MODAL:
        raise RotortrainError(f"modal damping / resonance check: {M.shape[0]} coordinates are "
                              f"above the limit of {MAX_MODAL} for the FEM's dense eigen-solve "
                              "(use --solver tmm, or fewer --shaft-elements)")
    lam, phi = _eigh(K, M, vectors)
    tiny = 100.0 * np.finfo(float).eps * max(float(np.max(np.abs(lam), initial=0.0)), 1e-300)
    lam = np.where(np.abs(lam) <= tiny, 0.0, lam)          # rigid-body / mechanism modes
    return lam, phi, E


def _eigh(K, M, vectors=True):
    """(lambda ascending, phi mass-normalised or None) of K phi = lambda M phi. The stiffness
    pencil keeps only eps lambda_max absolute accuracy (stiff beams: 1e-6 relative on the
    low modes); so the flexibility form of the shifted pencil, M phi = mu (K + sigma M) phi,
    mu = 1 / (lambda + sigma), is solved when K + sigma M is definite: its error is
    eps mu_max absolute, lambda_r to about eps (lambda_r + sigma)^2 / (sigma lambda_r)
    relative. sigma = 0 when K is definite (a grounded model), else the lowest nonzero
    lambda (rigid-body modes: mu = 1 / sigma); an indefinite K (spin-softening divergence)
    takes the stiffness pencil."""
    n = K.shape[0]
    try:
        np.linalg.cholesky(K)
    except np.linalg.LinAlgError:
        return _eigh_shifted(K, M, vectors, n)
    # (a Cholesky factor also exists for a numerically singular K: a free model's rigid-body
    # mode at lambda ~ +-1e-13 can give mu <= 0; then the shifted form below)
    try:
        if not vectors:
            mu = scipy.linalg.eigh(M, K, eigvals_only=True)
            if np.all(mu > 0.0):
                return np.sort(1.0 / mu), None
        else:
            mu, phi = scipy.linalg.eigh(M, K)
            if np.all(mu > 0.0):
                order = np.argsort(-mu)
                mu, phi = mu[order], phi[:, order]
                return 1.0 / mu, phi / np.sqrt(mu)[None, :]
    except np.linalg.LinAlgError:
        pass
    return _eigh_shifted(K, M, vectors, n)


def _eigh_shifted(K, M, vectors, n):
    """_eigh with sigma = the lowest nonzero lambda (K singular or indefinite)."""
    low = scipy.linalg.eigh(K, M, eigvals_only=True, subset_by_index=[0, min(n, 10) - 1])
    scale = n * float(np.max(np.abs(np.diag(K)) / np.diag(M)))
    positive = low[low > 1e-8 * scale]
    if positive.size == 0 and not low[0] < -1e-8 * scale:
        # stiff elements (flexible blades: scale ~ 1e15) put the low elastic lambdas below
        # 1e-8 scale too: the rigid-body ones are rounding noise about |low[0]|; sigma = the
        # first lambda 1e6 above it (any positive sigma of the low modes' order will do)
        noise = max(abs(float(low[0])), 1e-3 * np.finfo(float).eps * scale)
        positive = low[low > 1e6 * noise]
    if positive.size == 0 or low[0] < -1e-8 * scale:
        return scipy.linalg.eigh(K, M, eigvals_only=not vectors) if vectors else \
            (scipy.linalg.eigh(K, M, eigvals_only=True), None)
    sigma = float(positive[0])
    try:
        if not vectors:
            mu = scipy.linalg.eigh(M, K + sigma * M, eigvals_only=True)
            return np.sort(1.0 / mu[mu > 0] - sigma), None
        mu, phi = scipy.linalg.eigh(M, K + sigma * M)
    except np.linalg.LinAlgError:
        return scipy.linalg.eigh(K, M) if vectors else \
            (scipy.linalg.eigh(K, M, eigvals_only=True), None)
    order = np.argsort(-mu)
    mu, phi = mu[order], phi[:, order]
    phi = phi / np.sqrt(mu)[None, :]                       # phi^T M phi = 1
    return 1.0 / mu - sigma, phi


def natural_frequencies(sys_) -> np.ndarray:
    """Natural frequencies w_r (rad/s, ascending, >= 0) of a conservative system: real modes
    (C = 0), or the gyroscopic pencil's imaginary roots ('mbc' at speed, no dampers)."""
    if _conservative(sys_):
        lam = _modes(sys_, vectors=False)[0]
        return np.sqrt(lam[lam >= 0.0])
    M, C, K = _dense(sys_.M), _dense(sys_.C), _dense(sys_.K)
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -C]])
    Bm = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), M]])
    ev = scipy.linalg.eigvals(A, Bm)
    ev = ev[np.isfinite(ev)]
    on_axis = np.abs(ev.real) <= 1e-8 * np.maximum(np.abs(ev), 1e-300)
    return np.sort(np.abs(ev[on_axis].imag))


def _tree_count(sys_):
    """The eigenvalue count N(lam) of an undamped lumped tree (fem.large.TreeCount on its
    minimal coordinates), or None (rotors, or no tree)."""
    if sys_.model.rotors:
        return None
    from .canonical import canonical
    from .large import tree_count
    from .lumped import compiled

    tc = tree_count(compiled(canonical(sys_.model)))
    return None if tc is None else tc.count


def _gyroscopic_undamped(sys_) -> bool:
    """True for an 'mbc' model at speed with no dampers: C is skew (Coriolis only)."""
    if sys_.model.damped or not sys_.model.rotors:
        return False
    C = _dense(sys_.C)
    return bool(np.max(np.abs(C + C.T), initial=0.0) <=
                1e-12 * np.max(np.abs(C), initial=0.0))


def _resonant(sys_, f, diag) -> np.ndarray:
    """Grid points within RES_TOL relative of a natural frequency (undamped models)."""
    if not (_conservative(sys_) or _gyroscopic_undamped(sys_)):
        return np.zeros(len(f), bool)
    count = _tree_count(sys_) if sys_.sparse and _conservative(sys_) else None
    if count is not None:
        # a large lumped tree: Sylvester's inertia of K - lam M by the leaves-first LDL^T
        # (fem/_tree_ldl.py, O(n), certified): a natural frequency lies within RES_TOL of
        # f when the eigenvalue count changes across [f (1 - RES_TOL), f (1 + RES_TOL)]
        lo, hi = (_TWO_PI * f * (1.0 - RES_TOL)) ** 2, (_TWO_PI * f * (1.0 + RES_TOL)) ** 2
        hit = np.array([count(b) > count(a) for a, b in zip(lo, hi)], bool)
        diag["undamped"] = True
        return hit
    w = natural_frequencies(sys_) / _TWO_PI
    w = w[w > 0.0]
    if w.size == 0:
        return np.zeros(len(f), bool)
    j = np.clip(np.searchsorted(w, f), 1, len(w) - 1) if len(w) > 1 else np.zeros(len(f), int)
    near = np.minimum(np.abs(f - w[j]), np.abs(f - w[np.maximum(j - 1, 0)]))
    hit = near <= RES_TOL * np.maximum(f, 1e-300)
    diag["undamped"] = True
    return hit


def _modal(sys_, lds, prs, model, f, zeta):
    """(values [f, m], diagnostics) by modal superposition with zeta on every elastic mode."""
    lam, phi, Z = _modes(sys_)
    f_phys = load_vector(sys_, lds)
    Ez = sys_.E if Z is None else sys_.E @ Z
    fq = Ez.T @ f_phys
    A, B, G = probe_rows(sys_, prs, model)
    w = _TWO_PI * f
    wr = np.sqrt(np.maximum(lam, 0.0))
    cut = math.inf
    if sys_.blades == "flexible" or distributed.has_inertia(model):
        cut = MODAL_CUTOFF * _TWO_PI * float(f[-1])
    low = wr <= cut
    Y = np.asarray(Ez @ phi)                                        # physical shapes
    p = phi.T @ fq                                                  # modal forces
    h = 1.0 / (lam[None, low] - w[:, None] ** 2 + 2j * zeta * wr[None, low] * w[:, None])
    s = 1j * w
    values = np.zeros((len(f), len(prs)), dtype=complex)
    residual = np.zeros(len(sys_.names), dtype=complex)
    if np.any(~low):
        high = ~low
        residual = np.asarray(Y[:, high] @ (p[high] / lam[high])).reshape(-1)
    # a null vector of K (rigid-body or mechanism mode) twists no spring: its shaft and mesh
    # torques are 0 exactly (formed from the computed shape they would be eps k |phi|, far
    # below f1 amplified by 1 / w^2 into the elastic torques)
    twist_free = np.outer([p_.kind != "disk" for p_ in prs], lam[low] == 0.0)
    for rows, power in ((A, 0), (B, 1), (G, 2)):
        if rows.nnz == 0:
            continue
        Yl = np.asarray(rows @ Y)[:, low] * p[None, low]          # [m, r_low]
        if power < 2:
            Yl[twist_free] = 0.0
        values += s[:, None] ** power * (h @ Yl.T + (rows @ residual)[None, :])
    extra = {"solve": "modal superposition (real modes of the undamped model)",
             "modal_damping": zeta, "modes_superposed": int(low.sum()),
             "modes_total": int(len(lam))}
    if math.isfinite(cut):
        extra["modal_cutoff_hz"] = cut / _TWO_PI
        extra["residual_flexibility_modes"] = int((~low).sum())
    return values, extra


def _not_real(model, sys_, rpm) -> str:
    for d in model.disks:
        if d.damping > 0:
            return _why(f"disk {d.id!r} has a damper (damping = {d.damping})")
    for s in model.shafts:
        if s.damping > 0:
            return _why(f"shaft {s.id!r} has a damper (damping = {s.damping})")
    for g in model.gears:
        if g.mesh_damping > 0:
            return _why(f"gear {g.id!r} has mesh damping ({g.mesh_damping})")
    for r in model.rotors:
        if any(c > 0 for c in r.lag_damper):
            return _why(f"rotor {r.id!r} has lag dampers ({list(r.lag_damper)})")
    return _why(f"the 'mbc' representation at {rpm} rpm has gyroscopic (Coriolis) terms; use "
                "--rotor collective or blades")


def _why(reason):
    return (f"modal damping needs the real modes of an undamped, conservative model: {reason} "
            "(remove --modal-damping to use the element dampers)")
