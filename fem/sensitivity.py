"""Eigen-sensitivities by FEM: the bordered system of seed eq. 14c on the first-order form.

For x' = A x (eq. 10) with A = [[0, I], [-M^-1 K, -M^-1 C]] in the minimal coordinates, each
simple eigenvalue s with right vector x (L-infinity normalised, g^T x = 1, eq. 13) has
    [[sI - A, x], [g^T, 0]] [x_p; s_p] = [A_p x; 0]                      (eq. 14c)
with dA/dp assembled analytically from the element that p belongs to (never by differencing
matrices). A cluster of m equal eigenvalues (identical branches; or roots within 1e-6
relative, like the two rotors' lead-lag modes of a symmetric tiltrotor, which any
perturbation of one side splits) has no unique derivative of each root; its m branch
derivatives are the eigenvalues of (Y^H X)^-1 Y^H A_p X (X, Y right and left eigenvectors of
the cluster), reported in ascending order as such.

Flexible blades (``blades='flexible'``, eq. 51-52 by fem/beam.py): the blade matrices are
linear in every segment's m and EI and in lag_spring / lag_damper, and K is K_0 + Omega^2 K_2,
so dM/dp, dK/dp are the rotor matrices with that one datum set to 1 and the others to 0
(``_flexible_unit_rotor``) and dK/dOmega = 2 Omega K_2, exactly. Undamped: the symmetric
pencil K phi = lam M phi is re-solved (as fem.modes does, flexibility form) and
d lam/dp = phi^T (dK - lam dM) phi with phi^T M phi = 1; a damper's ds/dp = -phi^T dC phi / 2;
a cluster (1e-6) gets the eigenvalues of Phi^T (dK - lam dM) Phi. Damped (a hinged root's
lag damper): eq. 14c on the first-order form, as for rigid blades.
Rigid blades and ROTOR.segmentN.mass: the chain rule through eq. 31-34,
dA/dm = sum_f dA/df dJ_f/dm over f = J_xixi, J_xipsi, J_psipsi, S_xi
(``rotortrain.common.parameters.segment_mass_chain``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from rotortrain.common import RotortrainError, get_parameter
from rotortrain.common.blade import choose_representation
from rotortrain.common.results import check_work
from rotortrain.common.parameters import (SENSITIVITY_FIELDS, parameter_value,  # noqa: F401
                                          resolve_params, extended_selection, trim_selection,
                                          sensitivity_keys)

from . import distributed
from .canonical import canonical
from .beam import DEFAULT_ELEMENTS
from .constraints import mcs_projection
from .modes import modes as fem_modes
from .modes import reduced_matrices
from .derivatives import physical_derivatives, reduced_derivatives  # noqa: F401

CLUSTER = 1e-6      # roots closer than this (relative) are one cluster: branch derivatives


def _first_order(M, C, K):
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]]), Minv


def _state_derivative(Minv, M, C, K, dM, dC, dK):
    """dA/dp = [[0, 0], [-M^-1 (dK - dM M^-1 K), -M^-1 (dC - dM M^-1 C)]]."""
    n = M.shape[0]
    top = np.zeros((n, 2 * n))
    bottom = np.hstack([-Minv @ (dK - dM @ Minv @ K), -Minv @ (dC - dM @ Minv @ C)])
    return np.vstack([top, bottom])


@dataclass
class ModeSensitivity:
    """ds/dp (1/s per unit p) of one mode for each key, and dx/dp where the root is simple."""

    ds: dict
    dx: dict
    repeated: int = 1            # size of the cluster of equal roots this mode belongs to


def _check_keys(model, keys):
    for key in keys:
        if key.endswith(".speed") and key.count(".") == 1:
            if not any(f"{r.id}.speed" == key for r in model.rotors):
                raise RotortrainError(f"no rotor for parameter {key!r}")
        elif not any(s.id.startswith(key.split(".")[0] + "~") for s in model.shafts):
            get_parameter(model, key)    # (a meshed shaft with inertia: its elements)


def eigen_sensitivities(model, rpm=0.0, keys=None, rotor=None, count=None, fmax=None,
                        blades="rigid", elements=DEFAULT_ELEMENTS):
    """(ModalResult, [ModeSensitivity per mode]) by eq. 14c (undamped flexible blades: the
    symmetric pencil, see the module docstring); rigid-body modes get ds/dp = 0."""
    representation = choose_representation(model, rotor) if model.rotors else "collective"
    blades = blades or "rigid"
    result = fem_modes(model, rpm=rpm, count=count, fmax=fmax, rotor=rotor, blades=blades,
                       elements=elements)
    keys = sensitivity_keys(model, blades=blades) if keys is None else list(keys)
    _check_keys(model, keys)
    file_model, model = model, canonical(model)   # the order fem.modes assembled in
    Mq, Cq, Kq, E, names = reduced_matrices(model, "mcs", rpm, representation, blades,
                                            elements)
    if blades == "flexible" and not np.any(Cq != 0.0):
        return result, _file_ratios(file_model, model, result, keys, _symmetric(
            model, result, Mq, Kq, E, names, keys, rpm, representation, elements))
    derivs = {key: reduced_derivatives(model, key, rpm, representation, blades, elements)
              for key in keys}
    A, Minv = _first_order(Mq, Cq, Kq)
    dA = {key: _state_derivative(Minv, Mq, Cq, Kq, *derivs[key]) for key in keys}
    n_extra = len(names) - len(model.disks)
    roots = mcs_projection(model, n_extra)[1]
    coord_names = roots + names[len(model.disks):]       # q = group root angles, blade coords
    all_s, left, right = scipy.linalg.eig(A, left=True, right=True)
    # damped, symmetric (no Coriolis terms), rigid blades: simple roots on the pencil itself
    # (simple: no other certified elastic root of fem.modes within CLUSTER x |s|, relative
    # to the root itself, as A's roots near 0 carry that absolute error too)
    quadratic = (blades != "flexible" and bool(np.any(Cq != 0.0))
                 and np.array_equal(Cq, Cq.T) and np.array_equal(Kq, Kq.T))
    certified = np.asarray(result.s)[~np.asarray(result.rigid_body)]
    scale = max(1.0, float(np.max(np.abs(all_s)))) if all_s.size else 1.0

    def near(z, w):
        return abs(z - w) <= CLUSTER * max(abs(z), 1e-6 * scale)

    out = []
    for mode in result.modes:
        s = mode.eigenvalue
        if mode.rigid_body:
            out.append(ModeSensitivity(ds={k: 0.0j for k in keys}, dx={}))
            continue
        if blades == "flexible":     # internal beam DOFs are not in the shape: A's own vector
            x = right[:, int(np.argmin(np.abs(all_s - s)))].astype(complex)
        else:
            q = np.array([mode.shape[c] for c in coord_names], dtype=complex)
            x = np.concatenate([q, s * q])
        cluster = [i for i in range(len(all_s)) if near(all_s[i], s)]
        alone = sum(abs(z - s) <= CLUSTER * abs(s) for z in certified) == 1
        if quadratic and alone:
            # eq. 14 on the symmetric quadratic pencil itself, with the certified shape q of
            # fem.modes as right and left vector: ds/dp = -q^T (s^2 M' + s C' + K') q /
            # q^T (2 s M + C) q. The state-space bordered solve below carries an absolute
            # error ~ eps ||A||, which swamps a slow damper root (leadlag_validation with a
            # lag damper of 1e12: ds/dk_xi = -1/c = -1e-12 came out -1e-31)
            den = q @ ((2.0 * s) * Mq + Cq) @ q
            ds = {key: complex(-(q @ ((s * s) * derivs[key][0] + s * derivs[key][1]
                                     + derivs[key][2]) @ q) / den) for key in keys}
            out.append(ModeSensitivity(ds=ds, dx={}))
            continue
        if quadratic:
            # a cluster of certified roots (identical blades locked by their dampers): the
            # branch derivatives of eq. 14 on the quadratic pencil, eigenvalues of
            # -(Q^T (2 s M + C) Q)^-1 Q^T (s^2 M' + s C' + K') Q with Q the certified shapes
            # of the cluster (symmetric pencil: left vectors = right); the state-space
            # bases below carry eps ||A|| and gave a slow triple root's ds/dk_xi -9e-29 for
            # -1/c = -1e-12 (leadlag_validation, 'blades', lag dampers 1e12)
            members = [m for m in result.modes if not m.rigid_body
                       and abs(m.eigenvalue - s) <= CLUSTER * abs(s)]
            Q = np.array([[m.shape[c] for c in coord_names] for m in members], complex).T
            sm = complex(np.mean([m.eigenvalue for m in members]))
            den = Q.T @ ((2.0 * sm) * Mq + Cq) @ Q
            ds = {}
            for key in keys:
                dM, dC, dK = derivs[key]
                num = Q.T @ ((sm * sm) * dM + sm * dC + dK) @ Q
                branches = sorted(np.linalg.eigvals(-np.linalg.solve(den, num)),
                                  key=lambda z: (z.real, z.imag))
                ds[key] = complex(branches[members.index(mode)])
            out.append(ModeSensitivity(ds=ds, dx={}, repeated=len(members)))
            continue
        if len(cluster) <= 1:
            k = int(np.argmax(np.abs(x)))
            x = x / x[k]
            n2 = len(x)
            bordered = np.zeros((n2 + 1, n2 + 1), complex)
            bordered[:n2, :n2] = s * np.eye(n2) - A
            bordered[:n2, n2] = x
            bordered[n2, k] = 1.0
            ds, dx = {}, {}
            lu = scipy.linalg.lu_factor(bordered)
            for key in keys:
                rhs = np.concatenate([dA[key] @ x, [0.0]])
                sol = scipy.linalg.lu_solve(lu, rhs)
                ds[key], dx[key] = complex(sol[n2]), sol[:n2]
            out.append(ModeSensitivity(ds=ds, dx=dx))
        else:
            X, Y = _cluster_bases(A, s, near, right[:, cluster], left[:, cluster])
            members = [m for m in result.modes if near(m.eigenvalue, s)]
            position = members.index(mode)
            undamped = abs(s.real) <= 1e-12 * abs(s)
            ds = {}
            for key in keys:
                P = np.linalg.solve(Y.conj().T @ X, Y.conj().T @ dA[key] @ X)
                branches = list(np.linalg.eigvals(P))
                branches.sort(key=(lambda z: (-2 * s * z).real) if undamped
                              else (lambda z: (z.real, z.imag)))
                ds[key] = complex(branches[min(position, len(branches) - 1)])
            out.append(ModeSensitivity(ds=ds, dx={}, repeated=len(members)))
    return result, _file_ratios(file_model, model, result, keys, out)


def _cluster_bases(A, s, near, X, Y):
    """Orthonormal bases of the right and left invariant subspaces of A for its roots near
    s (ordered complex Schur forms of A and A^H): eig's own vectors of an exactly repeated
    root can be nearly parallel, and the projected dA of eq. 14c on them is then wrong (a
    degenerate mbc pair of two rotors gave both branches 0 where one is the damper's).
    X, Y (eig's vectors) are kept when the Schur forms find another number of roots."""
    A = A.astype(complex)
    k = X.shape[1]
    try:
        _, Zr, kr = scipy.linalg.schur(A, output="complex", sort=lambda z: near(z, s))
        _, Zl, kl = scipy.linalg.schur(A.conj().T, output="complex",
                                       sort=lambda z: near(np.conj(z), s))
    except (np.linalg.LinAlgError, ValueError):
        return X, Y
    if kr != k or kl != k:
        return X, Y
    return Zr[:, :k], Zl[:, :k]


def _file_ratios(file_model, model, result, keys, out):
    """The sensitivities to the file's gear ratios: a gear the canonical form reverses has
    ratio r' = 1 / r there, so ds/dr = -r'^2 ds/dr' (eigenvector derivatives dx dropped for
    it); within a cluster of repeated roots the branch derivatives are re-sorted (the
    factor is negative)."""
    mine = {g.id: g for g in file_model.gears}
    flipped = {f"{g.id}.ratio": -g.ratio ** 2 for g in model.gears
               if g.between != mine[g.id].between}
    flipped = {k: v for k, v in flipped.items() if k in keys}
    if not flipped:
        return out
    for k, factor in flipped.items():
        for se in out:
            se.ds[k] = se.ds[k] * factor
            se.dx.pop(k, None)
    i = 0
    while i < len(out):                                # clusters: consecutive, same size
        size = max(out[i].repeated, 1)
        if size > 1:
            group = out[i:i + size]
            s = complex(result.s[i])
            undamped = abs(s.real) <= 1e-12 * abs(s)
            for k in flipped:
                values = sorted((se.ds[k] for se in group),
                                key=(lambda z: (-2 * s * z).real) if undamped
                                else (lambda z: (z.real, z.imag)))
                for se, v in zip(group, values):
                    se.ds[k] = v
        i += size
    return out


def _low_modes(M, K, R, count):
    """The ``count`` lowest elastic modes (s, M-orthonormal q) of K q = lam M q with the
    rigid motion R split off M-orthogonally, lowest first. As fem.eigen.undamped_indefinite:
    the flexibility pencil when K is definite (it keeps the low modes' vectors accurate on
    fine meshes); zero modes below the pencil's resolution (a free hinge at rest) are split
    off M-orthogonally first (s = 0), so the rest still gets the flexibility pencil; a
    divergence (lam < 0) falls back to the stiffness pencil."""
    from .eigen import _split_rigid, _sym

    W = _split_rigid(M, R)
    Kw, Mw = _sym(W.T @ K @ W), _sym(W.T @ M @ W)
    n = Kw.shape[0]
    k = min(count, n)
    lam_all = scipy.linalg.eigh(Kw, Mw, eigvals_only=True)
    tol = 100 * np.finfo(float).eps * max(abs(lam_all[-1]), 1.0)
    zero = int(np.sum(np.abs(lam_all) <= tol))
    if lam_all[0] < -tol:                           # divergence: the stiffness pencil
        lam, V = scipy.linalg.eigh(Kw, Mw, subset_by_index=[0, k - 1])
        zl = []
    else:
        Z = np.zeros((n, 0))
        if zero:
            Z = scipy.linalg.eigh(Kw, Mw, subset_by_index=[0, zero - 1])[1]
        B = scipy.linalg.null_space((Mw @ Z).T) if zero else np.eye(n)
        Kb, Mb = _sym(B.T @ Kw @ B), _sym(B.T @ Mw @ B)
        m = Kb.shape[0]
        kb = max(min(k - zero, m), 0)
        if kb:
            mu, Vb = scipy.linalg.eigh(Mb, Kb, subset_by_index=[m - kb, m - 1])
            lam, V = 1.0 / mu[::-1], B @ Vb[:, ::-1]
        else:
            lam, V = np.zeros(0), np.zeros((n, 0))
        zl = [0.0] * zero
        lam = np.concatenate([zl, lam])
        V = np.hstack([Z, V])
    q = W @ V
    q = q / np.sqrt(np.einsum("ij,ik,kj->j", q, M, q))
    s = np.where(lam >= 0, 1j * np.sqrt(np.abs(lam)), np.sqrt(np.abs(lam)) + 0j)
    return s, q


def _symmetric(model, result, Mq, Kq, E, names, keys, rpm, representation, elements):
    """Undamped flexible blades: d lam/dp = phi^T (dK - lam dM) phi (phi^T M phi = 1), phi
    the lowest modes of the same pencil fem.modes solves (``_low_modes``); a damper's ds/dp = -phi^T dC phi / 2; clusters (1e-6 in s)
    the eigenvalues of Phi^T (dK - lam dM) Phi, ascending. Returned as ds/dp = -dlam/(2 s)
    (0 for s = 0, whose lam stays 0)."""
    from rotortrain.common import rigid_body_shape

    n_extra = len(names) - len(model.disks)
    rigid_phys = rigid_body_shape(model)
    R = None
    if rigid_phys is not None:
        roots = mcs_projection(model, n_extra)[1]
        R = np.array([rigid_phys[r] for r in roots] + [0.0] * n_extra).reshape(-1, 1)
    wanted_count = sum(1 for mode in result.modes if not mode.rigid_body)
    s_all, phi = _low_modes(Mq, Kq, R, wanted_count + 4)

    def nearest(z):
        return int(np.argmin(np.abs(s_all - z)))

    wanted = set()
    for mode in result.modes:
        if not mode.rigid_body:
            z = mode.eigenvalue
            wanted.update(int(j) for j in np.flatnonzero(np.abs(s_all - z) <= 1e-3 * abs(z)))
            wanted.add(nearest(z))
    wanted = sorted(wanted)
    sol_s = s_all
    X = np.zeros((E.shape[0], len(sol_s)))
    X[:, wanted] = E @ phi[:, wanted]               # physical coordinates (eq. 4: X = T q)
    derivs = {}
    for key in keys:
        if key.split(".")[-1] == "ratio":          # T depends on the ratio: reduced form
            dMq, dCq, dKq = reduced_derivatives(model, key, rpm, representation, "flexible",
                                                elements)
            derivs[key] = (dMq, dCq, dKq, phi)
        else:
            derivs[key] = physical_derivatives(model, key, rpm, representation, "flexible",
                                               elements) + (X,)

    def near(z, w):
        return abs(z - w) <= CLUSTER * max(abs(z), abs(w))

    out = []
    for mode in result.modes:
        s = complex(mode.eigenvalue)
        if mode.rigid_body:
            out.append(ModeSensitivity(ds={k: 0.0j for k in keys}, dx={}))
            continue
        lam = -(s * s).real
        members = [m for m in result.modes if not m.rigid_body and near(m.eigenvalue, s)]
        position = next((i for i, m in enumerate(members) if m is mode), 0)
        # the cluster over the listed modes only (as the TMM sees it), one vector each
        cluster = sorted(wanted, key=lambda j: abs(sol_s[j] - s))[:max(len(members), 1)]
        own_j = min(cluster, key=lambda j: abs(sol_s[j] - s))
        ds = {}
        for key in keys:
            dM, dC, dK, vectors = derivs[key]
            Phi, own = vectors[:, cluster], vectors[:, own_j]
            P = Phi.T @ (dK - lam * dM) @ Phi
            dlam = np.sort(np.linalg.eigvalsh(0.5 * (P + P.T)))
            dlam = float(dlam[min(position, len(dlam) - 1)])
            d = 0j if s == 0 else -dlam / (2.0 * s)
            if s != 0 and np.any(dC != 0.0):
                d += -0.5 * float(own @ dC @ own)
            ds[key] = complex(d)
        out.append(ModeSensitivity(ds=ds, dx={}, repeated=max(len(members), 1)))
    return out


def _meshed_sensitivity(model, rpm, keys, rotor, count, fmax, blades, elements, n_el):
    """``sensitivity`` of a model with shafts with inertia: on its ``fem.distributed`` mesh
    (the default number of elements), SHAFT.inertia / .stiffness / .damping of such a shaft
    through the derivatives of all its elements (``derivatives._meshed_shaft_derivative``)."""
    fine = distributed.meshed(model, n_el)
    distributed.check_damped_size(model, fine, n_el if n_el != distributed.DEFAULT_SHAFT_ELEMENTS
                                  else None, n_el)
    if count is None and fmax is None:
        distributed.refuse(model, "fem.sensitivity without count or fmax")
    n = len(fine.disks)
    check_work(n * n, "fem.sensitivity", f"the dense matrices of {n} disks and shaft nodes",
               "the bordered system of eq. 14c is dense; ask for few modes (count)")
    result, sens = eigen_sensitivities(fine, rpm=rpm, keys=keys, rotor=rotor, count=count,
                                       fmax=fmax, blades=blades, elements=elements)
    result = distributed.restrict(model, n_el, result)
    values = {key: parameter_value(model, key, rpm) for key in keys}
    result.attach_sensitivities([[se.ds[k] for k in keys] for se in sens], keys, values,
                                [se.repeated for se in sens])
    result.diagnostics["sensitivity_method"] = (
        "bordered system eq. 14c (FEM, analytic dA/dp) on the shaft-element mesh")
    return result


def sensitivity(model, rpm=0.0, params=None, rotor=None, count=None, fmax=None,
                blades="rigid", elements=None, steps=None, shaft_elements=None):
    """The modes of ``fem.modes`` with every mode's eigenvalue sensitivities attached.

    Real modes: d lambda/dp with lambda = -s^2 = w^2 (rad^2/s^2 per unit p); damped or
    gyroscopic modes: ds/dp (complex). Normalised: (p/lambda) d lambda/dp or (p/s) ds/dp.
    ROTOR.speed is per rad/s of that rotor's speed. Repeated roots: the branch derivatives
    of the cluster, in ascending order, with a note. blades: 'rigid' or 'flexible'
    (``elements`` Hermite elements per blade, default fem.beam.DEFAULT_ELEMENTS); keys
    ROTOR.segmentN.mass (kg/m) and .lag_stiffness (N m^2) as in common.parameters.
    shaft_elements: elements per shaft with inertia (``fem.distributed``; SHAFT.inertia,
    .stiffness and .damping of such a shaft are derivatives through all its elements; count
    or fmax required).
    ``steps`` (the TMM's blade resolution) is in the signature only so that both back-ends
    share it: the FEM does not use it, and a value is an error (as through the registry).
    """
    if steps is not None:
        raise RotortrainError("option 'steps' is not used by the fem back-end's sensitivity "
                              "(it is an option of tmm); the FEM mesh is set by elements")
    blades = blades or "rigid"
    elements = DEFAULT_ELEMENTS if elements is None else elements
    keys = resolve_params(model, params, blades)
    n_el = distributed.check_elements(shaft_elements)
    if distributed.has_inertia(model):
        return _meshed_sensitivity(model, rpm, keys, rotor, count, fmax, blades, elements,
                                   n_el)
    n = len(model.disks)
    check_work(n * n, "fem.sensitivity", f"the dense matrices of {n} disks",
               "the bordered system of eq. 14c is dense; use --solver tmm with few parameters")
    if blades == "flexible":
        # one mode beyond the selection, so that a repeated root cut by it is seen whole
        # (tmm.flexible_sensitivity does the same)
        ext_count, ext_fmax = extended_selection(count, fmax)
        result, sens = eigen_sensitivities(model, rpm=rpm, keys=keys, rotor=rotor,
                                           count=ext_count, fmax=ext_fmax, blades=blades,
                                           elements=elements)
        keep = trim_selection(result.modes, count, fmax)
        result.truncate(keep)
        sens = sens[:keep]
    else:
        result, sens = eigen_sensitivities(model, rpm=rpm, keys=keys, rotor=rotor, count=count,
                                           fmax=fmax, blades=blades, elements=elements)
    values = {key: parameter_value(model, key, rpm) for key in keys}
    result.attach_sensitivities([[se.ds[k] for k in keys] for se in sens], keys, values,
                                [se.repeated for se in sens])
    result.diagnostics["sensitivity_method"] = (
        "bordered system eq. 14c (FEM, analytic dA/dp)" if blades == "rigid" or
        result.diagnostics.get("first_order") else
        "phi^T (dK - lam dM) phi on the symmetric pencil (FEM, analytic dK/dp, dM/dp of the "
        "Hermite beam)")
    return result
