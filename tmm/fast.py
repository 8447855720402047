"""Frequencies-only fast path of the TMM back-end: ``rotortrain.tmm.frequencies``.

For undamped lumped trees (disks, shafts, ideal gears, grounded disks). The model is turned
into two flat arrays once (``_arrays``) and the result is cached on the model object itself
(a private attribute set with ``object.__setattr__`` on the frozen dataclass: the model
cannot change, ``==`` / ``hash`` / ``repr`` / ``dataclasses.replace`` only see the fields,
and the cache dies with the model). Every solve is then one call into the compiled kernel
:func:`rotortrain.tmm._fast_kernels.solve` (Laguerre on the deflated, pole-free
log-determinant, certified root by root by the Sturm / Wittrick-Williams count; see there).
Numba is imported on the first solve of the first model, never by ``import rotortrain``.
"""
from __future__ import annotations

import math

import numpy as np

from rotortrain.common import RotortrainError, kinematic_groups
from rotortrain.common.results import check_rpm, check_selection

from . import _coldstart

_ATTR = "_rotortrain_tmm_fast"
_TWO_PI = 2.0 * math.pi


class _Compiled:
    """Flat arrays of one model and the kernel's scratch (see ``_fast_kernels``)."""

    __slots__ = ("parent", "flts", "work", "scr", "n_dof", "kernel")

    def __init__(self, parent, flts, n_dof, n_rigid, lam_lo, lam_hi, kernel):
        from ._fast_kernels import META, RING

        self.parent, self.flts, self.n_dof, self.kernel = parent, flts, n_dof, kernel
        self.work = np.zeros((3, len(parent)))
        self.scr = np.zeros(META + n_dof + 1 + 4 * RING)
        self.scr[:4] = n_dof, n_rigid, lam_lo, lam_hi


def _refuse(model):
    if model.rotors:
        raise RotortrainError(
            f"tmm.frequencies: model '{model.name}' has rotors; the frequencies-only fast path "
            "covers undamped lumped trees (disks, shafts, gears): use rotortrain.tmm.modes")
    if model.damped:
        raise RotortrainError(
            f"tmm.frequencies: model '{model.name}' has dampers (complex modes); the "
            "frequencies-only fast path covers undamped lumped trees: use rotortrain.tmm.modes")


def _arrays(model):
    """(parent, flts[3, n], n_dof, n_rigid, lam_lo, lam_hi): one station per free kinematic
    group (seed eq. 4), the gears folded into the scaling of the group coordinates.

    A group's coordinate q carries angle(disk) = f_disk q. Breadth first over the groups,
    the child group B of a shaft (stiffness k, from disk a of A to disk b of B) gets the
    coordinate u_B = s_B q_B with s_B = f_b s_A / f_a, so the shaft's twist is
    (f_a / s_A)(u_B - u_A): a ratio-1 shaft of stiffness k (f_a / s_A)^2; the inertia and
    the springs to ground of B are divided by s_B^2. The pencil changes by a congruence
    only: same eigenvalues, same count."""
    groups = kinematic_groups(model)
    free = [g for g in groups if not g.grounded]
    gid, fac = {}, {}
    for j, g in enumerate(free):
        for d, f in g.factor.items():
            gid[d], fac[d] = j, f
    n_dof = len(free)
    inertia = [0.0] * n_dof
    for d in model.disks:
        if d.id in gid:
            inertia[gid[d.id]] += d.inertia * fac[d.id] ** 2
    k_ground = [0.0] * n_dof
    adj = [[] for _ in range(n_dof)]
    for s in model.shafts:
        a, b = s.between
        if a in gid and b in gid:
            adj[gid[a]].append((gid[b], fac[a], fac[b], s.stiffness))
            adj[gid[b]].append((gid[a], fac[b], fac[a], s.stiffness))
        elif a in gid or b in gid:
            d = a if a in gid else b
            k_ground[gid[d]] += s.stiffness * fac[d] ** 2
    order, parent, k_par, scale, seen = [], [], [], [], [False] * n_dof
    where = [0] * n_dof
    for top in range(n_dof):
        if seen[top]:
            continue
        seen[top] = True
        where[top] = len(order)
        order.append(top)
        parent.append(-1)
        k_par.append(0.0)
        scale.append(1.0)
        head = len(order) - 1
        while head < len(order):
            me = order[head]
            for other, f_me, f_other, k in adj[me]:
                if not seen[other]:
                    seen[other] = True
                    s_me = scale[head]
                    where[other] = len(order)
                    order.append(other)
                    parent.append(head)
                    k_par.append(k * (f_me / s_me) ** 2)
                    scale.append(f_other * s_me / f_me)
            head += 1
    flts = np.zeros((3, n_dof))
    for i, g in enumerate(order):
        flts[0, i] = k_par[i]
        flts[1, i] = inertia[g] / scale[i] ** 2
        flts[2, i] = k_ground[g] / scale[i] ** 2
    parent = np.ascontiguousarray(parent, dtype=np.int64)
    n_rigid = 0 if any(d.grounded for d in model.disks) else 1
    # rough bounds of the spectrum (the kernel checks them with the count)
    ks = np.concatenate([flts[0][parent >= 0], flts[2][flts[2] > 0]])
    if ks.size and n_dof:
        lam_lo = 0.25 * float(np.min(ks)) / float(np.sum(flts[1]))
        lam_hi = 4.0 * float(np.max(ks)) / float(np.min(flts[1]))
    else:
        lam_lo, lam_hi = 1.0, 4.0
    return parent, flts, n_dof, n_rigid, lam_lo, max(lam_hi, 2.0 * lam_lo)


def compiled(model) -> _Compiled:
    """The cached flat form of ``model`` (built on first use)."""
    c = model.__dict__.get(_ATTR)
    if c is None:
        _refuse(model)
        from . import _fast_kernels
        _coldstart.notice(_fast_kernels)

        c = _Compiled(*_arrays(model), _fast_kernels.solve)
        object.__setattr__(model, _ATTR, c)
    return c


def frequencies(model, rpm=0.0, count=None, fmax=None) -> np.ndarray:
    """Natural frequencies (Hz, ascending, the rigid-body mode as 0) of an undamped lumped tree.

    count: the first N modes; fmax: the modes with f <= fmax Hz (to 1e-12 relative, the
    accuracy of the roots); neither: all modes (as many
    as degrees of freedom). rpm is accepted for the common signature (a lumped model does not
    depend on it). Models with rotors or dampers raise RotortrainError (use ``tmm.modes``).
    Every root is certified by the eigenvalue count to 1e-12 relative (no missed or false
    root; a multiple root is repeated); ``evaluations(model)`` gives the work of the last solve.
    """
    c = model.__dict__.get(_ATTR)
    if c is None:
        c = compiled(model)
    if rpm != 0.0 or rpm.__class__ not in (float, int):
        check_rpm(rpm)
    if count is None and fmax is None:
        out = np.empty(c.n_dof)
        c.kernel(c.parent, c.flts, c.work, c.scr, out, -1.0)
        return out
    check_selection(count, fmax)
    if count is not None or not math.isfinite(fmax):
        out = np.empty(c.n_dof if count is None else min(int(count), c.n_dof))
        c.kernel(c.parent, c.flts, c.work, c.scr, out, -1.0)
        return out
    out = np.empty(c.n_dof)
    found = c.kernel(c.parent, c.flts, c.work, c.scr, out, (_TWO_PI * fmax * (1.0 + 1e-12)) ** 2)
    out = out[:found]
    return out[out <= fmax * (1.0 + 1e-12)]


def evaluations(model) -> dict:
    """Work of the last ``frequencies`` solve of this model: kernel evaluations (each one
    tree sweep giving the count and the log-determinant derivatives), bisection steps,
    certified roots (a multiple root counts once)."""
    c = compiled(model)
    return {"evaluations": int(c.scr[4]), "bisections": int(c.scr[5]),
            "certified_roots": int(c.scr[6]), "uncertified_roots": int(c.scr[7])}
