"""TMM modes of models with shafts with inertia (``[[shaft]] inertia``): the listing's size
and the shaft torques (the kernels: ``_wave_kernels`` and the DSHAFT / DGROUND cases of the
tree, shape and count layers).

The spectrum of a distributed shaft is infinite: with neither count nor fmax the listing is
the drive train's modes (one per degree of freedom of the disks) plus
``_compile.DISTRIBUTED_MODES`` per shaft with inertia. The shaft torque reported for a shaft
with inertia is the torque at the first end of ``between`` (N m, the internal torque
k L dtheta/dx of the wave solution there, positive as k (theta_2 - theta_1) for a massless
shaft); the FEM reports the same quantity.
"""
from __future__ import annotations

import numpy as np

from rotortrain.common import RotortrainError
from rotortrain.common.results import check_listing

from ._compile import BLADE, DGROUND, DSHAFT, GEAR, SHAFT
from ._wave_kernels import csig_complex


def undamped_plan(model, cm, count, fmax):
    """(cm with n_dof sized for the request, want) for an undamped model with shafts with
    inertia; a damped one is refused (not available in the TMM yet)."""
    if cm.damped:
        first = next(s for s in model.shafts if s.inertia > 0)
        raise RotortrainError(
            f"shaft '{first.id}': field 'inertia': damped or gyroscopic models with shafts "
            "with inertia are not available in the TMM back-end yet (use --solver fem)")
    n_dof = cm.n_dof
    if count is not None:
        want = int(count)
        n_dof = max(n_dof, want)
    elif fmax is not None:
        from ._tree_kernels import count_real

        lam = (2.0 * np.pi * float(fmax) * (1.0 + 1e-12)) ** 2
        below = count_real(cm.tree, min(lam, 1e300), np.zeros(len(cm.tree.kind)),
                           np.zeros(len(cm.tree.tops)))[0] + cm.n_rigid
        n_dof = max(n_dof, int(below) + 1)
        want = n_dof
    else:
        want = n_dof
    if fmax is None:
        check_listing(want, len(cm.names), "tmm.modes")
    return cm._replace(n_dof=n_dof), want


def _field(k, c, J, s):
    """(kappa, c(u), sig(u), kappa u) at s for a shaft (``_wave_kernels``)."""
    kap = k + s * c
    ku = -s * s * J
    cu, _c1, _c2, sg, _s1, _s2 = csig_complex(complex(ku / kap))
    return kap, cu, sg, ku


def end_torques(cm, s, x, torque, n_skip=0):
    """Overwrite torque[r, h] (N m) of every shaft with inertia by the torque at the first end
    of its ``between`` for the rows r >= n_skip of x [m, names] at the roots s [m].

    Pole-free: a leaf-first pass forms rho_i = (the station's own impedance) theta_i + what
    its child links exert on it, rho_i = -(what its parent link exerts); a shaft with
    inertia from the parent p to the station i passes s^2 J sig theta_i + c rho_i to p (the
    transfer matrix [[c, sig / kappa], [-kappa u sig, c]], entire in u), and its first-end
    torque is -s^2 J sig theta_i - c rho_i (first end p) or rho_i (first end i). A shaft to a
    disk at rest: kappa theta_p / sig (that disk first) or -kappa c theta_p / sig (at a
    clamped-clamped frequency of that shaft, sig = 0, this is the limit of a mode at rest
    there)."""
    t, dp = cm.tree, cm.damping
    X = x[:, cm.disk_of].astype(complex)
    nf = len(t.kind)
    for r in range(n_skip, x.shape[0]):
        sr = complex(s[r])
        th = X[r]
        rho = (t.k_ground + sr * dp.c_ground + sr * sr * t.inertia + sr * dp.c_disk) * th
        first = {}
        for i in range(nf - 1, -1, -1):
            kd, p = t.kind[i], t.parent[i]
            if kd == GEAR:
                rho[p] += t.n_par[i] * rho[i]
            elif kd == SHAFT:
                rho[p] += (t.k_par[i] + sr * dp.c_par[i]) * (th[p] - th[i])
            elif kd == BLADE:
                rho[p] += -sr * sr * t.m_par[i] * th[i]
            elif kd == DSHAFT:
                kap, cu, sg, ku = _field(t.k_par[i], dp.c_par[i], t.m_par[i], sr)
                rho[p] += -ku * sg * th[i] + cu * rho[i]
                first[i] = (ku * sg * th[i] - cu * rho[i], rho[i])
            elif kd == DGROUND:
                kap, cu, sg, ku = _field(t.k_par[i], dp.c_par[i], t.m_par[i], sr)
                sg = sg if sg != 0 else 1e-300
                rho[p] += kap * cu / sg * th[p]
                first[i] = (-kap * cu * th[p] / sg, kap * th[p] / sg)
        for i, h, parent_first in cm.dshafts:
            value = first[i][0 if parent_first else 1]
            torque[r, h] = value if np.iscomplexobj(torque) else value.real
