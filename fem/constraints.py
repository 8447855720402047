"""Gear and ground constraints, two independent ways.

* Minimal coordinate set (MCS, seed eq. 4-7): one coordinate per free kinematic group,
  physical angles X = T psi with T built from the gear ratios.
* Redundant coordinate set (RCS, seed eq. 8-9): every disk keeps its angle, each rigid gear
  adds one constraint row phi_/X X = 0 (N_2 psi_2 - N_1 psi_1 = 0 with teeth, else
  psi_2 - n psi_1 = 0), each grounded disk psi = 0 (an elastic mesh is a spring of
  fem.assemble: no row, no multiplier); the constrained eigenproblem is solved on
  the null space of phi_/X, which is what the Lagrange multipliers of eq. 9c enforce.

Blade coordinates of rotors (after the disks) are unconstrained in both.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from rotortrain.common import kinematic_groups

from .assemble import disk_index


def mcs_projection(model, n_extra=0) -> tuple[np.ndarray, list[str]]:
    """T of eq. 4 ((n_disks + n_extra) x n_dof) and the root disk id naming each group
    coordinate; the n_extra blade coordinates map through an identity block."""
    idx = disk_index(model)
    free = [g for g in kinematic_groups(model) if not g.grounded]
    n_disks = len(model.disks)
    T = np.zeros((n_disks + n_extra, len(free) + n_extra))
    for j, group in enumerate(free):
        for disk_id, factor in group.factor.items():
            T[idx[disk_id], j] = factor
    T[n_disks:, len(free):] = np.eye(n_extra)
    return T, [g.root for g in free]


def rcs_jacobian(model, n_extra=0) -> np.ndarray:
    """Constraint Jacobian phi_/X (eq. 8): one row per gear and per grounded disk."""
    idx = disk_index(model)
    n = len(model.disks) + n_extra
    rows = []
    for g in model.gears:
        if g.elastic:                    # a spring (fem.assemble), no multiplier
            continue
        row = np.zeros(n)
        first, second = idx[g.between[0]], idx[g.between[1]]
        if g.teeth is not None:
            row[first], row[second] = -g.teeth[0], g.teeth[1]
        else:
            row[first], row[second] = -g.ratio, 1.0
        rows.append(row)
    for d in model.disks:
        if d.grounded:
            row = np.zeros(n)
            row[idx[d.id]] = 1.0
            rows.append(row)
    return np.array(rows).reshape(len(rows), n)


def rcs_null_space(model, n_extra=0) -> np.ndarray:
    """Orthonormal basis Z of the admissible motions {X : phi_/X X = 0}."""
    phi = rcs_jacobian(model, n_extra)
    if phi.shape[0] == 0:
        return np.eye(phi.shape[1])
    return scipy.linalg.null_space(phi)
