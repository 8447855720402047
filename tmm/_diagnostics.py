"""Diagnostics shared by the TMM drivers (what limits the attainable accuracy)."""
from __future__ import annotations

import numpy as np


def static_conditioning(cm):
    """The model part of ``conditioning``: stiffness and inertia ratios of the stations."""
    t = cm.tree
    k = np.concatenate([t.k_par[t.kind == 1], t.k_ground[t.k_ground > 0]])
    return {
        "stiffness_ratio": float(k.max() / k.min()) if k.size else 1.0,
        "inertia_ratio": float(t.inertia.max() / t.inertia.min()) if t.inertia.size else 1.0,
    }


def conditioning(cm, omegas, static=None):
    """Spread of the data and of the roots: what limits the attainable accuracy.

    static: ``static_conditioning(cm)`` when the caller keeps it (it depends on the model
    only)."""
    out = dict(static_conditioning(cm) if static is None else static)
    om = sorted(float(w) for w in np.asarray(omegas, dtype=float).reshape(-1))
    gaps = [(b - a) / b for a, b in zip(om, om[1:]) if b - a > 0]
    out["frequency_ratio"] = float(om[-1] / om[0]) if om and om[0] > 0 else 1.0
    out["min_relative_gap"] = min(gaps) if gaps else None
    return out
