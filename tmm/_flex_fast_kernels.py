"""Numba kernels of ``rotortrain.tmm.flexible_frequencies``: the lowest eigenvalues of a
drive train with flexible blades at many rotor speeds in one compiled, parallel call.

One evaluation at lam = omega^2 (``evaluate``) is the Wittrick-Williams elimination of
:mod:`rotortrain.tmm._flex_kernels` (blades tip to root by the Magnus-Riccati elimination
:func:`rotortrain.tmm._blade_algebra.eliminate`, then the drive-train tree leaf first,
``tree_count``, the blades as hub impedances) returning, besides the
count N(lam) of eigenvalues below lam, log|det| = sum log|pivot| over the same pivots. The
pivot product is det of the assembled discrete dynamic stiffness: the poles of the hub
impedance Z (clamped-blade frequencies) cancel against the zeros of the blade pivots, so
det is continuous in the searched range (the only poles are the single-step clamped
frequencies, kept above it by the J0 = 0 step rule), and its sign is (-1)^N. Rotors with
identical blade arrays share one blade elimination (``rep[r]``).

Root search per speed (``solve_speed``), root by root upwards; every evaluated point is
kept with its count. For the (j+1)-th eigenvalue the bracket is [a, b] = (largest point with
N <= j, smallest with N >= j + 1); a start value (extrapolated from the previous speeds)
is bracketed by steps of the predicted error, doubling; bisection on N separates a cluster
until N(b) - N(a) = 1 (or the bracket is below tolerance: a multiple root, counted with its
multiplicity); then Brent's method on f = (-1)^(N - j) exp(log|det| - ref), which changes
sign exactly once in the bracket. Brent stops when the count-certified bracket (N(a) = j,
N(b) = j + 1 at its ends) is <= rtol |lam| wide (the tolerance of ``tmm.modes``; + atol
only for a bracket reaching down to ~0, the rigid-body mode, where the count jitters at the
rounding level), and the root is its mid-point. ``sweep_speeds`` runs contiguous chunks of
the speed grid in parallel (threads, ``sweep_chunk`` releases the GIL), each chunk from one
cold start.
"""
from __future__ import annotations

import math

import numpy as np
from rotortrain.common.numba_cache import njit

from ._blade_algebra import NSLOTS, eliminate, log_abs
from ._flex_kernels import tree_count
from ._search_kernels import zeroin_sides, zeroin_step

kernel = njit(cache=True, error_model="numpy")
inner = njit(cache=True, error_model="numpy", no_cpython_wrapper=True,
             no_cfunc_wrapper=True)   # called from kernels only: no Python wrapper
MAX_POINTS = 4000        # evaluated points kept per speed
MAX_BRENT = 200
OK, BAD_LOW, BAD_HIGH, TOO_MANY = 0, 1, 2, 3


@kernel
def evaluate(lam, om2, tree, hubs, wz, wc, rep, seg, xa, h, m, ei, pc, roots, kroots, order,
             acc, zb, nb, lb, w):
    """(N, log|det|) of the coupled system at lam (rad^2/s^2); acc (nf), zb, nb, lb (nr)
    and w (NSLOTS, 4, 4) are work arrays. Each blade: the tip-to-root elimination of
    :func:`rotortrain.tmm._blade_algebra.eliminate` (Z, its pivots' count and log|det|);
    then the tree, leaf first (:func:`rotortrain.tmm._flex_kernels.tree_count`)."""
    nr = hubs.shape[0]
    n_all = 0
    logdet = 0.0
    fwd = np.empty((0, 2, 2))
    for r in range(nr):
        q = rep[r]
        if q == r:
            lo = seg[r]
            hi = seg[r + 1]
            z, _, n, mant, ex = eliminate(lam, kroots[r], xa[lo:hi], h[lo:hi], m[lo:hi],
                                          ei[lo:hi], pc[lo:hi], om2, roots[r], order, w, fwd)
            zb[r] = z
            nb[r] = n
            lb[r] = log_abs(mant, ex)
        else:
            zb[r] = zb[q]
            nb[r] = nb[q]
            lb[r] = lb[q]
        n_all += wc[r] * nb[r]
        logdet += wc[r] * lb[r]
    for i in range(tree.kind.shape[0]):
        acc[i] = 0.0
    for r in range(nr):
        if hubs[r] >= 0:
            acc[hubs[r]] += wz[r] * zb[r]
    n_tree, ld_tree = tree_count(lam, tree, acc)
    return n_all + n_tree, logdet + ld_tree


@inner
def _keep(k, x, px, pn, pl, nl):
    """Kept point k of a speed: x (rad^2/s^2) and its (N, log|det|) nl; returns nl."""
    px[k] = x
    pn[k] = nl[0]
    pl[k] = nl[1]
    return nl


@inner
def _brent_value(n, ld, j, ref):
    """f = (-1)^(n - j) exp(ld - ref): positive left of the (j+1)-th root, negative right."""
    v = math.exp(ld - ref) if ld > -math.inf else 0.0
    return v if (n - j) % 2 == 0 else -v


@njit(cache=True, error_model="numpy", inline="always")
def solve_speed(om2, want, lam_lo, lam_hi, guess, width, rtol, atol, tree, hubs, wz, wc, rep,
                seg, xa, h, m, ei, pc, roots, kroots, order, out, out_lo, out_hi, mult):
    """The first ``want`` eigenvalues lam at rotor speed^2 om2 into out (mid-points of
    certified brackets out_lo, out_hi; mult[j] the cluster multiplicity of root j).

    guess[j], width[j]: start value and its expected error (width <= 0: no start value).
    Returns (status, evaluations): status OK, BAD_LOW (N(lam_lo) != 0), BAD_HIGH
    (N(lam_hi) < want) or TOO_MANY (points or Brent steps exhausted). Inlined into its one
    caller ``sweep_chunk`` (a one-point chunk solves one speed from given start values), so
    the solver is compiled once."""
    nf = tree.kind.shape[0]
    nr = hubs.shape[0]
    acc = np.zeros(nf)
    zb = np.zeros(nr)
    nb = np.zeros(nr, np.int64)
    lb = np.zeros(nr)
    w = np.zeros((NSLOTS, 4, 4))
    px = np.empty(MAX_POINTS)
    pn = np.empty(MAX_POINTS, np.int64)
    pl = np.empty(MAX_POINTS)
    # np.int64 indices, not literals: one compiled ``_keep`` (was four: 0, 1, 2, int64)
    n0, l0 = _keep(np.int64(0), lam_lo, px, pn, pl, evaluate(
        lam_lo, om2, tree, hubs, wz, wc, rep, seg, xa, h, m, ei, pc, roots, kroots, order,
        acc, zb, nb, lb, w))
    n1, l1 = _keep(np.int64(1), lam_hi, px, pn, pl, evaluate(
        lam_hi, om2, tree, hubs, wz, wc, rep, seg, xa, h, m, ei, pc, roots, kroots, order,
        acc, zb, nb, lb, w))
    npt = np.int64(2)
    if n0 != 0:
        return BAD_LOW, npt
    if n1 < want:
        return BAD_HIGH, npt
    j = np.int64(0)        # not the literal 0: one compiled ``_brent_value``
    while j < want:
        # bracket from the kept points
        ia = 0
        ib = 1
        for p in range(npt):
            if pn[p] <= j and px[p] > px[ia]:
                ia = p
            if pn[p] >= j + 1 and px[p] < px[ib]:
                ib = p
        a = px[ia]
        b = px[ib]
        if not a < b:
            # the count is not monotone here (rounding jitter, e.g. about the rigid-body
            # root lam = 0): the root lies between the two points
            out[j] = 0.5 * (a + b)
            out_lo[j] = min(a, b)
            out_hi[j] = max(a, b)
            mult[j] = 1
            j += 1
            continue
        # bracket the start value by steps of its expected error
        if width[j] > 0.0 and a < guess[j] < b and npt + 40 < MAX_POINTS:
            x = guess[j]
            step = width[j]
            for _ in range(30):
                if not (a < x < b):
                    break
                nx, lx = _keep(npt, x, px, pn, pl, evaluate(
                    x, om2, tree, hubs, wz, wc, rep, seg, xa, h, m, ei, pc, roots, kroots, order,
                    acc, zb, nb, lb, w))
                if nx <= j:
                    ia, a, x = npt, x, x + step
                else:
                    ib, b, x = npt, x, x - step
                npt += 1
                if b - a <= 4.0 * step:
                    break
                step *= 2.0
        # separate a cluster by bisection on the count
        while pn[ib] - pn[ia] > 1:
            if b - a <= rtol * max(abs(a), abs(b)) + atol:
                break
            if npt >= MAX_POINTS:
                return TOO_MANY, npt
            if a > 0.0 and b > 4.0 * a:
                c = math.sqrt(a * b)
            else:
                c = 0.5 * (a + b)
            nc, lc = _keep(npt, c, px, pn, pl, evaluate(
                c, om2, tree, hubs, wz, wc, rep, seg, xa, h, m, ei, pc, roots, kroots, order,
                acc, zb, nb, lb, w))
            if nc <= j:
                ia, a = npt, c
            else:
                ib, b = npt, c
            npt += 1
        jump = pn[ib] - pn[ia]
        if jump > 1:                  # a multiple root (or a cluster below the tolerance)
            for q in range(jump):
                if j + q < want:
                    out[j + q] = 0.5 * (a + b)
                    out_lo[j + q] = a
                    out_hi[j + q] = b
                    mult[j + q] = jump
            j += jump
            continue
        # Brent (zeroin) on f over [a, b]: f(a) > 0 > f(b)
        ref = max(pl[ia], pl[ib])
        if ref == -math.inf:
            ref = 0.0
        fa = _brent_value(pn[ia], pl[ia], j, ref)
        fb = _brent_value(pn[ib], pl[ib], j, ref)
        # b: best estimate, c: the other end of the bracket
        c = a
        fc = fa
        xlo = a        # certified bracket: N(xlo) = j, N(xhi) = j + 1
        xhi = b
        d = b - a
        e = d
        converged = False
        for _ in range(MAX_BRENT):
            if fb == 0.0:
                converged = True
                break
            a, fa, b, fb, c, fc, d, e = zeroin_sides(a, fa, b, fb, c, fc, d, e)
            # atol only where the bracket reaches down to ~0 (rigid-body or zero-frequency
            # roots, where the count jitters at the rounding level): elsewhere relative
            tol = 0.5 * (rtol * max(abs(xlo), abs(xhi)) + (atol if xlo < 1e4 * atol else 0.0))
            xm = 0.5 * (c - b)
            if xhi - xlo <= 2.0 * tol:
                converged = True
                break
            a, fa, b, d, e = zeroin_step(a, fa, b, fb, c, fc, d, e, tol, xm)
            if npt >= MAX_POINTS:
                return TOO_MANY, npt
            nx, lx = _keep(npt, b, px, pn, pl, evaluate(
                b, om2, tree, hubs, wz, wc, rep, seg, xa, h, m, ei, pc, roots, kroots, order,
                acc, zb, nb, lb, w))
            npt += 1
            if nx <= j:
                xlo = max(xlo, b)
            else:
                xhi = min(xhi, b)
            fb = _brent_value(nx, lx, j, ref)
        if not converged:
            return TOO_MANY, npt
        if fb == 0.0 and xhi - xlo > rtol * max(abs(xlo), abs(xhi)) + atol:
            # det exactly 0 at b (the top pivot's last sum can cancel to 0.0 at the root):
            # certify b by the count just around it
            wd = 0.5 * rtol * abs(b) + (atol if abs(b) < 1e4 * atol else 0.0)
            if npt + 2 > MAX_POINTS:
                return TOO_MANY, npt
            nl, ll = _keep(npt, b - wd, px, pn, pl, evaluate(
                b - wd, om2, tree, hubs, wz, wc, rep, seg, xa, h, m, ei, pc, roots, kroots,
                order, acc, zb, nb, lb, w))
            nh, lh = _keep(npt + 1, b + wd, px, pn, pl, evaluate(
                b + wd, om2, tree, hubs, wz, wc, rep, seg, xa, h, m, ei, pc, roots, kroots,
                order, acc, zb, nb, lb, w))
            npt += 2
            if nl <= j:
                xlo = max(xlo, b - wd)
            if nh >= j + 1:
                xhi = min(xhi, b + wd)
            if xhi - xlo > 2.0 * wd * (1.0 + 1e-12):
                continue          # not certified: the next pass bisects on the count
        out[j] = 0.5 * (xlo + xhi)
        out_lo[j] = xlo
        out_hi[j] = xhi
        mult[j] = 1
        j += 1
    return OK, npt


@inner
def _predict(lam, i, start, j, guess, width, floor):
    """Start value for root j at point i from the points start..i-1 of the chunk
    (constant, linear, then quadratic extrapolation; speeds equally spaced or not: the
    extrapolation is in the point index, the expected error is the last correction)."""
    k = i - start
    if k <= 0:
        width[j] = 0.0
        return
    if k == 1:
        guess[j] = lam[i - 1, j]
        width[j] = 0.0
        return
    p1 = 2.0 * lam[i - 1, j] - lam[i - 2, j]
    if k == 2:
        guess[j] = p1
        width[j] = 2.0 * abs(lam[i - 1, j] - lam[i - 2, j]) + floor
        return
    p2 = 3.0 * lam[i - 1, j] - 3.0 * lam[i - 2, j] + lam[i - 3, j]
    guess[j] = p2
    width[j] = 2.0 * abs(p2 - p1) + floor


@njit(cache=True, error_model="numpy", nogil=True)
def sweep_chunk(c, om2s, chunks, want, lam_lo, lam_hi, rtol, atol, tree, hubs, wz, wc, rep, seg,
                xa, h, m, ei, pc, roots, kroots, order, g_ext, w_ext, lam, lam_a, lam_b, mult,
                status, evals):
    """Chunk c of the speed grid: the points chunks[c] .. chunks[c + 1] - 1 (om2s[i] =
    Omega_i^2, sorted ascending within the chunk), each from the roots of the previous
    points (``_predict``), the chunk's first point from g_ext, w_ext [point, root] (start
    values and widths; w_ext <= 0: cold start). lam_lo[i], lam_hi[i]: search bounds. Fills
    rows of lam, lam_a, lam_b, mult [point, root], status and evals [point]. Releases the
    GIL: ``sweep_speeds`` runs the chunks on threads."""
    guess = np.zeros(want)
    width = np.zeros(want)
    start = chunks[c]
    for i in range(chunks[c], chunks[c + 1]):
        for j in range(want):
            _predict(lam, i, start, j, guess, width,
                     1e-12 * abs(lam[i - 1, j]) + atol if i > start else 0.0)
            if i - start == 1:
                # one previous point: a relative step of 1e-4 to start bracketing
                width[j] = 1e-4 * abs(guess[j]) + 1e3 * atol
            elif i == start and w_ext[i, j] > 0.0:
                guess[j] = g_ext[i, j]
                width[j] = w_ext[i, j]
        st, ne = solve_speed(om2s[i], want, lam_lo[i], lam_hi[i], guess, width, rtol, atol,
                             tree, hubs, wz, wc, rep, seg, xa, h, m, ei, pc, roots,
                             kroots, order, lam[i], lam_a[i], lam_b[i], mult[i])
        status[i] = st
        evals[i] = ne
        if st != OK:
            start = i + 1          # no extrapolation across a failed point


def sweep_speeds(*args):
    """All speeds: ``sweep_chunk(c, *args)`` for every chunk c of ``args[1]`` (chunks), the
    chunks on parallel threads (one per chunk; the kernel releases the GIL, so they run on
    separate cores, writing disjoint rows of the outputs). A thread pool instead of a
    ``prange`` loop: the same parallel sweep without compiling the solver a second time
    into a parallel region (Numba's parfor lowering builds its own copy of the call graph).
    """
    nch = args[1].shape[0] - 1
    if nch == 1:
        sweep_chunk(0, *args)
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=nch) as pool:
        for f in [pool.submit(sweep_chunk, c, *args) for c in range(nch)]:
            f.result()
