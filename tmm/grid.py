"""Frequencies over a parameter grid in one parallel compiled call: ``tmm.frequencies_grid``.

For the models of ``tmm.frequencies`` (undamped lumped trees: disks, shafts, ideal gears,
grounded disks; models with rotors or dampers are refused). The grid kernel
(:mod:`rotortrain.tmm._grid_kernels`) solves every point with the per-point kernel of
``tmm.frequencies`` in a Numba ``prange`` loop, so row p is what
``tmm.frequencies(with_parameters(model, {parameter: values[p]}))`` returns.

How a point's flat arrays are made (the arrays of ``tmm.fast._arrays``, seed eq. 4 with the
gears folded into the group coordinates):

* ``SHAFT.stiffness`` and ``DISK.inertia`` change one entry: k (a tree shaft), k_ground (a
  shaft to a grounded disk) or J (a disk of a free kinematic group). The entry and the rough
  spectrum bounds of every point are computed vectorised with the same floating-point
  operations in the same order as ``tmm.fast._arrays``, so the arrays are bitwise those of
  the per-point model (checked at the first and last grid value on every call; on a
  mismatch the exact path below is taken instead);
* ``GEAR.ratio`` rescales whole subtrees: every point's arrays are built by
  ``tmm.fast._arrays`` from the edited model (exact, Python cost per point; the solves are
  one parallel call per block of points holding at most 64 MB of arrays).

Damping keys are refused (a damper makes the model complex: use ``sweep(..., solver='tmm')``),
and so is ``rpm`` (a lumped tree does not depend on it; rotor models need ``tmm.modes``).
"""
from __future__ import annotations

import math

import numpy as np

from rotortrain.common import RotortrainError, kinematic_groups, with_parameters
from rotortrain.common.results import check_selection

from . import _coldstart
from . import fast

_TWO_PI = 2.0 * math.pi
_FIELDS = ("stiffness", "inertia", "ratio")
_BLOCK_FLOATS = 1 << 23     # 64 MB of per-point arrays per kernel call (GEAR.ratio grids)


def _stations(model):
    """The station bookkeeping of ``tmm.fast._arrays`` (same loops, same order):
    gid / fac per free disk, station of every free group, scale per station, and the
    station and coefficient (f_me / s_me)^2 of every tree shaft."""
    groups = kinematic_groups(model)
    free = [g for g in groups if not g.grounded]
    gid, fac = {}, {}
    for j, g in enumerate(free):
        for d, f in g.factor.items():
            gid[d], fac[d] = j, f
    n_dof = len(free)
    adj = [[] for _ in range(n_dof)]
    for s in model.shafts:
        a, b = s.between
        if a in gid and b in gid:
            adj[gid[a]].append((gid[b], fac[a], fac[b], s.id))
            adj[gid[b]].append((gid[a], fac[b], fac[a], s.id))
    order, scale, seen, where, tree = [], [], [False] * n_dof, [0] * n_dof, {}
    for top in range(n_dof):
        if seen[top]:
            continue
        seen[top] = True
        where[top] = len(order)
        order.append(top)
        scale.append(1.0)
        head = len(order) - 1
        while head < len(order):
            me = order[head]
            for other, f_me, f_other, sid in adj[me]:
                if not seen[other]:
                    seen[other] = True
                    s_me = scale[head]
                    where[other] = len(order)
                    tree[sid] = (len(order), (f_me / s_me) ** 2)
                    order.append(other)
                    scale.append(f_other * s_me / f_me)
            head += 1
    return gid, fac, where, scale, tree


def _edit(model, element, field, values):
    """(row, col, entry values per point) of the one flat-array entry the key changes, or
    None when it changes none (an element of a grounded group)."""
    gid, fac, where, scale, tree = _stations(model)
    if field == "stiffness":
        if element in tree:
            col, w = tree[element]
            return 0, col, values * w
        shaft = next(s for s in model.shafts if s.id == element)
        a, b = shaft.between
        if (a in gid) == (b in gid):
            return None                       # between two disks at rest
        disk = a if a in gid else b
        g, row = gid[disk], 2
        terms = []
        for s in model.shafts:                # k_ground of the group, in file order
            sa, sb = s.between
            if (sa in gid) != (sb in gid):
                d = sa if sa in gid else sb
                if gid[d] == g:
                    terms.append((s.id == element, s.stiffness, fac[d] ** 2))
    else:                                     # inertia
        if element not in gid:
            return None
        g, row = gid[element], 1
        terms = [(d.id == element, d.inertia, fac[d.id] ** 2)
                 for d in model.disks if d.id in gid and gid[d.id] == g]
    col = where[g]
    acc = np.zeros(len(values))
    for is_param, value, f2 in terms:
        acc = acc + (values * f2 if is_param else value * f2)
    return row, col, acc / scale[col] ** 2


def _bounds(parent, flts, row, col, entry):
    """lam_lo, lam_hi of ``tmm.fast._arrays`` at every point (flts with flts[row, col] =
    entry[p]); min / max are exact, the sum of J is numpy's sum of the edited row."""
    k0 = parent >= 0
    k2 = flts[2] > 0
    n = len(entry)
    if row == 1:
        ks = np.concatenate([flts[0][k0], flts[2][k2]])
        if not ks.size:
            return np.full(n, 1.0), np.full(n, 4.0)
        kmin = np.full(n, float(np.min(ks)))
        kmax = np.full(n, float(np.max(ks)))
        others = np.delete(flts[1], col)
        jmin = np.minimum(entry, float(np.min(others))) if others.size else entry.copy()
        buf = flts[1].copy()
        jsum = np.empty(n)
        for p in range(n):
            buf[col] = entry[p]
            jsum[p] = float(np.sum(buf))
    else:
        if row == 0:
            k0 = k0.copy()
            k0[col] = False
        else:
            k2 = k2.copy()
            k2[col] = False
        others = np.concatenate([flts[0][k0], flts[2][k2]])
        kmin = np.minimum(entry, float(np.min(others))) if others.size else entry.copy()
        kmax = np.maximum(entry, float(np.max(others))) if others.size else entry.copy()
        jsum = np.full(n, float(np.sum(flts[1])))
        jmin = np.full(n, float(np.min(flts[1])))
    lam_lo = 0.25 * kmin / jsum
    lam_hi = 4.0 * kmax / jmin
    return lam_lo, np.maximum(lam_hi, 2.0 * lam_lo)


def _exact_point(model, key, value):
    """(parent, flts, n_dof, n_rigid, lam_lo, lam_hi) of the per-point model."""
    return fast._arrays(with_parameters(model, {key: float(value)}))


def _arrays_exact(model, key, values, c):
    """Every point's arrays from the edited model (the general, slower path)."""
    flts = np.empty((len(values), 3, c.n_dof))
    bounds = np.empty((len(values), 2))
    for p, v in enumerate(values):
        parent, f, n_dof, n_rigid, lo, hi = _exact_point(model, key, v)
        if n_dof != c.n_dof or n_rigid != int(c.scr[1]) or not np.array_equal(parent, c.parent):
            raise RotortrainError(f"{key} = {v!r} changes the tree of model '{model.name}'")
        flts[p], bounds[p] = f, (lo, hi)
    return flts, bounds


def _arrays_edit(model, key, element, field, values, c):
    """(flts[1, 3, n], rows, cols, vals, bounds) of the one-entry edit, or None when the
    vectorised arrays do not reproduce ``tmm.fast._arrays`` bitwise at the grid ends."""
    edit = _edit(model, element, field, values)
    flts = c.flts[None].copy()
    n = len(values)
    if edit is None:
        rows = cols = np.zeros(0, np.int64)
        vals = np.zeros((n, 0))
        bounds = np.tile(c.scr[2:4], (n, 1))
    else:
        row, col, entry = edit
        lo, hi = _bounds(c.parent, c.flts, row, col, entry)
        rows, cols = np.array([row], np.int64), np.array([col], np.int64)
        vals, bounds = entry[:, None].copy(), np.column_stack([lo, hi])
    for p in sorted({0, n - 1}):
        _, f, _, _, lo, hi = _exact_point(model, key, values[p])
        mine = flts[0].copy()
        mine[rows, cols] = vals[p]
        if not (np.array_equal(mine, f) and bounds[p, 0] == lo and bounds[p, 1] == hi):
            return None
    return flts, rows, cols, vals, bounds


def _check(model, parameter, values):
    if parameter == "rpm":
        raise RotortrainError(
            "tmm.frequencies_grid: parameter 'rpm': a lumped tree does not depend on the rotor "
            "speed and models with rotors are not covered by the fast path; use "
            "rotortrain.sweep.sweep(model, rpm_values, solver='tmm')")
    if not isinstance(parameter, str) or parameter.count(".") != 1:
        raise RotortrainError(f"tmm.frequencies_grid: parameter must be ELEMENT.field "
                              f"(got {parameter!r})")
    from rotortrain.common import get_parameter

    get_parameter(model, parameter)                              # unknown element / field
    element, field = parameter.split(".")
    if field not in _FIELDS:
        raise RotortrainError(
            f"tmm.frequencies_grid: parameter {parameter}: the frequencies-only path covers "
            f"{', '.join(_FIELDS)} (a damper makes the modes complex: use "
            "rotortrain.sweep.sweep(..., solver='tmm'))")
    try:
        v = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise RotortrainError(f"tmm.frequencies_grid: {parameter} values must be numbers") \
            from None
    if v.ndim != 1 or v.size < 1:
        raise RotortrainError(f"tmm.frequencies_grid: {parameter} needs a 1-D grid of at "
                              f"least one value (got shape {v.shape})")
    bad = np.flatnonzero(~(np.isfinite(v) & (v > 0)))
    if bad.size:
        i = int(bad[0])
        raise RotortrainError(f"tmm.frequencies_grid: {parameter} must be finite and > 0 at "
                              f"every grid point (value {float(v[i])!r} at index {i})")
    return element, field, np.ascontiguousarray(v)


def frequencies_grid(model, parameter, values, count=None, fmax=None, threads=None,
                     stats=False):
    """Natural frequencies (Hz) at every value of one parameter, in one parallel call.

    parameter: ``SHAFT.stiffness`` (N m/rad), ``DISK.inertia`` (kg m^2) or ``GEAR.ratio``;
    values: the grid (1-D, every value > 0). Returns an array [len(values), modes]: row p is
    ``tmm.frequencies(with_parameters(model, {parameter: values[p]}), count=count,
    fmax=fmax)`` (ascending, the rigid-body mode as 0; certified root by root). With fmax
    the rows can have different lengths: they are padded with NaN to the longest.
    threads: Numba threads for this call (default: the current setting, at most
    NUMBA_NUM_THREADS). stats=True also returns an int array [len(values), 4] of
    evaluations, bisection steps, certified and uncertified roots per point.
    """
    c = fast.compiled(model)            # refuses rotors and dampers
    element, field, v = _check(model, parameter, values)
    check_selection(count, fmax)
    _check_threads(threads)
    if count is not None:
        width, lam_cap = min(int(count), c.n_dof), -1.0
    elif fmax is None or not math.isfinite(fmax):
        width, lam_cap = c.n_dof, -1.0
    else:
        width, lam_cap = c.n_dof, (_TWO_PI * fmax * (1.0 + 1e-12)) ** 2
    scr0 = np.zeros_like(c.scr)
    scr0[:2] = c.scr[:2]
    out = np.full((len(v), width), np.nan)
    found = np.zeros(len(v), np.int64)
    work = np.zeros((len(v), 4))
    made = None if field == "ratio" else _arrays_edit(model, parameter, element, field, v, c)
    if made is not None:                # one call for the whole grid
        flts, rows, cols, vals, bounds = made
        _run(c.parent, flts, rows, cols, np.ascontiguousarray(vals), scr0,
             np.ascontiguousarray(bounds), out, found, work, lam_cap, threads)
    else:                               # full arrays per point: one call per block of
        none = np.zeros(0, np.int64)    # at most _BLOCK_FLOATS floats of arrays
        step = max(1, _BLOCK_FLOATS // max(1, 3 * c.n_dof))
        for a in range(0, len(v), step):
            b = min(a + step, len(v))
            flts, bounds = _arrays_exact(model, parameter, v[a:b], c)
            _run(c.parent, flts, none, none, np.zeros((b - a, 0)), scr0, bounds, out[a:b],
                 found[a:b], work[a:b], lam_cap, threads)
    if lam_cap > 0.0:
        keep = np.arange(width)[None, :] < found[:, None]
        out = np.where(keep & (out <= fmax * (1.0 + 1e-12)), out, np.nan)
        out = out[:, :int(np.max(np.sum(~np.isnan(out), axis=1), initial=0))]
    elif np.any(found != width):
        raise RotortrainError(f"tmm.frequencies_grid: {parameter}: a point returned "
                              f"{int(np.min(found))} of {width} frequencies")
    return (out, work.astype(np.int64)) if stats else out


def _check_threads(threads):
    if threads is None:
        return
    from numba import config        # the configuration only: no compilation

    limit = config.NUMBA_NUM_THREADS
    if isinstance(threads, bool) or not isinstance(threads, int) or not 1 <= threads <= limit:
        raise RotortrainError(f"tmm.frequencies_grid: threads must be a whole number in "
                              f"1..{limit} (NUMBA_NUM_THREADS; got {threads!r})")


def _run(parent, flts, rows, cols, vals, scr0, bounds, out, found, work, lam_cap, threads):
    import numba

    from ._grid_kernels import solve_grid
    _coldstart.notice(solve_grid)

    before = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(threads)
    try:
        solve_grid(parent, flts, rows, cols, vals, scr0, bounds, out, found, work, lam_cap)
    finally:
        numba.set_num_threads(before)
