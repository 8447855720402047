"""Root-finding layer of the TMM kernels: written once, driven by any frequency function.

Every search here is *reverse communication*: the search never calls a model. It says which
point it wants evaluated next (``laguerre_next`` -> (x, request)), the caller evaluates its
own frequency function there (the lumped tree of ``_tree_kernels``, or any other transfer
chain) and hands the values back (``laguerre_take``). So one compiled search serves every
evaluator (Numba cannot cache a kernel that takes a function as an argument), and the
evaluator's loop stays in the caller's layer.

Laguerre search on a real-rooted, pole-free determinant (undamped)
-------------------------------------------------------------------
For lam = omega^2 the caller returns, at a point x:

* request FULL:  N(x) = number of eigenvalues below x (the Sturm / Wittrick-Williams count),
  G = d log|det| / dlam and H = -d2 log|det| / dlam2 of det(K - lam M), a polynomial of
  degree ``n_dof`` with real roots only and no pole;
* request COUNT: N(x) only (g, h ignored).

Roots come in ascending order. The roots already found are deflated from G and H (Maehly), so
the next root is the smallest root of a real-rooted polynomial, and Laguerre's method from any
point on its left converges to it monotonically and cubically. The count classifies every
evaluated point (left: N <= found; right: N > found), so no step can make a false root: a step
that leaves the bracket, or too many steps, falls back to bisection on the count. A root, or a
cluster of m roots (m entries), is accepted only on a count certificate N(lo) = found,
N(hi) = found + m with hi - lo <= CERT hi (1e-12 relative in omega); a cluster (m > 1) is then
bisected on the count to ``mult_tol`` relative in lam and reported at the midpoint (a multiple
root has no cubic Laguerre convergence). Every evaluated point is kept in a small ring; the
next root starts from the largest kept point left of it that is far enough from the deflated
roots. A root then costs about four evaluations.

State: ``st`` (float64[STATE]), ``roots`` (float64[n_dof + 1], lam entries ascending, the
zero roots first), ``ring`` (float64[4, RING]: x, g, h, n; g = NaN for a count-only point) and
``rec`` (float64[n_dof + 1, REC]: one row per accepted root or cluster: lam, multiplicity, lo,
hi, evaluations spent on it, certified 0/1, method LAGUERRE / CLUSTER).

Use (see ``_undamped_kernels.tree_roots`` for the lumped tree)::

    st, roots, ring, rec = laguerre_state(n_dof)
    laguerre_start(st, roots, n_dof, n_zero, want, lam_hi, mult_tol)
    laguerre_take(st, roots, ring, rec, x0, FULL, n, g, h)   # a left point (N <= n_zero)
    laguerre_right(st, ring, x1, n1)                          # optional: a known right point
    while True:
        x, req = laguerre_next(st, roots, ring, rec)
        if req == DONE: break
        n, g, h = (evaluate there)
        laguerre_take(st, roots, ring, rec, x, req, n, g, h)
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

kernel = njit(cache=True, error_model="numpy")

CERT = 2e-12          # certificate width, relative in lam (1e-12 in omega)
STEP_TOL = 1e-13      # a Laguerre step below this (relative) has converged
FAR = 1e-3            # a start point this close (relative) to a deflated root is not used
NEAR = 1e-4           # an overshoot this close to lo: certify from the left of hi
RING = 16             # evaluated points kept for starting later roots
MAX_LAGUERRE = 30     # Laguerre steps per root before bisection only
MAX_BISECT = 300      # bisection steps per root (a finite bracket needs < 120)
MAX_DOWN = 400        # factor-1e-3 steps looking for a left point
MAX_UP = 2000         # doublings looking for a right point

DONE, FULL, COUNT = 0, 1, 2
LAGUERRE, CLUSTER = 0, 1
PH_DOWN, PH_START, PH_INNER, PH_EXPAND, PH_CLUSTER, PH_DONE = 0, 1, 2, 3, 4, 5
(S_NDOF, S_WANT, S_FOUND, S_PHASE, S_LOX, S_LON, S_HIX, S_HIN, S_GD, S_HD, S_PEND, S_STEPS,
 S_NB, S_X, S_REFULL, S_NRING, S_HEAD, S_NEVAL, S_NBIS, S_NCERT, S_NBAD, S_LAMHI, S_MTOL,
 S_MOVES, S_NREC, S_LAST, S_M) = range(27)
STATE = 27
REC = 7


@kernel
def laguerre_state(n_dof):
    """Fresh work arrays (st, roots, ring, rec) of a search of degree ``n_dof``."""
    return (np.zeros(STATE), np.zeros(n_dof + 1), np.zeros((4, RING)),
            np.zeros((n_dof + 1, REC)))


@kernel
def scratch_size(n_dof):
    """Floats of a scratch buffer for ``laguerre_views`` (a caller that keeps one per model
    allocates nothing per solve)."""
    return STATE + (n_dof + 1) + 4 * RING + (n_dof + 1) * REC


@kernel
def laguerre_views(scr, n_dof):
    """(st, roots, ring, rec) as views of a scratch buffer of ``scratch_size(n_dof)`` floats."""
    a = STATE
    b = a + n_dof + 1
    c = b + 4 * RING
    return (scr[:a], scr[a:b], scr[b:c].reshape((4, RING)),
            scr[c:c + (n_dof + 1) * REC].reshape((n_dof + 1, REC)))


@kernel
def laguerre_start(st, roots, n_dof, n_zero, want, lam_hi, mult_tol):
    """Start a search for the first ``want`` entries (the ``n_zero`` zero roots included) of
    a real-rooted polynomial of degree ``n_dof``; ``lam_hi``: where to start looking for a
    right point if none is known (x 2 until the count says so)."""
    st[:] = 0.0
    st[S_NDOF] = n_dof
    st[S_WANT] = want
    found = min(n_zero, want)
    for j in range(found):
        roots[j] = 0.0
    st[S_FOUND] = found
    st[S_HIX] = math.inf
    st[S_HIN] = -1.0
    st[S_LAMHI] = lam_hi
    st[S_MTOL] = mult_tol
    st[S_PHASE] = PH_DOWN


@kernel
def _push(st, ring, x, g, h, n):
    head = int(st[S_HEAD])
    ring[0, head], ring[1, head], ring[2, head], ring[3, head] = x, g, h, n
    st[S_HEAD] = (head + 1) % RING
    st[S_NRING] = min(st[S_NRING] + 1, RING)


@kernel
def _deflate(x, g, h, roots, found):
    """G and H with the found roots (entries, ascending) removed."""
    for j in range(found):
        t = 1.0 / (x - roots[j])
        g -= t
        h -= t * t
    return g, h


@kernel
def _far(x, roots, found):
    """True when x is at least FAR (relative) from every found root."""
    for j in range(found - 1, -1, -1):
        r = roots[j]
        if abs(x - r) < FAR * max(x, r):
            return False
        if r < x * (1.0 - FAR):
            return True
    return True


@kernel
def laguerre_right(st, ring, x, n):
    """A right point known to the caller (count ``n`` at ``x``), e.g. the search cap."""
    _push(st, ring, x, math.nan, math.nan, n)
    if n > st[S_FOUND] and (st[S_HIN] < 0 or x < st[S_HIX]):
        st[S_HIX], st[S_HIN] = x, n


@kernel
def laguerre_cap(st, ring, x, n):
    """Search only below x (count ``n`` there): fewer entries wanted, and a right point."""
    st[S_WANT] = min(st[S_WANT], n)
    laguerre_right(st, ring, x, n)


@kernel
def _choose_start(st, roots, ring):
    found = int(st[S_FOUND])
    nr = int(st[S_NRING])
    best = -1
    for q in range(nr):
        if (ring[3, q] <= found and not math.isnan(ring[1, q])
                and (best < 0 or ring[0, q] > ring[0, best]) and _far(ring[0, q], roots, found)):
            best = q
    if best < 0:            # none far enough: the largest left point
        for q in range(nr):
            if ring[3, q] <= found and not math.isnan(ring[1, q]) and (
                    best < 0 or ring[0, q] > ring[0, best]):
                best = q
    st[S_LOX] = ring[0, best]
    st[S_LON] = ring[3, best]
    st[S_GD], st[S_HD] = _deflate(ring[0, best], ring[1, best], ring[2, best], roots, found)
    if st[S_HIN] <= found:
        st[S_HIX], st[S_HIN] = math.inf, -1.0
    for q in range(nr):      # tightest kept point right of the next root
        if ring[3, q] > found and ring[0, q] < st[S_HIX]:
            st[S_HIX], st[S_HIN] = ring[0, q], ring[3, q]
    st[S_STEPS] = 0.0
    st[S_NB] = 0.0
    st[S_PEND] = -1.0
    st[S_PHASE] = PH_INNER


@kernel
def _inner(st):
    """The next point of the current root: (x, request), or (-1, DONE) for none."""
    found = st[S_FOUND]
    lo_x, lo_n, hi_x, hi_n = st[S_LOX], st[S_LON], st[S_HIX], st[S_HIN]
    gd, hd = st[S_GD], st[S_HD]
    nd = st[S_NDOF] - found
    if st[S_STEPS] < MAX_LAGUERRE and st[S_NB] < MAX_BISECT:
        s2 = (nd - 1.0) * (nd * hd - gd * gd)
        den = math.sqrt(s2 if s2 > 0.0 else 0.0) - gd
        if den > 0.0:               # den = inf: lo_x is an exact zero of a pivot
            cand = lo_x + nd / den
            if cand >= lo_x and cand < hi_x:
                if cand - lo_x <= STEP_TOL * cand and lo_n == found:
                    st[S_PEND] = cand
                    xe = cand * (1.0 + 0.5 * CERT)
                    if xe < hi_x:
                        return xe, COUNT
                elif cand > lo_x:
                    return cand, FULL
            elif (cand >= hi_x and lo_n == found and hi_n > found
                  and hi_x - lo_x <= NEAR * hi_x):
                st[S_PEND] = hi_x       # the root is just below hi (a rounding-level overshoot)
                xe = hi_x * (1.0 - 0.5 * CERT)
                if xe > lo_x:
                    return xe, COUNT
    if hi_n < 0:                        # no right point yet: find one
        st[S_PHASE] = PH_EXPAND
        st[S_MOVES] = 0.0
        return max(st[S_LAMHI], 2.0 * lo_x), FULL
    if not (lo_n == found and hi_x - lo_x <= CERT * hi_x) and st[S_NB] < MAX_BISECT:
        st[S_NBIS] += 1
        st[S_NB] += 1
        st[S_PEND] = -1.0
        if lo_x > 0.0 and hi_x > 4.0 * lo_x:
            return math.sqrt(lo_x * hi_x), FULL
        return 0.5 * (lo_x + hi_x), FULL
    return -1.0, DONE


@kernel
def _record(st, roots, rec, value, m, certified, method):
    found = int(st[S_FOUND])
    for _ in range(m):
        if found < st[S_WANT]:
            roots[found] = value
            found += 1
    st[S_FOUND] = found
    k = int(st[S_NREC])
    rec[k, 0], rec[k, 1], rec[k, 2], rec[k, 3] = value, m, st[S_LOX], st[S_HIX]
    rec[k, 4] = st[S_NEVAL] - st[S_LAST]
    rec[k, 5] = 1.0 if certified else 0.0
    rec[k, 6] = method
    st[S_LAST] = st[S_NEVAL]
    st[S_NREC] = k + 1
    if certified:
        st[S_NCERT] += 1
    else:
        st[S_NBAD] += 1
    st[S_PHASE] = PH_START


@kernel
def _laguerre_from_lo(st):
    """The Laguerre estimate from the left end of the bracket, clipped to the bracket (a
    root whose count is rounding noise within 1e-13 of it can leave a bracket whose last
    step was not taken: its left end is still a point with accurate derivatives)."""
    nd = st[S_NDOF] - st[S_FOUND]
    gd, hd = st[S_GD], st[S_HD]
    s2 = (nd - 1.0) * (nd * hd - gd * gd)
    den = math.sqrt(s2 if s2 > 0.0 else 0.0) - gd
    if not den > 0.0:
        return -1.0
    return min(st[S_LOX] + nd / den, st[S_HIX])


@kernel
def _check(st, roots, rec):
    """Accept the current root if its bracket is certified (or the budget is spent)."""
    found = st[S_FOUND]
    lo_x, hi_x = st[S_LOX], st[S_HIX]
    certified = st[S_LON] == found and st[S_HIN] > found and hi_x - lo_x <= CERT * hi_x
    if not (certified or st[S_NB] >= MAX_BISECT):
        return
    m = int(max(st[S_HIN] - found, 1.0))
    if m > 1 and certified and st[S_MTOL] < CERT:
        st[S_M] = m
        st[S_PHASE] = PH_CLUSTER
        return
    pend = st[S_PEND]
    if not (pend >= lo_x and pend <= hi_x):
        pend = _laguerre_from_lo(st)
    value = pend if (pend >= lo_x and pend <= hi_x) else 0.5 * (lo_x + hi_x)
    _record(st, roots, rec, value, m, certified, LAGUERRE if m == 1 else CLUSTER)


@kernel
def laguerre_next(st, roots, ring, rec):
    """The next point to evaluate and what is wanted there: (x, FULL / COUNT), or (0, DONE)."""
    for _ in range(1 << 20):
        if st[S_FOUND] >= st[S_WANT] or st[S_PHASE] == PH_DONE:
            st[S_PHASE] = PH_DONE
            return 0.0, DONE
        ph = st[S_PHASE]
        if st[S_REFULL] > 0.0:
            st[S_REFULL] = 0.0
            return st[S_X], FULL
        if ph == PH_DOWN or ph == PH_EXPAND:
            return st[S_X], FULL
        if ph == PH_CLUSTER:
            lo_x, hi_x = st[S_LOX], st[S_HIX]
            mid = 0.5 * (lo_x + hi_x)
            if hi_x - lo_x <= st[S_MTOL] * hi_x or mid <= lo_x or mid >= hi_x:
                _record(st, roots, rec, 0.5 * (lo_x + hi_x), int(st[S_M]), True, CLUSTER)
                continue
            st[S_X] = mid
            return mid, COUNT
        if ph == PH_START:
            _choose_start(st, roots, ring)
        x, req = _inner(st)
        if req != DONE:
            st[S_X] = x
            return x, req
        if st[S_PHASE] == PH_INNER:
            _check(st, roots, rec)
    st[S_PHASE] = PH_DONE
    return 0.0, DONE


@kernel
def laguerre_take(st, roots, ring, rec, x, req, n, g, h):
    """The caller's values at x (g, h unused for COUNT): update brackets, maybe accept."""
    st[S_NEVAL] += 1
    found = st[S_FOUND]
    ph = st[S_PHASE]
    if req == FULL:
        _push(st, ring, x, g, h, n)
    if ph == PH_DOWN:
        if req == FULL and n <= found:
            st[S_PHASE] = PH_START
            return
        if st[S_HIN] < 0 or n < st[S_HIN]:
            st[S_HIX], st[S_HIN] = x, n
        st[S_MOVES] += 1
        st[S_X] = x * 1e-3
        if st[S_MOVES] >= MAX_DOWN:
            st[S_PHASE] = PH_START
        return
    if ph == PH_EXPAND:
        if n > found:
            st[S_HIX], st[S_HIN] = x, n
            st[S_PHASE] = PH_INNER
        else:
            st[S_LOX], st[S_LON] = x, n
            st[S_GD], st[S_HD] = _deflate(x, g, h, roots, int(found))
            st[S_PEND] = -1.0
            st[S_MOVES] += 1
            st[S_X] = 2.0 * x
            if st[S_MOVES] >= MAX_UP:
                st[S_PHASE] = PH_INNER
        return
    if ph == PH_CLUSTER:
        if n <= found:
            st[S_LOX], st[S_LON] = x, n
        elif n >= found + st[S_M]:
            st[S_HIX], st[S_HIN] = x, n
        else:                       # the cluster splits: two close roots, not one
            st[S_HIX], st[S_HIN] = x, n
            st[S_PEND] = -1.0
            st[S_PHASE] = PH_INNER
            _check(st, roots, rec)
        return
    st[S_STEPS] += 1
    if req == COUNT:
        if n > found:
            st[S_HIX], st[S_HIN] = x, n
        elif n == found and st[S_PEND] == st[S_HIX]:
            st[S_LOX], st[S_LON] = x, n     # left certificate: no Laguerre step needed
        else:
            st[S_REFULL] = 1.0              # a new left point: the derivatives too
            return
    else:
        if n > found:
            st[S_HIX], st[S_HIN] = x, n
        else:
            st[S_LOX], st[S_LON] = x, n
            st[S_GD], st[S_HD] = _deflate(x, g, h, roots, int(found))
            st[S_PEND] = -1.0
    _check(st, roots, rec)
