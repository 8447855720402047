"""Diagnostics shared by the TMM drivers (what limits the attainable accuracy)."""
from __future__ import annotations

import numpy as np


def conditioning(cm, omegas):
    """Spread of the data and of the roots: what limits the attainable accuracy."""
    t = cm.tree
    k = np.concatenate([t.k_par[t.kind == 1], t.k_ground[t.k_ground > 0]])
    om = np.sort(np.asarray(omegas, dtype=float))
    gaps = np.diff(om) / om[1:] if len(om) > 1 else np.array([])
    gaps = gaps[gaps > 0]
    return {
        "stiffness_ratio": float(k.max() / k.min()) if k.size else 1.0,
        "inertia_ratio": float(t.inertia.max() / t.inertia.min()) if t.inertia.size else 1.0,
        "frequency_ratio": float(om[-1] / om[0]) if len(om) and om[0] > 0 else 1.0,
        "min_relative_gap": float(gaps.min()) if gaps.size else None,
    }
