"""Root-finding layer of the TMM kernels, the model-free steps: Brent and Ehrlich-Aberth.

Written once, used by every search that needs them: Brent's zeroin on a sign-changing
real function (``zeroin_sides`` / ``zeroin_step``: the blade-alone eigenvalues of
``_blade_kernels.blade_eigenvalues`` and the flexible-blade speed sweep of
``_flex_fast_kernels.solve_speed``, each bracketing by its own count) and one Gauss-Seidel
sweep of the Ehrlich-Aberth iteration on complex roots (``aberth_sweep``: the damped lumped
tree ``_damped_kernels.damped_modes`` and the damped flexible blades
``_flex_damped_kernels.aberth``). The caller evaluates its own function (count, pivots,
log-derivative) and owns the stopping rule; these kernels hold no model data. The Laguerre
search on the lumped tree (``_root_kernels``) evaluates the tree itself (one compiled
function: see its docstring).
"""
from __future__ import annotations

import math

from rotortrain.common.numba_cache import njit

kernel = njit(cache=True, error_model="numpy")
inner = njit(cache=True, error_model="numpy", no_cpython_wrapper=True,
             no_cfunc_wrapper=True)   # called from kernels only: no Python wrapper


@inner
def zeroin_sides(a, fa, b, fb, c, fc, d, e):
    """Brent's (zeroin) bookkeeping before a step on the bracket [b, c] of f (Brent 1973,
    ch. 4): c becomes the previous point a when b and c lie on one side (sides: f > 0 and
    f <= 0), and b becomes the end with the smaller |f|. Returns (a, fa, b, fb, c, fc, d, e)
    (d: the last step, e: the one before)."""
    if (fb > 0.0) == (fc > 0.0):
        c = a
        fc = fa
        d = b - a
        e = d
    if abs(fc) < abs(fb):
        a = b
        b = c
        c = a
        fa = fb
        fb = fc
        fc = fa
    return a, fa, b, fb, c, fc, d, e


@inner
def zeroin_step(a, fa, b, fb, c, fc, d, e, tol, xm):
    """One zeroin step from b (xm = (c - b) / 2, tol the caller's tolerance at b): inverse
    quadratic interpolation (secant when a = c) if it stays inside the bracket and shrinks
    fast enough, else bisection; never shorter than tol. Returns (a, fa, b, d, e): the old b
    becomes a, the new b is the next point to evaluate."""
    if abs(e) >= tol and abs(fa) > abs(fb):
        s = fb / fa
        if a == c:
            p = 2.0 * xm * s
            q = 1.0 - s
        else:
            q = fa / fc
            r = fb / fc
            p = s * (2.0 * xm * q * (q - r) - (b - a) * (r - 1.0))
            q = (q - 1.0) * (r - 1.0) * (s - 1.0)
        if p > 0.0:
            q = -q
        p = abs(p)
        if 2.0 * p < min(3.0 * xm * q - abs(tol * q), abs(e * q)):
            e = d
            d = p / q
        else:
            d = xm
            e = d
    else:
        d = xm
        e = d
    a = b
    fa = fb
    if abs(d) > tol:
        b = b + d
    else:
        b = b + (tol if xm > 0.0 else -tol)
    return a, fa, b, d, e


@inner
def aberth_collapsed(app, done, n_zero):
    """Before a sweep: an approximation that collapsed onto the deflated root s = 0 (n_zero
    > 0; e.g. a slow root -k/c below the resolution of the function near 0) is left there
    and marked done, so that the caller's count certificate fails and it refuses (no
    division by 0)."""
    if n_zero > 0:
        for j in range(app.shape[0]):
            if not done[j] and app[j] == 0j:
                done[j] = True


@inner
def aberth_sweep(app, ld, done, last, n_zero, floor, done_tol, noise_tol, stall):
    """One Gauss-Seidel sweep of the Ehrlich-Aberth iteration (simultaneous Newton with
    implicit deflation) on the roots s (1/s) of an entire function F.

    ld[j] = F'/F at app[j] (evaluated by the caller before the sweep; app[j] does not move
    until its own correction), the n_zero roots at s = 0 divided out here. Each
    approximation not ``done`` moves by w = 1 / (ld - sum 1 / (s_j - s_q)) (w = 0 where it
    is not finite: s_j a root to the last bit), updated in place, the later ones seeing the
    new values. rel = |w| / max(|s_j|, floor, 1e-300); done when rel <= done_tol, or rel <=
    noise_tol and rel >= stall x the previous rel (the rounding floor of F: the corrections
    stopped shrinking). ``last`` (float64, inf at the start) receives rel. Returns the
    largest rel of the sweep."""
    n_app = app.shape[0]
    worst = 0.0
    for j in range(n_app):
        if done[j]:
            continue
        sj = app[j]
        dl = ld[j]
        if n_zero > 0:
            dl -= n_zero / sj
        sigma = 0j
        for q in range(n_app):
            if q != j and app[q] != sj:
                sigma += 1.0 / (sj - app[q])
        den = dl - sigma
        w = 1.0 / den if den != 0.0 else 0j
        if not (math.isfinite(w.real) and math.isfinite(w.imag)):
            w = 0j
        app[j] = sj - w
        rel = abs(w) / max(abs(app[j]), floor, 1e-300)
        worst = max(worst, rel)
        if rel <= done_tol or (rel <= noise_tol and rel >= stall * last[j]):
            done[j] = True
        last[j] = rel
    return worst
