"""Numba kernels of the DAMPED flexible-blade TMM (seed eq. 51 with complex s).

With s complex the blade ODE of :mod:`rotortrain.tmm._blade_kernels` keeps its form with
lam = -s^2 complex (Q' = m (lam + Omega^2) V + ...), and a hinged root's moment is
M(e) = (k + s c) (V'(e) - psi): the lag spring k (N m/rad) and root damper c (N m s/rad)
act on the blade's slope relative to the hub. The step transfer and the blade elimination
are those of :mod:`rotortrain.tmm._blade_algebra` (one source, compiled for complex128).

Blade groups
------------
A *group* is a set of identical blades of one rotor (same sections, same root spring and
damper): 'collective' has one group per rotor, weighted by N_b; 'blades' one group per
distinct damper value, weighted by its number of blades. Group g has its steps at
``xa[gseg[g]:gseg[g+1]]`` etc., hub station ``ghub[g]`` (-1: a hub at rest), weight
``gw[g]``, root ``groot[g]`` (0 hingeless, 1 hinged), spring ``gk[g]`` and damper ``gc[g]``;
``gz0[g]`` = Z_g(0), subtracted from Z_g on the hub: the Magnus scheme's defect on the rigid
rotation W = x psi (O(h^6), ~1e-6 N m/rad at 32 steps, 0 in the continuum), so that a free
drive train keeps its exact root at s = 0 (with a disk damper c the real root -c/J next to
it would otherwise move by Z(0)/c).

Characteristic functions (entire in s, pole-free)
-------------------------------------------------
One tip-to-root Riccati elimination of a group's blade (T_N = 0 at the free tip,
T_j = (D - T B)^-1 (T A - C)) gives both its hub impedance Z_g(s) (the Schur complement on
the hub angle, :func:`rotortrain.tmm._blade_algebra.eliminate`) and the
product of its pivots Delta_g(s) = prod_k det(D - T_k B) / det B (times k + s c - T_0[1,1]
for a hinged root): the determinant of the clamped blade's dynamic stiffness, whose zeros
are the hub-at-rest blade eigenvalues and the poles of Z_g. Hence

    F_c(s) = prod(tree pivots with Z_g added on the hubs) x prod_{g on a free hub} Delta_g(s)

is the determinant of the coupled dynamic stiffness (block elimination), entire up to the
member poles det B_j = 0 (real lam above 500 EI / (m h^4), kept outside every contour by the
step refinement of ``tmm.blade.discretize``). The 'blades' representation's N_g - 1
blade-differential modes of a group on a free hub (and all N_g on a hub at rest) are the
zeros of Delta_g alone: det(full) = F_c x prod_g Delta_g^(N_g - 1), so every function solved
has simple roots for distinct dampers. Values are carried as (mantissa, binary exponent):
a blade's pivot product over- or underflows a float64 on fine meshes.

Derivatives are forward differences of F (step 1e-8 |s|): the Aberth fixed points are the
exact roots of F whatever the derivative's error, which only sets the convergence rate.
"""
from __future__ import annotations

import math

import numpy as np
from rotortrain.common.numba_cache import njit

from ._blade_algebra import NSLOTS, eliminate, hub_shape, times
from ._compile import GEAR
from ._search_kernels import aberth_collapsed, aberth_sweep
from ._shape_kernels import eliminate as eliminate_tree
from ._shape_kernels import impedances

kernel = njit(cache=True, error_model="numpy")
# thin wrappers: inlined into their callers by Numba (no compiled function of their own,
# so no extra copy of the blade elimination for LLVM to generate code for)
wrapper = njit(cache=True, error_model="numpy", inline="always")
DONE_TOL = 1e-12        # Aberth: relative correction below which an approximation is a root
NOISE_TOL = 1e-8        # ... or below this when the corrections stop shrinking (noise floor)
CLUSTER = 1e-9          # approximations closer than this (relative) are one multiple root


@wrapper
def blade_eval(lam, kroot, xa, h, m, ei, pc, om2, root, order, shape):
    """(Z, Delta mantissa, Delta exponent) of one blade at complex lam, root spring+damper
    kroot = k + s c (hinged): :func:`rotortrain.tmm._blade_algebra.eliminate` in complex
    arithmetic. shape (nsteps, 2) receives (V, theta) per unit hub angle at the step ends
    (the blade part of a coupled mode) when it has nsteps rows."""
    ns = xa.shape[0]
    fwd = np.zeros((ns if shape.shape[0] == ns else 0, 2, 2), np.complex128)
    z, th, _, mant, ex = eliminate(lam, kroot, xa, h, m, ei, pc, om2, root, order,
                                   np.zeros((NSLOTS, 4, 4), np.complex128), fwd)
    if shape.shape[0] == ns:
        hub_shape(fwd, xa[0], th, xa, h, shape)
    return z, mant, ex


@wrapper
def group_value(s, g, gseg, gk, gc, groot, xa, h, m, ei, pc, om2, order):
    """(Z_g, Delta_g mantissa, exponent) of group g at s."""
    lo = gseg[g]
    hi = gseg[g + 1]
    return blade_eval(-s * s, gk[g] + s * gc[g], xa[lo:hi], h[lo:hi], m[lo:hi], ei[lo:hi],
                      pc[lo:hi], om2, groot[g], order, np.empty((0, 2), np.complex128))


@kernel
def value(which, s, tree, damp, gseg, ghub, gw, gz0, gk, gc, groot, xa, h, m, ei, pc, om2, order):
    """(mantissa, exponent) of F_c(s) (which = -1) or Delta_which(s) (see module doc)."""
    if which >= 0:
        z, mant, ex = group_value(s, which, gseg, gk, gc, groot, xa, h, m, ei, pc, om2, order)
        return mant, ex
    nf = tree.kind.shape[0]
    zz = np.empty(nf, np.complex128)
    mag = np.empty(nf)
    impedances(tree, damp, s, zz, mag)
    mant = complex(1.0, 0.0)
    ex = np.int64(0)       # not the literal 0: one compiled ``times`` per dtype
    for g in range(ghub.shape[0]):
        if ghub[g] < 0:
            continue
        z, dm, de = group_value(s, g, gseg, gk, gc, groot, xa, h, m, ei, pc, om2, order)
        zg = gw[g] * (z - gz0[g])
        zz[ghub[g]] += zg
        mag[ghub[g]] += abs(zg)
        mant, ex = times(mant, ex, dm)
        ex += de
    piv = np.empty(nf, np.complex128)
    eliminate_tree(tree, damp, s, zz, np.zeros(nf, np.complex128), piv, mag)
    for i in range(nf - 1, -1, -1):
        if tree.kind[i] != GEAR:
            mant, ex = times(mant, ex, piv[i])
    return mant, ex


@wrapper
def log_derivative(which, s, hrel, scale, tree, damp, gseg, ghub, gw, gz0, gk, gc, groot, xa, h,
                   m, ei, pc, om2, order):
    """(F'/F at s by a forward difference of step hrel max(|s|, scale), arg F(s))."""
    m0, e0 = value(which, s, tree, damp, gseg, ghub, gw, gz0, gk, gc, groot, xa, h, m, ei, pc,
                   om2, order)
    hs = hrel * max(abs(s), scale)
    m1, e1 = value(which, s + hs, tree, damp, gseg, ghub, gw, gz0, gk, gc, groot, xa, h, m, ei, pc,
                   om2, order)
    phase = math.atan2(m0.imag, m0.real)
    if m0 == 0.0:
        return complex(math.inf, 0.0), phase
    ratio = (m1 / m0) * math.ldexp(1.0, e1 - e0)
    return (ratio - 1.0) / hs, phase


@wrapper
def _phase(which, s, tree, damp, gseg, ghub, gw, gz0, gk, gc, groot, xa, h, m, ei, pc, om2, order):
    mant, ex = value(which, s, tree, damp, gseg, ghub, gw, gz0, gk, gc, groot, xa, h, m, ei, pc,
                     om2, order)
    return math.atan2(mant.imag, mant.real), math.log(max(abs(mant), 1e-300)) + ex * math.log(2.0)


@kernel
def arc_phase(which, center, radius, t0, t1, points, max_depth, tree, damp, gseg, ghub, gw,
              gz0, gk, gc, groot, xa, h, m, ei, pc, om2, order):
    """Change of arg F along center + radius e^{it}, t0 -> t1 (argument principle).

    Starts from ``points`` equal sub-arcs; a sub-arc whose wrapped phase step exceeds pi/4
    or whose log|F| changes by more than 1 is halved (to ``max_depth`` levels).
    Returns (total phase change, evaluations, ok) with ok False when a sub-arc still
    failed the test at the deepest level."""
    st_a = np.empty(points * (max_depth + 2) + 8)
    st_b = np.empty(points * (max_depth + 2) + 8)
    st_pa = np.empty(points * (max_depth + 2) + 8)
    st_la = np.empty(points * (max_depth + 2) + 8)
    st_d = np.empty(points * (max_depth + 2) + 8, np.int64)
    total = 0.0
    evals = 0
    ok = True
    ta = t0
    pa, la = _phase(which, center + radius * complex(math.cos(ta), math.sin(ta)), tree, damp,
                    gseg, ghub, gw, gz0, gk, gc, groot, xa, h, m, ei, pc, om2, order)
    evals += 1
    dt = (t1 - t0) / points
    for q in range(points):
        tb = t0 + (q + 1) * dt
        # depth-first refinement of [ta, tb]
        n = 0
        st_a[n] = ta
        st_b[n] = tb
        st_pa[n] = pa
        st_la[n] = la
        st_d[n] = 0
        n = 1
        while n > 0:
            n -= 1
            a_ = st_a[n]
            b_ = st_b[n]
            p_a = st_pa[n]
            l_a = st_la[n]
            dep = st_d[n]
            pb, lb = _phase(which, center + radius * complex(math.cos(b_), math.sin(b_)), tree,
                            damp, gseg, ghub, gw, gz0, gk, gc, groot, xa, h, m, ei, pc, om2, order)
            evals += 1
            step = (pb - p_a + math.pi) % (2.0 * math.pi) - math.pi
            if (abs(step) > 0.25 * math.pi or abs(lb - l_a) > 1.0) and dep < max_depth:
                mid = 0.5 * (a_ + b_)
                # the upper half waits (pushed first); the lower half is done next
                st_a[n] = mid
                st_b[n] = b_
                st_pa[n] = math.nan          # start phase filled in when its turn comes
                st_la[n] = math.nan
                st_d[n] = dep + 1
                n += 1
                st_a[n] = a_
                st_b[n] = mid
                st_pa[n] = p_a
                st_la[n] = l_a
                st_d[n] = dep + 1
                n += 1
                continue
            if dep >= max_depth and (abs(step) > 0.25 * math.pi or abs(lb - l_a) > 1.0):
                ok = False
            total += step
            pa, la = pb, lb
            if n > 0:
                st_pa[n - 1] = pb              # the next sub-arc starts where this one ended
                st_la[n - 1] = lb
        ta = tb
    return total, evals, ok


@kernel
def aberth(which, app, fixed, n_zero, max_sweeps, hrel, scale, tree, damp, gseg, ghub, gw, gz0, gk,
           gc, groot, xa, h, m, ei, pc, om2, order):
    """Ehrlich-Aberth iteration on F (simultaneous Newton with implicit deflation:
    :func:`rotortrain.tmm._search_kernels.aberth_sweep`), the n_zero roots at s = 0
    divided out. app (complex) is updated in place; approximations
    with ``fixed`` set are kept (converged roots deflating the others). An approximation is
    done when its correction is below DONE_TOL max(|s|, 1e-3 scale) (scale in 1/s: the
    roots next to s = 0 are known to an absolute, not a relative, accuracy), or below
    NOISE_TOL when it no longer halves (rounding of F; the last correction is reported).
    Returns (sweeps, converged, evaluations, worst relative correction of the last sweep)."""
    n_app = app.shape[0]
    done = fixed.copy()
    prev = np.full(n_app, np.inf)
    ld = np.zeros(n_app, np.complex128)
    n_eval = 0
    sweeps = 0
    converged = False
    worst = 0.0
    for sw in range(max_sweeps):
        sweeps = sw + 1
        aberth_collapsed(app, done, n_zero)
        for j in range(n_app):
            if not done[j]:
                ld[j] = log_derivative(which, app[j], hrel, scale, tree, damp, gseg, ghub, gw,
                                       gz0, gk, gc, groot, xa, h, m, ei, pc, om2, order)[0]
                n_eval += 2
        # converged, or at the noise floor of F (the correction no longer halves)
        worst = aberth_sweep(app, ld, done, prev, n_zero, 1e-3 * scale, DONE_TOL, NOISE_TOL, 0.5)
        if done.all():
            converged = True
            break
    return sweeps, converged, n_eval, worst


@kernel
def newton_polish(which, s, n_zero, iters, hrel, scale, tree, damp, gseg, ghub, gw, gz0, gk, gc,
                  groot, xa, h, m, ei, pc, om2, order):
    """A few plain Newton steps on F from s (a simple root); returns (s, last |step|/|s|)."""
    rel = 0.0
    for _ in range(iters):
        ld, _ = log_derivative(which, s, hrel, scale, tree, damp, gseg, ghub, gw, gz0, gk, gc,
                               groot, xa, h, m, ei, pc, om2, order)
        if n_zero > 0:
            ld -= n_zero / s
        if ld == 0.0 or not (math.isfinite(ld.real) and math.isfinite(ld.imag)):
            break
        w = 1.0 / ld
        s = s - w
        rel = abs(w) / max(abs(s), 1e-300)
        if rel <= 1e-15:
            break
    return s, rel


@kernel
def forced_shape(s, g, gseg, gk, gc, groot, xa, h, m, ei, pc, om2, order):
    """(Z_g(s), (V, theta) per unit hub angle at every step end of group g's blade)."""
    lo = gseg[g]
    hi = gseg[g + 1]
    shape = np.zeros((hi - lo, 2), np.complex128)
    z, _, _ = blade_eval(-s * s, gk[g] + s * gc[g], xa[lo:hi], h[lo:hi], m[lo:hi], ei[lo:hi],
                         pc[lo:hi], om2, groot[g], order, shape)
    return z, shape
