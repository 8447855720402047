"""The shared layer of the TMM mode drivers (``tmm.modes`` and ``tmm.distributed``): the one
undamped kernel entry (``run_undamped``), the per-model plan (shaft arrays, exact
zero-frequency rows, static conditioning), the row collector (``Rows``) and the
ModalResult built from it (``modal_result``). No driver calls another driver's private
function: both import from here.
"""
from __future__ import annotations

import numpy as np

from rotortrain.common import ModalResult, rigid_body_shape
from rotortrain.common.results import MAX_SHAPE_ENTRIES, check_listing, linf_normalise

from . import _coldstart
from ._diagnostics import static_conditioning

RTOL_BISECT = 1e-13     # count bisection stops at this relative width (pole on a zero, m > 1)
BIG = 1 << 62           # "no count"


def n_zero_modes(cm):
    """Zero-frequency entries: the rigid rotation and every blade without stiffness."""
    return cm.n_rigid + len(cm.free_blades)


def run_undamped(model, cm, want, cap, keep_max, fmax, *also):
    """``_undamped_kernels.undamped_result``, the one entry of every undamped tree solve:
    (x, torque, omega, table, stats, residual, total, refused, station vectors); ``also``:
    the other entries of the caller's path, named in the cold-start notice."""
    from . import _undamped_kernels as _kernels
    _coldstart.notice(_kernels.undamped_result, *also)

    plan = plan_of(model, cm)
    ids, k, c, ends = plan.shafts
    out = _kernels.undamped_result(
        cm.ints, cm.flts, cm.n_dof, n_zero_modes(cm), cm.omega_lo, cm.omega_hi, cap, want,
        RTOL_BISECT, plan.lead, cm.n_rigid, cm.disk_of, len(cm.names), ends, k, keep_max,
        -1.0 if fmax is None else float(fmax), MAX_SHAPE_ENTRIES)
    if out[7]:
        check_listing(out[7], len(cm.names), "tmm.modes")
    return out


class Rows:
    """Unsorted eigen-solutions collected as arrays (s, shapes over cm.names, flags)."""

    def __init__(self, cm, size, dtype):
        self.s = np.zeros(size, complex)
        self.x = np.zeros((size, len(cm.names)), dtype)
        self.rigid = np.zeros(size, bool)
        self.damped = np.zeros(size, bool)
        self.n = 0

    def add(self, s, x, damped, rigid=False):
        i = self.n
        self.s[i], self.x[i], self.damped[i], self.rigid[i] = s, x, damped, rigid
        self.n = i + 1

    def stations(self, cm, s, vec, damped):
        """Rows for the kernel's station vectors vec[:, k] at roots s[k] (disks at rest 0)."""
        k = len(s)
        i = self.n
        self.s[i:i + k] = s
        vec = vec[cm.real] if len(cm.real) < len(cm.disk_of) else vec     # (mesh stations)
        self.x[i:i + k][:, cm.disk_of[cm.real]] = vec.T if self.x.dtype == complex else vec.T.real
        self.damped[i:i + k] = damped
        self.n = i + k


def modal_result(model, cm, rpm, rows, count, fmax, diagnostics):
    """The ModalResult of the collected rows (sorted, selected, normalised, torques)."""
    n = rows.n
    ids, k, c, ends = shaft_arrays(model, cm)
    out = ModalResult.from_arrays(model.name, "tmm", float(rpm) + 0.0, rows.s[:n], rows.x[:n],
                                  cm.names, ids, k, c, ends, rigid_body=rows.rigid[:n],
                                  damped=rows.damped[:n], count=count, fmax=fmax,
                                  diagnostics=diagnostics, no_damping=not model.damped)
    if out.rigid_body.any():
        out.shaft_torques[out.rigid_body] = 0.0
    return out


_SHAFTS: dict = {}


def shaft_arrays(model, cm):
    """(ids, stiffness, damping, ends [h, 2] columns of cm.names) of the model's shafts."""
    key = id(cm)
    hit = _SHAFTS.get(key)
    if hit is not None and hit[0] is cm:
        return hit[1]
    col = {nm: i for i, nm in enumerate(cm.names)}
    sh = model.shafts
    val = (tuple(x.id for x in sh), np.array([x.stiffness for x in sh], float),
           np.array([x.damping for x in sh], float),
           np.array([[col[x.between[0]], col[x.between[1]]] for x in sh], int).reshape(-1, 2))
    if len(_SHAFTS) > 256:
        _SHAFTS.clear()
    _SHAFTS[key] = (cm, val)
    return val


def rigid_row(model, cm, rows, damped):
    """The rigid-body entry (s = 0 exactly) of a free model, with the shape of
    ``rigid_body_shape`` (L-inf normalised)."""
    if cm.n_rigid:
        rb = rigid_body_shape(model)
        x = linf_normalise(np.array([rb.get(n, 0.0) for n in cm.names], dtype=float))
        rows.add(0j, x, damped, rigid=True)


class Plan:
    """What a solve of one compiled model maps back with (built once per model, speed and
    representation): the shaft arrays, the exact zero-frequency rows, the static conditioning."""

    __slots__ = ("cm", "shafts", "lead", "n_lead", "cond")

    def __init__(self, model, cm):
        self.cm = cm
        self.shafts = shaft_arrays(model, cm)
        n_lead = cm.n_rigid + len(cm.free_blades)
        lead = np.zeros((n_lead, len(cm.names)))
        if cm.n_rigid:
            rb = rigid_body_shape(model)
            lead[0] = linf_normalise(np.array([rb.get(n, 0.0) for n in cm.names], dtype=float))
        for q, i in enumerate(cm.free_blades):   # a blade without stiffness: free lag at s = 0
            lead[cm.n_rigid + q, cm.disk_of[i]] = 1.0
        self.lead, self.n_lead = lead, n_lead
        self.cond = static_conditioning(cm)


_PLANS: dict = {}


def plan_of(model, cm):
    hit = _PLANS.get(id(cm))
    if hit is not None and hit.cm is cm:
        return hit
    if len(_PLANS) > 256:
        _PLANS.clear()
    plan = _PLANS[id(cm)] = Plan(model, cm)
    return plan


def cyclic_rows(cm, cyc_out, rows):
    """Rows and certificate of the 'mbc' cyclic pairs (hub and drive train at rest)."""
    s, row, xs, wind, radius, res, stats = cyc_out
    for z, j, x in zip(s, row, xs):
        vec = np.zeros(len(cm.names), dtype=complex)
        vec[int(cm.cyclic[j, 5])] = 1.0
        vec[int(cm.cyclic[j, 6])] = x
        rows.add(complex(z), vec, True)
    roots = [{"s": [float(z.real), float(z.imag)], "pair": cm.names[int(cm.cyclic[j, 5])],
              "winding": int(w), "radius": float(r), "relative_residual": float(e)}
             for z, j, w, r, e in zip(s, row, wind, radius, res)]
    pairs = [{"pair": cm.names[int(cm.cyclic[j, 5])],
              "winding_all_roots": int(stats[j, 0]), "expected": 4,
              "symmetric_count_at_0": int(stats[j, 1]),
              "soft_in_plane": bool(cm.cyclic[j, 2] < cm.cyclic[j, 0] * cm.cyclic[j, 3] ** 2)}
             for j in range(len(cm.cyclic))]
    ok = all(r["winding"] == 1 for r in roots) and all(p["winding_all_roots"] == 4
                                                       for p in pairs)
    return {"method": "rotating-frame blade roots shifted by -+ i k Omega0; winding of the "
                      "pair determinant (mbc matrices) around every root and all four",
            "roots": roots, "pairs": pairs, "certificate_ok": bool(ok),
            "max_relative_residual": float(np.max(res)) if len(res) else 0.0}
