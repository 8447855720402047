"""Diagnostics shared by the TMM drivers (what limits the attainable accuracy)."""
from __future__ import annotations

import numpy as np


def static_conditioning(cm):
    """The model part of ``conditioning``: stiffness and inertia ratios of the stations."""
    t = cm.tree
    k = np.concatenate([t.k_par[(t.kind == 1) | (t.kind >= 5)], t.k_ground[t.k_ground > 0]])
    j = t.inertia
    if cm.distributed:      # shafts with inertia (kinds 5, 6): half on each end, as a guess
        from ._shape_kernels import station_weights

        j = station_weights(t)[t.kind != 6]
    return {
        "stiffness_ratio": float(k.max() / k.min()) if k.size else 1.0,
        "inertia_ratio": (float(j.max() / j[j > 0].min())   # (mesh stations have none)
                          if j.size else 1.0),
    }


def conditioning(cm, omegas, static=None):
    """Spread of the data and of the roots: what limits the attainable accuracy.

    static: ``static_conditioning(cm)`` when the caller keeps it (it depends on the model
    only)."""
    out = dict(static_conditioning(cm) if static is None else static)
    om = sorted(np.asarray(omegas, dtype=float).reshape(-1).tolist())
    gaps = [(b - a) / b for a, b in zip(om, om[1:]) if b - a > 0]
    out["frequency_ratio"] = float(om[-1] / om[0]) if om and om[0] > 0 else 1.0
    out["min_relative_gap"] = min(gaps) if gaps else None
    return out


def certificate_failures(diag) -> list:
    """What failed in a result's certificate (``diagnostics``), one phrase each; [] if it
    holds. Reads the undamped search's per-root counts, the damped winding numbers, the
    degree and zero-root windings, the cyclic pairs and the flexible counts at the bounds."""
    out = []
    for r in diag.get("roots", ()):
        if "expected" in r and r.get("expected") != r.get("found"):
            out.append(f"the count jumps by {r['expected']} at the root "
                       f"{r.get('frequency_hz', float('nan')):.12g} Hz found with "
                       f"multiplicity {r['found']}")
    for r in diag.get("winding_certificate", ()):
        if r["winding"] != r["multiplicity"]:
            out.append(f"winding {r['winding']} around the root s = {r['s'][0]:.6g} "
                       f"{r['s'][1]:+.6g}i of multiplicity {r['multiplicity']}")
    deg = diag.get("degree")
    if deg and deg["expected"] != deg["winding_total"]:
        out.append(f"{deg['winding_total']} roots inside the contour, {deg['expected']} "
                   "expected")
    zero = diag.get("roots_at_zero")
    if zero and zero["expected"] != zero["winding"]:
        out.append(f"{zero['winding']} roots at s = 0, {zero['expected']} expected")
    proj = diag.get("passive_projection")
    if proj and proj["beyond_round_off"]:
        out.append(f"{proj['beyond_round_off']} root(s) of a passive model with Re s > 0 "
                   f"beyond round-off (up to {proj['max_re_s_over_abs_s']:.2g} |s|)")
    if diag.get("conjugate_pairs_ok") is False:
        out.append("the roots are not in conjugate pairs")
    cyc = diag.get("cyclic_pairs")
    if cyc and not cyc.get("certificate_ok", True):
        out.append("the certificate of the 'mbc' cyclic pairs (argument principle)")
    if not out and "lam_bounds" in diag:         # flexible blades
        out.append(f"the count {diag.get('count_at_upper_bound')} at lam = "
                   f"{diag['lam_bounds'][1]:.6g} rad^2/s^2 against the roots bracketed "
                   f"(count {diag.get('count_at_lower_bound')} at the lower bound)")
    if not out:
        rng = diag.get("search_range_hz")
        out.append("the eigenvalue count over the search range"
                   + (f" [{rng[0]:.6g}, {rng[1]:.6g}] Hz" if rng else "")
                   + " (a root missed or a false one)")
    return out


def check_certificate(diag, what):
    """RotortrainError naming what failed unless ``diag['certificate_ok']`` (a result whose
    certificate fails is never returned as a normal result; ``rotortrain roots`` shows it)."""
    if diag.get("certificate_ok", True):
        return
    from rotortrain.common import RotortrainError

    res = diag.get("max_relative_residual")
    tail = "" if res is None else f"; max relative residual {res:.2g}"
    raise RotortrainError(f"{what} (TMM): the certificate failed: "
                          + "; ".join(certificate_failures(diag)[:3]) + tail
                          + "; no result given (try --count N, a lower --fmax or --solver fem; "
                          "`rotortrain roots` shows the search)")


PASSIVE_RTOL = 1e-9     # a passive tree's Re s > 0 up to this |s| is round-off: set to 0


def passive(cm):
    """True when the tree is passive: every stiffness (shafts, grounded shafts, blade lag
    springs k~) and every damper >= 0 (the inertia matrix is positive definite, checked at
    compile time); then s^2 x^T M x + s x^T C x + x^T K x = 0 gives Re s <= 0 for every root."""
    t, d = cm.tree, cm.damping
    return bool(np.all(t.k_par[t.kind == 1] >= 0) and np.all(t.k_ground >= 0)
                and np.all(d.c_par >= 0) and np.all(d.c_disk >= 0) and np.all(d.c_ground >= 0))


def project_passive(cm, s):
    """The roots s of a passive tree with Re s > 0 set to Re s = 0 (exactly true: a passive
    system has Re s <= 0, and the projection onto that half-plane never moves a root away
    from the true one). Returns (s, how many were moved, the largest Re s / |s| moved, the
    number with Re s > PASSIVE_RTOL |s|: those are not round-off and fail the certificate)."""
    s = np.array(s, complex)
    if not passive(cm):
        return s, 0, 0.0, 0
    pos = s.real > 0
    if not np.any(pos):
        return s, 0, 0.0, 0
    rel = s.real[pos] / np.abs(s[pos])
    s.real[pos] = 0.0
    return s, int(np.sum(pos)), float(rel.max()), int(np.sum(rel > PASSIVE_RTOL))


def clusters(s, rigid, tol):
    """Lists of mode positions whose eigenvalues s (1/s) agree within tol (relative,
    transitively); a rigid-body mode (rigid[i]) is never joined to another."""
    label = list(range(len(s)))
    for i in range(len(s)):
        for j in range(i):
            if abs(s[i] - s[j]) <= tol * max(abs(s[i]), abs(s[j])) and \
                    not rigid[i] and not rigid[j]:
                old, new = label[i], label[j]
                label = [new if x == old else x for x in label]
    groups = {}
    for i, g in enumerate(label):
        groups.setdefault(g, []).append(i)
    return list(groups.values())
