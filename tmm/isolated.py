"""TMM modes of a shaft with inertia between two disks at rest (``Compiled.isolated``).

Such a shaft hangs alone, clamped at both ends: no station of the tree carries it. Its modes
are the wave shaft's own clamped-member modes, the zeros of the off-diagonal entry
sig(u) / kappa = sin(beta) / (kappa beta) of its field transfer (``_wave_kernels``), i.e.
beta = n pi (n = 1, 2, ...; u = beta^2 = omega^2 J / k), the poles the Wittrick-Williams
J0 term counts for every shaft with inertia: omega_n = n pi sqrt(k / J) (rad/s; k = GJ/L
N m/rad, J the shaft's total polar inertia kg m^2). Each is one entry with the shape 0 on
every disk (the motion theta(x) = sin(n pi x / L) is inside the shaft) and the internal torque
at the first end of ``between`` k L theta'(0) = n pi k (N m, the interior scaled to a largest
angle of 1, positive from the first end, as the FEM's mesh reports it); every other shaft
carries none. The rest of the model (the tree) is solved as without the shaft and the two
listings are merged in frequency order (count / fmax / the nominal size as for shafts with
inertia: ``_compile.DISTRIBUTED_MODES`` per isolated shaft). A damped isolated shaft is
refused (its real roots accumulate at s = -k/c, as in ``distributed.accumulation_point``).
"""
from __future__ import annotations

import math

import numpy as np

from rotortrain.common import ModalResult, RotortrainError
from rotortrain.common.results import select_order

from ._compile import DISTRIBUTED_MODES


def roots(shaft, count=None, fmax=None):
    """omega_n = n pi sqrt(k / J) (rad/s) of one isolated shaft: the first ``count``, those
    <= 2 pi fmax, or the first ``DISTRIBUTED_MODES``; bounded by ``distributed.MAX_ROOTS``."""
    from .distributed import MAX_ROOTS

    w1 = math.pi * math.sqrt(shaft.stiffness / shaft.inertia)
    if count is not None:
        n = int(count)
    elif fmax is not None:
        n = int(math.floor(2.0 * math.pi * float(fmax) * (1.0 + 1e-12) / w1)) \
            if math.isfinite(fmax) else MAX_ROOTS + 1
    else:
        n = DISTRIBUTED_MODES
    if n > MAX_ROOTS:
        raise RotortrainError(
            f"shaft '{shaft.id}': field 'inertia': the request asks for {n} of its clamped "
            f"modes (a shaft with inertia between two disks at rest); the TMM lists at most "
            f"{MAX_ROOTS} (give a lower count or fmax)")
    return w1 * np.arange(1, n + 1, dtype=float)


def with_isolated(model, cm, rpm, count, fmax, tree_solve):
    """The listing of ``model`` with its isolated shafts: tree_solve(cm, count) -> the
    ModalResult of the rest (a valid model always has a free disk or a rotor), merged with every
    isolated shaft's clamped modes (``roots``) in frequency order and selected by count /
    fmax."""
    shafts = [model.shafts[h] for h in cm.isolated]
    for s in shafts:
        if s.damping > 0:
            raise RotortrainError(
                f"shaft '{s.id}': field 'damping': a damped shaft with inertia between two "
                "disks at rest is not available in the TMM (its real roots accumulate at "
                "s = -k/c; use --solver fem)")
    rest = cm._replace(isolated=())
    tree = tree_solve(rest, count)
    cols = {h: i for i, h in enumerate(tree.shafts)}
    omega, torque, record = [], [], []
    for s in shafts:
        w = roots(s, count, fmax)
        t = np.zeros((len(w), len(tree.shafts)))
        t[:, cols[s.id]] = math.pi * s.stiffness * np.arange(1, len(w) + 1)
        omega.append(w)
        torque.append(t)
        record.append({"shaft": s.id, "entries": int(len(w)),
                       "omega_1": float(w[0]) if len(w) else math.pi * math.sqrt(
                           s.stiffness / s.inertia)})
    omega = np.concatenate(omega)
    complex_rows = np.iscomplexobj(tree.shapes)
    dtype = complex if complex_rows else float
    s = np.concatenate([tree.s, 1j * omega])
    shapes = np.concatenate([tree.shapes, np.zeros((len(omega), len(cm.names)), dtype)])
    torques = np.concatenate([tree.shaft_torques, np.concatenate(torque).astype(dtype)])
    rigid = np.concatenate([tree.rigid_body, np.zeros(len(omega), bool)])
    damped = np.concatenate([tree.damped, np.zeros(len(omega), bool)])
    keep = select_order(s, count, fmax)
    diag = dict(tree.diagnostics)
    diag["clamped_shafts"] = record
    diag["clamped_shafts_note"] = (
        "shafts with inertia between two disks at rest: their own clamped modes omega_n = "
        "n pi sqrt(k/J) (beta = n pi), shape 0 on every disk, torque n pi k at the first end")
    out = ModalResult(model.name, "tmm", tree.rpm, diagnostics=diag, s=s[keep],
                      shapes=shapes[keep], coordinates=tree.coordinates,
                      shaft_torques=torques[keep], shafts=tree.shafts, rigid_body=rigid[keep],
                      damped=damped[keep])
    return out

