"""TMM modes of a drive train with flexible blades AND dampers (seed eq. 51, complex s).

Dampers: disk dampers to ground, shaft dampers (kappa = k + s c) and blade root lag dampers
of hinged roots (root moment (k + s c) x slope relative to the hub, as fem/beam.py; a
hingeless root is clamped, so its ``lag_spring`` and ``lag_damper`` do not act, in both
back-ends). Method (kernels and characteristic functions: :mod:`rotortrain.tmm.
_flex_damped_kernels`):

1. undamped skeleton: the model with every damper removed, count-certified bisection of
   :mod:`rotortrain.tmm.flexible` (full representation, to place the contour), of the
   coupled 'collective' system of the rotors on free hubs, and of each clamped blade;
2. contour |s| = R with R in a gap of the skeleton above the wanted modes (for a mode
   m s^2 + c s + k, |s|^2 = k / m whatever c: |s| is what damping moves least). The winding
   of each characteristic function on it (argument principle, adaptive sampling of the
   upper half, conjugate symmetry) is the number of its roots inside;
3. Ehrlich-Aberth iteration on each function with that many approximations started at the
   skeleton roots +-i omega (the rigid motion's s = 0 roots divided out, a damped rigid
   motion adding the real start -c/J), then clustering, a winding number on a small circle
   around every root (its multiplicity) and around s = 0;
4. shapes: coupled roots from the null vector of the condensed drive-train dynamic stiffness
   D(s) (complex, blade impedances on the hubs) with the blade part = hub angle x the
   blade's response to a unit hub rotation; a group's blade-differential (hub-at-rest) roots
   from its clamped mode, taken as the direction of that response next to its pole
   (|s - s_r| = 1e-8 |s_r|: the pole's residue dominates by 1e6 over the rounding of s_r).

5. real roots beyond the contour (damper-dominated, e.g. the root damper's boundary-layer
   root near s = -2 sqrt(EI^3 m) / c^2): the real symmetric D(-sigma) = K + sigma^2 M -
   sigma C has an exact inertia count (tree pivots + clamped-blade counts, J0 = 0 there), so
   its jumps on a geometric grid (ratio 1.01) of sigma in [R, S] bracket them; bisection,
   then Newton on the function that changes sign. S = 20 x the largest damper estimate, grown
   until the count reaches its end value (one per damped hinged root coordinate: -sigma c
   on the massless root slope outgrows the boundary layer's ~ sqrt(sigma) stiffness).

Certificate: every Aberth approximation converged, each root's winding equals its cluster
size, the roots found inside the contour equal its winding (no root missed, none spurious),
conjugate pairs balance, s = 0 carries the expected roots, each real-axis bracket holds a
count jump of 1 and the count at S has its end value. Not covered: complex roots with |s| >= R
(a mode damped so heavily that |s| >= R while Im s is below the listed frequencies), a pair
of real roots closer than the grid ratio, real roots beyond S (``contour_radius`` and
``real_axis`` in the diagnostics). A free hinge at rest (a zero-frequency clamped blade) is
refused, as in the lumped damped TMM.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from rotortrain.common import ModalResult, Mode, RotortrainError, rigid_body_shape
from rotortrain.common.blade import flexible_station_names
from rotortrain.common.results import linf_normalise, sort_and_select

from . import _coldstart
from . import flexible as flex
from ._compile import GEAR, SHAFT
from ._diagnostics import conditioning

MAX_SWEEPS = 200
HREL = 1e-8             # forward-difference step of F'/F, relative to |s|
EXTRA = 9               # skeleton roots searched beyond the wanted ones (contour in a gap)
GAP = 1.15              # wanted ratio of the skeleton |s| on both sides of the contour
ARC_POINTS = 64         # initial sub-arcs of the upper half contour
ARC_DEPTH = 14          # halvings allowed per sub-arc
ROOT_POINTS = 16        # initial sub-arcs of a root's small circle
RESTARTS = 4            # Aberth restarts of approximations that left the contour
_TWO_PI = 2.0 * math.pi


def effectively_damped(model) -> bool:
    """True when a damper acts: a disk or shaft damper, or a lag damper on a hinged root."""
    return (any(d.damping > 0 for d in model.disks) or any(s.damping > 0 for s in model.shafts)
            or any(c > 0 for r in model.rotors if r.root == "hinged" for c in r.lag_damper))


def undamped(model):
    """The model with every damper removed (the skeleton)."""
    return dataclasses.replace(
        model,
        disks=tuple(dataclasses.replace(d, damping=0.0) for d in model.disks),
        shafts=tuple(dataclasses.replace(s, damping=0.0) for s in model.shafts),
        rotors=tuple(dataclasses.replace(r, lag_damper=(0.0,) * len(r.lag_damper))
                     for r in model.rotors))


def _kernels():
    from . import _flex_damped_kernels
    _coldstart.notice(_flex_damped_kernels, "_flex_kernels")
    return _flex_damped_kernels


@dataclasses.dataclass
class _Group:
    rotor: int          # index in model.rotors
    members: list       # blade coordinates (0-based) of the rotor that belong to the group
    hub: int            # station (-1 at rest)
    weight: float       # on the hub impedance
    damper: float       # N m s/rad acting at the root (0 hingeless)
    separate: int       # multiplicity of Delta_g's roots as hub-at-rest modes


def _groups(model, st, representation):
    groups = []
    for r, rot in enumerate(model.rotors):
        hinged = rot.root == "hinged"
        hub = int(st.hubs[r])
        if representation == "collective":
            c = rot.lag_damper[0] if hinged else 0.0
            groups.append(_Group(r, [0], hub, float(rot.blades), float(c), 1 if hub < 0 else 0))
            continue
        by_c = {}
        for i, c in enumerate(rot.lag_damper):
            by_c.setdefault(float(c) if hinged else 0.0, []).append(i)
        for c, members in by_c.items():
            n = len(members)
            groups.append(_Group(r, members, hub, float(n), c, n if hub < 0 else n - 1))
    return groups


def _data(cm, groups, arrs, omega0):
    """The kernels' argument tuple (tree, damping, groups, concatenated steps)."""
    seg = np.zeros(len(groups) + 1, np.int64)
    cat = {f: [] for f in ("xa", "h", "m", "ei", "pc")}
    for g, gr in enumerate(groups):
        a = arrs[gr.rotor]
        seg[g + 1] = seg[g] + a.xa.shape[0]
        for f in cat:
            cat[f].append(getattr(a, f))
    arr = {f: np.ascontiguousarray(np.concatenate(v)) if v else np.zeros(0)
           for f, v in cat.items()}
    i64 = lambda v: np.asarray(v, np.int64)  # noqa
    f64 = lambda v: np.asarray(v, np.float64)  # noqa
    order = int(arrs[0].order) if arrs else 6
    gk = f64([arrs[g.rotor].kroot for g in groups])
    gc = f64([g.damper for g in groups])
    groot = i64([arrs[g.rotor].root for g in groups])
    blade = (arr["xa"], arr["h"], arr["m"], arr["ei"], arr["pc"], float(omega0) ** 2, order)
    k = _kernels()
    gz0 = f64([k.group_value(0j, g, seg, gk, gc, groot, *blade)[0].real
               for g in range(len(groups))])
    return (cm.tree, cm.damping, seg, i64([g.hub for g in groups]),
            f64([g.weight for g in groups]), gz0, gk, gc, groot) + blade


def _starts(lams):
    """Aberth starting points +-i sqrt(lam) (a divergence lam < 0: +-sqrt(-lam))."""
    out = []
    for lam in lams:
        if lam > 0:
            w = math.sqrt(lam)
            out += [1j * w, -1j * w]
        else:
            w = math.sqrt(-lam)
            out += [complex(w, 0.0), complex(-w, 0.0)]
    return out


def _fit(starts, n_app, beyond, radius):
    """Exactly n_app starting points: the skeleton's inside the contour, completed from the
    skeleton beyond it (or points near the contour) or trimmed from the outside."""
    starts = sorted(starts, key=abs)
    extra = sorted(beyond, key=abs)
    while len(starts) < n_app:
        if extra:
            starts.append(extra.pop(0))
        else:
            k = len(starts)
            starts.append(0.9 * radius * complex(math.cos(1.0 + k), math.sin(1.0 + k)))
    starts = starts[:n_app]
    out = np.array(starts, np.complex128)
    for j in range(len(out)):        # break exact ties (identical branches) and symmetry
        t = 2.399963 * (j + 1)
        out[j] *= 1.0 + 1e-6 * complex(math.cos(t), math.sin(t))
    return out


def _solve(k, data, which, n_zero, starts, beyond, radius, scale):
    """Roots of one characteristic function inside |s| < radius, certified."""
    total, ev_arc, ok_arc = k.arc_phase(which, 0j, radius, 0.0, math.pi, ARC_POINTS, ARC_DEPTH,
                                        *data)
    wind = int(round(total / math.pi))
    n_app = wind - n_zero
    evals = int(ev_arc)
    rec = {"function": "coupled" if which < 0 else f"clamped group {which}",
           "contour_winding": wind, "contour_sampling_ok": bool(ok_arc), "roots_at_zero":
           {"expected": int(n_zero), "winding": None}}
    if n_app < 0:
        raise RotortrainError(f"damped flexible TMM: winding {wind} on |s| = {radius:g} below "
                              f"the {n_zero} roots at s = 0")
    app = _fit(starts, n_app, beyond, radius)
    fixed = np.zeros(n_app, np.bool_)
    restarts = 0
    for attempt in range(RESTARTS + 1):
        sweeps, conv, ev, worst = k.aberth(which, app, fixed, n_zero, MAX_SWEEPS, HREL, scale,
                                           *data)
        evals += int(ev)
        escaped = np.abs(app) >= radius
        if not escaped.any() or attempt == RESTARTS:
            break
        # approximations drawn to roots outside the contour restart inside it, the others
        # (converged roots inside) deflating them
        restarts += 1
        fixed = ~escaped
        idx = np.flatnonzero(escaped)
        for q, j in enumerate(idx):
            t = math.pi * (q + 0.5) / len(idx) + 0.3 * attempt
            app[j] = 0.5 * radius * complex(math.cos(t), math.sin(t))
    # clusters (multiple roots) and real roots
    label = list(range(n_app))
    for j in range(n_app):
        for q in range(j):
            if abs(app[j] - app[q]) <= k.CLUSTER * max(abs(app[j]), abs(app[q])):
                old, new = label[j], label[q]
                label = [new if x == old else x for x in label]
    centers, sizes = [], []
    for j in range(n_app):
        if label[j] == j:
            members = [app[q] for q in range(n_app) if label[q] == j]
            c = complex(np.mean(members))
            if abs(c.imag) <= 1e-9 * abs(c):
                c = complex(c.real, 0.0)
            centers.append(c)
            sizes.append(len(members))
    upper = sum(n for c, n in zip(centers, sizes) if c.imag > 0)
    lower = sum(n for c, n in zip(centers, sizes) if c.imag < 0)
    smallest = min((abs(c) for c in centers), default=radius)
    kept, total_wind = [], 0
    inside = all(abs(c) < radius for c in centers)
    for j, c in enumerate(centers):
        if c.imag < 0:
            continue
        near = abs(c) if n_zero > 0 else math.inf
        near = min([near, radius - abs(c)] + [abs(c - q) for i, q in enumerate(centers)
                                               if i != j])
        if c.imag != 0.0:
            near = min(near, 2.0 * abs(c.imag))
        rad = min(0.25 * near, 1e-3 * abs(c))
        ph, ev_r, ok_r = k.arc_phase(which, c, rad, 0.0, _TWO_PI, ROOT_POINTS, 8, *data)
        evals += int(ev_r)
        wd = int(round(ph / _TWO_PI))
        total_wind += wd if c.imag == 0.0 else 2 * wd
        kept.append({"s": c, "multiplicity": sizes[j], "winding": wd, "radius": rad,
                     "sampling_ok": bool(ok_r)})
    # near-multiple roots (e.g. two mirror rotors, 1e-9 apart) whose own circles are below
    # the resolution of F: one circle around the cluster must wind its total multiplicity
    bad = [r for r in kept if r["winding"] != r["multiplicity"]]
    while bad:
        seed = bad.pop(0)
        group = [seed] + [r for r in bad if abs(r["s"] - seed["s"]) <= 1e-6 * abs(seed["s"])]
        bad = [r for r in bad if r not in group]
        c = complex(np.mean([r["s"] for r in group]))
        spread = max(abs(r["s"] - c) for r in group)
        others = [abs(q - c) for q in centers if all(abs(q - r["s"]) > 0 for r in group)]
        if c.imag != 0.0:
            others.append(2.0 * abs(c.imag))
        rad = min(max(4.0 * spread, 1e-7 * abs(c)), 0.25 * min(others, default=abs(c)))
        ph, ev_r, ok_r = k.arc_phase(which, c, rad, 0.0, _TWO_PI, ROOT_POINTS, 8, *data)
        evals += int(ev_r)
        wd = int(round(ph / _TWO_PI))
        mult = sum(r["multiplicity"] for r in group)
        if wd == mult:
            old = sum(r["winding"] for r in group)
            total_wind += (wd - old) * (1 if c.imag == 0.0 else 2)
            for r in group:
                r["winding"] = r["multiplicity"]
                r["radius"] = rad
                r["cluster"] = len(group)
    w_zero = 0
    if n_zero > 0:
        ph, ev_z, ok_z = k.arc_phase(which, 0j, 0.25 * smallest, 0.0, _TWO_PI, ROOT_POINTS, 8,
                                     *data)
        evals += int(ev_z)
        w_zero = int(round(ph / _TWO_PI))
        total_wind += w_zero
    rec["roots_at_zero"]["winding"] = w_zero
    ok = (bool(conv) and ok_arc and inside and upper == lower
          and all(r["winding"] == r["multiplicity"] for r in kept)
          and total_wind == wind and w_zero == n_zero)
    rec.update({"aberth_sweeps": int(sweeps), "aberth_restarts": restarts,
                "aberth_converged": bool(conv),
                "max_relative_correction": float(worst), "roots_inside": bool(inside),
                "conjugate_pairs_ok": bool(upper == lower), "winding_total": int(total_wind),
                "function_evaluations": evals, "certificate_ok": bool(ok)})
    return kept, rec


def _skeleton(model, rpm, representation, steps, want, fmax):
    """Undamped skeleton: full count-certified roots (lam), the discretisation, the contour
    radius, the coupled-collective roots of the free hubs and the clamped roots per rotor."""
    from . import _blade_kernels as bk

    und = undamped(model)
    k = flex._kernels()
    st = flex._setup(und, rpm, representation, steps)
    om2 = st.omega0 ** 2
    lam_lo = -(om2 + 1e-9 * st.scale)
    atol = 1e-15 * st.scale
    if fmax is not None and math.isfinite(fmax):
        lam_f = (_TWO_PI * fmax * 1.05) ** 2
    else:
        lam_f = None
    lam_hi = max(st.scale, 1.0)
    for _ in range(80):
        arrs, packed = flex._blades(und, st, lam_hi)
        n_hi = flex._count(k, st, packed, lam_hi)[0]
        need = want if lam_f is None else flex._count(k, st, packed, min(lam_f, lam_hi))[0]
        if lam_f is not None and lam_f > lam_hi:
            need = n_hi + 1
        if n_hi >= need + EXTRA:
            break
        lam_hi *= 4.0
    else:
        raise RotortrainError("damped flexible TMM search: no upper bound found")
    lo, hi, jump, _, _, ev = k.bisect_roots(n_hi, lam_lo, lam_hi, flex.RTOL, atol, st.cm.tree,
                                            st.hubs, st.wz, st.wc, *packed)
    evals = int(ev)
    floor = 1e-8 * st.scale
    lams = 0.5 * (lo + hi)
    lams[np.abs(lams) <= floor] = 0.0
    mags = np.sort(np.repeat(np.sqrt(np.abs(lams)), jump))
    # contour in the first gap >= GAP at or above the wanted modes
    if lam_f is None:
        first = max(int(want), 1)
    else:
        first = max(int(np.count_nonzero(mags <= math.sqrt(lam_f))), 1)
    first = min(first, len(mags) - 1)
    w_f = 0.0 if lam_f is None else math.sqrt(lam_f)     # the contour encloses fmax too
    low = lambda i: max(mags[i], w_f)  # noqa
    cand = [i for i in range(first - 1, len(mags) - 1) if low(i) > 0 and mags[i + 1] > low(i)]
    if not cand:
        raise RotortrainError("damped flexible TMM search: no gap in the undamped skeleton "
                              "for the contour")
    best = next((i for i in cand if mags[i + 1] / low(i) >= GAP), None)
    if best is None:
        best = max(cand, key=lambda i: mags[i + 1] / low(i))
    radius = math.sqrt(low(best) * mags[best + 1])
    # clamped (hub-at-rest) blade roots of each rotor, with the rotor's spring, no damper
    clamped = []
    for a in arrs:
        n_c = int(bk.sweep(lam_hi, *a.args(), np.empty((1, 2, 2)))[0])
        if n_c:
            lc = bk.search(n_c, lam_lo, lam_hi, flex.RTOL, 1e-24 * st.scale, *a.args())[0]
        else:
            lc = np.zeros(0)
        if np.any(np.abs(lc) <= floor):
            raise RotortrainError("a blade with a zero-frequency lag mode on a hub at rest (a "
                                  "free hinge at rest) in a damped analysis is not available "
                                  "in the TMM back-end (use --solver fem)")
        clamped.append(np.asarray(lc, float))
    # coupled 'collective' roots of the rotors on free hubs (F_c's skeleton)
    free = [r for r in range(len(model.rotors)) if st.hubs[r] >= 0]
    coupled = np.zeros(0)
    if len(st.cm.tree.kind):
        sub = dataclasses.replace(und, rotors=tuple(und.rotors[r] for r in free))
        if free:
            stc = flex._setup(sub, rpm, "collective", steps)
            _, pc_ = flex._blades(sub, stc, lam_hi)
            nc_hi = flex._count(k, stc, pc_, lam_hi)[0]
            lo2, hi2, j2, _, _, ev2 = k.bisect_roots(nc_hi, lam_lo, lam_hi, flex.RTOL, atol,
                                                     stc.cm.tree, stc.hubs, stc.wz, stc.wc,
                                                     *pc_)
            evals += int(ev2)
            lc2 = 0.5 * (lo2 + hi2)
            lc2[np.abs(lc2) <= floor] = 0.0
            coupled = np.repeat(lc2, j2)
        else:
            D, T = flex._tree_matrix(st, 0.0, np.zeros(len(st.hubs)))
            Mt = T.T @ np.diag(st.cm.tree.inertia) @ T
            coupled = np.sort(np.linalg.eigvals(np.linalg.solve(Mt, D)).real)
            coupled[np.abs(coupled) <= floor] = 0.0
    return dict(st=st, arrs=arrs, radius=radius, lams=lams, jump=jump, clamped=clamped,
                coupled=coupled, evals=evals, lam_hi=lam_hi, scale=st.scale, floor=floor)


def damped_flexible_modes(model, rpm, count, fmax, representation, steps):
    """(modes, diagnostics) of a damped model with flexible blades (module docstring)."""
    k = _kernels()
    st0 = flex._setup(undamped(model), rpm, representation, steps)
    n_tree = (int(np.count_nonzero(st0.cm.tree.kind != GEAR)) if len(st0.cm.tree.kind) else 0)
    if count is not None:
        want = int(count)
    else:
        want = n_tree + flex.DEFAULT_LAG_MODES * sum(st0.ncoord)
    sk = _skeleton(model, rpm, representation, steps, want, fmax)
    st, arrs, radius = sk["st"], sk["arrs"], sk["radius"]
    bare = dataclasses.replace(model, rotors=(), symmetry=())
    from ._compile import _compile

    cm = _compile(bare, 0.0, None)          # the drive train WITH its dampers
    groups = _groups(model, st, representation)
    data = _data(cm, groups, arrs, st.omega0)
    scale = math.sqrt(sk["scale"])
    inside = lambda lams: [s for s in _starts(lams) if abs(s) < radius]  # noqa
    outside = lambda lams: [s for s in _starts(lams) if abs(s) >= radius]  # noqa
    found_roots, records = [], []
    if len(cm.tree.kind):
        lams = [x for x in sk["coupled"] if x != 0.0]
        for r in range(len(model.rotors)):
            if st.hubs[r] >= 0:
                n_groups = sum(1 for g in groups if g.rotor == r)
                lams += list(sk["clamped"][r]) * (n_groups - 1)
        starts, beyond = inside(lams), outside(lams)
        n_zero = int(cm.n_zero_roots)
        if n_zero == 1:                      # damped rigid rotation: the real root -c / J
            rb = rigid_body_shape(bare)
            J = sum(d.inertia * rb[d.id] ** 2 for d in model.disks)
            J += sum(r.blades * arrs[i].j_axis * rb[r.hub] ** 2
                     for i, r in enumerate(model.rotors))
            c = sum(d.damping * rb[d.id] ** 2 for d in model.disks)
            starts = [complex(-c / J, 0.0)] + starts
        kept, rec = _solve(k, data, -1, n_zero, starts, beyond, radius, scale)
        found_roots += [(-1, r) for r in kept]
        records.append(rec)
    for g, gr in enumerate(groups):
        if gr.separate == 0:
            continue
        lams = list(sk["clamped"][gr.rotor])
        kept, rec = _solve(k, data, g, 0, inside(lams), outside(lams), radius, scale)
        rec["separate_multiplicity"] = gr.separate
        found_roots += [(g, r) for r in kept]
        records.append(rec)
    real, real_diag = _real_roots(model, cm, groups, data, arrs, radius, representation,
                                  scale)
    for _, r in real:
        r["winding"] = r["jump"]                 # count jump of the real-axis inertia
    found_roots += real
    real_ok = (real_diag["count_at_end"] == real_diag["expected_count_at_end"]
               and all(r["jump"] == 1 for _, r in real))
    # shapes
    names = list(cm.names)
    blade_names = [flexible_station_names(r, representation) for r in model.rotors]
    offsets = np.cumsum([len(names)] + [len(bn) for bn in blade_names])
    for bn in blade_names:
        names += bn
    found = []
    if cm.n_rigid:
        rb = rigid_body_shape(bare)
        x = np.array([rb.get(n, 0.0) for n in names], dtype=complex)
        found.append(_mode(model, names, 0j, x, rigid=True))
    max_res = 0.0
    for which, root in found_roots:
        s = root["s"]
        if which < 0:
            vecs, res = _coupled_shapes(k, model, cm, groups, data, arrs, s,
                                        root["multiplicity"], names, offsets, representation)
            max_res = max(max_res, res)
        else:
            vecs = _group_shapes(k, model, groups, which, data, arrs, s, names, offsets,
                                 st.ncoord)
            vecs = vecs * root["multiplicity"]
        for x in vecs:
            found.append(_mode(model, names, s, x))
    certificate = [{"s": [float(r["s"].real), float(r["s"].imag)],
                    "multiplicity": int(r["multiplicity"]) * (1 if w < 0 else
                                                               groups[w].separate),
                    "winding": int(r["winding"]) * (1 if w < 0 else groups[w].separate),
                    "radius": float(r["radius"]),
                    "function": "coupled" if w < 0 else f"clamped group {w}"}
                   for w, r in found_roots]
    zero = next((r["roots_at_zero"] for r in records if r["function"] == "coupled"),
                {"expected": 0, "winding": 0})
    ok = all(r["certificate_ok"] for r in records) and real_ok
    diag = {
        "method": "damped flexible blades: undamped count-certified skeleton, contour |s| = R "
                  "in a skeleton gap, Ehrlich-Aberth on the pole-free characteristic functions "
                  "(drive-train pivots x clamped-blade determinants; each group's clamped "
                  "determinant for its hub-at-rest modes), argument-principle certificate",
        "blades": "flexible",
        "dof": None,
        "rigid_body_modes": int(cm.n_rigid),
        "free_components": int(len(cm.tree.tops)),
        "steps_per_blade": [int(a.xa.shape[0]) for a in arrs],
        "steps_refined": bool(any(a.refined for a in arrs)),
        "magnus_order": int(arrs[0].order) if arrs else None,
        "contour_radius": float(radius),
        "contour_radius_hz": float(radius / _TWO_PI),
        "function_evaluations": int(sum(r["function_evaluations"] for r in records)
                                    + sk["evals"] + real_diag["evaluations"]),
        "undamped_skeleton_evaluations": int(sk["evals"]),
        "aberth_sweeps": int(max((r["aberth_sweeps"] for r in records), default=0)),
        "aberth_converged": bool(all(r["aberth_converged"] for r in records)),
        "max_relative_correction": float(max((r["max_relative_correction"] for r in records),
                                             default=0.0)),
        "roots_at_zero": zero,
        "conjugate_pairs_ok": bool(all(r["conjugate_pairs_ok"] for r in records)),
        "degree": {"expected": int(sum(r["contour_winding"] * (1 if r["function"] == "coupled"
                                                              else r["separate_multiplicity"])
                                       for r in records)),
                   "winding_total": int(sum(r["winding_total"] * (1 if r["function"] ==
                                                                 "coupled" else
                                                                 r["separate_multiplicity"])
                                            for r in records))},
        "functions": records,
        "real_axis": real_diag,
        "winding_certificate": certificate,
        "certificate_ok": bool(ok),
        "max_relative_residual": float(max_res),
        "conditioning": conditioning(cm, np.array([abs(r["s"]) for _, r in found_roots])),
    }
    return found, diag


def _mode(model, names, s, x, rigid=False):
    x = linf_normalise(np.asarray(x, dtype=complex))
    shape = {n: complex(x[i]) for i, n in enumerate(names)}
    torque = {sh.id: complex((sh.stiffness + s * sh.damping)
                             * (shape[sh.between[1]] - shape[sh.between[0]]))
              for sh in model.shafts}
    return Mode(eigenvalue=complex(s), shape=shape, shaft_torque=torque, rigid_body=rigid,
                damped=True)


def _tree_matrix(cm, groups, zs, s):
    """Condensed complex dynamic stiffness D(s) over the tree's non-gear stations (blade
    impedances zs[g] on the hubs) and the map T from those DOFs to every station."""
    t, dp = cm.tree, cm.damping
    nf = t.kind.shape[0]
    free = [i for i in range(nf) if t.kind[i] != GEAR]
    col = {i: j for j, i in enumerate(free)}
    T = np.zeros((nf, len(free)))
    for i in range(nf):
        if t.kind[i] == GEAR:
            T[i] = t.n_par[i] * T[t.parent[i]]
        else:
            T[i, col[i]] = 1.0
    D = np.diag(t.k_ground + s * dp.c_ground + s * s * t.inertia + s * dp.c_disk).astype(complex)
    for i in range(nf):
        if t.kind[i] == SHAFT:
            p, kk = t.parent[i], t.k_par[i] + s * dp.c_par[i]
            D[i, i] += kk
            D[p, p] += kk
            D[i, p] -= kk
            D[p, i] -= kk
    for g, gr in enumerate(groups):
        if gr.hub >= 0:
            D[gr.hub, gr.hub] += gr.weight * zs[g]
    return T.T @ D @ T, T


def _coupled_shapes(k, model, cm, groups, data, arrs, s, mult, names, offsets, representation):
    """mult independent shapes of a root s of F_c, and the relative residual of D(s) q."""
    zs, forced = [], []
    gargs = (data[2], data[6], data[7], data[8]) + tuple(data[9:])
    for g, gr in enumerate(groups):
        z, sh = k.forced_shape(s, g, *gargs)
        zs.append(z - data[5][g])
        forced.append(sh[arrs[gr.rotor].segment_end_step, 0])
    D, T = _tree_matrix(cm, groups, zs, s)
    sc = 1.0 / np.sqrt(np.maximum(np.abs(np.diag(D)), 1e-300))
    Ds = sc[:, None] * D * sc[None, :]
    _, sv, vh = np.linalg.svd(Ds)
    vecs = []
    res = float(sv[-1] / sv[0]) if len(sv) else 0.0
    nseg = [len(r.segments) for r in model.rotors]
    for j in range(1, mult + 1):
        q = sc * vh[-j].conj()
        ang = T @ q
        x = np.zeros(len(names), dtype=complex)
        x[cm.disk_of] = ang
        for g, gr in enumerate(groups):
            if gr.hub < 0:
                continue
            for i in gr.members:
                a = offsets[gr.rotor] + i * nseg[gr.rotor]
                x[a:a + nseg[gr.rotor]] = forced[g] * ang[gr.hub]
        vecs.append(x)
    return vecs, res


def _group_shapes(k, model, groups, g, data, arrs, s, names, offsets, ncoord):
    """Hub-at-rest shapes of group g at a root s of its clamped determinant: the clamped
    blade mode on each member (hub at rest), or differences of members (free hub: zero net
    hub moment)."""
    gr = groups[g]
    gargs = (data[2], data[6], data[7], data[8]) + tuple(data[9:])
    near = s * (1.0 + 1e-8 * complex(math.cos(0.7), math.sin(0.7)))
    _, sh = k.forced_shape(near, g, *gargs)
    phi = sh[arrs[gr.rotor].segment_end_step, 0]
    phi = phi / phi[np.argmax(np.abs(phi))]
    nseg = len(model.rotors[gr.rotor].segments)
    if gr.hub < 0:
        combos = [[(i, 1.0)] for i in gr.members]
    else:
        combos = [[(gr.members[0], 1.0), (i, -1.0)] for i in gr.members[1:]]
    vecs = []
    for combo in combos:
        x = np.zeros(len(names), dtype=complex)
        for i, w in combo:
            a = offsets[gr.rotor] + i * nseg
            x[a:a + nseg] = w * phi
        vecs.append(x)
    return vecs


def result(model, rpm, count, fmax, representation, steps):
    """ModalResult of a damped model with flexible blades."""
    if not effectively_damped(model):
        # only lag dampers on hingeless (clamped) roots, which do not act: undamped modes
        return flex.result(undamped(model), rpm, count, fmax, representation, steps)
    found, diag = damped_flexible_modes(model, rpm, count, fmax, representation, steps)
    selected = sort_and_select(found, count, fmax)
    diag["modes_total"] = len(found)
    diag["rotor"] = representation
    return ModalResult(model=model.name, solver="tmm", rpm=float(rpm) + 0.0, modes=selected,
                       diagnostics=diag)


# ---------------------------------------------------------------------------------------
# real roots on the negative real axis beyond the contour (damper-dominated modes)
# ---------------------------------------------------------------------------------------
REAL_RATIO = 1.01       # geometric grid of the real-axis count
REAL_SPAN = 20.0        # the real axis is searched to 20 x the largest damper estimate
KAPPA_REAL = 150.0 ** 4  # largest h^4 m sigma^2 / EI of a step on the real axis (e^150)


def _real_bound(model, cm, groups, radius):
    """sigma (1/s) beyond which no real root is expected: 20 x the largest of c / J (disk
    and shaft dampers: the fast root of J s^2 + c s + k) and of the root-damper boundary-
    layer root sigma* of a hinged blade (V = e^{-ax} sin ax, a = (m sigma^2 / EI)^(1/4) / sqrt 2
    at the root: c sigma - k = sqrt 2 (EI^3 m)^(1/4) sigma^(1/2))."""
    est = [radius]
    t, dp = cm.tree, cm.damping
    for i in range(len(t.kind)):
        c = dp.c_disk[i] + dp.c_ground[i] + dp.c_par[i]
        if c > 0 and t.inertia[i] > 0:
            est.append(c / t.inertia[i])
    for g in groups:
        if g.damper > 0:
            rot = model.rotors[g.rotor]
            seg = rot.segments[0]
            a = math.sqrt(2.0) * (seg.lag_stiffness ** 3 * seg.mass) ** 0.25
            u = (a + math.sqrt(a * a + 4.0 * g.damper * max(rot.lag_spring, 0.0))) / (2 * g.damper)
            est.append(u * u)
    return REAL_SPAN * max(est)


def _real_roots(model, cm, groups, data, arrs, radius, representation, scale):
    """Real roots s = -sigma, sigma in [radius, S], by the exact inertia count of the real
    symmetric D(-sigma) = K + sigma^2 M - sigma C (tree pivots + clamped-blade counts of
    :func:`rotortrain.tmm._flex_kernels.flex_count`, J0 = 0 as lam + Omega^2 < 0 there),
    on a geometric grid, each jump bisected; then Newton on the function that changes sign.
    Returns (roots [(which, record)], diagnostics)."""
    from . import _flex_kernels as fk

    k = _kernels()
    tree, damp = cm.tree, cm.damping
    seg, ghub, gw, gz0, gk, gc, groot = data[2:9]
    xa, h, m, ei, pc, om2, order = data[9:]
    wc = np.array([1 if representation == "collective" else len(g.members) for g in groups],
                  np.int64)
    rtips = np.array([arrs[g.rotor].rtip for g in groups], np.float64)
    nf = len(tree.kind)
    work = (np.zeros(nf), np.zeros(max(len(tree.tops), 1)), np.zeros(nf), np.zeros(len(groups)))
    evals = [0]

    def count(sig):
        t2 = tree._replace(k_par=np.ascontiguousarray(tree.k_par - sig * damp.c_par),
                           k_ground=np.ascontiguousarray(tree.k_ground - sig * (damp.c_ground
                                                                                + damp.c_disk)))
        evals[0] += 1
        return int(fk.flex_count(-sig * sig, t2, ghub, gw, wc, seg, xa, h, m, ei, pc, om2,
                                 groot, np.ascontiguousarray(gk - sig * gc), order, rtips,
                                 *work)[0])

    if not (np.any(gc > 0) or np.any(damp.c_par > 0) or np.any(damp.c_disk > 0)
            or np.any(damp.c_ground > 0)):
        return [], {"searched": [-radius, -radius], "count_at_end": 0,
                    "expected_count_at_end": 0, "evaluations": 0, "roots": 0}
    # beyond every real root D(-sigma) keeps one negative eigenvalue per damped hinged root
    # coordinate (-sigma c on the massless root slope outgrows its ~ sqrt(sigma) boundary-
    # layer stiffness), none from the drive train (sigma^2 J outgrows sigma c)
    n_end = int(sum(w for w, g in zip(wc, groups) if g.damper > 0))
    # the steps' transfer exp(kappa^(1/4)) must stay finite: sigma <= cap
    if len(xa):
        cap = math.sqrt(KAPPA_REAL / float(np.max(h ** 4 * m / ei)))
    else:
        cap = math.inf
    top = min(_real_bound(model, cm, groups, radius), cap)
    n_top = count(top)
    for _ in range(4):                  # extend until the count has its end value
        if n_top == n_end or top >= cap:
            break
        top = min(4.0 * top, cap)
        n_top = count(top)
    grid = [radius]
    while grid[-1] < top:
        grid.append(min(grid[-1] * REAL_RATIO, top))
    ns = [count(x) for x in grid]
    brackets = []
    stack = [(grid[i], grid[i + 1], ns[i], ns[i + 1]) for i in range(len(grid) - 2, -1, -1)
             if ns[i] != ns[i + 1]]
    while stack:
        a, b, na, nb = stack.pop()
        if abs(nb - na) == 1 and b - a <= 1e-9 * b or b - a <= 1e-13 * b:
            brackets.append((a, b, abs(nb - na)))
            continue
        c = 0.5 * (a + b)
        nc = count(c)
        if nc != nb:
            stack.append((c, b, nc, nb))
        if nc != na:
            stack.append((a, c, na, nc))
    funcs = ([-1] if len(tree.kind) else []) + [g for g, gr in enumerate(groups)
                                                if gr.separate > 0]
    out = []
    for a, b, jump in sorted(brackets):
        owners = []
        for w in funcs:
            fa = k.value(w, complex(-a, 0.0), *data)[0].real
            fb = k.value(w, complex(-b, 0.0), *data)[0].real
            if (fa > 0) != (fb > 0):
                owners.append(w)
        if not owners:
            owners = [funcs[0]]
        for w in owners:
            s0 = complex(-0.5 * (a + b), 0.0)
            s, rel = k.newton_polish(w, s0, 0, 8, HREL, scale, *data)
            if not (-b * (1 + 1e-9) <= s.real <= -a * (1 - 1e-9)):
                s = s0                     # Newton left the bracket: keep the bisection
            s = complex(s.real, 0.0)
            mult = 1 if jump == 1 else jump
            out.append((w, {"s": s, "multiplicity": mult if w < 0 else 1, "winding": None,
                            "radius": 0.5 * (b - a), "bracket": [-b, -a], "jump": int(jump)}))
    return out, {"searched": [float(-top), float(-radius)], "count_at_end": int(n_top),
                 "truncated_at_step_limit": bool(top >= cap and n_top != n_end),
                 "expected_count_at_end": n_end,
                 "grid_ratio": REAL_RATIO, "roots": len(out), "evaluations": int(evals[0])}
