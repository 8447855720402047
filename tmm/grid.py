"""Frequencies over a parameter grid in one parallel compiled call: ``tmm.frequencies_grid``.

For the models of ``tmm.frequencies`` (undamped trees: disks, shafts, shafts with inertia,
ideal gears, elastic meshes, grounded disks; models with rotors or dampers are refused; a
model with shafts with inertia has each row sized as ``tmm.frequencies`` sizes it, and
``SHAFT.inertia`` edits the shaft's m_par entry). The grid kernel
(:mod:`rotortrain.tmm._grid_kernels`) solves every point with the per-point kernel of
``tmm.frequencies`` in a Numba ``prange`` loop, so row p is what
``tmm.frequencies(with_parameters(model, {parameter: values[p]}))`` returns.

How a point's arrays are made (the packed rows ``flts`` of :mod:`rotortrain.tmm._compile`,
the one flattening; where a key acts is read from the compiled ``deps``):

* ``SHAFT.stiffness``, ``DISK.inertia``, ``GEAR.ratio`` and ``GEAR.mesh_stiffness`` (an
  elastic mesh: its station's k_par, K or K / ratio^2) change one entry: k_par (a tree
  shaft), k_ground (a shaft to a grounded disk: the sum over that station's grounding shafts
  in file order, as ``_compile`` adds them), the inertia of a free disk's station, or n_par
  (the ratio, or 1 / ratio on the second side of the gear). The entries of every point are
  computed vectorised with the same floating-point operations as ``_compile``, so the arrays
  are bitwise those of the per-point model (checked at the first and last grid value on
  every call; on a mismatch the exact path below is taken instead); the spectrum bounds are
  computed inside the kernel from the arrays, for a point as for a single solve;
* otherwise every point's arrays are compiled from the edited model (exact, Python cost per
  point; the solves are one parallel call per block of points holding at most 64 MB).

Damping keys are refused (a damper makes the model complex: use ``sweep(..., solver='tmm')``),
and so is ``rpm`` (a lumped tree does not depend on it; rotor models need ``tmm.modes``).
"""
from __future__ import annotations

import math

import numpy as np

from rotortrain.common import RotortrainError, with_parameters
from rotortrain.common.results import check_selection

from . import _coldstart
from . import fast
from ._compile import FLTS, compile_model

_TWO_PI = 2.0 * math.pi
_FIELDS = ("stiffness", "inertia", "ratio", "mesh_stiffness")
_BLOCK_FLOATS = 1 << 23     # 64 MB of per-point arrays per kernel call (the exact path)


def _point(model, key, value):
    """The packed arrays (ints, flts) of the per-point model."""
    cm = compile_model(with_parameters(model, {key: float(value)}), distributed=True)
    return cm.ints, cm.flts


def _edit(model, key, element, field, values):
    """(row, col, entry values per point) of the one flts entry the key changes, or None
    when it changes none (an element of a grounded group)."""
    deps = compile_model(model, distributed=True).deps.get(key, [])
    if not deps:
        return None
    array, col, _ = deps[0]
    row = FLTS.index(array)
    if array == "n_par":
        inverse = deps[0][2] != 1.0         # d(1 / ratio) / d ratio on the second side
        return row, col, 1.0 / values if inverse else values.copy()
    if array in ("k_par", "inertia", "m_par"):     # (m_par: a shaft's inertia)
        if field == "mesh_stiffness":    # K referred to the parent: x 1 or x 1 / ratio^2
            return row, col, values * deps[0][2]
        return row, col, values.copy()
    # k_ground: the station's grounding shafts in file order, as _compile adds them
    cm = compile_model(model, distributed=True)
    acc = np.zeros(len(values))
    for s in model.shafts:
        for a2, c2, _ in cm.deps.get(f"{s.id}.stiffness", []):
            if a2 == "k_ground" and c2 == col:
                acc = acc + (values if s.id == element else s.stiffness)
    return row, col, acc


def _arrays_exact(model, key, values, c):
    """Every point's arrays from the edited model (the general, slower path)."""
    flts = np.empty((len(values),) + c.flts.shape)
    for p, v in enumerate(values):
        ints, f = _point(model, key, v)
        if f.shape != c.flts.shape or not np.array_equal(ints, c.ints):
            raise RotortrainError(f"{key} = {v!r} changes the tree of model '{model.name}'")
        flts[p] = f
    return flts


def _arrays_edit(model, key, element, field, values, c):
    """(flts[1, 8, n], rows, cols, vals) of the one-entry edit, or None when the vectorised
    arrays do not reproduce ``_compile`` bitwise at the grid ends."""
    edit = _edit(model, key, element, field, values)
    flts = c.flts[None].copy()
    n = len(values)
    if edit is None:
        rows = cols = np.zeros(0, np.int64)
        vals = np.zeros((n, 0))
    else:
        row, col, entry = edit
        rows, cols = np.array([row], np.int64), np.array([col], np.int64)
        vals = np.ascontiguousarray(entry[:, None])
    for p in sorted({0, n - 1}):
        ints, f = _point(model, key, values[p])
        mine = flts[0].copy()
        mine[rows, cols] = vals[p]
        if not (np.array_equal(ints, c.ints) and np.array_equal(mine, f)):
            return None
    return flts, rows, cols, vals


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
    made = _arrays_edit(model, parameter, element, field, v, c)
    n_dof = c.n_dof
    if count is not None:
        width, lam_cap = min(int(count), c.n_dof), -1.0
    elif fmax is None or not math.isfinite(fmax):
        width, lam_cap = c.n_dof, -1.0
    else:
        w_cap = _TWO_PI * fmax * (1.0 + 1e-12)
        width, lam_cap = c.n_dof, w_cap * w_cap     # inf past 1e154 Hz (no OverflowError)
    if fast.has_inertia(model):         # an infinite spectrum: sized as tmm.frequencies
        width = _distributed_width(model, parameter, v, made, c, count, fmax)
        n_dof = max(c.n_dof, width)     # the scratch of tmm.frequencies (fast.sized)
    out = np.full((len(v), width), np.nan)
    found = np.zeros(len(v), np.int64)
    work = np.zeros((len(v), 4))
    if made is not None:                # one call for the whole grid
        flts, rows, cols, vals = made
        _run(c, flts, rows, cols, vals, out, found, work, lam_cap, threads, n_dof)
    else:                               # full arrays per point: one call per block of
        none = np.zeros(0, np.int64)    # at most _BLOCK_FLOATS floats of arrays
        step = max(1, _BLOCK_FLOATS // max(1, c.flts.size))
        for a in range(0, len(v), step):
            b = min(a + step, len(v))
            flts = _arrays_exact(model, parameter, v[a:b], c)
            _run(c, flts, none, none, np.zeros((b - a, 0)), out[a:b], found[a:b], work[a:b],
                 lam_cap, threads, n_dof)
    if np.any(work[:, 3] > 0):
        bad = int(np.flatnonzero(work[:, 3] > 0)[0])
        raise RotortrainError(f"tmm.frequencies_grid: {parameter} = {v[bad]!r}: a root "
                              "without a count certificate; no result given")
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


def _distributed_width(model, parameter, v, made, c, count, fmax):
    """Entries per point for a model with shafts with inertia: ``distributed.listing_size``
    of every point (count: count; fmax: the most roots below fmax over the points, + 1;
    neither: the nominal size), as ``tmm.frequencies`` sizes each point's listing."""
    from ._compile import views
    from .distributed import listing_size

    cm = compile_model(model, distributed=True)
    if count is not None or fmax is None:
        return listing_size(model, cm, count, fmax)
    width = cm.n_dof
    for p in range(len(v)):
        if made is not None:
            f = made[0][0].copy()
            f[made[1], made[2]] = made[3][p]
        else:
            f = _point(model, parameter, v[p])[1]
        tree = views(cm.ints, f)[0]
        width = max(width, listing_size(model, cm._replace(flts=f, tree=tree), None, fmax))
    return width


def _run(c, flts, rows, cols, vals, out, found, work, lam_cap, threads, n_dof):
    import numba

    from ._grid_kernels import solve_grid
    _coldstart.notice(solve_grid)

    before = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(threads)
    try:
        solve_grid(c.ints, np.ascontiguousarray(flts), rows, cols, np.ascontiguousarray(vals),
                   n_dof, c.n_rigid, out, found, work, lam_cap)
    finally:
        numba.set_num_threads(before)
