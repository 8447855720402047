"""Numba kernel of ``rotortrain.tmm.frequencies_grid``: one compiled call for a whole grid.

The per-point solver is :func:`rotortrain.tmm._undamped_kernels.tree_frequencies` (the
kernel of ``tmm.frequencies``), called from a ``prange`` loop over the grid points; the points
run on the Numba threads (``NUMBA_NUM_THREADS``, or ``numba.set_num_threads``). Each point
gets its own copy of the packed arrays, so every point solves exactly what
``tmm.frequencies`` solves for the model with that parameter value.

Arrays (built by :mod:`rotortrain.tmm.grid`):

* ``ints`` (int64, 4 x n): the tree of the model (the same at every point);
* ``flts`` (q, 8, n): the packed float rows of ``_compile``; q = 1 (one base for every
  point, then edited) or q = number of points (one full set per point);
* ``rows``, ``cols`` (int64, e) and ``vals`` (points, e): the entries ``flts[rows[j],
  cols[j]]`` set to ``vals[p, j]`` at point p (e = 0: no edit);
* ``out`` (points, width): frequencies in Hz, ascending; ``found`` (points): how many
  were written per point; ``stats`` (points, 4): evaluations, bisection steps, certified
  roots, uncertified roots of every point.
"""
from __future__ import annotations

import numpy as np
from numba import prange

from rotortrain.common.numba_cache import njit

from ._undamped_kernels import frequencies_scratch, tree_frequencies


@njit(cache=True, parallel=True, error_model="numpy")
def solve_grid(ints, flts, rows, cols, vals, n_dof, n_zero, out, found, stats, lam_cap):
    """Solve every grid point (in parallel); see the module docstring for the arrays."""
    n_points = out.shape[0]
    q = np.int64(flts.shape[0])
    n_edit = rows.shape[0]
    for p in prange(n_points):
        src = p * (q > 1)          # not "p if q > 1 else 0": the unsigned parfor index and
        #                            an int64 0 would unify to float64
        f = flts[src].copy()
        for j in range(n_edit):
            f[rows[j], cols[j]] = vals[p, j]
        scr = frequencies_scratch(n_dof, n_zero, ints.shape[1])
        found[p] = tree_frequencies(ints, f, scr, out[p], lam_cap)
        for j in range(4):
            stats[p, j] = scr[2 + j]
