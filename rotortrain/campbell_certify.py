"""The certified Campbell diagram (issue 15 item 2): a mode count at every speed, and every
close approach of two tracked branches labelled *crossing* or *veering*.

Certificate. At every speed of the grid the number of modes the diagram lists below its top
frequency ``top_hz`` (the plot's ``fmax`` when given, else the lowest over the speeds of the
highest tracked frequency, speeds where every tracked mode is at 0 Hz left out, so that below
it the tracked set should be complete at every speed) is compared with an independent count
of the eigenvalues omega^2 < (2 pi top_hz)^2 of
the undamped, symmetric pencil (K, M) at that speed (Sylvester's law of inertia: the number
of negative eigenvalues of K - omega^2 M with M positive definite; the rigid-body modes and a
divergent mode, omega^2 <= 0, are counted, as they are listed with frequency 0):

- ``tmm``: the Sturm / Wittrick-Williams count of the transfer-matrix sweep (negative pivots
  of the Riccati recursion plus the clamped counts J0 of the shafts with inertia and of the
  flexible blades: ``tmm.sweep.frequency_function``, ``tmm._flex_setup.count``); no matrix.
- ``fem``: the inertia of K - omega^2 M of the FEM's own reduced matrices by a symmetric
  indefinite LDL^T (``scipy.linalg.ldl``, Bunch-Kaufman; the negative eigenvalues of the
  1x1 / 2x2 blocks of D).

A speed where a listed mode lies within ``NEAR`` (relative) of top_hz is counted at a top
moved below that mode (the count is ambiguous on an eigenvalue); that speed's top is stated.
Damped models and gyroscopic ones ('mbc' at rpm > 0: Coriolis coupling, complex modes) have
no such count, nor a model the back-end's count refuses (e.g. the TMM's for a shaft with
inertia between two disks at rest, which only tmm.modes handles): those speeds are stated as
not certified, with the reason (a damped TMM solve
is certified by its own argument-principle winding inside ``tmm.modes``, which refuses a
failed root set; that is a check of each solve, not of the diagram's listing).

Approaches. For every pair of tracked elastic branches whose relative gap
|f_k - f_l| / max(f_k, f_l) has an interior local minimum below ``APPROACH`` (or changes
sign: the tracked curves cross), the window [a, b] about the minimum (the nearest grid
points where the gap has grown to ``WIDEN`` x the minimum, at most ``REACH`` points away)
gives two independent indicators:

- MAC: ``mac_kept`` = min(MAC(x_k(a), x_k(b)), MAC(x_l(a), x_l(b))) against ``mac_swapped``
  = max(MAC(x_k(a), x_l(b)), MAC(x_l(a), x_k(b))): a crossing keeps each branch's shape, a
  veering exchanges the shapes between the branches;
- the eigenvalue derivative with speed, df/drpm (Hz per rpm, one-sided differences of the
  tracked frequencies at a and b): a crossing keeps each branch's slope, a veering exchanges
  them.

The label is "crossing" when mac_kept > mac_swapped, else "veering"; ``consistent`` says
whether the slopes agree with it (False: the grid is too coarse about the approach to tell;
refine it there).
"""
from __future__ import annotations

import math

import numpy as np

from rotortrain import backends
from rotortrain.common import RotortrainError

NEAR = 1e-7         # a listed mode this close (relative) to top_hz: counted at a lower top
APPROACH = 0.05     # a local minimum of the relative gap below this: a close approach
WIDEN = 3.0         # the window about an approach: where the gap is WIDEN x its minimum
REACH = 10          # ... at most this many grid points from it
REPEATED = 1e-6     # a pair whose gap stays below this (relative) everywhere: a repeated pair
FAST_APPROACHES = ("not labelled: the frequencies-only fast path (--fast) has no mode shapes "
                   "for the MAC; its near-crossings are listed in the notes (run without "
                   "--fast there for crossing / veering)")


# ---- the count -------------------------------------------------------------------------
def _why_not(model, rpm, representation):
    """Why the count does not apply at this speed (None: it does)."""
    if model.damped:
        return ("damped (element dampers): the modes are complex and the inertia count "
                "of K - w^2 M is of the undamped model")
    if model.rotors and representation == "mbc" and rpm > 0:
        return ("gyroscopic ('mbc' at rpm > 0: Coriolis coupling of the cyclic lag "
                "coordinates): the pencil is not symmetric")
    return None


def negative_inertia(a) -> int:
    """The number of negative eigenvalues of the symmetric matrix ``a`` (Sylvester), from
    its Bunch-Kaufman LDL^T (scipy.linalg.ldl): D's 1x1 and 2x2 blocks."""
    import scipy.linalg

    _, d, _ = scipy.linalg.ldl(np.asarray(a, float), lower=True, hermitian=True)
    n, i, neg = d.shape[0], 0, 0
    while i < n:
        if i + 1 < n and d[i + 1, i] != 0.0:
            neg += int(np.sum(np.linalg.eigvalsh(d[i:i + 2, i:i + 2]) < 0.0))
            i += 2
        else:
            neg += int(d[i, i] < 0.0)
            i += 1
    return neg


def fem_count(model, rpm, omega, rotor=None, blades="rigid", method=None, elements=None,
              shaft_elements=None) -> int:
    """Eigenvalues of the FEM pencil (K, M) below omega^2 (omega rad/s) at rpm (rev/min):
    the negative inertia of K - omega^2 M (its own reduced matrices; shafts with inertia on
    the FEM's mesh of ``shaft_elements``)."""
    from rotortrain.fem import distributed, reduced_matrices
    from rotortrain.fem.modes import DEFAULT_ELEMENTS

    if distributed.has_inertia(model):
        model = distributed.meshed(model, distributed.check_elements(shaft_elements))
    M, _, K = reduced_matrices(model, method=method or "mcs", rpm=rpm, rotor=rotor,
                               blades=blades or "rigid",
                               elements=DEFAULT_ELEMENTS if elements is None else elements)[:3]
    return negative_inertia(K - omega * omega * M)


def tmm_count(model, rpm, omega, rotor=None, blades="rigid", steps=None) -> int:
    """Eigenvalues below omega^2 (omega rad/s) at rpm (rev/min) by the TMM's Sturm /
    Wittrick-Williams count (no matrix)."""
    if blades == "flexible":
        from rotortrain.common.blade import choose_representation
        from rotortrain.tmm import _flex_setup as fs

        st = fs.setup(model, rpm, choose_representation(model, rotor), steps,
                      distributed=True)
        lam = omega * omega
        packed = fs.pack_blades(model, st, lam)[1]
        return fs.count(st, packed, lam)[0]
    from rotortrain.tmm.sweep import frequency_function

    return int(frequency_function(model, np.array([omega]), rpm=rpm, rotor=rotor)[2][0])


def _top_at(f, top):
    """The count's top at one speed, Hz: ``top``, or just below a listed mode that lies
    within NEAR of it (halfway to the next lower listed frequency)."""
    near = np.abs(f - top) <= NEAR * top
    if not np.any(near):
        return top
    below = f[(f < top) & ~near]
    lo = float(np.max(below)) if below.size else 0.0
    return 0.5 * (lo + float(np.min(f[near])))


def certificate(model, sweep, solver, top_hz=None, rotor=None, blades="rigid",
                **options) -> dict:
    """The mode count of a Campbell sweep (see the module docstring): a dict with
    ``method``, ``top_hz``, ``certified`` (every speed countable), ``agree`` (every counted
    speed: counted == listed) and ``points`` [{rpm, top_hz, counted, listed, agree} or
    {rpm, certified: False, reason[, checked]}: ``checked`` (TMM) names the check each solve
    passed instead]."""
    from rotortrain.common.blade import choose_representation

    backend = backends.get(solver)
    f = sweep.frequencies_hz
    if top_hz is None:                  # the speeds whose modes are all at 0 Hz left out
        highest = np.max(f, axis=1) if f.size else np.zeros(0)
        highest = highest[highest > 0.0]
        if highest.size == 0:
            why = "every tracked mode is at 0 Hz: no top frequency to count below"
            return {"method": backend.counting["method"], "top_hz": None, "certified": False,
                    "agree": True, "points": [{"rpm": float(r), "certified": False,
                                               "reason": why} for r in sweep.values]}
        top_hz = float(np.min(highest))
    top_hz = float(top_hz)
    if not (math.isfinite(top_hz) and top_hz > 0.0):
        raise RotortrainError(f"certificate: the top frequency must be a finite number > 0 Hz "
                              f"(got {top_hz!r})")
    rep = choose_representation(model, rotor) if model.rotors else None
    blades = blades or "rigid"
    points = []
    for i, rpm in enumerate(sweep.values):
        rpm = float(rpm)
        why = _why_not(model, rpm, rep)
        if why is not None:
            point = {"rpm": rpm, "certified": False, "reason": why}
            if backend.counting["damped"]:
                point["checked"] = backend.counting["damped"]
            points.append(point)
            continue
        top = _top_at(f[i], top_hz)
        omega = 2.0 * math.pi * top
        try:
            counted = backend.mode_count(model, rpm, omega, rotor, blades, **options)
        except RotortrainError as exc:      # a model the count does not cover: stated
            points.append({"rpm": rpm, "certified": False,
                           "reason": f"the {backend.label} count is not available: {exc}"})
            continue
        listed = int(np.sum(f[i] < top))
        points.append({"rpm": rpm, "top_hz": top, "counted": int(counted), "listed": listed,
                       "agree": int(counted) == listed})
    counted = [p for p in points if p.get("certified", True)]
    return {"method": backend.counting["method"],
            "top_hz": top_hz,
            "certified": len(counted) == len(points),
            "agree": all(p["agree"] for p in counted),
            "points": points}


def certificate_lines(cert) -> list[str]:
    """The certificate in words (the table's and the plot's)."""
    pts = cert["points"]
    counted = [p for p in pts if p.get("certified", True)]
    bad = [p for p in counted if not p["agree"]]
    out = []
    if counted:
        out.append(f"certificate ({cert['method']}): below {cert['top_hz']:.6g} Hz counted "
                   f"= listed at {len(counted) - len(bad)} of {len(counted)} speeds"
                   + ("" if not bad else "; DISAGREE at " + ", ".join(
                       f"{p['rpm']:g} rpm (counted {p['counted']}, listed {p['listed']})"
                       for p in bad[:6]) + (" ..." if len(bad) > 6 else "")))
    skipped = [p for p in pts if not p.get("certified", True)]
    if skipped:
        out.append(f"not certified at {len(skipped)} of {len(pts)} speeds: "
                   f"{skipped[0]['reason']}")
    if isinstance(cert.get("approaches"), str):
        out.append("close approaches " + cert["approaches"])
    return out


# ---- the approaches --------------------------------------------------------------------
def _mac(a, b) -> float:
    den = float(np.vdot(a, a).real * np.vdot(b, b).real)
    return float(abs(np.vdot(a, b)) ** 2 / den) if den > 0 else 0.0


def _window(gap, i0, sign_change):
    """Grid points (a, b) about the approach at i0 (see the module docstring)."""
    n = len(gap)
    g0 = abs(gap[i0])
    if sign_change:                     # the crossing lies between i0 and i0 + 1
        g0 = min(abs(gap[i0]), abs(gap[i0 + 1]))
    a, b = i0, i0 + 1 if sign_change else i0
    while a > 0 and i0 - a < REACH and abs(gap[a]) < WIDEN * max(g0, 1e-300):
        a -= 1
    while b < n - 1 and b - i0 < REACH and abs(gap[b]) < WIDEN * max(g0, 1e-300):
        b += 1
    return a, b


def _slope(x, f, i, toward):
    """df/dx at grid point i, one-sided away from the approach (toward = +1: use i, i - 1)."""
    j = i - 1 if toward > 0 else i + 1
    if j < 0 or j >= len(x):
        j = i + 1 if toward > 0 else i - 1
    return float((f[i] - f[j]) / (x[i] - x[j]))


def approaches(sweep, rigid=None) -> list[dict]:
    """Every close approach of two tracked elastic branches, labelled (module docstring):
    [{modes: [k, l] (1-based), rpm, frequency_hz, gap_hz, relative_gap, label, mac_kept,
    mac_swapped, slopes_hz_per_rpm {k: [at a, at b], l: ...}, slopes, consistent,
    window_rpm}], sorted by rpm."""
    x = np.asarray(sweep.values, float)
    f = sweep.frequencies_hz
    shapes = sweep.shapes
    rigid = sweep.rigid if rigid is None else rigid
    elastic = [k for k in range(f.shape[1]) if not rigid[k]]
    out = []
    if len(x) < 3 or shapes.shape[2] == 0:
        return out
    for ia, k in enumerate(elastic):
        for l in elastic[ia + 1:]:
            d = f[:, l] - f[:, k]
            scale = np.maximum(np.maximum(np.abs(f[:, k]), np.abs(f[:, l])), 1e-300)
            rel = d / scale
            if np.max(np.abs(rel)) < REPEATED:
                continue                         # a repeated pair at every speed
            found = set()
            for i in np.flatnonzero(np.sign(rel[:-1]) * np.sign(rel[1:]) < 0):
                found.add((int(i), True))
            r = np.abs(rel)
            for i in range(1, len(x) - 1):
                if r[i] < APPROACH and r[i] <= r[i - 1] and r[i] < r[i + 1] and \
                        not any(abs(i - j) <= 1 for j, _ in found):
                    found.add((i, False))
            for i0, crossed in sorted(found):
                a, b = _window(rel, i0, crossed)
                kept = min(_mac(shapes[a, k], shapes[b, k]), _mac(shapes[a, l], shapes[b, l]))
                swapped = max(_mac(shapes[a, k], shapes[b, l]), _mac(shapes[a, l], shapes[b, k]))
                sk = (_slope(x, f[:, k], a, +1), _slope(x, f[:, k], b, -1))
                sl = (_slope(x, f[:, l], a, +1), _slope(x, f[:, l], b, -1))
                kept_slopes = abs(sk[1] - sk[0]) + abs(sl[1] - sl[0])
                swapped_slopes = abs(sk[1] - sl[0]) + abs(sl[1] - sk[0])
                label = "crossing" if kept > swapped else "veering"
                slopes = "kept" if kept_slopes <= swapped_slopes else "exchanged"
                j = i0 + 1 if crossed and r[i0 + 1] < r[i0] else i0
                out.append({"modes": [k + 1, l + 1], "rpm": float(x[j]),
                            "frequency_hz": float(0.5 * (f[j, k] + f[j, l])),
                            "gap_hz": float(abs(d[j])), "relative_gap": float(r[j]),
                            "label": label, "mac_kept": kept, "mac_swapped": swapped,
                            "slopes_hz_per_rpm": {str(k + 1): list(sk), str(l + 1): list(sl)},
                            "slopes": slopes,
                            "consistent": (slopes == "kept") == (label == "crossing"),
                            "window_rpm": [float(x[a]), float(x[b])]})
    out.sort(key=lambda e: (e["rpm"], e["modes"]))
    return out


def approach_lines(found) -> list[str]:
    """The approaches in words."""
    return [f"{e['label']}: modes {e['modes'][0]} and {e['modes'][1]} at {e['rpm']:g} rpm, "
            f"{e['frequency_hz']:.4f} Hz (gap {e['gap_hz']:.3g} Hz; MAC kept "
            f"{e['mac_kept']:.3f} / swapped {e['mac_swapped']:.3f}; slopes {e['slopes']}"
            + ("" if e["consistent"] else ": the indicators disagree, refine the grid there")
            + ")" for e in found]
