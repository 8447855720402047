"""Shaft-twist coordinates for the minimal coordinate set of a tree.

With q the MCS coordinates (one angle per free kinematic group, then blade coordinates),
q = L t where t = (root angle of a free model, one twist per shaft psi_b - psi_a and per
elastic gear mesh psi_b / ratio - psi_a (``common.springs``), blade coordinates). In t the
stiffness is diagonal and exact -- k_s on each twist, the rotors' own blocks on their
coordinates, nothing on the root angle -- so the rigid-body motion separates exactly and a
stiffness ratio of 1e12 or more loses nothing to cancellation.
Only defined when at most one kinematic group is grounded (otherwise the shaft twists are
not independent and ``twist_basis`` returns None).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from rotortrain.common import kinematic_groups, springs


@dataclass
class TwistBasis:
    L: np.ndarray          # q = L t
    free_root: bool        # t[0] is the rigid-body angle of the root group
    shaft_slots: list      # index in t of each spring (common.springs order: shafts, meshes)
    extra: slice           # blade coordinates in t


def twist_basis(model, n_extra: int) -> TwistBasis | None:
    groups = kinematic_groups(model)
    grounded = [i for i, g in enumerate(groups) if g.grounded]
    if len(grounded) > 1:
        return None
    free = [i for i, g in enumerate(groups) if not g.grounded]
    qpos = {g: j for j, g in enumerate(free)}         # group -> column of q
    group_of, factor = {}, {}
    for i, g in enumerate(groups):
        for disk_id, f in g.factor.items():
            group_of[disk_id], factor[disk_id] = i, f
    n_q = len(free) + n_extra
    root = grounded[0] if grounded else free[0]
    free_root = not grounded
    links = springs(model)
    n_t = (1 if free_root else 0) + len(links) + n_extra
    slot = {s.id: (1 if free_root else 0) + j for j, s in enumerate(links)}
    rows = {root: np.zeros(n_t)}                      # q_group as a row over t
    if free_root:
        rows[root][0] = 1.0
    adj = {i: [] for i in range(len(groups))}
    for s in links:
        a, b = s.between
        adj[group_of[a]].append((s, a, b))
        adj[group_of[b]].append((s, a, b))
    todo = deque([root])
    while todo:
        p = todo.popleft()
        for s, a, b in adj[p]:
            child_disk, parent_disk, sign = (b, a, 1.0) if group_of[a] == p else (a, b, -1.0)
            c = group_of[child_disk]
            if c in rows:
                continue
            # twist t_s = w f_b q_B - f_a q_A (w: 1 for a shaft, 1 / ratio for a mesh),
            # solved for the child group
            w_parent, w_child = (1.0, s.weight) if sign > 0 else (s.weight, 1.0)
            row = (w_parent * factor[parent_disk]) * rows[p]
            row[slot[s.id]] += sign
            rows[c] = row / (w_child * factor[child_disk])
            todo.append(c)
    L = np.zeros((n_q, n_t))
    for g, j in qpos.items():
        L[j] = rows[g]
    L[len(free):, n_t - n_extra:] = np.eye(n_extra)
    return TwistBasis(L=L, free_root=free_root, shaft_slots=[slot[s.id] for s in links],
                      extra=slice(n_t - n_extra, n_t))


def twist_stiffness(model, basis: TwistBasis, K_q: np.ndarray) -> np.ndarray:
    """K in twist coordinates, assembled exactly: k_s on each twist, the blade block of K_q."""
    n_t = basis.L.shape[1]
    K = np.zeros((n_t, n_t))
    for s, j in zip(springs(model), basis.shaft_slots):
        K[j, j] = s.stiffness
    n_extra = basis.extra.stop - basis.extra.start
    if n_extra:
        K[basis.extra, basis.extra] = K_q[-n_extra:, -n_extra:]
    return K


def group_columns(model):
    """(free, col, group_of, factor): the free kinematic groups (indices into
    ``kinematic_groups(model)``), each one's MCS column, and per disk id its group and gear
    factor (angle = factor x the group coordinate)."""
    groups = kinematic_groups(model)
    free = [i for i, g in enumerate(groups) if not g.grounded]
    col = {g: j for j, g in enumerate(free)}
    group_of, factor = {}, {}
    for i, g in enumerate(groups):
        for disk_id, f in g.factor.items():
            group_of[disk_id], factor[disk_id] = i, f
    return free, col, group_of, factor


def stiffness_factor(model, n_extra: int, K_q: np.ndarray) -> np.ndarray | None:
    """F with K_q = F^T F (None when the blade block is indefinite: spin-softening divergence) in the MCS coordinates, assembled exactly: one row per shaft,
    sqrt(k) (f_b e_B - f_a e_A) (f the gear factors, grounded groups dropped), then rows for
    the blade-coordinate block of K_q (sqrt(k) on the diagonal when it is diagonal)."""
    return with_blade_rows(*shaft_factor_rows(model, n_extra), n_extra, K_q)


def shaft_factor_rows(model, n_extra: int) -> tuple[list, int]:
    """(rows, n_q): the shaft rows of :func:`stiffness_factor` (they do not depend on the
    rotor speed) and their length."""
    free, col, group_of, factor = group_columns(model)
    n_q = len(free) + n_extra
    rows = []
    for s in springs(model):
        row = np.zeros(n_q)
        root_k = np.sqrt(s.stiffness)
        for disk_id, sign in ((s.between[1], s.weight), (s.between[0], -1.0)):
            g = group_of[disk_id]
            if g in col:
                row[col[g]] += sign * root_k * factor[disk_id]
        rows.append(row)
    return rows, n_q


def with_blade_rows(shaft_rows, n: int, n_extra: int, K) -> np.ndarray | None:
    """The factor F [rows, n]: ``shaft_rows`` (a list of rows of length n, or an array
    [h, n]), then the rows of the blade-coordinate block (the last n_extra) of K
    (:func:`_blade_rows`); None when that block is indefinite."""
    blade = _blade_rows(n, n_extra, K)
    if blade is None:
        return None
    return np.concatenate([np.asarray(shaft_rows, float).reshape(-1, n), blade])


def physical_stiffness_factor(model, n_extra: int, K_phys: np.ndarray) -> np.ndarray | None:
    """F with K = F^T F over the physical coordinates (disk angles, then blade coordinates):
    sqrt(k) (e_b - e_a) per shaft, no gear or ground information (that is in the RCS basis)."""
    return with_blade_rows(*physical_shaft_rows(model, n_extra), n_extra, K_phys)


def physical_shaft_rows(model, n_extra: int) -> tuple[list, int]:
    """(rows, n): the shaft rows of :func:`physical_stiffness_factor` (speed-independent)
    and their length."""
    n = len(model.disks) + n_extra
    index = {d.id: i for i, d in enumerate(model.disks)}
    rows = []
    for s in springs(model):
        row = np.zeros(n)
        row[index[s.between[1]]] += s.weight * np.sqrt(s.stiffness)
        row[index[s.between[0]]] -= np.sqrt(s.stiffness)
        rows.append(row)
    return rows, n


def _blade_rows(n, n_extra, K):
    """Rows [n_extra, n] whose Gram matrix is the blade-coordinate block (the last n_extra)
    of K, or None when that block is indefinite."""
    rows = np.zeros((n_extra, n))
    if n_extra:
        block = K[-n_extra:, -n_extra:]
        lam = np.diagonal(block)
        diagonal = np.count_nonzero(block) == np.count_nonzero(lam)
        if diagonal:
            lam = lam.copy()
        else:
            lam, vecs = np.linalg.eigh(0.5 * (block + block.T))
        if lam.size and lam.min() < -1e-12 * abs(lam).max():
            return None                                   # indefinite: no real factor
        root = np.sqrt(np.clip(lam, 0.0, None))
        if diagonal:                                      # sqrt(k) on the diagonal
            j = np.arange(n_extra)
            rows[j, n - n_extra + j] = root
        else:
            rows[:, n - n_extra:] = root[:, None] * vecs.T
    return rows
