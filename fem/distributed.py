"""FEM of shafts with inertia (``[[shaft]] inertia``): shaft elements with lumped mass.

Each shaft of stiffness k (N m/rad), damping c (N m s/rad) and polar inertia J (kg m^2) is
meshed into ``shaft_elements`` = N equal two-node torsion elements: N springs N k (dampers
N c) in series, the element masses lumped at the nodes (J / N at each of the N - 1 interior
nodes, J / (2N) added to each end disk). The lumped-mass chain is second order: a mode of
wavenumber beta (= omega sqrt(J / k)) has omega_h = omega sin(x) / x, x = beta / (2N), so
relative error beta^2 / (24 N^2); the default N = DEFAULT_SHAFT_ELEMENTS puts the first three
modes of a uniform shaft (beta <= 3 pi: free-free, clamped-free, with or without end disks)
within 1e-5 of the exact values (measured at N = 800: 5.8e-6 for the free-free 3 pi mode,
7.9e-6 for the clamped-free 5 pi / 2 mode, the worst of them).

The meshed model is an ordinary lumped model (interior nodes are disks ``SHAFT~j``, element
springs are shafts ``SHAFT~j``; '~' never appears in a user's id, and '#' marks the
flexible blades' internal DOFs), solved by every FEM path
as it is. Interior nodes are internal coordinates: the public shapes and coordinates stay
at the model's disks (rows L-infinity normalised over them), and the torque of a shaft with
inertia is the torque at the first end of its ``between`` (N m): the first element's torque
(k_e + s c_e)(theta_1 - theta_0) less the inertia torque s^2 J / (2N) theta_0 of the end's
half element (the TMM reports the same quantity exactly).
"""
from __future__ import annotations

import weakref

import numpy as np

from rotortrain.common import Disk, ModalResult, Model, RotortrainError, Shaft
from rotortrain.common.limits import check_size
from rotortrain.common.results import linf_normalise_rows

DEFAULT_SHAFT_ELEMENTS = 800
MARK = "~"                  # interior nodes and elements: SHAFT~j (ids are [A-Za-z0-9_-]+)
MAX_SHAFT_ELEMENTS = 20_000
MAX_DAMPED_COORDINATES = 500   # meshed models with dampers or rotors (dense every-root solve)
DISTRIBUTED_MODES = 5       # modes per shaft with inertia when neither count nor fmax (as the TMM)
_WHY = ("each element adds a coordinate; the FEM's damped and sensitivity paths are dense "
        "(cost grows as the cube of the coordinates); the TMM is exact with no mesh")
_CACHE: dict = {}


def has_inertia(model) -> bool:
    """True when any shaft of ``model`` has inertia."""
    return any(s.inertia > 0 for s in model.shafts)


def check_elements(shaft_elements):
    """The number of elements per shaft with inertia (default DEFAULT_SHAFT_ELEMENTS)."""
    if shaft_elements is None:
        return DEFAULT_SHAFT_ELEMENTS
    return check_size("shaft_elements", shaft_elements, MAX_SHAFT_ELEMENTS,
                      "--shaft-elements", why=_WHY)


def meshed(model, n):
    """The lumped model of ``model`` with every shaft with inertia in ``n`` elements
    (cached per model object and n)."""
    key = (id(model), n)
    hit = _CACHE.get(key)
    if hit is not None and hit[0]() is model:
        return hit[1]
    extra = {d.id: 0.0 for d in model.disks}
    disks, shafts = [], []
    for s in model.shafts:
        if not s.inertia > 0:
            shafts.append(s)
            continue
        a, b = s.between
        extra[a] += s.inertia / (2 * n)
        extra[b] += s.inertia / (2 * n)
        nodes = [a] + [f"{s.id}{MARK}{j}" for j in range(1, n)] + [b]
        disks += [Disk(id=nd, inertia=s.inertia / n) for nd in nodes[1:-1]]
        shafts += [Shaft(id=f"{s.id}{MARK}{j + 1}", between=(nodes[j], nodes[j + 1]),
                         stiffness=n * s.stiffness, damping=n * s.damping)
                   for j in range(n)]
    ends = [Disk(id=d.id, inertia=d.inertia + extra[d.id], damping=d.damping,
                 grounded=d.grounded) for d in model.disks]
    out = Model(name=model.name, title=model.title, disks=tuple(ends + disks),
                shafts=tuple(shafts), gears=model.gears, rotors=model.rotors,
                provenance=model.provenance, symmetry=model.symmetry)
    _CACHE[key] = (weakref.ref(model, lambda _r, k=key: _CACHE.pop(k, None)), out)
    return out


def check_damped_size(model, fine, shaft_elements, n_el):
    """RotortrainError when a damped (or rotor) model's mesh has more than
    MAX_DAMPED_COORDINATES coordinates: the FEM solves every root of such a model with dense
    per-root blocks (memory ~ 16 n^3 bytes), so its mesh must be chosen small, explicitly."""
    if not (model.damped or model.rotors):
        return
    n = len(fine.disks)
    if n > MAX_DAMPED_COORDINATES:
        per = max(1, (MAX_DAMPED_COORDINATES - len(model.disks))
                  // max(1, sum(1 for s in model.shafts if s.inertia > 0)) + 1)
        given = " (the default)" if shaft_elements is None else ""
        raise RotortrainError(
            f"shaft_elements (--shaft-elements) = {n_el}{given}: the FEM "
            f"mesh of '{model.name}' (dampers or rotors) has {n} coordinates, above the limit "
            f"of {MAX_DAMPED_COORDINATES} for its dense every-root solve; give "
            f"--shaft-elements {per} or fewer, or use --solver tmm (exact, no mesh)")


def default_count(model, n_dof):
    """Modes listed with neither count nor fmax: the drive train's ``n_dof`` degrees of
    freedom (free kinematic groups and blade coordinates) plus DISTRIBUTED_MODES per shaft
    with inertia."""
    return n_dof + DISTRIBUTED_MODES * sum(1 for s in model.shafts if s.inertia > 0)


def restrict(model, n, result) -> ModalResult:
    """The result of the meshed model on the model's own coordinates and shafts."""
    names = list(result.coordinates)
    keep = [i for i, nm in enumerate(names) if MARK not in nm]
    shapes = np.array(result.shapes)[:, keep]
    col = {nm: i for i, nm in enumerate(names)}
    sub = {nm: h for h, nm in enumerate(result.shafts)}
    s = np.asarray(result.s)
    full = np.asarray(result.shapes)
    torque = np.zeros((len(s), len(model.shafts)), dtype=np.asarray(result.shaft_torques).dtype)
    for h, sh in enumerate(model.shafts):
        if sh.inertia > 0:
            first = np.asarray(result.shaft_torques)[:, sub[f"{sh.id}{MARK}1"]]
            theta0 = full[:, col[sh.between[0]]]
            value = first - s ** 2 * (sh.inertia / (2 * n)) * theta0
            torque[:, h] = value if np.iscomplexobj(torque) else value.real
        else:
            torque[:, h] = np.asarray(result.shaft_torques)[:, sub[sh.id]]
    scale = np.ones(len(s), dtype=shapes.dtype)
    if shapes.size:
        normed = linf_normalise_rows(shapes.copy())
        big = np.abs(shapes).max(axis=1)
        ok = big > 0
        scale[ok] = normed[ok, np.argmax(np.abs(shapes[ok]), axis=1)] / \
            shapes[ok, np.argmax(np.abs(shapes[ok]), axis=1)]
        shapes = np.where(ok[:, None], normed, shapes)
    torque = torque * scale[:, None] if torque.size else torque
    rigid = np.asarray(result.rigid_body)
    if rigid.any():
        torque[rigid] = 0.0
    diag = dict(result.diagnostics)
    diag["shaft_elements"] = {"elements_per_shaft": n, "mass": "lumped",
                              "internal_coordinates": len(names) - len(keep)}
    return ModalResult(model.name, result.solver, result.rpm, diagnostics=diag, s=s,
                       shapes=shapes, coordinates=[names[i] for i in keep],
                       shaft_torques=torque, shafts=tuple(sh.id for sh in model.shafts),
                       rigid_body=rigid, damped=np.asarray(result.damped))


def refuse(model, what):
    """RotortrainError for an FEM analysis that does not take shafts with inertia."""
    first = next(s for s in model.shafts if s.inertia > 0)
    raise RotortrainError(f"shaft '{first.id}': field 'inertia': shafts with inertia are not "
                          f"available in {what} (use fem.modes / rotortrain modes)")
