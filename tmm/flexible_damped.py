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

from rotortrain.common import RotortrainError, rigid_body_shape
from rotortrain.common.blade import rigid_blade

from . import _coldstart
from . import _flex_setup as fs
from ._compile import GEAR, _compile
from ._diagnostics import conditioning
from ._flex_damped_roots import real_roots, solve_function, starts_of
from ._flex_setup import effectively_damped, undamped  # noqa: F401 (public names)

EXTRA = 9               # skeleton roots searched beyond the wanted ones (contour in a gap)
# A hinged root damper c with spring k adds a slow real root s ~ -k / c next to s = 0, where
# the blade functions carry an absolute rounding error (Z_g(0) ~ eps x the blade's step
# stiffnesses): measured on leadlag_validation with hinged roots (sqrt(scale) = 100 rad/s),
# k / c = 2.4e-7 sqrt(scale) is within 4e-11 of -k / c, 8e-8 sqrt(scale) is 1.7e-9 off and
# 2.4e-8 sqrt(scale) fails the certificate (a spurious root +3.7e-8 1/s). Below the floor (a
# factor 12 above the first inaccurate figure) the model is refused (the rigid-blade damped
# TMM solves such dampers).
SLOW_ROOT_FLOOR = 1e-6
# The real-axis search stops where the blade steps' transfer would overflow (|s| = cap). A
# count there still short of its end value (one negative eigenvalue per damped hinged root
# coordinate) leaves a real root of the continuous blade beyond the cap unresolved; where the
# cap is at least UNRESOLVED_FLOOR x the blades' frequency scale that root is far outside any
# beam model's range (the FEM's meshes have no such root either: table7_blade_hinged with a
# lag damper at 565 rpm, 96 elements, lists no real root): the result is kept, certified for
# |s| below the cap, and the diagnostics say so. A count beyond its end value (a lumped
# damper's fast root past the cap, e.g. a mast damper of 1e10) is refused.
UNRESOLVED_FLOOR = 1e6
GAP = 1.15              # wanted ratio of the skeleton |s| on both sides of the contour
_TWO_PI = 2.0 * math.pi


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
    # Z_g(0) by the shapes' kernel (the same elimination; group_value is inlined into
    # the characteristic function, not compiled on its own)
    gz0 = f64([k.forced_shape(0j, g, seg, gk, gc, groot, *blade)[0].real
               for g in range(len(groups))])
    return (cm.tree, cm.damping, seg, i64([g.hub for g in groups]),
            f64([g.weight for g in groups]), gz0, gk, gc, groot) + blade

def _skeleton(model, rpm, representation, steps, want, fmax):
    """Undamped skeleton: full count-certified roots (lam), the discretisation, the contour
    radius, the coupled-collective roots of the free hubs and the clamped roots per rotor."""
    from . import _blade_kernels as bk

    from ._flex_kernels import bisect_roots

    und = undamped(model)
    st = fs.setup(und, rpm, representation, steps)
    om2 = st.omega0 ** 2
    lam_lo = -(om2 + 1e-9 * st.scale)
    atol = 1e-15 * st.scale
    if fmax is not None and math.isfinite(fmax):
        lam_f = fs.squared(_TWO_PI * fmax * 1.05)
    else:
        lam_f = None
    lam_hi = max(st.scale, 1.0)
    for _ in range(80):
        arrs, packed = fs.pack_blades(und, st, lam_hi)
        n_hi = fs.count(st, packed, lam_hi)[0]
        need = want if lam_f is None else fs.count(st, packed, min(lam_f, lam_hi))[0]
        fs.check_mode_count(need)
        if lam_f is not None and lam_f > lam_hi:
            need = n_hi + 1
        if n_hi >= need + EXTRA:
            break
        lam_hi *= 4.0
    else:
        raise RotortrainError("damped flexible TMM search: no upper bound found")
    lo, hi, jump, _, _, ev = bisect_roots(n_hi, lam_lo, lam_hi, fs.RTOL, atol, st.cm.tree,
                                          st.hubs, st.wz, st.wc, *packed)
    lo, hi, jump = fs.merge_noisy_brackets(lo, hi, jump)     # a count rounded inside a cluster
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
            lc = bk.search(n_c, lam_lo, lam_hi, fs.RTOL, 1e-24 * st.scale, *a.args())[0]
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
            stc = fs.setup(sub, rpm, "collective", steps)
            _, pc_ = fs.pack_blades(sub, stc, lam_hi)
            nc_hi = fs.count(stc, pc_, lam_hi)[0]
            lo2, hi2, j2, _, _, ev2 = bisect_roots(nc_hi, lam_lo, lam_hi, fs.RTOL, atol,
                                                   stc.cm.tree, stc.hubs, stc.wz, stc.wc, *pc_)
            lo2, hi2, j2 = fs.merge_noisy_brackets(lo2, hi2, j2)
            evals += int(ev2)
            lc2 = 0.5 * (lo2 + hi2)
            lc2[np.abs(lc2) <= floor] = 0.0
            coupled = np.repeat(lc2, j2)
        else:
            t = st.cm.tree
            D, T = fs.tree_matrix(t, t.k_ground, t.k_par, [])
            Mt = T.T @ np.diag(st.cm.tree.inertia) @ T
            coupled = np.sort(np.linalg.eigvals(np.linalg.solve(Mt, D)).real)
            coupled[np.abs(coupled) <= floor] = 0.0
    return dict(st=st, arrs=arrs, radius=radius, lams=lams, jump=jump, clamped=clamped,
                coupled=coupled, evals=evals, lam_hi=lam_hi, scale=st.scale, floor=floor)


def damped_flexible_modes(model, rpm, count, fmax, representation, steps):
    """(s [modes], shapes [modes, labels], rigid [modes], labels, diagnostics) of a damped
    model with flexible blades, unsorted (module docstring)."""
    k = _kernels()
    st0 = fs.setup(undamped(model), rpm, representation, steps)
    n_tree = (int(np.count_nonzero(st0.cm.tree.kind != GEAR)) if len(st0.cm.tree.kind) else 0)
    if count is not None:
        want = int(count)
    else:
        want = n_tree + fs.DEFAULT_LAG_MODES * sum(st0.ncoord)
    fs.check_mode_count(want)
    sk = _skeleton(model, rpm, representation, steps, want, fmax)
    st, arrs, radius = sk["st"], sk["arrs"], sk["radius"]
    _check_slow_roots(model, math.sqrt(sk["scale"]), st.omega0)
    bare = dataclasses.replace(model, rotors=(), symmetry=())
    cm = _compile(bare, 0.0, None)          # the drive train WITH its dampers
    groups = _groups(model, st, representation)
    data = _data(cm, groups, arrs, st.omega0)
    scale = math.sqrt(sk["scale"])
    inside = lambda lams: [s for s in starts_of(lams) if abs(s) < radius]  # noqa
    outside = lambda lams: [s for s in starts_of(lams) if abs(s) >= radius]  # noqa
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
        kept, rec = solve_function(k, data, -1, n_zero, starts, beyond, radius, scale)
        found_roots += [(-1, r) for r in kept]
        records.append(rec)
    for g, gr in enumerate(groups):
        if gr.separate == 0:
            continue
        lams = list(sk["clamped"][gr.rotor])
        kept, rec = solve_function(k, data, g, 0, inside(lams), outside(lams), radius, scale)
        rec["separate_multiplicity"] = gr.separate
        found_roots += [(g, r) for r in kept]
        records.append(rec)
    real, real_diag = real_roots(model, cm, groups, data, arrs, radius, representation, scale)
    for _, r in real:
        r["winding"] = r["jump"]                 # count jump of the real-axis inertia
    found_roots += real
    real_ok = (real_diag["count_at_end"] == real_diag["expected_count_at_end"]
               and all(r["jump"] == 1 for _, r in real))
    # shapes
    names, _, offsets = fs.labels(model, cm, representation)
    s_all, vecs_all, rigid_all = [], [], []
    if cm.n_rigid:
        rb = rigid_body_shape(bare)
        s_all.append(0j)
        vecs_all.append(np.array([rb.get(n, 0.0) for n in names], dtype=complex))
        rigid_all.append(True)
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
        s_all += [s] * len(vecs)
        vecs_all += vecs
        rigid_all += [False] * len(vecs)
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
    top = abs(real_diag["searched"][0])
    short = real_diag["expected_count_at_end"] - real_diag["count_at_end"]
    if (not ok and all(r["certificate_ok"] for r in records)
            and all(r["jump"] == 1 for _, r in real) and short > 0
            and real_diag.get("truncated_at_step_limit") and top >= UNRESOLVED_FLOOR * scale):
        real_diag["unresolved_real_roots_beyond"] = {"roots": int(short), "abs_s": float(top)}
        ok = True                       # certified for |s| below the steps' limit (see above)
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
    shapes = np.array(vecs_all, complex).reshape(len(vecs_all), len(names))
    return np.array(s_all, complex), shapes, np.array(rigid_all, bool), names, diag


def _certificate_failure(model, diag):
    """The refusal message of a failed certificate: the checks that failed, the dampers."""
    failed = []
    for rec in diag["functions"]:
        bad = [text for k, text in (("aberth_converged", "Aberth not converged"),
                                    ("contour_sampling_ok", "contour phase unresolved"),
                                    ("roots_inside", "an approximation left the contour"),
                                    ("conjugate_pairs_ok", "conjugate pairs unbalanced"))
               if not rec.get(k, True)]
        if rec["winding_total"] != rec["contour_winding"]:
            bad.append(f"{rec['winding_total']} of the {rec['contour_winding']} roots inside "
                       "the contour found")
        z = rec["roots_at_zero"]
        if z["winding"] != z["expected"]:
            bad.append(f"{z['winding']} roots at s = 0, expected {z['expected']}")
        if bad:
            failed.append(f"{rec['function']} function: {', '.join(bad)}")
    ra = diag["real_axis"]
    if ra["count_at_end"] != ra["expected_count_at_end"]:
        limit = " (the blade steps' limit)" if ra.get("truncated_at_step_limit") else ""
        failed.append(f"real axis: {ra['count_at_end'] - ra['expected_count_at_end']} real "
                      f"root(s) beyond s = {ra['searched'][0]:.3g} 1/s{limit}")
    dampers = ([f"shaft '{x.id}' damping {x.damping:g}" for x in model.shafts if x.damping]
               + [f"disk '{d.id}' damping {d.damping:g}" for d in model.disks if d.damping]
               + [f"rotor '{r.id}' lag_damper {max(r.lag_damper):g}" for r in model.rotors
                  if r.root == "hinged" and max(r.lag_damper) > 0])
    return ("damped flexible-blade TMM: the certificate failed (" + "; ".join(failed or
            ["see diagnostics"]) + "), so the roots are not all resolved; dampers: "
            + (", ".join(dampers) or "none") + ". Use --blades rigid (the lumped damped TMM "
            "solves dampers up to 1e30) or smaller dampers")


def _check_slow_roots(model, scale, omega):
    """Refuse a hinged root damper whose slow root k / c (1/s) is below SLOW_ROOT_FLOOR x
    scale (rad/s, the blades' frequency scale): the root is not resolved next to s = 0.
    k (N m/rad) is the hinge's lag stiffness: the spring plus the centrifugal term
    omega^2 e S_xi (omega rad/s, e the hinge offset, S_xi the blade's first moment, eq. 34);
    k = 0 is the exact hinge mechanism at s = 0 (counted, not a slow root)."""
    for r in model.rotors:
        if r.root != "hinged":
            continue
        stiffness = r.lag_spring + omega * omega * r.root_radius * rigid_blade(r).S_xi
        if stiffness == 0.0:
            continue
        for i, c in enumerate(r.lag_damper):
            if c > 0.0 and stiffness / c < SLOW_ROOT_FLOOR * scale:
                which = f" (blade {i + 1})" if len(set(r.lag_damper)) > 1 else ""
                raise RotortrainError(
                    f"rotor '{r.id}': field 'lag_damper'{which}: {c:g} N m s/rad locks the hinge "
                    f"(slow root -k/c = {-stiffness / c:.3g} 1/s with the hinge's lag "
                    f"stiffness k = {stiffness:.3g} N m/rad, below "
                    f"{SLOW_ROOT_FLOOR:g} x the blades' frequency scale {scale:.3g} rad/s, "
                    "which the damped flexible-blade TMM does not resolve next to s = 0); use "
                    "--blades rigid (solved for any damper) or a smaller lag_damper")


def _coupled_shapes(k, model, cm, groups, data, arrs, s, mult, names, offsets, representation):
    """mult independent shapes of a root s of F_c, and the relative residual of D(s) q."""
    zs, forced = [], []
    gargs = (data[2], data[6], data[7], data[8]) + tuple(data[9:])
    for g, gr in enumerate(groups):
        z, sh = k.forced_shape(s, g, *gargs)
        zs.append(z - data[5][g])
        forced.append(sh[arrs[gr.rotor].segment_end_step, 0])
    t, dp = cm.tree, cm.damping
    D, T = fs.tree_matrix(t, (t.k_ground + s * dp.c_ground + s * s * t.inertia
                              + s * dp.c_disk).astype(complex), t.k_par + s * dp.c_par,
                          [(gr.hub, gr.weight * zs[g]) for g, gr in enumerate(groups)
                           if gr.hub >= 0])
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
        x[cm.disk_of[cm.real]] = ang[cm.real]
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
    """ModalResult of a damped model with flexible blades; refused (RotortrainError naming
    the failed checks and the model's dampers) when the certificate fails."""
    s, shapes, rigid, names, diag = damped_flexible_modes(model, rpm, count, fmax,
                                                          representation, steps)
    if not diag["certificate_ok"]:
        raise RotortrainError(_certificate_failure(model, diag))
    diag["modes_total"] = len(s)
    diag["rotor"] = representation
    return fs.build_result(model, rpm, s, shapes, rigid, names, count, fmax, diag, damped=True)


# ---------------------------------------------------------------------------------------
# real roots on the negative real axis beyond the contour (damper-dominated modes)
# ---------------------------------------------------------------------------------------
