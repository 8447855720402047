"""Campbell diagrams with flexible blades from the frequencies-only fast paths
(``fem.flexible_frequencies`` / ``tmm.flexible_frequencies``): no mode shapes.

Tracking: without shapes there is no MAC, so curve k is the k-th lowest frequency at every
speed (sorted order). The critical speeds do not depend on the tracking: a crossing of the
n/rev line with *any* mode is a sign change of f_k(rpm) - n rpm / 60 for the sorted curve
k that carries it (each sorted curve is continuous in rpm), so they are found and refined
(Brent, 1e-9 rpm, on the same fast solver started from the nearest grid point) exactly as
with tracked modes. What sorted order cannot tell is a crossing of two modes from a
veering: where two neighbouring sorted curves come within ``CLOSE`` (relative) of each other
the result lists a note naming the speed, so that the full ``rotortrain.campbell.campbell``
(shapes, MAC) can be run there if the mode identities matter.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.optimize

from rotortrain import backends
from rotortrain.common import RotortrainError, rigid_body_shape
from rotortrain.common.blade import harmonic_hz
from rotortrain.common.limits import MAX_HARMONICS, check_size

CLOSE = 0.02           # neighbouring sorted curves closer than this (relative): a note


def _close_notes(rpm, f, first):
    """Notes on neighbouring sorted curves that come within CLOSE of each other."""
    notes = []
    for k in range(first, f.shape[1] - 1):
        lo, hi = f[:, k], f[:, k + 1]
        rel = (hi - lo) / np.maximum(hi, 1e-300)
        for i in np.flatnonzero(rel < CLOSE):
            left = rel[i - 1] if i > 0 else np.inf
            right = rel[i + 1] if i + 1 < len(rel) else np.inf
            if rel[i] <= left and rel[i] <= right:        # a local minimum of the gap
                notes.append(f"sorted modes {k + 1} and {k + 2} come within "
                             f"{100 * rel[i]:.2g}% at {rpm[i]:g} rpm ({lo[i]:.4f} / {hi[i]:.4f} "
                             "Hz): a crossing or a veering (sorted order, no shapes; run "
                             "rotortrain.campbell.campbell there for the mode identities)")
    return notes


def _refine(fun, rpm, g, i):
    """Root of fun in [rpm_i, rpm_i+1] to 1e-10 rpm (Brent): first on a small bracket about
    the cubic interpolation of the grid values g (two evaluations), else on the cell."""
    lo, hi = rpm[i], rpm[i + 1]
    j0 = min(max(i - 1, 0), max(len(rpm) - 4, 0))
    xs, ys = rpm[j0:j0 + 4], g[j0:j0 + 4]
    guess = None
    if len(xs) == 4:
        roots = np.roots(np.polyfit(xs - lo, ys, 3)) + lo
        real = [r.real for r in roots if abs(r.imag) < 1e-12 * (hi - lo) and lo < r.real < hi]
        guess = real[0] if len(real) == 1 else None
    if guess is not None:
        d = 1e-4 * (hi - lo)
        a, b = max(lo, guess - d), min(hi, guess + d)
        fa, fb = fun(a), fun(b)
        if fa * fb < 0:
            return scipy.optimize.brentq(fun, a, b, xtol=1e-10, rtol=4 * np.finfo(float).eps,
                                         maxiter=200)
    return scipy.optimize.brentq(fun, lo, hi, xtol=1e-10, rtol=4 * np.finfo(float).eps,
                                 maxiter=200)


def campbell_flexible(model, rpm_values, solver=backends.DEFAULT, harmonics=6, count=10,
                      rotor=None,
                      elements=None, steps=None, refine=True, threads=None, orders=None,
                      operating=None):
    """Campbell diagram of ``model`` with flexible blades by the fast paths.

    Returns a :class:`rotortrain.campbell.CampbellResult` whose sweep has the sorted
    frequencies as eigenvalues (s = i omega; divergent modes at 0), no shapes
    (``coordinates`` empty) and ``min_mac`` NaN; the crossings (critical speeds) are the
    same as those of ``rotortrain.campbell.campbell`` (see the module docstring).
    count: modes per speed (rigid-body mode included); rotor: 'collective' or 'blades'
    (None: as the solvers); elements (FEM) / steps (TMM) as in the solvers; threads: TMM
    chunks in parallel (default: the Numba threads); an option the back-end does not use
    is an error (``rotortrain.backends``); orders / operating as in ``campbell``. The same
    arguments as
    ``rotortrain.campbell.campbell(..., blades='flexible')`` where they exist."""
    from rotortrain.campbell import CampbellResult, Crossing, check_operating
    from rotortrain.orders import order_lines, reference_label
    from rotortrain.sweep import SweepResult, check_points

    backend = backends.get(solver)
    solver = backend.name
    options = backend.check("flexible", {"elements": elements, "steps": steps,
                                         "threads": threads})
    harmonics = check_size("harmonics", harmonics, MAX_HARMONICS, "--harmonics", low=0)
    lines = order_lines(model, orders)
    rpm = np.asarray(rpm_values, dtype=float)
    check_points(rpm.size, "a Campbell diagram")
    if rpm.ndim != 1 or rpm.size < 2 or np.any(np.diff(rpm) <= 0):
        raise RotortrainError("a Campbell diagram needs an increasing grid of >= 2 speeds")
    check_operating(operating, rpm)
    sw = backend.flexible_session(model, rpm, count, rotor, **options)
    f, diag = sw.run(rpm)
    n_rigid = 0 if rigid_body_shape(model) is None else 1
    n = f.shape[1]
    eig = 1j * 2.0 * math.pi * f
    notes = [f"frequencies-only fast path ({solver}): modes in sorted order, no shapes"]
    notes += _close_notes(rpm, f, n_rigid)
    result = SweepResult(model=model.name, solver=solver, parameter="rpm", values=rpm,
                         eigenvalues=eig, shapes=np.zeros((len(rpm), n, 0), complex),
                         coordinates=[], shaft_torque=np.zeros((len(rpm), n, 0), complex),
                         shafts=[], rigid=np.arange(n) < n_rigid,
                         min_mac=np.full((len(rpm), n), np.nan), notes=notes)
    out = CampbellResult(sweep=result, harmonics=int(harmonics), orders=lines,
                         operating_rpm=operating, reference=reference_label(model))
    out.names = [f"sorted mode {k + 1} ({f[0, k]:.3f} Hz at {rpm[0]:g} rpm)" for k in range(n)]

    for k in range(n_rigid, n):
        for h, line in out.lines():
            g = f[:, k] - harmonic_hz(rpm, h)
            for i in np.flatnonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0):
                lin = rpm[i] - g[i] * (rpm[i + 1] - rpm[i]) / (g[i + 1] - g[i])
                crit = lin
                if refine:
                    near = i if lin - rpm[i] <= rpm[i + 1] - lin else i + 1
                    crit = _refine(lambda r: sw.at(r, near)[k] - harmonic_hz(r, h), rpm, g,
                                   i)
                out.crossings.append(Crossing(mode=k + 1, name=out.names[k], harmonic=h,
                                              rpm=float(crit),
                                              frequency_hz=float(harmonic_hz(crit, h)),
                                              line=line))
    out.crossings.sort(key=lambda c: c.rpm)
    out.diagnostics = diag
    return out
