"""Physical (unconstrained) matrices: disk angles in model.disks order, then the blade
coordinates of every rotor (seed eq. 1, and eq. 41/46/47 for the rotors)."""
from __future__ import annotations

import numpy as np

from rotortrain.common import RotortrainError, springs
from rotortrain.common.blade import rotor_coordinate_names
from rotortrain.common.limits import MAX_FLEXIBLE_COORDINATES

from .beam import DEFAULT_ELEMENTS, flexible_coordinate_count, flexible_rotor_matrices
from .rotor import rotor_matrices


def disk_index(model) -> dict[str, int]:
    return {d.id: i for i, d in enumerate(model.disks)}


def coordinate_names(model, representation="collective", blades="rigid",
                     elements=DEFAULT_ELEMENTS) -> list[str]:
    """Disk ids, then ROTOR.xi0 / ROTOR.xi1c / ROTOR.blade1 ... (rigid blades, common.blade)
    or the beam DOFs of flexible blades (station deflections ROTOR.V1 ..., internal DOFs
    ROTOR.#v2 ...: fem.beam.is_internal; ids cannot contain '#' or '.', so no coordinate
    name equals a user's id)."""
    names = model.disk_ids
    if blades == "flexible":              # bounded before any beam matrix is built
        check_flexible_size(model, len(names) + sum(
            flexible_coordinate_count(r, representation, elements) for r in model.rotors),
            representation, elements)
    for r in model.rotors:
        if blades == "flexible":
            names += flexible_rotor_matrices(r, representation, 0.0, elements)[3]
        else:
            names += rotor_coordinate_names(r, representation)
    return names


def check_flexible_size(model, n, representation, elements):
    """RotortrainError before allocating when a flexible model's dense FEM matrices would
    have more than MAX_FLEXIBLE_COORDINATES rows (``n``: its coordinates; the memory grows
    as n^2, the eigen-solve as n^3), with the estimate and what to lower."""
    if n > MAX_FLEXIBLE_COORDINATES:
        raise RotortrainError(
            f"elements (--elements) = {elements}: the flexible FEM model '{model.name}' "
            f"({representation or 'default'} representation) would have {n} coordinates, "
            f"above the limit of {MAX_FLEXIBLE_COORDINATES}: its dense matrices and eigen-solve "
            f"take about 100 n^2 bytes ({100 * n * n / 1e9:.1f} GB estimated; measured "
            "1.0 GB at 3211) and time growing as n^3; lower --elements, or use the TMM "
            "(--solver tmm, --steps)")


def _rotor_local(rotor, representation, omega, blades, elements):
    if blades == "flexible":
        return flexible_rotor_matrices(rotor, representation, omega, elements)[:3]
    return rotor_matrices(rotor, representation, omega)


def physical_matrices(model, omega=0.0, representation="collective", blades="rigid",
                      elements=DEFAULT_ELEMENTS):
    """Inertia M (kg m^2), damping C (N m s/rad) and stiffness K (N m/rad).

    Disks give diagonal inertia and damping to ground; each shaft adds k [[1, -1], [-1, 1]]
    (and its damper likewise) between its two disks, each elastic gear mesh K [[1, -1/n],
    [-1/n, 1/n^2]] (n its ratio, K referred to its first member). Rigid gears add nothing
    here: they are constraints (see constraints.py). Each rotor adds its local matrices
    (fem.rotor, or fem.beam for flexible blades) on its hub disk and its own blade
    coordinates; omega is the rotor speed in rad/s.
    """
    n = len(coordinate_names(model, representation, blades, elements))   # checks the size
    M, C, K = base_matrices(model, n)
    add_rotors(model, (M, C, K), omega, representation, blades, elements)
    return M, C, K


def base_matrices(model, n):
    """(M, C, K) [n, n] of the disks, shafts and elastic gear meshes alone (the
    speed-independent part of :func:`physical_matrices`; the rotors' blocks are added by
    :func:`add_rotors`). A spring of weight w (``common.springs``: 1 for a shaft, 1 / ratio
    for a mesh) adds k v v^T with v = w e_b - e_a."""
    if any(s.inertia > 0 for s in model.shafts):    # meshed first (fem.distributed)
        first = next(s for s in model.shafts if s.inertia > 0)
        raise RotortrainError(f"shaft '{first.id}': field 'inertia': a shaft with inertia has "
                              "no lumped matrices; mesh the model first "
                              "(fem.distributed.meshed) or use fem.modes / fem.sensitivity")
    idx = disk_index(model)
    n_disks = len(model.disks)
    M = np.zeros((n, n))
    C = np.zeros((n, n))
    K = np.zeros((n, n))
    M[:n_disks, :n_disks] = np.diag([d.inertia for d in model.disks])
    C[:n_disks, :n_disks] = np.diag([d.damping for d in model.disks])
    for s in springs(model):
        a, b = idx[s.between[0]], idx[s.between[1]]
        w = s.weight
        for mat, value in ((K, s.stiffness), (C, s.damping)):
            mat[a, a] += value
            mat[b, b] += value * w * w             # (w = 1: exact, the shaft's numbers)
            mat[a, b] -= value * w
            mat[b, a] -= value * w
    return M, C, K


def add_rotors(model, matrices, omega, representation="collective", blades="rigid",
               elements=DEFAULT_ELEMENTS, which=(0, 1, 2)):
    """Add every rotor's local (M, C, K) at speed omega (rad/s) to ``matrices`` in place,
    on its hub disk and its own blade coordinates (model.rotors order); ``which``: the
    indices (0 M, 1 C, 2 K) of the matrices to add to (the others may be None)."""
    idx = disk_index(model)
    start = len(model.disks)
    for r in model.rotors:
        local = _rotor_local(r, representation, omega, blades, elements)
        dofs = np.array([idx[r.hub]] + list(range(start, start + local[0].shape[0] - 1)))
        cells = (dofs[:, None], dofs[None, :])              # np.ix_(dofs, dofs)
        for j in which:
            matrices[j][cells] += local[j]
        start += local[0].shape[0] - 1
