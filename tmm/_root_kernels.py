"""Root-finding layer of the TMM kernels: the Laguerre search on the tree's determinant.

One search, written once, for every lumped solve: ``tmm.modes`` (``_undamped_kernels.
tree_roots``), ``tmm.frequencies`` and every ``tmm.frequencies_grid`` point
(``_undamped_kernels.tree_frequencies``). It evaluates the lumped tree of ``_tree_kernels``
itself (``lam_eval``: count and log-determinant derivatives; ``count_real``: count only),
so it is one compiled function with its state in local variables: an earlier "caller
evaluates, search proposes" form (about fifteen small kernels exchanging a state array)
cost twice the time per solve and more compile time.

Laguerre search on a real-rooted, pole-free determinant (undamped)
-------------------------------------------------------------------
For lam = omega^2 the tree gives, at a point x:

* a FULL evaluation: N(x) = number of eigenvalues below x (the Sturm / Wittrick-Williams
  count), G = d log|det| / dlam and H = -d2 log|det| / dlam2 of det(K - lam M), a
  polynomial of degree ``n_dof`` with real roots only and no pole;
* a COUNT evaluation: N(x) only.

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
roots. A root then costs about four evaluations. A step from a start far left of the root
(its G and H then carry the deflation's cancellation) can overshoot it by rounding (N > found
at the step); then, once per root, one Laguerre step leftwards from that right point (its
G and H from the ring) gives the root, certified by two counts SIDE relative either side of
it (instead of bisecting the wide bracket and stepping again: two evaluations less, the
root as accurate). The frequencies-only path takes these steps (``RIGHT_STEPS``); ``tmm.modes``
does not (``NO_RIGHT_STEPS``): the roots agree to rounding (~1e-14), but its recorded goldens
hold derived figures to the last bit (the relative gap of a near-double pair, sensitivities of
round-off size), which a root moved by 1e-15 changes.

Arrays: ``roots`` (float64[n_dof + 1], lam entries ascending, the zero roots first), ``ring``
(float64[4, RING]: x, g, h, n; g = NaN for a count-only point), ``rec`` (float64[n_dof + 1,
REC]: one row per accepted root or cluster: lam, multiplicity, lo, hi, evaluations spent on
it, certified 0/1, method LAGUERRE / CLUSTER) and the tree's work arrays (``work``
float64[3, nf] zeros, ``acc`` float64[nf], ``tops`` float64[components]); a caller that keeps
them (``scratch_size``) allocates nothing per solve.
"""
from __future__ import annotations

import math

import numpy as np
from rotortrain.common.numba_cache import njit

from ._tree_kernels import count_real, lam_eval

kernel = njit(cache=True, error_model="numpy")
inner = njit(cache=True, error_model="numpy", no_cpython_wrapper=True,
             no_cfunc_wrapper=True)   # called from kernels only: no Python wrapper
# inlined by Numba into their callers (no arrays passed by value, views made and released
# once: ~0.45 us of a 2.8 us tmm.frequencies solve on wang_xia_2022)
inlined = njit(cache=True, error_model="numpy", inline="always")

CERT = 2e-12          # certificate width, relative in lam (1e-12 in omega)
STEP_TOL = 1e-13      # a Laguerre step below this (relative) has converged
FAR = 1e-3            # a start point this close (relative) to a deflated root is not used
NEAR = 1e-4           # an overshoot this close to lo: certify from the left of hi
SIDE = 0.45 * CERT    # a two-sided certificate: counts this far (relative) either side
RING = 16             # evaluated points kept for starting later roots
MAX_LAGUERRE = 30     # Laguerre steps per root before bisection only
MAX_BISECT = 300      # bisection steps per root (a finite bracket needs < 120)
MAX_DOWN = 400        # factor-1e-3 steps looking for a left point
MAX_UP = 2000         # doublings looking for a right point
REC = 7

DONE, FULL, COUNT = 0, 1, 2
# flags as np.bool_ (a literal True / False would compile the search once more for it)
RIGHT_STEPS = np.bool_(True)
NO_RIGHT_STEPS = np.bool_(False)
LAGUERRE, CLUSTER = 0, 1
PH_DOWN, PH_START, PH_INNER, PH_EXPAND, PH_CLUSTER = 0, 1, 2, 3, 4


@inner
def scratch_size(n_dof, nf, n_comp):
    """Floats of a scratch buffer holding roots, ring, rec and the tree's work arrays."""
    return (n_dof + 1) + 4 * RING + (n_dof + 1) * REC + 4 * nf + n_comp


@inlined
def _deflate(x, g, h, roots, found):
    """G and H with the found roots (entries, ascending) removed."""
    for j in range(found):
        t = 1.0 / (x - roots[j])
        g -= t
        h -= t * t
    return g, h


@inner
def laguerre_search(tree, n_dof, n_zero, want, lam_hi, mult_tol, x_down, left, right, n_eval0,
                    right_steps, roots, ring, rec, work, acc, tops):
    """Run the search for the first ``want`` entries (the ``n_zero`` zero roots included).

    x_down: the first point to evaluate (x 1e-3 until the count is <= n_zero); left =
    (x, n, g, h): a point already evaluated in full, taken first (n < 0: none); right =
    (x, n): a known right point (n < 0: none; n caps ``want``, e.g. the search cap lam_cap);
    lam_hi: where to look for a right point if none is known (x 2 until the count says so).
    n_eval0: evaluations the caller spent already (charged to the first root). right_steps
    (``RIGHT_STEPS`` / ``NO_RIGHT_STEPS``): after an overshoot, the leftward step from the
    right point (see the module docstring) or the bisection.
    Returns (found entries, records, evaluations, bisection steps, certified, uncertified);
    evaluations include n_eval0 and the ``left`` point.
    """
    found = min(n_zero, want)
    for j in range(found):
        roots[j] = 0.0
    phase = PH_DOWN
    lo_x = lo_n = gd = hd = 0.0
    hi_x, hi_n = math.inf, -1.0
    pend = -1.0
    rpend = -1.0
    rtried = not right_steps
    steps = nb = moves = 0
    m = 1
    x = x_down
    refull = False
    n_ring = head = 0
    n_bis = n_cert = n_bad = n_rec = 0
    n_eval = last = n_eval0
    pre = left[1] >= 0.0
    rx, rn = right
    pend_right = rn >= 0.0
    if pend_right:
        want = min(want, int(rn))
    for _ in range(1 << 22):
        if pend_right and not pre:      # the known right point, after the ``left`` one
            ring[0, head], ring[1, head], ring[2, head], ring[3, head] = (
                rx, math.nan, math.nan, rn)
            head = (head + 1) % RING
            n_ring = min(n_ring + 1, RING)
            if rn > found and (hi_n < 0 or rx < hi_x):
                hi_x, hi_n = rx, rn
            pend_right = False
        # ---- the next point and what is wanted there, or an acceptance
        accept = check = certified = False
        value = n = g = h = 0.0
        method = LAGUERRE
        req = DONE
        if pre:
            x, n, g, h = left
            req = FULL
        elif found >= want:
            break
        elif refull:
            refull = False
            req = FULL
        elif phase == PH_DOWN or phase == PH_EXPAND:
            req = FULL
        elif phase == PH_CLUSTER:
            mid = 0.5 * (lo_x + hi_x)
            if hi_x - lo_x <= mult_tol * hi_x or mid <= lo_x or mid >= hi_x:
                accept, value, certified, method = True, mid, True, CLUSTER
            else:
                x, req = mid, COUNT
        else:
            if phase == PH_START:       # start from the best kept point
                best = -1
                for q in range(n_ring):
                    if ring[3, q] <= found and not math.isnan(ring[1, q]) and (
                            best < 0 or ring[0, q] > ring[0, best]):
                        far = True      # at least FAR (relative) from every found root
                        for j in range(found - 1, -1, -1):
                            r = roots[j]
                            if abs(ring[0, q] - r) < FAR * max(ring[0, q], r):
                                far = False
                                break
                            if r < ring[0, q] * (1.0 - FAR):
                                break
                        if far:
                            best = q
                if best < 0:            # none far enough: the largest left point
                    for q in range(n_ring):
                        if ring[3, q] <= found and not math.isnan(ring[1, q]) and (
                                best < 0 or ring[0, q] > ring[0, best]):
                            best = q
                lo_x, lo_n = ring[0, best], ring[3, best]
                gd, hd = _deflate(lo_x, ring[1, best], ring[2, best], roots, found)
                if hi_n <= found:
                    hi_x, hi_n = math.inf, -1.0
                for q in range(n_ring):  # tightest kept point right of the next root
                    if ring[3, q] > found and ring[0, q] < hi_x:
                        hi_x, hi_n = ring[0, q], ring[3, q]
                steps = nb = 0
                pend = rpend = -1.0
                rtried = not right_steps
                phase = PH_INNER
            # the next point of the current root
            nd = n_dof - found
            if rpend < 0.0 and steps < MAX_LAGUERRE and nb < MAX_BISECT:
                s2 = (nd - 1.0) * (nd * hd - gd * gd)
                den = math.sqrt(s2 if s2 > 0.0 else 0.0) - gd
                if den > 0.0:           # den = inf: lo_x is an exact zero of a pivot
                    cand = lo_x + nd / den
                    if cand >= lo_x and cand < hi_x:
                        if cand - lo_x <= STEP_TOL * cand and lo_n == found:
                            pend = cand
                            xe = cand * (1.0 + 0.5 * CERT)
                            if xe < hi_x:
                                x, req = xe, COUNT
                        elif cand > lo_x:
                            x, req = cand, FULL
                    elif (cand >= hi_x and lo_n == found and hi_n > found
                          and hi_x - lo_x <= NEAR * hi_x):
                        pend = hi_x     # the root is just below hi (a rounding overshoot)
                        xe = hi_x * (1.0 - 0.5 * CERT)
                        if xe > lo_x:
                            x, req = xe, COUNT
                    elif cand >= hi_x and hi_n == found + 1 and not rtried:
                        # overshoot from far left: a Laguerre step leftwards from hi (its
                        # derivatives from the ring), certified by two counts
                        rtried = True
                        for q in range(n_ring):
                            if ring[0, q] == hi_x and not math.isnan(ring[1, q]):
                                gr, hr = _deflate(hi_x, ring[1, q], ring[2, q], roots, found)
                                s2 = (nd - 1.0) * (nd * hr - gr * gr)
                                den = math.sqrt(s2 if s2 > 0.0 else 0.0) + gr
                                if den > 0.0:
                                    cl = hi_x - nd / den
                                    if cl > lo_x and hi_x - cl <= NEAR * hi_x:
                                        rpend = pend = cl
                                break
            if rpend > 0.0:             # the estimate from the right: a count either side
                xe = rpend * (1.0 + SIDE)
                if xe < hi_x:
                    x, req = xe, COUNT
                else:
                    xe = rpend * (1.0 - SIDE)
                    if xe > lo_x:
                        x, req = xe, COUNT
            if req == DONE:
                if hi_n < 0:            # no right point yet: find one
                    phase = PH_EXPAND
                    moves = 0
                    x, req = max(lam_hi, 2.0 * lo_x), FULL
                elif not (lo_n == found and hi_x - lo_x <= CERT * hi_x) and nb < MAX_BISECT:
                    n_bis += 1
                    nb += 1
                    pend = rpend = -1.0
                    req = FULL
                    x = math.sqrt(lo_x * hi_x) if lo_x > 0.0 and hi_x > 4.0 * lo_x else (
                        0.5 * (lo_x + hi_x))
                else:
                    check = True
        # ---- evaluate and classify the point
        if req != DONE:
            if pre:
                pre = False
            elif req == COUNT:
                n = count_real(tree, x, acc, tops)[0]
                g = h = 0.0
            else:
                n, c, g, h = lam_eval(tree, x, work)
            n_eval += 1
            if req == FULL:
                ring[0, head], ring[1, head], ring[2, head], ring[3, head] = x, g, h, n
                head = (head + 1) % RING
                n_ring = min(n_ring + 1, RING)
            if phase == PH_DOWN:
                if req == FULL and n <= found:
                    phase = PH_START
                else:
                    if hi_n < 0 or n < hi_n:
                        hi_x, hi_n = x, n
                    moves += 1
                    x = x * 1e-3
                    if moves >= MAX_DOWN:
                        phase = PH_START
            elif phase == PH_EXPAND:
                if n > found:
                    hi_x, hi_n = x, n
                    phase = PH_INNER
                else:
                    lo_x, lo_n = x, n
                    gd, hd = _deflate(x, g, h, roots, found)
                    pend = -1.0
                    moves += 1
                    x = 2.0 * x
                    if moves >= MAX_UP:
                        phase = PH_INNER
            elif phase == PH_CLUSTER:
                if n <= found:
                    lo_x, lo_n = x, n
                elif n >= found + m:
                    hi_x, hi_n = x, n
                else:                   # the cluster splits: two close roots, not one
                    hi_x, hi_n = x, n
                    pend = -1.0
                    phase = PH_INNER
                    check = True
            else:
                steps += 1
                check = True
                if req == COUNT:
                    if n > found:
                        hi_x, hi_n = x, n
                        if rpend > 0.0 and x < rpend:   # the estimate was right of the root
                            rpend = pend = -1.0
                    elif n == found and (pend == hi_x or (rpend > 0.0 and x < rpend)):
                        lo_x, lo_n = x, n   # left certificate: no Laguerre step needed
                    else:
                        refull = True       # a new left point: the derivatives too
                        check = False
                        rpend = pend = -1.0
                elif n > found:
                    hi_x, hi_n = x, n
                else:
                    lo_x, lo_n = x, n
                    gd, hd = _deflate(x, g, h, roots, found)
                    pend = -1.0
        # ---- accept the current root if its bracket is certified (or the budget is spent)
        if check:
            certified = lo_n == found and hi_n > found and hi_x - lo_x <= CERT * hi_x
            if certified or nb >= MAX_BISECT:
                m = int(max(hi_n - found, 1.0))
                if m > 1 and certified and mult_tol < CERT:
                    phase = PH_CLUSTER
                else:
                    v = pend
                    if not (v >= lo_x and v <= hi_x):     # Laguerre from lo, clipped
                        v = -1.0
                        nd = n_dof - found
                        s2 = (nd - 1.0) * (nd * hd - gd * gd)
                        den = math.sqrt(s2 if s2 > 0.0 else 0.0) - gd
                        if den > 0.0:
                            v = min(lo_x + nd / den, hi_x)
                    value = v if (v >= lo_x and v <= hi_x) else 0.5 * (lo_x + hi_x)
                    accept, method = True, LAGUERRE if m == 1 else CLUSTER
        if accept:
            for _ in range(m):
                if found < want:
                    roots[found] = value
                    found += 1
            rec[n_rec, 0], rec[n_rec, 1], rec[n_rec, 2], rec[n_rec, 3] = value, m, lo_x, hi_x
            rec[n_rec, 4] = n_eval - last
            rec[n_rec, 5] = 1.0 if certified else 0.0
            rec[n_rec, 6] = method
            last = n_eval
            n_rec += 1
            if certified:
                n_cert += 1
            else:
                n_bad += 1
            phase = PH_START
    return found, n_rec, n_eval, n_bis, n_cert, n_bad


@inlined
def search_views(scr, n_dof, nf, n_comp):
    """(roots, ring, rec, work, acc, tops) of ``laguerre_search`` as views of a scratch
    buffer of ``scratch_size(n_dof, nf, n_comp)`` zeros (``work`` is returned to zeros)."""
    a = n_dof + 1
    b = a + 4 * RING
    c = b + (n_dof + 1) * REC
    d = c + 3 * nf
    return (scr[:a], scr[a:b].reshape((4, RING)), scr[b:c].reshape((n_dof + 1, REC)),
            scr[c:d].reshape((3, nf)), scr[d:d + nf], scr[d + nf:d + nf + n_comp])
