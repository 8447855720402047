"""FEM modes: assemble, constrain (MCS or RCS), solve, expand to every coordinate."""
from __future__ import annotations

import weakref

import numpy as np

from rotortrain.common import ModalResult, RotortrainError, kinematic_groups
from rotortrain.common.blade import (check_blade_model, choose_representation,
                                     flexible_mechanisms, rpm_to_rad_s)
from rotortrain.common.results import check_listing, check_rpm, check_selection, select_order
from rotortrain.common.shapes import shape_options

from .assemble import coordinate_names
from .canonical import canonical
from .beam import DEFAULT_ELEMENTS
from .constraints import mcs_projection
from . import distributed, large, lumped
from . import pencil, pencil_dense, pencil_guesses
from .eigen import (EigenSolution, _residual, _with_rigid, damped, damped_flexibility,
                    damped_twist, svd_factor, undamped_indefinite, undamped_svd)
from .reduced import METHODS, assembly, cached_assembly
from .refine import MAX_DOF, refine_pencil
from .twist import twist_stiffness



def reduced_matrices(model, method="mcs", rpm=0.0, rotor=None, blades="rigid",
                     elements=DEFAULT_ELEMENTS):
    """(M, C, K, E, names): reduced matrices, the expansion X = E q to physical coordinates
    and the physical coordinate names (disk ids, then blade coordinates).

    method 'mcs': E = T of eq. 4 and M = T^T M T etc. (eq. 7b-7c).
    method 'rcs': E = Z, an orthonormal null-space basis of the constraint Jacobian (eq. 8).
    rotor: representation of the rotors ('collective', 'mbc', 'blades'; None = default).
    blades: 'rigid' (eq. 35-48) or 'flexible' (eq. 51-52, ``elements`` Hermite elements each).
    (fem/reduced.py: the speed-independent part is cached on the model for rigid blades.)
    """
    omega = rpm_to_rad_s(rpm)
    a = assembly(model, model, method, rotor, blades, elements, omega)
    M, C, K = a.reduced(omega)[:3]
    return M.copy(), C.copy(), K, a.E.copy(), list(a.names)    # the cache stays intact


def _check_positive_mass(model, M):
    """Kinetic energy must be positive: refuse rigid-blade data that make M indefinite."""
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        rotors = ", ".join(f"'{r.id}'" for r in model.rotors) or "none"
        raise RotortrainError(
            "the inertia matrix is not positive definite (negative kinetic energy); rotors: "
            f"{rotors}: a rigid blade needs J_xipsi^2 < J_xixi (J_psipsi + J_hub / N)") from None


@shape_options
def modes(model, rpm=0.0, count=None, fmax=None, method="mcs", rotor=None, blades="rigid",
          elements=DEFAULT_ELEMENTS, shaft_elements=None) -> ModalResult:
    """Natural modes by FEM.

    rpm: rotor speed, rev/min (every rotor of the model). count: first N modes; fmax: modes
    with frequency <= fmax Hz (rigid-body and zero-frequency modes count like any other).
    method: 'mcs' (minimal coordinates, eq. 4-7) or 'rcs' (redundant coordinates, eq. 8-9).
    rotor: 'collective' (eq. 47/50), 'mbc' (eq. 46-48) or 'blades' (eq. 41); None picks
    'collective' for isotropic rotors and 'blades' otherwise. blades: 'rigid' or 'flexible'
    (``elements`` Hermite elements per blade; shapes then carry the lag deflection V, m, at
    every segment end: ROTOR.V1 ... or ROTOR.bladeI.VJ). A mode whose stiffness spin softening
    has driven negative (divergence) is a real root s > 0: frequency 0, damping ratio -1.

    refer_to (a disk id) and normalise ('linf' | 'mass'), keywords added by
    ``common.shapes.shape_options``: shapes referred to that disk (seed Table 4) and scaled.

    shaft_elements: elements per shaft with inertia (``fem.distributed``; default
    DEFAULT_SHAFT_ELEMENTS, lumped mass); their interior nodes are internal coordinates
    (shapes stay at the disks). With neither count nor fmax such a model lists the drive
    train's modes plus 5 per shaft with inertia.
    """
    check_rpm(rpm)
    check_selection(count, fmax)
    n_el = distributed.check_elements(shaft_elements)
    if distributed.has_inertia(model):
        fine = distributed.meshed(model, n_el)
        distributed.check_damped_size(model, fine, shaft_elements, n_el)
        if count is None and fmax is None:
            rep = choose_representation(model, rotor) if model.rotors else "collective"
            n_free = sum(1 for g in kinematic_groups(model) if not g.grounded)
            n_blade = len(coordinate_names(model, rep)) - len(model.disks)
            count = distributed.default_count(model, n_free + n_blade)
        return distributed.restrict(model, n_el, modes(fine, rpm, count, fmax, method, rotor,
                                                       blades, elements))
    file_model, model = model, canonical(model)   # assembled in the canonical order
    if method == "mcs" and not model.rotors and not model.damped:
        check_blade_model(model, blades, choose_representation(model, rotor))  # as below
        if np.all(lumped.compiled(model).m > 0.0):
            return _lumped_modes(file_model, model, rpm, count, fmax)
    omega = rpm_to_rad_s(rpm)
    asm = cached_assembly(file_model, model, method, rotor, blades)
    if asm is None:                  # (a cached assembly passed these checks when built)
        n_coords = len(coordinate_names(model, choose_representation(model, rotor),
                                        check_blade_model(model, blades, None), elements))
        check_listing(n_coords, n_coords, "fem.modes", every_root=True)   # dense matrices
        asm = assembly(file_model, model, method, rotor, blades, elements, omega)
    Mr, Cr, Kr, K_phys = asm.reduced(omega)
    E, names = asm.E, asm.names
    if not asm.mass_checked:                   # once per cached (rigid-blade) assembly
        _check_positive_mass(model, Mr)
        asm.mass_checked = True
    first_order = asm.first_order          # dampers, or Coriolis terms in 'mbc'
    if first_order is None:
        first_order = bool(np.any(Cr != 0.0))
    basis = asm.basis
    rigid_phys = asm.rigid_phys
    F, rigid_q, certificate = None, None, None
    exact_factor = blades == "rigid"       # a flexible blade's K (spin softening) has no F^T F
    if not first_order:
        # (a flexible blade's factor is never used: skip its dense eigh of the blade block)
        F = asm.factor(Kr, K_phys) if exact_factor else None
        rigid_q = asm.rigid_q
    if F is not None and exact_factor:
        # undamped: Jacobi SVD of an exact stiffness factor (high relative accuracy)
        sol = undamped_svd(F, Mr, rigid_q, svd_factor(F, Mr, *asm.mass_factor))
    elif not first_order:
        # undamped flexible blades (possibly indefinite: spin-softening divergence)
        R = None if rigid_q is None else rigid_q.reshape(-1, 1)
        sol = undamped_indefinite(Mr, Kr, R, flexible_mechanisms(
            model, rpm_to_rad_s(rpm), choose_representation(model, rotor)))
    elif not model.rotors:
        # damped lumped tree: every root refined on the quadratic pencil and certified
        sol, E, certificate = _damped_lumped(model, method, Mr, Cr, Kr, E, rigid_phys)
    elif basis is not None:
        # MCS damped: shaft-twist coordinates, stiffness exact and diagonal (twist.py)
        L = basis.L
        Mt, Ct, Kt = L.T @ Mr @ L, L.T @ Cr @ L, twist_stiffness(model, basis, Kr)
        rigid_damped = basis.free_root and any(d.damping > 0 for d in model.disks)
        sol = None
        with np.errstate(all="ignore"):     # a lost root (s = 0, inf): certified below
            if blades == "flexible":                  # stiff pencil: flexibility form
                sol = damped_flexibility(Mt, Ct, Kt, basis.free_root, rigid_damped, False)
            if sol is None:
                sol = damped_twist(Mt, Ct, Kt, basis.free_root, rigid_damped, False)
            sol = _refined(sol, Mt, Ct, Kt)
        sol, E, certificate = _certified_first_order(model, blades, sol, (Mt, Ct, Kt), E @ L,
                                                     (Mr, Cr, Kr), E, names, rigid_phys)
    else:
        # damped RCS (or several grounded groups): rigid motion split off M-orthogonally
        R = None
        if rigid_phys is not None:
            x = np.array([rigid_phys.get(name, 0.0) for name in names])  # blades do not lag
            R = np.linalg.lstsq(E, x, rcond=None)[0].reshape(-1, 1)
        with np.errstate(all="ignore"):
            sol = _refined(damped(Mr, Cr, Kr, R, residual=False), Mr, Cr, Kr)
        sol, E, certificate = _certified_first_order(model, blades, sol, (Mr, Cr, Kr), E,
                                                     (Mr, Cr, Kr), E, names, rigid_phys)
    if not (np.all(np.isfinite(sol.s)) and np.all(np.isfinite(sol.q))):
        raise RotortrainError("numerical failure: the eigen-solution is not finite (are the "
                              "model's values within a sane range?)")
    X = E @ sol.q
    zero, rows, reported = asm.expansion
    X[zero, :] = 0.0                                      # exact (RCS: 1e-16)
    X = X[rows]
    X = X if first_order else X.real
    diagnostics = {
        "method": method,
        "rotor": asm.representation if model.rotors else None,
        "blades": blades if model.rotors else None,
        "dof": int(Mr.shape[0]),
        "constraints": asm.constraints,
        "rigid_body_modes": int(sol.rigid.sum()),
        "first_order": first_order,
        "eigen_solver": ("QZ, first-order form" if first_order else
                         "Jacobi SVD (dgejsv)" if blades == "rigid" else
                         "symmetric pencil (flexibility form)"),
        "max_relative_residual": sol.residual,
    }
    if certificate is not None:
        eta, err = certificate
        order = select_order(sol.s, count, fmax)
        diagnostics["eigen_solver"] = ("QZ guesses, refined on the quadratic pencil and "
                                       "certified (fem.pencil)")
        diagnostics["backward_errors"] = [float(eta[i]) for i in order]
        diagnostics["max_backward_error"] = float(np.max(eta, initial=0.0))
        diagnostics["max_error_estimate"] = float(np.max(err, initial=0.0))
    if asm.shafts is None:
        asm.shafts = shaft_arrays(file_model, reported)
    return _result(file_model, rpm, sol.s, X, reported, sol.rigid, first_order, count, fmax,
                   diagnostics, asm.shafts)


def _refined(sol, M, C, K):
    """The first-order solution with every eigenpair refined on its quadratic pencil
    (fem.refine; the residual is recomputed)."""
    s, q = refine_pencil(M, C, K, sol.s, sol.q, sol.rigid)
    return EigenSolution(s=s, q=q, rigid=sol.rigid, residual=_residual(M, C, K, s, q))


def _certified_first_order(model, blades, sol, pencil_mck, E, q_mck, Eq, names, rigid_phys):
    """(sol, E, certificate): the first-order solution of a rotor model (rigid blades,
    at most refine.MAX_DOF coordinates) kept when every root is finite and certified to
    CERT_TOL on its own quadratic pencil (fem/pencil_dense.py), certificate None; else every
    root sought again on the pencil in q, then in the solve's own (twist) coordinates
    (pencil_dense.solve: certified, or refused naming the least accurate root of the
    first), certificate (err, err) per mode."""
    M, C, K = pencil_mck
    with np.errstate(all="ignore"):
        finite = bool(np.all(np.isfinite(sol.s)) and np.all(np.isfinite(sol.q)))
    if blades != "rigid" or M.shape[0] > MAX_DOF:
        return sol, E, None
    live = ~sol.rigid
    err = pencil_dense.errors(M, C, K, sol.s[live], sol.q[:, live]) if finite else None
    if finite and np.all(err <= pencil.CERT_TOL):
        s = sol.s.copy()
        s[live] = pencil_dense.stable_sign(M, C, K, s[live], err)
        return EigenSolution(s=s, q=sol.q, rigid=sol.rigid, residual=sol.residual), E, None
    first_error = None
    forms = [(q_mck, Eq)] + ([(pencil_mck, E)] if pencil_mck is not q_mck else [])
    for (Mf, Cf, Kf), Ef in forms:       # angles q (disk dampers), then twists (shaft ones)
        R = None
        if rigid_phys is not None:
            x = np.array([rigid_phys.get(name, 0.0) for name in names])
            R = np.linalg.lstsq(Ef, x, rcond=None)[0].reshape(-1, 1)
            R[np.abs(R) <= 1e-12 * np.max(np.abs(R))] = 0.0       # exact in twists (e_0)
        # a disk damper damps the rigid motion (one zero root), a shaft or lag damper not
        zeros = 0 if R is None else (1 if any(d.damping > 0 for d in model.disks) else 2)
        guesses = []
        if finite:
            guesses.append((sol.s[live], np.linalg.lstsq(Ef, E @ sol.q[:, live], rcond=None)[0]))
        with np.errstate(all="ignore"):
            qz = damped(Mf, Cf, Kf, R, residual=False)
        guesses.append((qz.s[~qz.rigid], qz.q[:, ~qz.rigid]))
        try:
            s, X, err = pencil_dense.solve(Mf, Cf, Kf, guesses, 2 * Mf.shape[0] - zeros,
                                           pencil_dense.root_bound(Mf, Cf, Kf), model.name,
                                           None if zeros != 2 else R[:, 0])
        except RotortrainError as exc:
            first_error = first_error or exc
            continue
        s_all, q_all, mask = _with_rigid(pencil_dense.stable_sign(Mf, Cf, Kf, s, err), X, R)
        err = np.concatenate([np.zeros(int(mask.sum())), err])
        return (EigenSolution(s=s_all, q=q_all, rigid=mask,
                              residual=_residual(Mf, Cf, Kf, s_all, q_all)), Ef, (err, err))
    raise first_error


def _damped_lumped(model, method, Mr, Cr, Kr, E, rigid_phys):
    """(EigenSolution in the minimal coordinates q, the expansion T, (eta, err) per mode)
    of a damped lumped tree: guesses from the first-order QZ of the chosen method (MCS:
    shaft-twist coordinates; RCS: the null space of the constraints, mapped over), then the
    balanced and flexibility forms while roots are missing, every root refined on
    Q(s) = s^2 M + s C + K and certified (fem/pencil.py; refuses when it cannot)."""
    P = pencil.lumped_pencil(model)
    T = mcs_projection(model, 0)[0]
    M, C, K = P.dense()
    free_root, rigid_damped = P.rigid is not None and P.rigid[0] == 1.0, P.rigid_damped
    free_root = free_root and not np.any(K[0])         # t[0]: the free root angle

    def twist_qz():
        return pencil_guesses.qz_guesses(M, C, K, free_root, rigid_damped)

    def rcs_qz():
        R = None
        if rigid_phys is not None:
            x = np.array([rigid_phys[d.id] for d in model.disks])
            R = np.linalg.lstsq(E, x, rcond=None)[0].reshape(-1, 1)
        sol = damped(Mr, Cr, Kr, R, residual=False)
        q = np.linalg.lstsq(T, E @ sol.q[:, ~sol.rigid], rcond=None)[0]
        return sol.s[~sol.rigid], P.from_q(q)

    first = twist_qz if method == "mcs" else rcs_qz
    hint = []

    def first_source():
        g = first()
        if g is not None:
            hint.extend(g[0])
        return g

    sources = [first_source, lambda: pencil_guesses.shifted_guesses(P, hint)] + [
        (lambda f=f: pencil_guesses.balanced_guesses(M, C, K, free_root, rigid_damped, f))
        for f in (False, True)]
    s, X, eta, err = pencil.solve(P, sources, model.name)
    rigid = None if P.rigid is None else P.to_q(P.rigid).reshape(-1, 1)
    s_all, q_all, mask = _with_rigid(s, X, rigid)
    if P.rigid is not None:
        eta, err = np.concatenate([[0.0], eta]), np.concatenate([[0.0], err])
    Cq = P.V.T @ (P.c[:, None] * P.V) + np.diag(P.cd)
    Kq = P.V.T @ (P.k[:, None] * P.V)
    sol = EigenSolution(s=s_all, q=q_all, rigid=mask,
                        residual=_residual(np.diag(P.m), Cq, Kq, s_all, q_all))
    return sol, T, (eta, err)


def shaft_arrays(model, coordinates):
    """(ids, stiffness, damping, ends [h, 2]) of the shafts, ends as columns of
    ``coordinates`` (the arguments of ModalResult.from_arrays)."""
    column = {name: i for i, name in enumerate(coordinates)}
    ends = np.array([[column[sh.between[0]], column[sh.between[1]]] for sh in model.shafts],
                    int).reshape(-1, 2)
    return ([sh.id for sh in model.shafts], np.array([sh.stiffness for sh in model.shafts]),
            np.array([sh.damping for sh in model.shafts]), ends)


def _result(model, rpm, s, X, coordinates, rigid, first_order, count, fmax, diagnostics,
            shafts=None):
    """The sorted, selected ModalResult of eigenvalues s [m] and shapes X [n, m] over the
    reported coordinates (normalised, eq. 13, and torques by ModalResult.from_arrays)."""
    ids, k, c, ends = shaft_arrays(model, coordinates) if shafts is None else shafts
    result = ModalResult.from_arrays(
        model.name, "fem", float(rpm) + 0.0, s, X.T, coordinates, ids, k, c, ends,
        rigid_body=rigid, damped=first_order, count=count, fmax=fmax, diagnostics=diagnostics,
        no_damping=not model.damped)
    diagnostics["modes_total"] = len(result.s)
    return result


def _lumped_modes(file_model, model, rpm, count, fmax):
    """Undamped lumped tree, MCS (fem/lumped.py: cached O(n) assembly, solver by size; with
    count or fmax on more than large.SELECT_MIN coordinates, fem/large.py: O(n) memory), on
    the canonical form ``model``, reported in the file's disk order."""
    c = lumped.compiled(model)
    extras = {}
    got = None
    selected = count is not None or fmax is not None
    if (selected and c.n > large.SELECT_MIN) or (c.n > large.ALL_MIN and c.chain is None):
        if not selected:
            check_listing(c.n, len(model.disks), "fem.modes")
        got = large.solve(model, c, count, fmax)
    if got is not None:
        s, Q, n_rigid, R, solver, extras = got
        rigid = np.arange(len(s)) < n_rigid
        residual = lumped.residual_max(c, s, R, Q)
    else:
        check_listing(c.n, len(model.disks), "fem.modes", every_root=selected)
        s, Q, rigid, residual, solver = lumped.solve(model)
    diagnostics = {"method": "mcs", "rotor": None, "blades": None, "dof": int(Q.shape[0]),
                   "constraints": 0, "rigid_body_modes": int(rigid.sum()),
                   "first_order": False, "eigen_solver": solver,
                   "max_relative_residual": residual, **extras}
    if c.shafts is None or c.shafts[0]() is not file_model:
        row = {name: i for i, name in enumerate(model.disk_ids)}
        c.shafts = (weakref.ref(file_model), tuple(file_model.disk_ids),
                    shaft_arrays(file_model, file_model.disk_ids),
                    np.array([row[name] for name in file_model.disk_ids], int))
    return _result(file_model, rpm, s, lumped.expand(model, Q)[c.shafts[3]], c.shafts[1],
                   rigid, False, count, fmax, diagnostics, c.shafts[2])
