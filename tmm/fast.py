"""Frequencies-only fast path of the TMM back-end: ``rotortrain.tmm.frequencies``.

For undamped trees (disks, shafts, ideal gears, elastic meshes, grounded disks; shafts with
inertia too: their listing sized by ``distributed.listing_size``, see ``sized``). The model is
flattened once by :mod:`rotortrain.tmm._compile` (the one flattening of every TMM solve), and
the solve state is cached on the model object itself (a private attribute set with
``object.__setattr__`` on the frozen dataclass: the model cannot change, ``==`` / ``hash`` /
``repr`` / ``dataclasses.replace`` only see the fields, and the cache dies with the model).
Every solve is then one call into the compiled kernel
:func:`rotortrain.tmm._undamped_kernels.tree_frequencies`: the Laguerre search of
:mod:`rotortrain.tmm._root_kernels` on the deflated, pole-free log-determinant, certified
root by root by the Sturm / Wittrick-Williams count -- the search that ``tmm.modes`` uses.
Numba is imported on the first solve of the first model, never by ``import rotortrain``.
"""
from __future__ import annotations

import math

import numpy as np

from rotortrain.common import RotortrainError
from rotortrain.common.results import check_rpm, check_selection

from . import _coldstart
from ._compile import compile_model

_ATTR = "_rotortrain_tmm_fast"
_ATTR_D = "_rotortrain_tmm_fast_distributed"   # models with shafts with inertia
_TWO_PI = 2.0 * math.pi


class _Compiled:
    """The compiled model, its degrees of freedom and the statistics of the last solve."""

    __slots__ = ("ints", "flts", "n_dof", "n_rigid", "scr", "kernel", "stats")

    def __init__(self, cm, kernel, scratch):
        self.ints, self.flts, self.kernel = cm.ints, cm.flts, kernel
        self.n_dof, self.n_rigid = cm.n_dof, cm.n_rigid
        # the kernel holds the GIL: one model is never solved twice at once
        self.scr = scratch(cm.n_dof, cm.n_rigid, cm.ints.shape[1])
        self.stats = memoryview(self.scr)     # scr[5] as a Python float (no NumPy scalar)


def _entry(kernel, c):
    """The compiled entry of ``kernel`` for the argument types of ``c``: called directly it
    skips the dispatcher's type resolution (~0.2 us of a ~4 us solve); the dispatcher
    itself if Numba does not expose it."""
    # compiles or loads it from the cache; one root wanted (the kernel seeks len(out)):
    # all of them made the first call of a 10 000-disk chain cost 23 s CPU for nothing
    out = np.empty(min(1, c.n_dof))
    kernel(c.ints, c.flts, c.scr, out, -1.0)
    try:
        sig = tuple(kernel.typeof_pyval(a) for a in (c.ints, c.flts, c.scr, out, -1.0))
        return kernel.overloads[sig].entry_point
    except (AttributeError, KeyError, TypeError):
        return kernel


def _refuse(model):
    if model.rotors:
        raise RotortrainError(
            f"tmm.frequencies: model '{model.name}' has rotors; the frequencies-only fast path "
            "covers undamped lumped trees (disks, shafts, gears): use rotortrain.tmm.modes")
    if model.damped:
        raise RotortrainError(
            f"tmm.frequencies: model '{model.name}' has dampers (complex modes); the "
            "frequencies-only fast path covers undamped lumped trees: use rotortrain.tmm.modes")


def compiled(model) -> _Compiled:
    """The cached solve state of ``model`` (built on first use). A model with shafts with
    inertia is kept under its own attribute (``_ATTR_D``), never under ``_ATTR``: the lumped
    hot path of ``frequencies`` reads ``_ATTR`` and sizes the listing by ``n_dof``, which
    for an infinite spectrum is the nominal size only (see ``_distributed``)."""
    c = model.__dict__.get(_ATTR) or model.__dict__.get(_ATTR_D)
    if c is None:
        _refuse(model)
        from ._undamped_kernels import frequencies_scratch, tree_frequencies
        _coldstart.notice(tree_frequencies)

        cm = compile_model(model, distributed=True)
        c = _Compiled(cm, tree_frequencies, frequencies_scratch)
        c.kernel = _entry(tree_frequencies, c)
        object.__setattr__(model, _ATTR_D if cm.distributed else _ATTR, c)
    return c


def has_inertia(model):
    """True when a shaft of ``model`` has inertia (an infinite spectrum)."""
    return any(s.inertia > 0 for s in model.shafts)


def sized(model, c, count, fmax):
    """(solve state, entries) for a model with shafts with inertia: the spectrum is
    infinite, so the listing follows ``tmm.distributed.listing_size`` (count: count entries;
    fmax: every root below it, counted first; neither: the nominal size ``c.n_dof``), on a
    scratch sized for it (the cached one when it is large enough)."""
    from .distributed import listing_size

    cm = compile_model(model, distributed=True)
    n = listing_size(model, cm, count, fmax)
    if n <= c.n_dof:
        return c, n
    from ._undamped_kernels import frequencies_scratch

    big = _Compiled(cm._replace(n_dof=n), c.kernel, frequencies_scratch)
    big.kernel = c.kernel
    return big, n


def _distributed(model, rpm, count, fmax):
    """``frequencies`` of a model with shafts with inertia (the same kernel; the listing
    sized by ``sized``); the statistics land in the cached state for ``evaluations``."""
    c = compiled(model)
    check_rpm(rpm)
    check_selection(count, fmax)
    run, n = sized(model, c, count, fmax)
    out = np.empty(n)
    cap = -1.0
    if count is None and fmax is not None and math.isfinite(fmax):
        w_cap = _TWO_PI * fmax * (1.0 + 1e-12)
        cap = w_cap * w_cap
    found = run.kernel(run.ints, run.flts, run.scr, out, cap)
    c.scr[2:6] = run.scr[2:6]
    if c.scr[5]:
        _uncertified(model, c)
    if cap > 0.0:
        out = out[:found]
        return out[out <= fmax * (1.0 + 1e-12)]
    if found != n:
        raise RotortrainError(f"{model.name}: tmm.frequencies: {found} of {n} frequencies "
                              "found; no result given (use tmm.modes or the FEM)")
    return out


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
        if has_inertia(model):
            return _distributed(model, rpm, count, fmax)
        c = compiled(model)
    if rpm.__class__ is not float or rpm != 0.0:
        check_rpm(rpm)
    if count is None and fmax is None:
        out = np.empty(c.n_dof)
        c.kernel(c.ints, c.flts, c.scr, out, -1.0)
        if c.stats[5]:
            _uncertified(model, c)
        return out
    check_selection(count, fmax)
    if count is not None or not math.isfinite(fmax):
        out = np.empty(c.n_dof if count is None else min(int(count), c.n_dof))
        c.kernel(c.ints, c.flts, c.scr, out, -1.0)
        if c.stats[5]:
            _uncertified(model, c)
        return out
    out = np.empty(c.n_dof)
    w_cap = _TWO_PI * fmax * (1.0 + 1e-12)
    found = c.kernel(c.ints, c.flts, c.scr, out, w_cap * w_cap)   # inf past 1e154 Hz: all modes
    if c.stats[5]:
        _uncertified(model, c)
    out = out[:found]
    return out[out <= fmax * (1.0 + 1e-12)]


def _uncertified(model, c):
    """RotortrainError: the last solve accepted a root without its count certificate."""
    raise RotortrainError(f"{model.name}: tmm.frequencies: {int(c.scr[5])} root(s) "
                          "without a count certificate; no result given (use tmm.modes "
                          "or the FEM)")


def evaluations(model) -> dict:
    """Work of the last ``frequencies`` solve of this model: kernel evaluations (each one
    tree sweep giving the count, or the count and the log-determinant derivatives),
    bisection steps, certified roots (a multiple root counts once)."""
    c = compiled(model)
    st = c.scr[2:6]
    return {"evaluations": int(st[0]), "bisections": int(st[1]),
            "certified_roots": int(st[2]), "uncertified_roots": int(st[3])}
