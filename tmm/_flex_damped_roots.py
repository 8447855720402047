"""Root finding of the damped flexible-blade TMM (:mod:`rotortrain.tmm.flexible_damped`):
the certified roots of one characteristic function inside the contour |s| = R (argument
principle for the count, Ehrlich-Aberth for the roots, a small circle per root for its
multiplicity) and the real roots beyond it (exact inertia count of the real symmetric
D(-sigma) on a geometric grid, bisection, Newton). Kernels:
:mod:`rotortrain.tmm._flex_damped_kernels` (F, arg F, Aberth, Newton) and
:func:`rotortrain.tmm._flex_kernels.flex_count` (the real-axis count).
"""
from __future__ import annotations

import math

import numpy as np

from rotortrain.common import RotortrainError

MAX_SWEEPS = 200
HREL = 1e-8             # forward-difference step of F'/F, relative to |s|
ARC_POINTS = 64         # initial sub-arcs of the upper half contour
ARC_DEPTH = 14          # halvings allowed per sub-arc
ROOT_POINTS = 16        # initial sub-arcs of a root's small circle
RESTARTS = 4            # Aberth restarts of approximations that left the contour
_TWO_PI = 2.0 * math.pi


def starts_of(lams):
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


def fit_starts(starts, n_app, beyond, radius):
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


def solve_function(k, data, which, n_zero, starts, beyond, radius, scale):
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
    app = fit_starts(starts, n_app, beyond, radius)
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


def real_roots(model, cm, groups, data, arrs, radius, representation, scale):
    """Real roots s = -sigma, sigma in [radius, S], by the exact inertia count of the real
    symmetric D(-sigma) = K + sigma^2 M - sigma C (tree pivots + clamped-blade counts of
    :func:`rotortrain.tmm._flex_kernels.flex_count`, J0 = 0 as lam + Omega^2 < 0 there),
    on a geometric grid, each jump bisected; then Newton on the function that changes sign.
    Returns (roots [(which, record)], diagnostics)."""
    from . import _flex_damped_kernels as k
    from . import _flex_kernels as fk

    tree, damp = cm.tree, cm.damping
    seg, ghub, gw, gz0, gk, gc, groot = data[2:9]
    xa, h, m, ei, pc, om2, order = data[9:]
    wc = np.array([1 if representation == "collective" else len(g.members) for g in groups],
                  np.int64)
    rtips = np.array([arrs[g.rotor].rtip for g in groups], np.float64)
    nf = len(tree.kind)
    work = (np.zeros(nf), np.zeros(len(groups)))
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
