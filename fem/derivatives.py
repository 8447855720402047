"""Analytic derivatives dM/dp, dC/dp, dK/dp of the FEM matrices for one parameter key
(``ELEMENT.field``; seed eq. 12: A_/p is built from them, never by differencing matrices),
physical (every coordinate) and reduced to the minimal coordinates (eq. 4-7, with dT/dn for
a gear ratio); rotor blades through eq. 31-34 (rigid) or the beam matrices' linearity in each
segment's m and EI and in Omega^2 (flexible, eq. 51-52). Used by fem/sensitivity.py."""
from __future__ import annotations

import dataclasses

import numpy as np

from rotortrain.common import RotortrainError, RigidBlade, kinematic_groups
from rotortrain.common.blade import rpm_to_rad_s
from rotortrain.common.parameters import segment_mass_chain, split_segment_key

from .assemble import disk_index
from .beam import DEFAULT_ELEMENTS, flexible_rotor_matrices
from .constraints import mcs_projection
from .rotor import blade_frame_matrices, multiblade_transform, rotor_matrices

_BLADE_FIELDS = ("J_xixi", "J_xipsi", "J_psipsi", "S_xi", "k_xi", "c_xi")


def _unit_rotor(rotor, field):
    """The rotor with every blade parameter zero except ``field`` = 1: its matrices are the
    derivatives with respect to that field (the rotor matrices are linear in them)."""
    blade = RigidBlade(J_xixi=0.0, J_xipsi=0.0, J_psipsi=0.0, S_xi=0.0)
    if field in ("J_xixi", "J_xipsi", "J_psipsi", "S_xi"):
        blade = dataclasses.replace(blade, **{field: 1.0})
    return dataclasses.replace(
        rotor, rigid_blade=blade, segments=(), lag_spring=1.0 if field == "k_xi" else 0.0,
        lag_damper=(1.0 if field == "c_xi" else 0.0,) * rotor.blades)


def _rotor_speed_derivative(rotor, representation, omega):
    """d(M, C, K)/d Omega0 of one rotor (eq. 41 / 47 / 46), analytically."""
    M, C, K = blade_frame_matrices(rotor, omega)
    from rotortrain.common.blade import rigid_blade

    dK = np.zeros_like(K)
    dK[1:, 1:] = np.eye(rotor.blades) * 2.0 * rotor.root_radius * omega * rigid_blade(rotor).S_xi
    zero = np.zeros_like(M)
    if representation == "blades":
        return zero, zero.copy(), dK
    if representation == "collective":
        n = rotor.blades
        z2 = np.zeros((2, 2))
        dKc = z2.copy()
        dKc[1, 1] = n * dK[1, 1]
        return z2, z2.copy(), dKc
    H, _, _ = multiblade_transform(rotor.blades, 1.0)
    _, H1, H2 = multiblade_transform(rotor.blades, 1.0)       # H' = W H1, H'' = W^2 H2
    dC = H.T @ (2 * M @ H1)
    dKb = H.T @ (dK @ H + C @ H1 + 2.0 * omega * M @ H2)
    return np.zeros_like(dC), dC, dKb


def _flexible_unit_rotor(rotor, datum, index=None):
    """The rotor with every beam datum zero except ``datum`` = 1 ('mass' or 'lag_stiffness'
    of segment ``index``, 'k_xi', 'c_xi'; 'none': all zero): its fem.beam matrices are the
    derivatives with respect to that datum (they are linear in each)."""
    segments = tuple(dataclasses.replace(
        seg, mass=1.0 if (datum == "mass" and i == index) else 0.0,
        lag_stiffness=1.0 if (datum == "lag_stiffness" and i == index) else 0.0)
        for i, seg in enumerate(rotor.segments))
    return dataclasses.replace(
        rotor, segments=segments, rigid_blade=None,
        lag_spring=1.0 if datum == "k_xi" else 0.0,
        lag_damper=(1.0 if datum == "c_xi" else 0.0,) * rotor.blades)


def _flexible_rotor_derivative(rotor, field, index, representation, omega, elements):
    """d(M, C, K)/dp of one flexible rotor over (hub angle, beam DOFs), analytically."""
    if field in ("J_xixi", "J_xipsi", "J_psipsi", "S_xi"):
        raise RotortrainError(f"rotor '{rotor.id}': {field} is a rigid-blade property, not "
                              "used by flexible blades")
    if field == "speed":
        # K = K_0 + Omega^2 K_2 with K_2 linear in m: the massive, EI-free rotor at Omega = 1
        bare = dataclasses.replace(_flexible_unit_rotor(rotor, "none"), segments=tuple(
            dataclasses.replace(seg, lag_stiffness=0.0) for seg in rotor.segments))
        M, C, K2, _ = flexible_rotor_matrices(bare, representation, 1.0, elements)
        return np.zeros_like(M), np.zeros_like(C), 2.0 * omega * K2
    if field in ("mass", "lag_stiffness"):
        unit = _flexible_unit_rotor(rotor, field, index)
    elif field in ("k_xi", "c_xi"):
        unit = _flexible_unit_rotor(rotor, field)
    else:
        raise RotortrainError(f"rotor '{rotor.id}' has no sensitivity parameter '{field}'")
    return flexible_rotor_matrices(unit, representation, omega, elements)[:3]


def _rigid_rotor_derivative(rotor, field, index, representation, omega):
    if field == "speed":
        return _rotor_speed_derivative(rotor, representation, omega)
    if field == "lag_stiffness":
        raise RotortrainError(f"rotor '{rotor.id}': lag_stiffness has no effect on a rigid "
                              "blade (use flexible blades)")
    if field == "mass":                      # chain rule through eq. 31-34
        chain = segment_mass_chain(rotor, index)
        parts = [rotor_matrices(_unit_rotor(rotor, f), representation, omega)
                 for f in chain]
        return tuple(sum(c * part[k] for c, part in zip(chain.values(), parts))
                     for k in range(3))
    return rotor_matrices(_unit_rotor(rotor, field), representation, omega)


def _rotor_sizes(model, representation, blades, elements):
    """Number of coordinates of each rotor besides its hub angle (coordinate_names order)."""
    from .beam import element_mesh

    sizes = []
    for r in model.rotors:
        if blades == "flexible":
            free = 2 * (len(element_mesh(r, elements)) + 1) - (2 if r.root == "hingeless" else 1)
            sizes.append(free * (1 if representation == "collective" else r.blades))
        else:
            sizes.append(len(rotor_matrices(r, representation, 0.0)[0]) - 1)
    return sizes


def physical_derivatives(model, key, rpm=0.0, representation="collective", blades="rigid",
                         elements=DEFAULT_ELEMENTS):
    """d(M, C, K)/dp over the physical coordinates (disk angles, then blade coordinates)."""
    sizes = _rotor_sizes(model, representation, blades, elements)
    n = len(model.disks) + sum(sizes)
    dM, dC, dK = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    seg = split_segment_key(key)
    if seg is not None:
        eid, index, field = seg
    else:
        eid, field = key.split(".")
        index = None
    idx = disk_index(model)
    omega = rpm_to_rad_s(rpm)
    for d in model.disks:
        if d.id == eid:
            (dM if field == "inertia" else dC)[idx[d.id], idx[d.id]] = 1.0
            return dM, dC, dK
    for s in model.shafts:
        if s.id == eid:
            a, b = idx[s.between[0]], idx[s.between[1]]
            mat = dK if field == "stiffness" else dC
            mat[a, a] = mat[b, b] = 1.0
            mat[a, b] = mat[b, a] = -1.0
            return dM, dC, dK
    for g in model.gears:
        if g.id == eid:
            if g.elastic:                     # the mesh spring K v v^T, v = e_b / n - e_a
                _mesh_derivative(g, field, idx, dC, dK)
            return dM, dC, dK                 # a rigid gear acts through T only (see below)
    start = len(model.disks)
    for r, size in zip(model.rotors, sizes):
        if r.id == eid:
            if blades == "flexible":
                local = _flexible_rotor_derivative(r, field, index, representation, omega,
                                                   elements)
            else:
                local = _rigid_rotor_derivative(r, field, index, representation, omega)
            dofs = [idx[r.hub]] + list(range(start, start + size))
            for mat, loc in zip((dM, dC, dK), local):
                mat[np.ix_(dofs, dofs)] += loc
            return dM, dC, dK
        start += size
    meshed = _meshed_shaft_derivative(model, eid, field, idx, (dM, dC, dK))
    if meshed is not None:
        return meshed
    raise RotortrainError(f"no parameter {key!r} in model '{model.name}'")


def _mesh_derivative(g, field, idx, dC, dK):
    """d(C, K)/dp of an elastic mesh (fem.assemble: K v v^T, C v v^T, v = e_b / n - e_a) for
    p = mesh_stiffness, mesh_damping or ratio n (dv/dn = -e_b / n^2), in place."""
    a, b = idx[g.between[0]], idx[g.between[1]]
    v = {a: -1.0, b: 1.0 / g.ratio}
    if field == "ratio":
        dv = {b: -1.0 / g.ratio ** 2}
        for mat, value in ((dK, g.mesh_stiffness), (dC, g.mesh_damping)):
            for i, vi in v.items():
                mat[i, b] += value * vi * dv[b]
                mat[b, i] += value * vi * dv[b]
        return
    mat = dK if field == "mesh_stiffness" else dC
    for i, vi in v.items():
        for j, vj in v.items():
            mat[i, j] += vi * vj


def _meshed_shaft_derivative(model, eid, field, idx, mats):
    """d(M, C, K)/dp of a shaft with inertia ``eid`` meshed by ``fem.distributed`` (elements
    ``eid~1`` ... ``eid~N``, interior disks ``eid~1`` ... ``eid~N-1``): inertia J: 1/N on
    every interior node and 1/(2N) on each end; stiffness (damping): N times every element's
    unit matrix. None when ``model`` has no such elements."""
    parts = [s for s in model.shafts if s.id.startswith(f"{eid}~")]
    if not parts:
        return None
    dM, dC, dK = mats
    n = len(parts)
    for s in parts:
        a, b = idx[s.between[0]], idx[s.between[1]]
        if field == "inertia":
            dM[a, a] += 0.5 / n
            dM[b, b] += 0.5 / n
            continue
        mat = dK if field == "stiffness" else dC
        mat[a, a] += n
        mat[b, b] += n
        mat[a, b] -= n
        mat[b, a] -= n
    return dM, dC, dK


def _projection_derivative(model, gear_id, n_extra):
    """dT/dn of eq. 4 for the ratio n of one gear: disks beyond the gear (seen from the
    group's root) scale with n (second side) or 1/n (first side)."""
    gear = next(g for g in model.gears if g.id == gear_id)
    T, _ = mcs_projection(model, n_extra)
    dT = np.zeros_like(T)
    idx = disk_index(model)
    adj = {d.id: [] for d in model.disks}
    for g in model.gears:
        if g.id != gear_id:
            adj[g.between[0]].append(g.between[1])
            adj[g.between[1]].append(g.between[0])
    side2, todo = {gear.between[1]}, [gear.between[1]]
    while todo:
        x = todo.pop()
        for y in adj[x]:
            if y not in side2:
                side2.add(y)
                todo.append(y)
    group = next(g for g in kinematic_groups(model) if gear.between[0] in g.factor)
    root_on_second = group.root in side2
    for disk_id in group.factor:
        beyond = (disk_id not in side2) if root_on_second else (disk_id in side2)
        if beyond:
            i = idx[disk_id]
            dT[i] = T[i] * ((-1.0 if root_on_second else 1.0) / gear.ratio)
    return T, dT


def reduced_derivatives(model, key, rpm=0.0, representation="collective", blades="rigid",
                        elements=DEFAULT_ELEMENTS):
    """d(M^, C^, K^)/dp in the minimal coordinates (eq. 7b-7c, with dT/dp for a gear ratio)."""
    from .assemble import physical_matrices

    n_extra = sum(_rotor_sizes(model, representation, blades, elements))
    dM, dC, dK = physical_derivatives(model, key, rpm, representation, blades, elements)
    eid, field = key.split(".")[0], key.split(".")[-1]
    if field == "ratio" and not any(g.id == eid and g.elastic for g in model.gears):
        T, dT = _projection_derivative(model, eid, n_extra)
        M, C, K = physical_matrices(model, rpm_to_rad_s(rpm), representation, blades, elements)
        return tuple(dT.T @ X @ T + T.T @ X @ dT for X in (M, C, K))
    T, _ = mcs_projection(model, n_extra)
    return tuple(T.T @ X @ T for X in (dM, dC, dK))
