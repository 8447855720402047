"""Shared layer of the flexible-blade TMM drivers (``flexible``, ``flexible_damped``,
``flexible_fast``): the drive train flattened without its rotors, each rotor's blade steps
packed for the kernels, the certified count N(lam), the condensed drive-train dynamic
stiffness and the labels of a flexible-blade mode. No solving here; Numba is loaded on the
first count.

Each flexible rotor is a frequency-dependent hub element: at the trial lam = omega^2 one
blade adds Z(lam) (N m/rad) on its hub's diagonal, weighted ``wz`` = N_b, and N_c(lam)
clamped-blade eigenvalues to the Wittrick-Williams count, weighted ``wc`` = 1 ('collective')
or N_b ('blades'); see :mod:`rotortrain.tmm._flex_kernels`.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from rotortrain.common import ModalResult, RotortrainError
from rotortrain.common.blade import flexible_station_names, rpm_to_rad_s

from . import _coldstart
from . import blade as tmm_blade
from ._compile import DGROUND, DSHAFT, GEAR, SHAFT, _compile

RTOL = 1e-13            # bracket width on lam (omega: 5e-14 relative)
DEFAULT_LAG_MODES = 5   # count=None: the drive-train modes plus 5 lag modes per blade coordinate


def effectively_damped(model) -> bool:
    """True when a damper acts: a disk, shaft or gear-mesh damper, or a lag damper on a hinged
    root."""
    return (any(d.damping > 0 for d in model.disks) or any(s.damping > 0 for s in model.shafts)
            or any(g.mesh_damping > 0 for g in model.gears)
            or any(c > 0 for r in model.rotors if r.root == "hinged" for c in r.lag_damper))


def undamped(model):
    """The model with every damper removed (the skeleton)."""
    return dataclasses.replace(
        model,
        disks=tuple(dataclasses.replace(d, damping=0.0) for d in model.disks),
        shafts=tuple(dataclasses.replace(s, damping=0.0) for s in model.shafts),
        gears=tuple(dataclasses.replace(g, mesh_damping=0.0) for g in model.gears),
        rotors=tuple(dataclasses.replace(r, lag_damper=(0.0,) * len(r.lag_damper))
                     for r in model.rotors))


@dataclasses.dataclass
class Setup:
    cm: object                 # Compiled tree of the model without rotors
    hubs: np.ndarray           # station of each rotor's hub (-1: at rest)
    wz: np.ndarray             # impedance weight (N_b)
    wc: np.ndarray             # count weight (1 collective, N_b blades)
    ncoord: list               # blade coordinates per rotor (1 or N_b)
    scale: float               # lam scale, rad^2/s^2
    omega0: float              # rotor speed, rad/s
    steps: int | None


def setup(model, rpm, representation, steps, distributed=False,
          what="the TMM with flexible blades and dampers"):
    """Setup of an undamped model with flexible blades at ``rpm`` (rev/min). distributed:
    the caller takes shafts with inertia (kinds DSHAFT / DGROUND of ``_compile``: the count
    gains their J0, ``tree_matrix`` their exact dynamic stiffness); otherwise such a model is
    refused naming ``what``."""
    _coldstart.notice("_flex_kernels")          # every flexible driver starts here
    if not distributed:
        from ._compile import refuse_distributed

        refuse_distributed(model, what)
    bare = dataclasses.replace(model, rotors=(), symmetry=())
    cm = _compile(bare, 0.0, None)
    if cm.isolated:         # (no station carries it: refused, never dropped)
        raise RotortrainError(
            f"shaft '{model.shafts[cm.isolated[0]].id}': field 'inertia': a shaft with inertia "
            "between two disks at rest is not available with flexible blades in the TMM "
            "(tmm.modes takes it with rigid blades; use --solver fem)")
    if cm.damped or model.damped:
        raise RotortrainError("flexible blades in the TMM back-end are undamped only (the model "
                              "has dampers); use --solver fem for the damped modes")
    station_of = {cm.names[cm.disk_of[i]]: i for i in range(len(cm.disk_of))}
    hubs, wz, wc, ncoord = [], [], [], []
    scale = 0.0
    for r in model.rotors:
        hubs.append(station_of.get(r.hub, -1))
        wz.append(float(r.blades))
        wc.append(1 if representation == "collective" else r.blades)
        ncoord.append(1 if representation == "collective" else r.blades)
        scale = max(scale, tmm_blade._lam_scale(r))
    t = cm.tree
    if len(t.kind):
        k = np.concatenate([t.k_par[(t.kind == SHAFT) | (t.kind >= DSHAFT)],
                            t.k_ground[t.k_ground > 0]])
        if k.size:
            scale = max(scale, float(k.max() / t.inertia[t.inertia > 0].min()))
    return Setup(cm=cm, hubs=np.asarray(hubs, np.int64), wz=np.asarray(wz),
                 wc=np.asarray(wc, np.int64), ncoord=ncoord, scale=scale or 1.0,
                 omega0=rpm_to_rad_s(float(rpm)), steps=steps)


def with_speed(st, omega):
    """The setup at another rotor speed (rad/s)."""
    return dataclasses.replace(st, omega0=float(omega))


def pack_blades(model, st, lam_max):
    """(BladeArrays per rotor, the kernels' packed tuple (seg, xa, h, m, ei, pc, om2, roots,
    kroots, order, rtips)) with J0 = 0 up to lam_max (rad^2/s^2)."""
    arrs = [tmm_blade.discretize(r, st.omega0, st.steps, lam_max=lam_max) for r in model.rotors]
    seg = np.zeros(len(arrs) + 1, np.int64)
    for i, a in enumerate(arrs):
        seg[i + 1] = seg[i] + a.xa.shape[0]
    cat = lambda f: np.ascontiguousarray(np.concatenate([getattr(a, f) for a in arrs]))  # noqa
    packed = (seg, cat("xa"), cat("h"), cat("m"), cat("ei"), cat("pc"), st.omega0 ** 2,
              np.array([a.root for a in arrs], np.int64), np.array([a.kroot for a in arrs]),
              int(arrs[0].order), np.array([a.rtip for a in arrs]))
    return arrs, packed


def count(st, packed, lam):
    """(N(lam), clamped-blade part of N, one blade's Z per rotor) of the coupled system."""
    from ._flex_kernels import flex_count

    t = st.cm.tree
    zb = np.zeros(len(st.hubs))
    n, nb = flex_count(lam, t, st.hubs, st.wz, st.wc, *packed, np.zeros(t.kind.shape[0]), zb)
    return int(n), int(nb), zb


def blade_terms(st, packed, lam):
    """(clamped counts per rotor, one blade's Z per rotor (0 on a hub at rest)) at lam."""
    from ._flex_kernels import blade_terms as kernel

    zb = np.zeros(len(st.hubs))
    return kernel(lam, st.hubs, *packed, zb), zb


def squared(w):
    """w ** 2 (the same rounding as before), inf where it overflows (a huge fmax: then the
    blade-step bound of tmm.blade.discretize refuses it)."""
    try:
        return w ** 2
    except OverflowError:
        return float("inf")


def check_mode_count(want):
    """RotortrainError if one flexible-blade solve is asked for more than MAX_FLEXIBLE_MODES
    modes (by count, or by fmax once counted)."""
    from rotortrain.common.limits import MAX_FLEXIBLE_MODES, WHY

    if want > MAX_FLEXIBLE_MODES:
        raise RotortrainError(f"flexible blades (TMM): {want} modes asked for (count / fmax), "
                              f"above the limit of {MAX_FLEXIBLE_MODES}: {WHY['modes']}")


def upper_bound(model, st, want, grow=4.0, tries=80):
    """(lam_hi, arrays, packed) with N(lam_hi) >= want, lam_hi grown from the setup's scale."""
    lam_hi = max(st.scale, 1.0)
    for _ in range(tries):
        arrs, packed = pack_blades(model, st, lam_hi)
        if count(st, packed, lam_hi)[0] >= want:
            return lam_hi, arrs, packed
        lam_hi *= grow
    raise RotortrainError("flexible TMM search: no upper bound found")


def tree_matrix(tree, diag, k_par, hub_terms, lam=None):
    """Condensed dynamic stiffness D over the tree's non-gear stations and the map T from
    those DOFs to every station angle (gears as constraints). diag[i]: station i's own term
    (k_ground - lam J, or with dampers k_ground + s c_ground + s^2 J + s c_disk), k_par[i] its
    shaft to the parent (k, or k + s c), hub_terms [(station, Z)] the blade impedances.
    Shafts with inertia (undamped, at the real ``lam``, rad^2/s^2): their exact dynamic
    stiffness (k / sig) [[c, -1], [-1, c]] (``_wave_kernels``; DGROUND: k c / sig on the
    parent, its leaf station no DOF)."""
    from ._wave_kernels import field_real

    nf = tree.kind.shape[0]
    free = [i for i in range(nf) if tree.kind[i] not in (GEAR, DGROUND)]
    col = {i: j for j, i in enumerate(free)}
    T = np.zeros((nf, len(free)))
    for i in range(nf):
        if tree.kind[i] == GEAR:
            T[i] = tree.n_par[i] * T[tree.parent[i]]
        elif tree.kind[i] != DGROUND:
            T[i, col[i]] = 1.0
    D = np.diag(diag).astype(np.result_type(diag, float))
    for i in range(nf):
        kd, p = tree.kind[i], tree.parent[i]
        if kd == SHAFT:
            a = b = k_par[i]
        elif kd >= DSHAFT:
            c, _c1, _c2, sg = field_real(tree.k_par[i], tree.m_par[i], float(lam))[:4]
            b = tree.k_par[i] / sg
            a = c * b
            if kd == DGROUND:
                D[p, p] += a
                continue
        else:
            continue
        D[i, i] += a
        D[p, p] += a
        D[i, p] -= b
        D[p, i] -= b
    for h, z in hub_terms:
        D[h, h] += z
    return T.T @ D @ T, T


def labels(model, cm, representation):
    """(coordinate labels: stations then blade coordinates, blade labels per rotor, offset of
    each rotor's first blade label)."""
    names = list(cm.names)
    blade_names = [flexible_station_names(r, representation) for r in model.rotors]
    offsets = np.cumsum([len(names)] + [len(bn) for bn in blade_names])
    for bn in blade_names:
        names += bn
    return names, blade_names, offsets


def build_result(model, rpm, s, shapes, rigid, names, count, fmax, diag, damped):
    """The sorted, selected ModalResult (``ModalResult.from_arrays``) of unsorted roots s [m]
    with shapes [m, labels]: torques (k + s c) x twist over the model's shafts (c only for
    ``damped``)."""
    shafts = model.shafts
    col = {n: i for i, n in enumerate(names)}
    ends = np.array([[col[sh.between[0]], col[sh.between[1]]] for sh in shafts],
                    np.int64).reshape(-1, 2)
    return ModalResult.from_arrays(
        model.name, "tmm", float(rpm) + 0.0, s, shapes, names, [sh.id for sh in shafts],
        [sh.stiffness for sh in shafts], [sh.damping if damped else 0.0 for sh in shafts],
        ends, rigid_body=rigid, damped=damped, count=count, fmax=fmax, diagnostics=diag,
        no_damping=not model.damped)


def merge_noisy_brackets(lo, hi, jump):
    """Brackets of ``bisect_roots`` with a count jump <= 0 merged with their touching
    neighbours into one cluster bracket (count jump = the sum), until every jump is > 0.

    Where two roots coincide to ~1e-13 relative (two identical rotors on one drive train:
    xv15_config1_table7 at 4257.29 rad/s with 768 steps) the rounding of the count inside
    the cluster can make N(lam) step 17, 18, 17, 19 across adjacent brackets; the counts at
    the outer ends (17 and 19) are exact and certify a cluster of 2 there. A jump <= 0 not
    touching a neighbour is left alone (the caller refuses it)."""
    lo, hi, jump = list(lo), list(hi), [int(j) for j in jump]
    i = 0
    while i < len(jump):
        bad = jump[i] <= 0
        nxt = i + 1 < len(jump) and lo[i + 1] <= hi[i]
        if nxt and (bad or jump[i + 1] <= 0):
            hi[i], jump[i] = hi[i + 1], jump[i] + jump[i + 1]
            del lo[i + 1], hi[i + 1], jump[i + 1]
            continue
        if bad and i > 0 and lo[i] <= hi[i - 1]:
            i -= 1
            continue
        i += 1
    return np.array(lo), np.array(hi), np.array(jump, np.int64)
