"""Undamped drivers of the lumped TMM kernels: certified roots, shapes, one call per solve.

``tree_roots`` runs the Laguerre search of ``_root_kernels`` (on the tree's ``lam_eval``:
count, d log|det| / dlam, d2 log|det| / dlam2) and certifies every root by fresh counts;
``undamped_result`` adds the shapes (``_shape_kernels.eigenvectors``) and is the one entry
of every undamped tree solve (packed arrays in, the listing and the station vectors out:
``tmm.modes``, ``tmm.natural_frequencies``, the skeleton of the damped path and the
gyroscopic 'mbc' path, which calls ``_cyclic_kernels.cyclic_modes`` beside it);
``tree_frequencies`` the entry of ``tmm.frequencies`` and of every ``tmm.frequencies_grid``
point (the same search, no shapes).
"""
from __future__ import annotations

import math

import numpy as np
from rotortrain.common.numba_cache import njit

from ._compile import DSHAFT, SHAFT, FlatDamping
from ._root_kernels import (CERT, LAGUERRE, NO_RIGHT_STEPS, RIGHT_STEPS, laguerre_search,
                            scratch_size, search_views)
from ._shape_kernels import eigenvectors, real_rows
from ._tree_kernels import count_real, lam_eval, unpack


kernel = njit(cache=True, error_model="numpy")   # x/0 gives inf/nan, guarded where it matters
inner = njit(cache=True, error_model="numpy", no_cpython_wrapper=True,
             no_cfunc_wrapper=True)   # called from kernels only: no Python wrapper
# A literal argument (0, True) in a call from one kernel to another compiles the callee for
# Literal[int](0) / Literal[bool](True) besides int64 / bool (Numba types the first pass with
# the literal): kernels pass np.int64(0) instead, so each callee compiles once.
BRENT, BISECTION, LAGUERRE_ROOT = 0, 1, 2   # per-root method codes (BRENT: no longer made)
LAM_MAX = 1e300      # rad^2/s^2: the search never counts beyond (a huge fmax: see tree_roots)
HEAD = 8            # header of the ``tree_frequencies`` scratch: n_dof, n_zero, 4 statistics


@inner
def tree_roots(tree, n_dof, n_zero, omega_lo, omega_hi, omega_cap, want, rtol_mult):
    """Natural frequencies (rad/s) of the undamped tree, certified by the count.

    want: number of entries wanted counting the n_zero zero-frequency ones (<= n_dof).
    omega_cap > 0: only roots below omega_cap; else widen the range until ``want`` are in.
    The search range [wl, wh] (rad/s): wl = omega_lo / 1000^j until N(wl) <= n_zero, wh =
    omega_cap or omega_hi x 2^j until N(wh) >= want; a cap above the guess omega_hi is
    approached the same way (wh = min(omega_hi x 2^j, omega_cap)), so a huge cap (fmax 1e300)
    stops where the count says every wanted root is in, never squaring the cap itself (the
    certificate fails if wh^2 passes LAM_MAX before the count is reached). Roots: the Laguerre search of
    ``_root_kernels`` on the pole-free log-determinant (``lam_eval``), clusters bisected on
    the count to ``rtol_mult`` relative in omega. Certificate: fresh counts just below and
    above every root (1e-9 relative, or the midpoint to a neighbour), which must jump by the
    multiplicity and nowhere else; the clamped count there tells a root on a pole (a
    cancelled root: the clamped count jumps within 1e-13 of it too).

    Returns (roots, mult, method, evals, br_lo, br_hi, cert_lo, cert_hi, cert_jump,
    stats) with stats = [evaluations, Laguerre roots, poles in range not on a root,
    cancelled, clusters (count-bisection roots), certificate_evaluations, staircase_ok,
    omega_lo, omega_hi].
    """
    nf = tree.kind.shape[0]
    n_comp = tree.tops.shape[0]
    lam_roots, ring, rec, work, acc, tops = search_views(
        np.zeros(scratch_size(n_dof, nf, n_comp)), n_dof, nf, n_comp)
    n_eval = 0
    wl = omega_lo
    nl, cl, gl, hl = lam_eval(tree, wl * wl, work)
    n_eval += 1
    for _ in range(200):
        if nl <= n_zero:
            break
        wl *= 1e-3
        nl, cl, gl, hl = lam_eval(tree, wl * wl, work)
        n_eval += 1
    if omega_cap > 0.0 and omega_cap <= max(omega_hi, 2.0 * wl):
        wh = omega_cap
        nh, ch = count_real(tree, wh * wh, acc, tops)
        n_eval += 1
    else:       # no cap, or one above the guess: widen from the guess, never beyond the cap
        wh = max(omega_hi, 2.0 * wl)
        nh, ch = count_real(tree, wh * wh, acc, tops)
        n_eval += 1
        for _ in range(2000):
            if nh >= want or (omega_cap > 0.0 and wh >= omega_cap) or wh * wh > LAM_MAX:
                break
            wh *= 2.0
            if omega_cap > 0.0:
                wh = min(wh, omega_cap)
            nh, ch = count_real(tree, wh * wh, acc, tops)
            n_eval += 1
    short = nh < want and not (omega_cap > 0.0 and wh >= omega_cap)   # range not reached
    want = min(want, nh)
    nroot = n_search = n_bad = 0
    if want > n_zero and wh > wl:
        out = laguerre_search(tree, n_dof, n_zero, want, wh * wh, 2.0 * rtol_mult, wl * wl,
                              (wl * wl, float(nl), gl, hl), (wh * wh, float(nh)), np.int64(0),
                              NO_RIGHT_STEPS, lam_roots, ring, rec, work, acc, tops)
        # np.int64(0), not 0: a literal 0 would compile the search a second time (~3 s)
        nroot, n_search, n_bad = out[1], out[2], out[5]
        n_eval += n_search - 1      # the point wl was counted above
    roots = np.zeros(nroot)
    mult = np.zeros(nroot, np.int64)
    method = np.zeros(nroot, np.int64)
    evals = np.zeros(nroot, np.int64)
    br_lo = np.zeros(nroot)
    br_hi = np.zeros(nroot)
    for j in range(nroot):
        roots[j] = math.sqrt(rec[j, 0])
        mult[j] = int(rec[j, 1])
        method[j] = LAGUERRE_ROOT if rec[j, 6] == LAGUERRE else BISECTION
        evals[j] = int(rec[j, 4])
        br_lo[j], br_hi[j] = math.sqrt(rec[j, 2]), math.sqrt(rec[j, 3])
    if nroot > 0:                           # the search range: charged to the first root
        evals[0] += n_eval - n_search

    # certificate: fresh counts just below and above every root (1e-9 relative, or the
    # midpoint to a neighbour), which must jump by the multiplicity and nowhere else
    cert_lo = np.zeros(nroot)
    cert_hi = np.zeros(nroot)
    cert_jump = np.zeros(nroot, np.int64)
    stair_ok = 1.0 if n_bad == 0 and not short else 0.0
    below = n_zero
    n_cert = 0
    cancelled = 0
    on_roots = 0
    for j in range(nroot):
        r = roots[j]
        lo = r * (1.0 - 1e-9)
        hi = r * (1.0 + 1e-9)
        if j > 0:
            lo = max(lo, 0.5 * (roots[j - 1] + r))
        if j < nroot - 1:
            hi = min(hi, 0.5 * (r + roots[j + 1]))
        n_lo, c_lo = count_real(tree, lo * lo, acc, tops)
        n_hi, c_hi = count_real(tree, hi * hi, acc, tops)
        n_cert += 2
        if c_hi > c_lo:                 # a pole nearby: on the root itself?
            t_lo = r * (1.0 - 5e-14)
            t_hi = r * (1.0 + 5e-14)
            c_tight = (count_real(tree, t_hi * t_hi, acc, tops)[1]
                       - count_real(tree, t_lo * t_lo, acc, tops)[1])
            n_cert += 2
            cancelled += min(mult[j], c_tight)
            on_roots += c_tight
        cert_lo[j], cert_hi[j], cert_jump[j] = lo, hi, n_hi - n_lo
        if n_lo != below or n_hi - n_lo != mult[j]:
            stair_ok = 0.0
        below += mult[j]
    stats = np.zeros(9)
    n_cluster = 0
    for j in range(nroot):
        if method[j] == BISECTION:
            n_cluster += 1
    stats[0], stats[1] = n_eval, nroot - n_cluster
    stats[2], stats[3] = max(ch - cl - on_roots, 0), cancelled
    stats[4], stats[5], stats[6], stats[7], stats[8] = n_cluster, n_cert, stair_ok, wl, wh
    return (roots, mult, method, evals, br_lo, br_hi, cert_lo, cert_hi, cert_jump, stats)


@kernel
def undamped_result(ints, flts, n_dof, n_zero, omega_lo, omega_hi, omega_cap, want,
                    rtol_bisect, lead, n_rigid, disk_of, n_names, ends, k, keep_max, fmax,
                    max_entries):
    """One undamped solve mapped to the listing: (x[keep, n_names], torque[keep, h],
    omega[keep - len(lead)] rad/s, table[roots, 9], stats, residual[shaped entries], total,
    refused, vectors[nf, shaped entries] complex).

    The one entry of every undamped tree solve: ``tmm.modes`` (undamped), the gyroscopic
    'mbc' path and the skeleton of the damped path (keep_max = all, the station vectors
    taken), ``tmm.natural_frequencies`` (keep_max = 0: the table and stats only, no shape);
    one entry so that LLVM optimises the search and shape layers once (issue 12 item 5).

    The rows are the zero-frequency ``lead`` rows (exact shapes: the first ``n_rigid``
    rigid), then every root entry in ascending order, its station vector on the
    coordinates ``disk_of`` (0 elsewhere), L-inf normalised (``real_rows``); kept: the first
    ``keep_max`` rows and, fmax >= 0, those with omega / 2 pi <= fmax Hz. Shapes are made
    for the kept entries only: a root of multiplicity m cut by keep_max gets as many
    inverse-iteration columns as it has kept entries (not m: the cost is O(n kept^2), not
    O(n m^2)). refused > 0: keep x n_names would exceed ``max_entries`` (with fmax, known
    from one count at the cap before the search); then no shape is made (x, torque empty)
    and refused = keep. table columns: omega, multiplicity, method,
    evaluations, bracket lo, hi, certificate lo, hi, count jump (rad/s, as ``tree_roots``
    returns them)."""
    tree, damp = unpack(ints, flts)
    nf = tree.kind.shape[0]
    n_lead = lead.shape[0]
    if omega_cap > 0.0:                   # fmax: the listing's size by one count, first
        below = count_real(tree, omega_cap * omega_cap, np.zeros(nf),
                           np.zeros(tree.tops.shape[0]))[0]
        below = min(max(below, n_lead), keep_max)
        if below * n_names > max_entries:
            return (np.zeros((0, n_names)), np.zeros((0, ends.shape[0])), np.zeros(0),
                    np.zeros((0, 9)), np.zeros(9), np.zeros(0), below, below,
                    np.zeros((nf, 0), np.complex128))
    zero = np.zeros(nf)
    skel = FlatDamping(zero, zero, zero)
    out = tree_roots(tree, n_dof, n_zero, omega_lo, omega_hi, omega_cap, want, rtol_bisect)
    roots, mult = out[0], out[1]
    entries = 0
    for j in range(mult.shape[0]):
        entries += mult[j]
    total = n_lead + entries
    keep = min(total, keep_max)
    om = np.zeros(entries)
    e = 0
    for j in range(roots.shape[0]):
        for _ in range(mult[j]):
            om[e] = roots[j]
            e += 1
    if fmax >= 0.0:
        for e in range(entries):
            if n_lead + e < keep and om[e] / (2.0 * math.pi) > fmax:
                keep = n_lead + e
                break
    table = np.zeros((roots.shape[0], 9))
    for j in range(roots.shape[0]):
        table[j, 0], table[j, 1], table[j, 2], table[j, 3] = roots[j], mult[j], out[2][j], out[3][j]
        table[j, 4], table[j, 5], table[j, 6], table[j, 7] = out[4][j], out[5][j], out[6][j], out[7][j]
        table[j, 8] = out[8][j]
    if keep * n_names > max_entries:
        return (np.zeros((0, n_names)), np.zeros((0, ends.shape[0])), np.zeros(0), table,
                out[9], np.zeros(0), total, keep, np.zeros((nf, 0), np.complex128))
    shaped = max(keep - n_lead, 0)
    vec = np.zeros((nf, shaped), np.complex128)
    res = np.zeros(shaped)
    col = np.int64(0)                     # not the literal 0 (one eigenvectors signature)
    for j in range(roots.shape[0]):
        if col >= shaped:
            break
        m = min(mult[j], shaped - col)
        worst = eigenvectors(tree, skel, complex(0.0, roots[j]), m, vec, col)
        res[col:col + m] = worst
        col += m
    x = np.zeros((keep, n_names))
    for r in range(min(n_lead, keep)):
        for i in range(n_names):
            x[r, i] = lead[r, i]
    for r in range(n_lead, keep):
        for i in range(nf):
            x[r, disk_of[i]] = vec[i, r - n_lead].real
    torque = np.empty((keep, ends.shape[0]))
    real_rows(x, n_rigid, ends, k, torque)
    return x, torque, om[:max(keep - n_lead, 0)], table, out[9], res, total, 0, vec


@kernel
def frequencies_scratch(n_dof, n_zero, nf):
    """The scratch buffer of ``tree_frequencies`` for a tree of ``nf`` stations: a header
    (n_dof, n_zero, then the statistics of the last solve) and the search's arrays."""
    scr = np.zeros(HEAD + scratch_size(n_dof, nf, nf))
    scr[0], scr[1] = n_dof, n_zero
    return scr


@inner
def lam_guesses(tree):
    """Rough bounds (lam_lo, lam_hi) of the spectrum, rad^2/s^2, from the arrays alone (the
    search checks them with the count): the squares of ``_compile._omega_guesses`` without
    the blade term (the fast path has no rotors); a shaft with inertia counts its stiffness
    and half its inertia on each end, as there."""
    nf = tree.kind.shape[0]
    k_min, k_max = math.inf, 0.0
    scale = 1.0
    j_total = 0.0
    j_min = math.inf
    for i in range(nf):
        kd = tree.kind[i]
        k = tree.k_par[i] if kd == SHAFT or kd >= DSHAFT else 0.0
        for v in (k, tree.k_ground[i]):
            if v > 0.0:
                k_min = min(k_min, v)
                k_max = max(k_max, v)
        n = tree.n_par[i]
        scale = max(scale, n, 1.0 / n)
        j_total += tree.inertia[i]
        if tree.inertia[i] > 0.0:                 # (the massless station of an elastic mesh)
            j_min = min(j_min, tree.inertia[i])
        if kd >= DSHAFT and tree.m_par[i] > 0.0:  # a shaft with inertia: half on each end
            j_total += tree.m_par[i]
            j_min = min(j_min, 0.5 * tree.m_par[i])
    if k_max == 0.0:
        return 1.0, 4.0
    lo = k_min / (j_total * scale * scale)
    hi = 4.0 * k_max * scale * scale / j_min
    return lo, max(hi, 4.0 * lo)


@kernel
def tree_frequencies(ints, flts, scr, out, lam_cap):
    """Natural frequencies in Hz (ascending, the n_zero zero entries first) of the undamped
    tree into ``out`` (len(out) = entries wanted); lam_cap > 0: only roots below lam_cap
    (rad^2/s^2). Returns how many were written; scr[2:6] <- evaluations, bisection steps,
    roots certified (a cluster once), roots accepted without a certificate (never seen).

    The entry of ``tmm.frequencies`` and of every ``tmm.frequencies_grid`` point: packed
    arrays in (see ``_compile.Compiled.ints``), the same Laguerre search as ``tree_roots``
    (a cluster is reported at its certified bracket, 1e-12, without the extra bisection).
    scr: ``frequencies_scratch(n_dof, n_zero, nf)``, kept by the caller (returned to a
    reusable state). Five arguments: each one costs ~0.15 us of dispatch per call."""
    n_dof = int(scr[0])
    n_zero = int(scr[1])
    tree, damp = unpack(ints, flts)
    roots, ring, rec, work, acc, tops = search_views(scr[HEAD:], n_dof, tree.kind.shape[0],
                                                     tree.tops.shape[0])
    lam_lo, lam_hi = lam_guesses(tree)
    want = out.shape[0]
    right = (lam_cap, -1.0)
    n_eval = 0
    if lam_cap > 0.0 and min(n_zero, want) < want:
        if lam_cap > lam_hi:    # a cap above the guess (fmax 1e300: inf): never count there
            n_hi = count_real(tree, lam_hi, acc, tops)[0]
            right = (lam_hi, float(n_hi)) if n_hi >= want else (lam_cap, -1.0)
            if n_hi < want and lam_cap <= LAM_MAX:
                right = (lam_cap, float(count_real(tree, lam_cap, acc, tops)[0]))
                n_eval += 1
        else:
            right = (lam_cap, float(count_real(tree, lam_cap, acc, tops)[0]))
        n_eval += 1
    res = laguerre_search(tree, n_dof, n_zero, want, lam_hi, CERT,
                          0.0 if n_zero == 0 else lam_lo, (0.0, -1.0, 0.0, 0.0), right, n_eval,
                          RIGHT_STEPS, roots, ring, rec, work, acc, tops)
    found = res[0]
    for j in range(found):
        out[j] = math.sqrt(roots[j]) / (2.0 * math.pi)
    scr[2], scr[3], scr[4], scr[5] = res[2], res[3], res[4], res[5]
    return found
