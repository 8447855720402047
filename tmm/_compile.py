"""Compile a :class:`~rotortrain.common.Model` once into flat arrays for the kernels.

Only the ``common`` description is read (disks, shafts, gears, kinematic groups, rigid
blades); no mass or stiffness matrix is ever formed.

Layout (all arrays C-contiguous, index ``i`` = station in breadth-first order, so that
``parent[i] < i`` and a reversed loop visits every child before its parent):

* stations are the *free* disks (disks of grounded kinematic groups are at rest, angle 0)
  and the blade coordinates of the rotors;
* ``kind[i]``: 0 = top of a free component (no parent), 1 = hangs from ``parent[i]`` by a
  shaft of stiffness ``k_par[i]`` (N m/rad) and damping ``c_par[i]`` (N m s/rad), 2 = geared
  to ``parent[i]`` with angle(i) = ``n_par[i]`` x angle(parent) (seed eq. 2-3), 3 = a blade
  coordinate xi on the hub ``parent[i]``, coupled to it by the inertia ``-m_par[i]``
  (the off-diagonal -J_xipsi of eq. 35 / 41 / 47);
* an elastic gear mesh (potential 1/2 K (theta_2 / ratio - theta_1)^2) is two rows: a
  massless station (inertia 0, not in ``real``) hanging from the parent disk by a shaft row
  with the mesh referred to the parent (K and C from the first member, K / ratio^2 and
  C / ratio^2 from the second), then the child disk geared to it (angle x n_par): the
  spring and gear cases of every kernel, nothing new. The massless station reports in its
  child's column of ``disk_of`` (written before it: the child's angle wins);
* ``inertia`` (kg m^2), ``c_disk`` (N m s/rad, disk damper to ground; a blade: its lag
  damper); ``k_ground`` / ``c_ground``: shafts from the station to a disk at rest act as a
  spring and damper to ground (N m/rad, N m s/rad); a blade: k~ = k_xi + e_r Omega0^2 S_xi;
* ``comp[i]``: index of the free component, ``tops[c]`` its top station;
* kind 5 (DSHAFT): hangs from ``parent[i]`` by a shaft with inertia (the exact field
  transfer of ``_wave_kernels``): stiffness ``k_par[i]``, damping ``c_par[i]``, its total
  polar inertia in ``m_par[i]`` (kg m^2); kind 6 (DGROUND): a leaf standing for a shaft with
  inertia from ``parent[i]`` to a disk at rest (angle 0, no degree of freedom): k_par, c_par,
  m_par as for kind 5. Massless shafts keep kinds 1 and k_ground as before.

Rotor representations (seed eq. 41-47, the matrices of ``rotortrain.fem.rotor`` derived
independently here): the hub station carries N J_psipsi on top of the hub disk;
'collective' adds one blade station xi0 with N J_xixi, N J_xipsi, N k~, N c; 'blades' one
station per blade (J_xixi, J_xipsi, k~, c_m); 'mbc' the collective station, the
differential coordinate xi_{N/2} (N even; it does not couple to the hub: a separate
component N (J_xixi s^2 + c s + k~)) and the cyclic pairs (xi_kc, xi_ks), which do not
couple to the hub either and are kept apart in ``cyclic`` (rows J, c, k~, k Omega0, N/2,
column of xi_kc, column of xi_ks): their Coriolis terms make them gyroscopic.

``deps[key]`` records, for every parameter key (ELEMENT.field, ROTOR.speed in rad/s), the
derivative of every array entry it touches: (array name, station or row, d entry / dp).
Every entry is linear in its parameters except n_par (1/ratio on the second side), k~ in
the speed (2 e_r Omega0 S_xi) and the cyclic k Omega0.
"""
from __future__ import annotations

import math
import weakref
from typing import NamedTuple

import numpy as np

from rotortrain.common import RotortrainError, kinematic_groups, rigid_body_shape
from rotortrain.common.blade import (choose_representation, rigid_blade,
                                     rotor_coordinate_names, rpm_to_rad_s)

TOP, SHAFT, GEAR, BLADE = 0, 1, 2, 3
MESH = 4            # (an elastic gear mesh while flattening: becomes a SHAFT then a GEAR row)
DSHAFT, DGROUND = 5, 6      # shafts with inertia: to the parent / to a disk at rest
DISTRIBUTED_MODES = 5       # modes per shaft with inertia listed when neither count nor fmax
# cyclic rows: J_xixi, c, k~, k Omega0, N/2, column xi_kc, column xi_ks
CYC_J, CYC_C, CYC_K, CYC_W, CYC_HALF, CYC_COS, CYC_SIN = range(7)


class FlatTree(NamedTuple):
    """Structure-of-arrays form of a lumped tree (see the module docstring)."""

    parent: np.ndarray     # int64[nf]
    kind: np.ndarray       # int64[nf]
    k_par: np.ndarray      # float64[nf], N m/rad
    n_par: np.ndarray      # float64[nf], gear ratio parent -> station
    inertia: np.ndarray    # float64[nf], kg m^2
    k_ground: np.ndarray   # float64[nf], N m/rad
    comp: np.ndarray       # int64[nf]
    tops: np.ndarray       # int64[ncomp]
    m_par: np.ndarray      # float64[nf], kg m^2 (blade-hub inertia coupling, kind 3)


class FlatDamping(NamedTuple):
    """Dampers on the same stations (N m s/rad); all zeros for the undamped skeleton."""

    c_par: np.ndarray
    c_disk: np.ndarray
    c_ground: np.ndarray


class Compiled(NamedTuple):
    """A compiled model: the kernel arrays plus what maps results back to the model."""

    tree: FlatTree
    damping: FlatDamping
    skeleton: FlatDamping          # zero dampers (undamped skeleton of a damped model)
    disk_of: np.ndarray            # int64[nf]: station -> index in names (disks first)
    n_dof: int                     # degrees of freedom of the tree (cyclic pairs apart)
    n_rigid: int                   # 1 for a free model, else 0
    n_zero_roots: int              # multiplicity of s = 0 in det(s^2 M + s C + K)
    omega_lo: float                # rad/s, a guess below the first elastic mode
    omega_hi: float                # rad/s, a guess above the last mode
    damped: bool                   # complex modes (dampers, or Coriolis terms in 'mbc')
    names: list                    # shape keys: disk ids, then the blade coordinates
    representation: str | None     # rotor representation (None: no rotor)
    cyclic: np.ndarray             # float64[ncyc, 7]: gyroscopic cyclic pairs ('mbc')
    cyclic_damped: bool            # any lag damper on a cyclic pair
    deps: dict                     # key -> [(array, index, derivative)]
    omega0: float                  # rotor speed, rad/s
    free_blades: np.ndarray        # int64: blade stations with k~ = 0 (a zero-frequency mode each)
    real: np.ndarray = None        # int64: the stations that are disks or blade coordinates
    #                                (not the massless station of an elastic mesh)
    ints: np.ndarray = None        # int64[4, nf]: parent, kind, comp, tops (padded with -1)
    flts: np.ndarray = None        # float64[8, nf]: k_par, n_par, inertia, k_ground, m_par,
    #                                c_par, c_disk, c_ground (tree and damping are views of
    #                                these rows: the packed form the entry kernels take, one
    #                                array argument each instead of a NamedTuple of nine)
    distributed: bool = False      # shafts with inertia (kinds DSHAFT / DGROUND)
    dshafts: tuple = ()            # (station, index in model.shafts, first end is the parent)
    isolated: tuple = ()           # indices in model.shafts of the shafts with inertia between
    #                                two disks at rest (no station: tmm.isolated)


FLTS = ("k_par", "n_par", "inertia", "k_ground", "m_par", "c_par", "c_disk", "c_ground")


def views(ints, flts):
    """(FlatTree, FlatDamping) as views of the packed rows (see ``Compiled.ints``)."""
    ncomp = int(np.count_nonzero(ints[1] == TOP))
    tree = FlatTree(parent=ints[0], kind=ints[1], k_par=flts[0], n_par=flts[1],
                    inertia=flts[2], k_ground=flts[3], comp=ints[2], tops=ints[3, :ncomp],
                    m_par=flts[4])
    return tree, FlatDamping(c_par=flts[5], c_disk=flts[6], c_ground=flts[7])


_CACHE: dict[tuple, tuple] = {}


def compile_model(model, rpm=0.0, rotor=None, distributed=False, isolated=False) -> Compiled:
    """The flat arrays of ``model`` at ``rpm`` in the rotor representation ``rotor``
    (cached per model object, speed and representation). distributed: the caller handles
    shafts with inertia (kinds DSHAFT, DGROUND); otherwise such a model is refused here.
    isolated: the caller handles shafts with inertia between two disks at rest
    (``Compiled.isolated``, tmm.modes only); otherwise such a model is refused here."""
    if not distributed:
        refuse_distributed(model, "this TMM analysis")
    out = _compiled(model, rpm, rotor)
    if out.isolated and not isolated:
        s = model.shafts[out.isolated[0]]
        raise RotortrainError(
            f"shaft '{s.id}': field 'inertia': a shaft with inertia between two disks at rest "
            "(its own clamped modes) is available in tmm.modes only, not in this TMM "
            "analysis (use --solver fem)")
    return out


def _compiled(model, rpm, rotor) -> Compiled:
    representation = choose_representation(model, rotor) if model.rotors else None
    omega0 = rpm_to_rad_s(float(rpm)) if model.rotors else 0.0
    key = (id(model), omega0, representation)
    hit = _CACHE.get(key)
    if hit is not None and hit[0]() is model:
        return hit[1]
    out = _compile(model, omega0, representation)
    _CACHE[key] = (weakref.ref(model, lambda _r, k=key: _CACHE.pop(k, None)), out)
    return out


def refuse_distributed(model, what):
    """RotortrainError naming the first shaft with inertia, for an analysis without them."""
    for s in model.shafts:
        if s.inertia > 0:
            raise RotortrainError(
                f"shaft '{s.id}': field 'inertia': shafts with inertia are not available in "
                f"{what} (the TMM takes them with rigid blades in tmm.modes, damped and "
                "'mbc' too, "
                "tmm.sensitivity, tmm.frequencies, tmm.frequencies_grid and rotortrain roots, "
                "and undamped with flexible blades in tmm.modes, tmm.flexible_frequencies and "
                "tmm.sensitivity; use --solver fem for the rest)")


def _compile(model, omega0, representation) -> Compiled:
    at_rest = {d for g in kinematic_groups(model) if g.grounded for d in g.factor}
    disks = {d.id: d for d in model.disks}
    names = list(model.disk_ids)
    for r in model.rotors:
        names += rotor_coordinate_names(r, representation)
    col = {n: i for i, n in enumerate(names)}
    # station payload: name -> dict of local fields and their dependencies
    local = {}
    for d in model.disks:
        if d.id in at_rest:
            continue
        local[d.id] = {"inertia": d.inertia, "c_disk": d.damping, "k_ground": 0.0,
                       "c_ground": 0.0, "m_par": 0.0,
                       "deps": [(f"{d.id}.inertia", "inertia", 1.0),
                                (f"{d.id}.damping", "c_disk", 1.0)]}
    adj = {n: [] for n in local}
    isolated = []
    for s in model.shafts:
        a, b = s.between
        if s.inertia > 0:
            if a in adj and b in adj:
                adj[a].append((b, DSHAFT, s))
                adj[b].append((a, DSHAFT, s))
            elif a in adj or b in adj:
                free = a if a in adj else b
                adj[free].append(((b if free == a else a, s.id), DGROUND, s))
            else:           # clamped at both ends, alone: its own modes (tmm.isolated)
                isolated.append(s)
        elif a in adj and b in adj:
            adj[a].append((b, SHAFT, s))
            adj[b].append((a, SHAFT, s))
        elif a in adj or b in adj:
            free = a if a in adj else b
            local[free]["k_ground"] += s.stiffness
            local[free]["c_ground"] += s.damping
            local[free]["deps"] += [(f"{s.id}.stiffness", "k_ground", 1.0),
                                    (f"{s.id}.damping", "c_ground", 1.0)]
    for g in model.gears:
        a, b = g.between
        if g.elastic and (a in adj) != (b in adj):     # a mesh to a disk at rest: a spring
            free = a if a in adj else b                # to ground, referred to the free side
            scale = 1.0 if free == a else 1.0 / g.ratio ** 2
            local[free]["k_ground"] += g.mesh_stiffness * scale
            local[free]["c_ground"] += g.mesh_damping * scale
            local[free]["deps"] += [(f"{g.id}.mesh_stiffness", "k_ground", scale),
                                    (f"{g.id}.mesh_damping", "c_ground", scale)]
            if free == b:
                d_scale = -2.0 / g.ratio ** 3
                local[free]["deps"] += [(f"{g.id}.ratio", "k_ground", g.mesh_stiffness * d_scale),
                                        (f"{g.id}.ratio", "c_ground", g.mesh_damping * d_scale)]
        elif a in adj:  # both free (a rigid gear never joins a free disk to a grounded one)
            kind = MESH if g.elastic else GEAR
            adj[a].append((b, kind, (g, False)))
            adj[b].append((a, kind, (g, True)))

    cyclic, cyclic_damped = [], False
    for r in model.rotors:
        blade = rigid_blade(r)
        n = r.blades
        er = r.root_radius
        k_tilde = r.lag_spring + er * omega0 ** 2 * blade.S_xi
        hub_free = r.hub in local
        if hub_free:
            local[r.hub]["inertia"] += n * blade.J_psipsi
            local[r.hub]["deps"].append((f"{r.id}.J_psipsi", "inertia", float(n)))

        def station(name, scale, c, coupled, rid=r.id, jxx=blade.J_xixi, jxp=blade.J_xipsi,
                    kt=k_tilde, s_xi=blade.S_xi, er=er):
            local[name] = {
                "inertia": scale * jxx, "c_disk": scale * c, "k_ground": scale * kt,
                "c_ground": 0.0, "m_par": scale * jxp if coupled else 0.0,
                "deps": [(f"{rid}.J_xixi", "inertia", scale),
                         (f"{rid}.c_xi", "c_disk", scale),
                         (f"{rid}.k_xi", "k_ground", scale),
                         (f"{rid}.S_xi", "k_ground", scale * er * omega0 ** 2),
                         (f"{rid}.speed", "k_ground", scale * 2.0 * er * omega0 * s_xi)]
                + ([(f"{rid}.J_xipsi", "m_par", scale)] if coupled else [])}
            local[name]["blade"] = True
            adj[name] = []
            if coupled:
                adj[r.hub].append((name, BLADE, None))

        coords = rotor_coordinate_names(r, representation)
        if representation == "collective":
            station(coords[0], float(n), r.lag_damper[0], hub_free)
        elif representation == "blades":
            for m, name in enumerate(coords):
                station(name, 1.0, r.lag_damper[m], hub_free)
        else:  # mbc
            station(coords[0], float(n), r.lag_damper[0], hub_free)
            if n % 2 == 0:
                station(coords[-1], float(n), r.lag_damper[0], False)
            for k in range(1, (n - 1) // 2 + 1):
                cos_name, sin_name = f"{r.id}.xi{k}c", f"{r.id}.xi{k}s"
                if omega0 == 0.0:          # no Coriolis term: two clamped blades each
                    station(cos_name, n / 2.0, r.lag_damper[0], False)
                    station(sin_name, n / 2.0, r.lag_damper[0], False)
                else:
                    cyclic.append((r.id, k, [blade.J_xixi, r.lag_damper[0], k_tilde,
                                             k * omega0, n / 2.0, col[cos_name],
                                             col[sin_name]], blade, er))
                    cyclic_damped |= r.lag_damper[0] > 0

    rows, tops, seen = [], [], set()
    order = [d.id for d in model.disks if d.id in local] + [x for x in local if x not in disks]
    for start in order:                       # one breadth-first tree per free component
        if start in seen:
            continue
        comp = len(tops)
        tops.append(len(rows))
        seen.add(start)
        rows.append((start, -1, TOP, None, False, comp))
        head = len(rows) - 1
        while head < len(rows):
            me = rows[head][0]
            for other, kind, el in (adj.get(me, ()) if rows[head][2] != DGROUND else ()):
                if other not in seen:
                    seen.add(other)
                    if kind == MESH:     # the mesh spring on a massless station, then the gear
                        rows.append((None, head, SHAFT, el, True, comp))
                        rows.append((other, len(rows) - 1, GEAR, el, True, comp))
                    else:
                        rows.append((other, head, kind, el, True, comp))
            head += 1

    nf = len(rows)
    arrays = {nm: np.zeros(nf) for nm in ("k_par", "n_par", "inertia", "k_ground", "m_par",
                                          "c_par", "c_disk", "c_ground")}
    arrays["n_par"][:] = 1.0
    deps: dict = {}

    def dep(key, array, index, value):
        if value != 0.0:
            deps.setdefault(key, []).append((array, index, float(value)))

    shaft_index = {sh.id: q for q, sh in enumerate(model.shafts)}
    dshafts = []
    for i, (name, _, kind, el, _, _) in enumerate(rows):
        if name is None:                          # the massless station of an elastic mesh
            g, inverse = el
            scale = 1.0 / g.ratio ** 2 if inverse else 1.0      # K referred to the parent
            arrays["k_par"][i] = g.mesh_stiffness * scale
            arrays["c_par"][i] = g.mesh_damping * scale
            dep(f"{g.id}.mesh_stiffness", "k_par", i, scale)
            dep(f"{g.id}.mesh_damping", "c_par", i, scale)
            if inverse:
                dep(f"{g.id}.ratio", "k_par", i, -2.0 * g.mesh_stiffness / g.ratio ** 3)
                dep(f"{g.id}.ratio", "c_par", i, -2.0 * g.mesh_damping / g.ratio ** 3)
            continue
        if kind != DGROUND:
            loc = local[name]
            for field in ("inertia", "c_disk", "k_ground", "c_ground", "m_par"):
                arrays[field][i] = loc[field]
            for key, field, value in loc["deps"]:
                dep(key, field, i, value)
        if kind in (DSHAFT, DGROUND):
            dshafts.append((i, shaft_index[el.id], el.between[0] == rows[rows[i][1]][0]))
            arrays["k_par"][i], arrays["c_par"][i] = el.stiffness, el.damping
            arrays["m_par"][i] = el.inertia
            dep(f"{el.id}.stiffness", "k_par", i, 1.0)
            dep(f"{el.id}.damping", "c_par", i, 1.0)
            dep(f"{el.id}.inertia", "m_par", i, 1.0)
        elif kind == SHAFT:
            arrays["k_par"][i], arrays["c_par"][i] = el.stiffness, el.damping
            dep(f"{el.id}.stiffness", "k_par", i, 1.0)
            dep(f"{el.id}.damping", "c_par", i, 1.0)
        elif kind == GEAR:
            g, inverse = el
            arrays["n_par"][i] = 1.0 / g.ratio if inverse else g.ratio
            dep(f"{g.id}.ratio", "n_par", i, -1.0 / g.ratio ** 2 if inverse else 1.0)
    cyc = np.zeros((len(cyclic), 7))
    for j, (rid, k, row, blade, er) in enumerate(cyclic):
        cyc[j] = row
        dep(f"{rid}.J_xixi", "cyc_J", j, 1.0)
        dep(f"{rid}.c_xi", "cyc_C", j, 1.0)
        dep(f"{rid}.k_xi", "cyc_K", j, 1.0)
        dep(f"{rid}.S_xi", "cyc_K", j, er * omega0 ** 2)
        dep(f"{rid}.speed", "cyc_K", j, 2.0 * er * omega0 * blade.S_xi)
        dep(f"{rid}.speed", "cyc_W", j, float(k))

    # a mesh station reports in its gear station's column (the next row), written after it
    ids = [rows[i + 1][0] if r[0] is None else r[0][0] if r[2] == DGROUND else r[0]
           for i, r in enumerate(rows)]
    i64 = lambda xs: np.ascontiguousarray(xs, dtype=np.int64)    # noqa: E731
    ints = np.full((4, nf), -1, np.int64)
    ints[0] = [r[1] for r in rows]
    ints[1] = [r[2] for r in rows]
    ints[2] = [r[5] for r in rows]
    ints[3, :len(tops)] = tops
    flts = np.zeros((8, nf))
    for q, nm in enumerate(FLTS):
        flts[q] = arrays[nm]
    tree, damping = views(ints, flts)
    _check_positive_mass(model, tree)
    skeleton = FlatDamping(*(np.zeros(nf) for _ in range(3)))
    n_dof = int(np.count_nonzero((tree.kind != GEAR) & (tree.kind != DGROUND)))
    n_distributed = int(np.count_nonzero(tree.kind >= DSHAFT))
    n_dof += DISTRIBUTED_MODES * n_distributed      # a nominal size: the spectrum is infinite
    n_rigid = 0 if rigid_body_shape(model) is None else 1
    disk_damped = any(d.damping > 0 for d in model.disks)
    n_zero = 0 if not n_rigid else (1 if disk_damped else 2)
    lo, hi = _omega_guesses(tree)
    damped = bool(model.damped or np.any(damping.c_disk > 0) or len(cyclic))
    return Compiled(ints=ints, flts=flts, tree=tree, damping=damping, skeleton=skeleton,
                    disk_of=i64([col[i] for i in ids]), n_dof=n_dof, n_rigid=n_rigid,
                    n_zero_roots=n_zero, omega_lo=lo, omega_hi=hi, damped=damped,
                    names=names, representation=representation, cyclic=cyc,
                    cyclic_damped=bool(cyclic_damped), deps=deps, omega0=omega0,
                    distributed=n_distributed > 0, dshafts=tuple(dshafts),
                    isolated=tuple(shaft_index[s.id] for s in isolated),
                    free_blades=i64([i for i, r in enumerate(rows)
                                     if r[0] is not None and r[2] != DGROUND
                                     and local[r[0]].get("blade") and tree.k_ground[i] == 0.0]),
                    real=i64([i for i, r in enumerate(rows) if r[0] is not None]))


def station_values(cm: Compiled, X):
    """X [nf, m] gathered over ``disk_of`` (a mesh station holds its child's angle) with every
    mesh station's own angle: theta_child / n_par[child] (its child is the next row, geared
    to it); contiguous complex, as the kernels take it."""
    X = np.array(X, dtype=complex, order="C")
    mesh = np.setdiff1d(np.arange(len(cm.disk_of)), cm.real)
    if mesh.size:
        X[mesh] = X[mesh + 1] / cm.tree.n_par[mesh + 1][:, None]
    return X


def _check_positive_mass(model, tree):
    """Kinetic energy must be positive: the leaf-first Cholesky pivots of the inertia."""
    nf = tree.kind.shape[0]
    acc = np.zeros(nf)
    for i in range(nf):         # a shaft with inertia: half of it on each end, for this check
        if tree.kind[i] in (DSHAFT, DGROUND):
            acc[tree.parent[i]] += 0.5 * tree.m_par[i]
            acc[i] += 0.5 * tree.m_par[i] if tree.kind[i] == DSHAFT else 1.0
    for i in range(nf - 1, -1, -1):
        z = tree.inertia[i] + acc[i]
        p = tree.parent[i]
        if not z > 0.0:
            break
        if tree.kind[i] == GEAR:
            acc[p] += tree.n_par[i] ** 2 * z
        elif tree.kind[i] == BLADE:
            acc[p] -= tree.m_par[i] ** 2 / z
    else:
        return
    rotors = ", ".join(f"'{r.id}'" for r in model.rotors) or "none"
    raise RotortrainError(
        "the inertia matrix is not positive definite (negative kinetic energy); rotors: "
        f"{rotors}: a rigid blade needs J_xipsi^2 < J_xixi (J_psipsi + J_hub / N)")


def tangent(cm: Compiled, key: str):
    """(FlatTree, FlatDamping, cyclic) of d(array entry)/dp for the parameter ``key``."""
    t = {nm: np.zeros_like(getattr(cm.tree, nm)) for nm in
         ("k_par", "n_par", "inertia", "k_ground", "m_par")}
    c = {nm: np.zeros_like(getattr(cm.damping, nm)) for nm in ("c_par", "c_disk", "c_ground")}
    cyc = np.zeros_like(cm.cyclic)
    slots = {"cyc_J": CYC_J, "cyc_C": CYC_C, "cyc_K": CYC_K, "cyc_W": CYC_W}
    for array, index, value in cm.deps.get(key, ()):
        if array in t:
            t[array][index] += value
        elif array in c:
            c[array][index] += value
        else:
            cyc[index, slots[array]] += value
    tree = cm.tree._replace(**t)
    return tree, FlatDamping(**c), cyc


def _omega_guesses(tree: FlatTree) -> tuple[float, float]:
    """Rough bounds of the spectrum, rad/s; the kernels widen them until the count agrees."""
    shafts = (tree.kind == SHAFT) | (tree.kind >= DSHAFT)
    k = np.concatenate([tree.k_par[shafts], tree.k_ground[tree.k_ground > 0]])
    if k.size == 0:
        return 1.0, 2.0
    n = tree.n_par
    scale = max(float(np.max(n)), float(np.max(1.0 / n)))
    mass = tree.inertia.copy()        # shafts with inertia: half on each end (a guess only)
    for i in np.flatnonzero(tree.kind >= DSHAFT):
        mass[tree.parent[i]] += 0.5 * tree.m_par[i]
        mass[i] += 0.5 * tree.m_par[i]
    mass = mass[tree.kind != DGROUND]
    j_total = float(np.sum(mass)) * scale ** 2
    lo = math.sqrt(float(np.min(k)) / j_total)
    j_min = float(np.min(mass[mass > 0.0]))     # (a mesh station has none)
    blade = tree.kind == BLADE
    if np.any(blade):   # the effective inertia of a blade on its hub can be far smaller
        eff = tree.inertia[blade] - tree.m_par[blade] ** 2 / np.maximum(
            tree.inertia[tree.parent[blade]], 1e-300)
        j_min = min(j_min, float(np.min(np.abs(eff[eff != 0]))) if np.any(eff != 0) else j_min)
    hi = math.sqrt(4.0 * float(np.max(k)) * scale ** 2 / j_min)
    return lo, max(hi, 2.0 * lo)
