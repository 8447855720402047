"""The linear system of the FEM forced response (issue 15): reduced matrices, loads, probes.

``system(...)`` gives the reduced inertia M, damping C and stiffness K (kg m^2, N m s/rad,
N m/rad) in the solve's coordinates q, the expansion X = E q to the physical coordinates
(disk angles, then the blade coordinates, fem.assemble order) and, for the redundant
coordinates of a large model, the constraint rows. Two assemblies, the same numbers:

* dense (at most DENSE_MAX physical coordinates): the cached ``fem.reduced.assembly`` of
  ``fem.modes`` itself (MCS: E = T of eq. 4; RCS: E = Z, the null space of eq. 8);
* sparse (larger models, e.g. a 1000-disk chain or a meshed shaft with inertia):
  scipy.sparse physical matrices (disks, shafts, elastic meshes, the rotors' local blocks,
  as fem.assemble), MCS: the sparse T of the kinematic groups (eq. 4), M_r = T^T M T
  (eq. 7); RCS: the physical matrices kept and the constraints phi_/X X = 0 enforced by
  Lagrange multipliers (eq. 9c: the saddle-point system [[D, phi^T], [phi, 0]]).

Loads are generalised forces on the physical coordinates (common.response conventions: a
blade's couple does work on its tip section's rotation, psi - xi for a rigid blade (xi
positive lagging, eq. 35) and psi + V'(tip) for a flexible one; 'collective' and 'mbc' through
the multiblade transform of eq. 43 at t = 0: f_mbc = H^T f_blades). A probe is a row
(A + s B + s^2 G) over the physical coordinates: a disk's angle, a shaft's torque
(k + s c)(X2 - X1), an elastic mesh's (K + s c)(X2 / ratio - X1), a shaft with inertia's
torque at its first end (first element's torque less s^2 J / (2N) X1, fem.distributed).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from rotortrain.common import kinematic_groups, rigid_body_shape, springs
from rotortrain.common.blade import (check_blade_model, choose_representation,
                                     rotor_coordinate_names, rpm_to_rad_s)
from rotortrain.common.response import is_free

from . import distributed
from .assemble import _rotor_local, coordinate_names, disk_index
from .beam import DEFAULT_ELEMENTS, flexible_coordinate_count
from .constraints import rcs_jacobian
from .reduced import assembly, check_method
from .rotor import multiblade_transform

DENSE_MAX = 40           # physical coordinates: above, the sparse assembly and sparse LU


@dataclass
class System:
    """M, C, K [n, n] (dense ndarray or scipy.sparse CSC) in the solve's coordinates q;
    E [n_phys, n] the expansion X = E q; phi [r, n] constraint rows (RCS sparse: q = X,
    multipliers added) or None; model: the model solved (meshed when shafts have
    inertia); representation, blades; n_el: elements per shaft with inertia."""

    M: object
    C: object
    K: object
    E: object
    phi: object
    model: object
    representation: str | None
    blades: str
    elements: int
    n_el: int
    names: list

    @property
    def sparse(self) -> bool:
        return sp.issparse(self.K)

    @property
    def dof(self) -> int:
        return int(self.K.shape[0])


def system(model, method="mcs", rpm=0.0, rotor=None, blades="rigid",
           elements=DEFAULT_ELEMENTS, shaft_elements=None) -> System:
    """The :class:`System` of ``model`` at ``rpm`` (rev/min); see the module docstring."""
    check_method(method)
    n_el = distributed.check_elements(shaft_elements)
    solve = distributed.meshed(model, n_el) if distributed.has_inertia(model) else model
    representation = choose_representation(solve, rotor) if solve.rotors else None
    blades = check_blade_model(solve, blades, representation or "collective")
    rep = representation or "collective"
    names = coordinate_names(solve, rep, blades, elements)        # checks the size
    omega = rpm_to_rad_s(rpm)
    if len(names) <= DENSE_MAX:
        a = assembly(solve, solve, method, rotor, blades, elements, omega)
        M, C, K = a.reduced(omega)[:3]
        return System(M, C, K, a.E, None, solve, representation, blades, elements, n_el,
                      names)
    M, C, K = _physical_sparse(solve, omega, rep, blades, elements, len(names))
    n_extra = len(names) - len(solve.disks)
    if method == "rcs":
        phi = sp.csr_matrix(rcs_jacobian(solve, n_extra))
        return System(M, C, K, sp.identity(len(names), format="csr"), phi, solve,
                      representation, blades, elements, n_el, names)
    T = _mcs_sparse(solve, n_extra)
    TT = T.T.tocsr()
    return System(*((TT @ X @ T).tocsc() for X in (M, C, K)), T, None, solve,
                  representation, blades, elements, n_el, names)


def _physical_sparse(model, omega, rep, blades, elements, n):
    """Sparse (M, C, K) of ``fem.assemble.physical_matrices`` (CSC)."""
    idx = disk_index(model)
    rows = {0: [], 1: [], 2: []}
    for i, d in enumerate(model.disks):
        rows[0].append((i, i, d.inertia))
        rows[1].append((i, i, d.damping))
    for s in springs(model):
        a, b, w = idx[s.between[0]], idx[s.between[1]], s.weight
        for j, value in ((2, s.stiffness), (1, s.damping)):
            rows[j] += [(a, a, value), (b, b, value * w * w), (a, b, -value * w),
                        (b, a, -value * w)]
    start = len(model.disks)
    for r in model.rotors:
        local = _rotor_local(r, rep, omega, blades, elements)
        dofs = np.array([idx[r.hub]] + list(range(start, start + local[0].shape[0] - 1)))
        for j in range(3):
            ii, jj = np.nonzero(local[j])
            rows[j] += list(zip(dofs[ii], dofs[jj], local[j][ii, jj]))
        start += local[0].shape[0] - 1
    out = []
    for j in range(3):
        if rows[j]:
            r_, c_, v_ = zip(*rows[j])
        else:
            r_, c_, v_ = (), (), ()
        out.append(sp.csc_matrix((np.array(v_, float), (np.array(r_, int), np.array(c_, int))),
                                 shape=(n, n)))
    return out


def _mcs_sparse(model, n_extra):
    """Sparse T of eq. 4 (``fem.constraints.mcs_projection``, one column per free group)."""
    idx = disk_index(model)
    free = [g for g in kinematic_groups(model) if not g.grounded]
    r, c, v = [], [], []
    for j, group in enumerate(free):
        for disk_id, factor in group.factor.items():
            r.append(idx[disk_id])
            c.append(j)
            v.append(factor)
    n_d = len(model.disks)
    r += list(range(n_d, n_d + n_extra))
    c += list(range(len(free), len(free) + n_extra))
    v += [1.0] * n_extra
    return sp.csr_matrix((v, (r, c)), shape=(n_d + n_extra, len(free) + n_extra))


def load_vector(sys_, loads_) -> np.ndarray:
    """Generalised forces f [n_phys] (N m, complex) of the parsed loads (common.response)."""
    model, rep = sys_.model, sys_.representation or "collective"
    idx = disk_index(model)
    f = np.zeros(len(sys_.names), dtype=complex)
    starts, start = {}, len(model.disks)
    for r in model.rotors:
        starts[r.id] = start
        start += (flexible_coordinate_count(r, rep, sys_.elements) if sys_.blades == "flexible"
                  else len(rotor_coordinate_names(r, rep)))
    rotors = {r.id: r for r in model.rotors}
    for ld in loads_:
        if ld.kind == "disk":
            f[idx[ld.element]] += ld.amplitude
            continue
        r = rotors[ld.element]
        loaded = range(1, r.blades + 1) if ld.kind == "lag" else (ld.blade,)
        for k in loaded:
            f[idx[r.hub]] += ld.amplitude              # the hub angle's share of the work
            f[_blade_rows(r, rep, sys_, starts[r.id], k)] += ld.amplitude * \
                _blade_weights(r, rep, sys_, k)
    return f


def _blade_rows(rotor, rep, sys_, start, k):
    """Physical rows of blade k's tip rotation (rigid: xi; flexible: the tip slope)."""
    if sys_.blades == "flexible":
        nb = flexible_coordinate_count(rotor, "collective", sys_.elements)
        return np.array([start + nb - 1 if rep == "collective" else start + k * nb - 1])
    if rep == "blades":
        return np.array([start + k - 1])
    if rep == "collective":
        return np.array([start])
    return start + np.arange(rotor.blades)                 # mbc: H^T e_k at t = 0


def _blade_weights(rotor, rep, sys_, k):
    """A rigid blade's tip section turns by psi - xi (xi positive lagging: the coupling
    -J_xipsi of eq. 35), a flexible one's by psi + V'(tip) (V with the rotation)."""
    if sys_.blades == "flexible":
        return 1.0
    if rep == "mbc":
        H = multiblade_transform(rotor.blades, 0.0)[0]
        return -H[k, 1:]                                   # row k of H (hub first)
    return -1.0


def probe_rows(sys_, probes_, model):
    """(A, B, G) [m, n_phys] (CSR): probe value = (A + s B + s^2 G) X (``model``: as given,
    for the shafts with inertia)."""
    idx = disk_index(sys_.model)
    spring = {s.id: s for s in springs(sys_.model)}
    given = {s.id: s for s in model.shafts}
    n = len(sys_.names)
    parts = ([], [], [])

    def add(j, i, col, value):
        parts[j].append((i, col, value))

    for i, p in enumerate(probes_):
        if p.kind == "disk":
            add(0, i, idx[p.id], 1.0)
            continue
        sh = given.get(p.id)
        if sh is not None and sh.inertia > 0:              # meshed: first element + J/2N
            s = spring[f"{p.id}{distributed.MARK}1"]
            add(2, i, idx[sh.between[0]], -sh.inertia / (2 * sys_.n_el))
        else:
            s = spring[p.id]
        a, b = idx[s.between[0]], idx[s.between[1]]
        for j, value in ((0, s.stiffness), (1, s.damping)):
            if value:
                add(j, i, b, value * s.weight)
                add(j, i, a, -value)
    out = []
    for rows in parts:
        r_, c_, v_ = zip(*rows) if rows else ((), (), ())
        out.append(sp.csr_matrix((np.array(v_, float), (np.array(r_, int),
                                                       np.array(c_, int))),
                                 shape=(len(probes_), n)))
    return tuple(out)


def rigid_split(sys_, prs, rows, f_phys, s):
    """A free model's rigid-body motion split off exactly, or None (grounded, s = 0).

    With r the rigid-body shape (physical angles through the gear ratios, blade coordinates
    0; r_q its solve coordinates, E r_q = r) and D(s) = s^2 M + s C + K (K r = 0): the
    rigid amplitude alpha = r_q^T f_q / (s^2 r_q^T M r_q + s r_q^T C r_q) (the total
    inertia, and any damper to ground, referred through the ratios), the elastic part
    solved with the self-equilibrated load f_q - (s^2 M + s C) r_q alpha (r_q^T of it is
    0: its torques carry no rigid-body cancellation), X = elastic + r alpha. The probes of
    r alpha are formed exactly: a shaft's or mesh's k (X2 - X1) vanishes on r; the inertial
    term of a shaft with inertia's end torque (G rows) and the disk angles remain.
    (rhs [len(s), n] in the solve's coordinates, rigid probes [len(s), m], alpha [len(s)],
    r [n_phys], eps k_max / J (1/s^2): the unsplit solve's error scale along r times |s|^2)."""
    if not is_free(sys_.model) or len(s) == 0 or np.any(s == 0.0):
        return None
    rb = rigid_body_shape(sys_.model)
    r = np.zeros(len(sys_.names))
    r[:len(sys_.model.disks)] = [rb[d.id] for d in sys_.model.disks]
    E = sys_.E
    if sys_.phi is not None:                               # RCS sparse: q = X
        rq = r
    elif sp.issparse(E):                                   # MCS: disjoint group columns
        rq = np.asarray(E.T @ r).reshape(-1) / np.asarray(
            E.multiply(E).sum(axis=0)).reshape(-1)
    else:
        rq = np.linalg.lstsq(np.asarray(E, float), r, rcond=None)[0]
    if np.max(np.abs(E @ rq - r)) > 1e-12 * np.max(np.abs(r)):
        return None                                        # (not representable: no split)
    fq = f_phys if sys_.phi is not None else sys_.E.T @ f_phys
    Mr = np.asarray(sys_.M @ rq).reshape(-1)
    Cr = np.asarray(sys_.C @ rq).reshape(-1)
    den = s * s * float(rq @ Mr) + s * float(rq @ Cr)
    alpha = complex(rq @ fq) / den                         # [len(s)]
    rhs = fq[None, :] - (s[:, None] ** 2 * Mr[None, :] + s[:, None] * Cr[None, :]) * \
        alpha[:, None]
    A, B, G = (np.asarray(x @ r).reshape(-1) for x in rows)
    angle = np.array([p.kind == "disk" for p in prs])
    A, B = np.where(angle, A, 0.0), np.where(angle, B, 0.0)
    probes_rigid = (A[None, :] + s[:, None] * B[None, :] + s[:, None] ** 2 * G[None, :]) * \
        alpha[:, None]
    Kd = np.abs(sys_.K.diagonal() if sp.issparse(sys_.K) else np.diag(sys_.K))
    scale = np.finfo(float).eps * float(np.max(Kd, initial=0.0)) * float(
        np.max(np.abs(rq))) ** 2 / float(rq @ Mr)
    return rhs, probes_rigid, alpha, r, scale
