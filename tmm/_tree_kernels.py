"""Tree layer of the lumped TMM kernels: the impedance recursion with its count (eq. 1-7, 35-48).

Contract: ``@njit(cache=True, error_model="numpy")`` nopython leaf functions on the C-contiguous float64/int64
arrays of :class:`~rotortrain.tmm._compile.FlatTree` / ``FlatDamping`` (0-based station
indices, ``parent[i] < i``). No Python objects, no closures, no allocation of model size
inside the frequency loops except work arrays created once per call.

Riccati (impedance) form of the branched transfer matrices
-----------------------------------------------------------
Per station the state is (angle theta, torque T). The transfer matrices are the disk point
matrix [[1, 0], [s^2 J + s c, 1]] (undamped: s^2 = -omega^2), the shaft field matrix
[[1, 1/kappa], [0, 1]] with kappa = k + s c, and the ideal gear [[n, 0], [0, 1/n]]
(seed eq. 2-3, angle x n, torque / n). Instead of multiplying 2x2 matrices, which
overflows on long chains and loses the small modes next to stiff shafts, the kernels carry
the impedance Z = T / theta of every subtree from the leaves to the top:

* disk:            Z = k_ground + s c_ground + s^2 J + s c_disk + sum(children)
* through a gear:  the child's Z is seen by the parent as n^2 Z            (eq. 3)
* through a shaft: the child's Z is seen by the parent as kappa Z / (kappa + Z)

This is exactly the leaf-first Gaussian elimination of the dynamic stiffness
D(s) = s^2 M + s C + K on the minimal coordinates (seed eq. 4-7) without forming it: the
pivot of a shaft-hung station is d = kappa + Z, the pivot of a component top is Z. Hence
det D(s) = product of pivots (a polynomial: no poles), and for real omega the number of
negative pivots is the number of eigenvalues below omega^2 (Sylvester's law of inertia,
the Wittrick-Williams count with J0 = 0 for massless shafts). The *clamped count* (all
pivots but the tops) counts the eigenvalues of the system with every top held: those are
the poles of the top pivot, the frequency function of the sweep.

This module: one elimination step (``station_pivot``), the count and the frequency function
on the real axis (``count_real``,
``frequency_function``, ``clamped_jumps``), the pivots' lam-derivatives for the Laguerre
search (``lam_eval``), the log-derivative and winding of det D(s) for complex s
(``log_derivative``, ``winding``) and ``unpack`` (the packed rows of ``Compiled`` as the
NamedTuples). Layers above: ``_shape_kernels`` (forced solve, inverse iteration, residual),
``_root_kernels`` (root finding), ``_undamped_kernels`` / ``_damped_kernels`` /
``_cyclic_kernels`` (drivers), ``_sens_kernels`` (sensitivities), ``_grid_kernels``.
"""
from __future__ import annotations

import math

import numpy as np
from rotortrain.common.numba_cache import njit

from ._compile import BLADE, DGROUND, DSHAFT, GEAR, SHAFT, TOP, FlatDamping, FlatTree
from ._wave_kernels import field_real, ground_term_complex, j0, shaft_step_complex


kernel = njit(cache=True, error_model="numpy")   # x/0 gives inf/nan, guarded where it matters
inner = njit(cache=True, error_model="numpy", no_cpython_wrapper=True,
             no_cfunc_wrapper=True)   # called from kernels only: no Python wrapper
# inlined by Numba into its callers: a call passes the tree by value (nine arrays, ~70
# words pushed on the stack per call: a quarter of the Laguerre search's time for lam_eval)
inlined = njit(cache=True, error_model="numpy", inline="always")
EPS = 2.220446049250313e-16
GUARD = 1e-30          # a pivot smaller than GUARD x its scale is replaced by +-GUARD x scale


@inlined
def station_pivot(tree, i, lam, acc):
    """One leaf-first elimination step of K - lam M at station i (lam = omega^2, rad^2/s^2).

    The station's diagonal z = k_ground - lam J + acc[i] (N m/rad; acc[i] holds what its
    children already passed to it) is condensed into acc[parent]: across a gear as n^2 z
    (no pivot, eq. 3), across a shaft as k z / d with the pivot d = k + z, a rigid blade
    as -(lam m)^2 / d with the pivot d = z (the clamped blade's J0); a pivot smaller than
    GUARD x its scale is clamped to +-GUARD x scale. A component top passes nothing on:
    its pivot is z. A shaft with inertia (``_wave_kernels``): the pivot d = (k c + z sig) /
    sig, passing k (c z - lam J sig) / (k c + z sig); to a disk at rest (DGROUND): k c / sig
    and no pivot. Returns (pivot, has_pivot) (has_pivot False on a gear and a DGROUND); the
    Wittrick-Williams J0 of a shaft with inertia is ``shaft_j0``."""
    z = tree.k_ground[i] - lam * tree.inertia[i] + acc[i]
    kd = tree.kind[i]
    if kd >= DSHAFT:
        d, pivot, passed = _wave_pivot(kd == DGROUND, tree.k_par[i], tree.m_par[i], lam, z)
        acc[tree.parent[i]] += passed
        return d, pivot
    if kd == GEAR:
        n = tree.n_par[i]
        acc[tree.parent[i]] += n * n * z
        return z, False
    if kd == SHAFT:
        k = tree.k_par[i]
        d = k + z
        if abs(d) < GUARD * k:
            d = GUARD * k if d >= 0.0 else -GUARD * k
        acc[tree.parent[i]] += k * z / d
        return d, True
    if kd == BLADE:
        # blade clamped at the hub: pivot z, coupling -s^2 J_xipsi = lam m to the hub,
        # condensed: -(lam m)^2 / z
        scale = tree.k_ground[i] + lam * tree.inertia[i]
        d = z
        if abs(d) < GUARD * scale:
            d = GUARD * scale if d >= 0.0 else -GUARD * scale
        b = lam * tree.m_par[i]
        acc[tree.parent[i]] -= b * b / d
        return d, True
    return z, True


@inlined
def _wave_pivot(ground, k, jj, lam, z):
    """``station_pivot`` of a shaft with inertia (stiffness k N m/rad, inertia jj kg m^2;
    ground: DGROUND) at lam (rad^2/s^2), subtree impedance z: (pivot, has_pivot, what it
    passes to the parent).

    Scalars in and out (no array crosses the call), as ``_shaft_lam`` and ``wave_j0``: a
    call taking the tree or work arrays in a branch of the hot loops defeated Numba's
    reference-count pruning for the whole loop (an atomic incref / decref per array
    access, ~40 % of the time by perf): tmm.frequencies on wang_xia_2022 went from 3.0 to
    10.2 us CPU when shafts with inertia were added, lumped models included."""
    c, _c1, _c2, sg, _s1, _s2 = field_real(k, jj, lam)
    if ground:
        if sg == 0.0:
            sg = 1e-300
        return 0.0, False, k * c / sg
    e = k * c + z * sg
    if abs(e) < GUARD * k:
        e = GUARD * k if e >= 0.0 else -GUARD * k
    return (e if sg > 0.0 else -e), True, k * (c * z - lam * jj * sg) / e   # sign of e / sig


@inlined   # (called from Python by tmm.distributed: inline keeps the wrapper)
def count_real(tree, lam, acc, tops):
    """Negative pivots of K - lam M (lam = omega^2, rad^2/s^2), by ``station_pivot``.

    Returns (N, C): N = eigenvalues below lam, C = the same with every component top
    clamped. ``tops[c]`` receives the top pivot of component c (N m/rad), ``acc`` is work.
    """
    nf = tree.kind.shape[0]
    for i in range(nf):
        acc[i] = 0.0
    n_all = 0
    n_top = 0
    for i in range(nf - 1, -1, -1):
        d, pivot = station_pivot(tree, i, lam, acc)
        if tree.kind[i] >= DSHAFT:
            n_all += wave_j0(tree.k_par[i], tree.m_par[i], lam)
        top = tree.kind[i] == TOP
        if pivot and d < 0.0:
            n_all += 1
            if top:
                n_top += 1
        if top:
            tops[tree.comp[i]] = d
    return n_all, n_all - n_top


@kernel
def shaft_j0(tree, i, lam):
    """The Wittrick-Williams J0 of the shaft with inertia of station i at lam (rad^2/s^2)."""
    return wave_j0(tree.k_par[i], tree.m_par[i], lam)


@inlined
def wave_j0(k, jj, lam):
    """``shaft_j0`` from the shaft's stiffness k (N m/rad) and inertia jj (kg m^2) alone
    (scalars: see ``_wave_pivot``)."""
    sg = field_real(k, jj, lam)[3]
    return j0(k, jj, lam, sg)


@kernel
def frequency_function(tree, omegas):
    """Sweep for plots: (sign, log10 |F|, N, C) at each omega (rad/s).

    F is the product of the component top pivots (N m/rad; one factor per free
    component), the function whose sign changes are the roots and the poles.
    """
    nf = tree.kind.shape[0]
    m = omegas.shape[0]
    acc = np.zeros(nf)
    tops = np.zeros(tree.tops.shape[0])
    sign = np.zeros(m)
    mag = np.zeros(m)
    n_all = np.zeros(m, np.int64)
    n_clamped = np.zeros(m, np.int64)
    for j in range(m):
        n_all[j], n_clamped[j] = count_real(tree, omegas[j] * omegas[j], acc, tops)
        sg = 1.0
        lg = 0.0
        for c in range(tops.shape[0]):
            t = tops[c]
            if t < 0.0:
                sg = -sg
            lg += math.log10(abs(t)) if t != 0.0 else -300.0
        sign[j] = sg
        mag[j] = lg
    return sign, mag, n_all, n_clamped


@kernel
def clamped_jumps(tree, lo, hi, rtol):
    """Poles of the frequency function in (lo, hi] rad/s: jumps of the clamped count.

    Returns (omega, size) arrays, omega located by bisection to ``rtol`` relative (from
    lo = 0 the first splits halve (0, hi]; a jump at 0 itself ends after ~1075 halvings, at 0).
    """
    nf = tree.kind.shape[0]
    acc = np.zeros(nf)
    tops = np.zeros(tree.tops.shape[0])
    c_lo = count_real(tree, lo * lo, acc, tops)[1]
    c_hi = count_real(tree, hi * hi, acc, tops)[1]
    where = np.zeros(max(c_hi - c_lo, 0))
    size = np.zeros(max(c_hi - c_lo, 0), np.int64)
    found = 0
    stack = [(lo, hi, c_lo, c_hi)]
    while len(stack) > 0:
        a, b, ca, cb = stack.pop()
        if cb == ca:
            continue
        if b - a <= rtol * b:
            where[found] = 0.5 * (a + b)
            size[found] = cb - ca
            found += 1
            continue
        # geometric mean, or halving from a = 0 (sqrt(0 b) = 0 would split (0, b] into
        # itself and bisect forever: tmm.poles(model, 0.0, ...) hung)
        m = (math.sqrt(a * b) if a > 0.0 else 0.5 * b) if b > 4.0 * a else 0.5 * (a + b)
        cm = count_real(tree, m * m, acc, tops)[1]
        stack.append((m, b, cm, cb))
        stack.append((a, m, ca, cm))
    return where[:found], size[:found]


@inlined
def lam_eval(tree, lam, work):
    """(N, C, G, H) at lam = omega^2 (rad^2/s^2) for the Laguerre search (undamped tree).

    N, C: the counts of ``count_real``; G = d log|det(K - lam M)| / dlam and
    H = -d2 log|det| / dlam2: every pivot carries its first and second lam-derivative
    forward (shaft: the child seen as k Z / (k + Z); gear: n^2 Z; blade: the condensed
    coupling -(lam m)^2 / d). ``work`` (float64[3, nf]) is returned to zeros.
    """
    a0 = work[0]
    a1 = work[1]
    a2 = work[2]
    n_all = 0
    n_top = 0
    g_sum = 0.0
    h_sum = 0.0
    for i in range(tree.kind.shape[0] - 1, -1, -1):
        jj = tree.inertia[i]
        z = tree.k_ground[i] - lam * jj + a0[i]
        z1 = a1[i] - jj
        z2 = a2[i]
        a0[i] = 0.0
        a1[i] = 0.0
        a2[i] = 0.0
        kd = tree.kind[i]
        p = tree.parent[i]
        if kd == GEAR:
            n2 = tree.n_par[i] * tree.n_par[i]
            a0[p] += n2 * z
            a1[p] += n2 * z1
            a2[p] += n2 * z2
            continue
        if kd >= DSHAFT:
            cnt, g, h, q0, q1, q2 = _shaft_lam(kd == DGROUND, tree.k_par[i], tree.m_par[i],
                                               lam, z, z1, z2)
            a0[p] += q0
            a1[p] += q1
            a2[p] += q2
            n_all += cnt
            g_sum += g
            h_sum += h
            continue
        if kd == SHAFT:
            k = tree.k_par[i]
            d = k + z
            if abs(d) < GUARD * k:
                d = GUARD * k if d >= 0.0 else -GUARD * k
        elif kd == BLADE:
            scale = tree.k_ground[i] + lam * jj
            d = z
            if abs(d) < GUARD * scale:
                d = GUARD * scale if d >= 0.0 else -GUARD * scale
        else:
            d = z
        if d < 0.0:
            n_all += 1
            if kd == TOP:
                n_top += 1
        r = 1.0 / d
        g = z1 * r
        g_sum += g
        h_sum += g * g - z2 * r
        if kd == SHAFT:
            kr = k * r
            kr2 = kr * kr
            a0[p] += kr * z
            a1[p] += kr2 * z1
            a2[p] += kr2 * (z2 - 2.0 * z1 * g)
        elif kd == BLADE:
            # q = -b^2 / d with b = lam m: q' = -2 b m / d + b^2 d' / d^2,
            # q'' = -2 m^2 / d + 4 b m d' / d^2 + b^2 d'' / d^2 - 2 b^2 d'^2 / d^3
            m = tree.m_par[i]
            b = lam * m
            br = b * r
            a0[p] -= b * br
            a1[p] += -2.0 * m * br + br * br * z1
            a2[p] += (-2.0 * m * m * r + 4.0 * m * br * g + br * br * z2
                      - 2.0 * br * br * z1 * g)
    return n_all, n_all - n_top, g_sum, h_sum


@inlined
def _shaft_lam(ground, k, jj, lam, z, z1, z2):
    """``lam_eval`` through a shaft with inertia (stiffness k N m/rad, inertia jj kg m^2;
    ground: DGROUND; subtree impedance z, z1 = dz/dlam, z2 = d2z/dlam2): returns (negative
    pivots + J0, g, h, q0, q1, q2) with g = d log|f| / dlam and h = g^2 - f'' / f of its
    determinant factor f (DSHAFT: e = k c + z sig, the pole-free pivot d sig; DGROUND: sig,
    the clamped-clamped shaft) and q0, q1, q2 the parent's share and its lam-derivatives.
    Scalars only (see ``_wave_pivot``)."""
    c, c1, c2, sg, s1, s2 = field_real(k, jj, lam)
    cnt = j0(k, jj, lam, sg)
    if ground:                           # parent gets k c / sig; factor sig
        if sg == 0.0:
            sg = 1e-300
        r = 1.0 / sg
        f0 = c * r
        f1 = (c1 - f0 * s1) * r
        f2 = (c2 - 2.0 * f1 * s1 - f0 * s2) * r
        g = s1 * r
        return cnt, g, g * g - s2 * r, k * f0, k * f1, k * f2
    e = k * c + z * sg
    if abs(e) < GUARD * k:
        e = GUARD * k if e >= 0.0 else -GUARD * k
    e1 = k * c1 + z1 * sg + z * s1
    e2 = k * c2 + z2 * sg + 2.0 * z1 * s1 + z * s2
    if (e < 0.0) != (sg < 0.0):          # d = e / sig < 0
        cnt += 1
    # q = N / e, N = k (c z - lam J sig)
    n0 = k * (c * z - lam * jj * sg)
    n1 = k * (c1 * z + c * z1 - jj * sg - lam * jj * s1)
    n2 = k * (c2 * z + 2.0 * c1 * z1 + c * z2 - 2.0 * jj * s1 - lam * jj * s2)
    r = 1.0 / e
    q0 = n0 * r
    q1 = (n1 - q0 * e1) * r
    q2 = (n2 - 2.0 * q1 * e1 - q0 * e2) * r
    g = e1 * r
    return cnt, g, g * g - e2 * r, q0, q1, q2


@inner
def local_impedance(tree, damp, i, s):
    """Impedance of station i alone (N m/rad): ground spring/damper, disk inertia/damper."""
    return (tree.k_ground[i] + s * damp.c_ground[i] + s * s * tree.inertia[i]
            + s * damp.c_disk[i])


@kernel   # (called from Python by tmm.distributed)
def log_derivative(tree, damp, s, z, dz):
    """(d/ds log det D(s), arg det D(s) mod 2 pi) from the pivots and their derivatives."""
    nf = tree.kind.shape[0]
    for i in range(nf):
        z[i] = local_impedance(tree, damp, i, s)
        dz[i] = (damp.c_ground[i] + 2.0 * s * tree.inertia[i] + damp.c_disk[i])
    ld = 0j
    phase = 0.0
    for i in range(nf - 1, -1, -1):
        kd = tree.kind[i]
        p = tree.parent[i]
        if kd == GEAR:
            n2 = tree.n_par[i] ** 2
            z[p] += n2 * z[i]
            dz[p] += n2 * dz[i]
        elif kd == DSHAFT:
            e, de, q, dq, _sg, _kap = shaft_step_complex(tree.k_par[i], damp.c_par[i],
                                                         tree.m_par[i], s, z[i], dz[i])
            ld += de / e
            phase += math.atan2(e.imag, e.real)
            z[p] += q
            dz[p] += dq
        elif kd == DGROUND:
            a, da, sg, dsg = ground_term_complex(tree.k_par[i], damp.c_par[i], tree.m_par[i], s)
            ld += dsg / sg
            phase += math.atan2(sg.imag, sg.real)
            z[p] += a
            dz[p] += da
        elif kd == SHAFT:
            c = damp.c_par[i]
            kap = tree.k_par[i] + s * c
            d = kap + z[i]
            if abs(d) < GUARD * abs(kap):
                d = GUARD * abs(kap)
            dd = c + dz[i]
            ld += dd / d
            phase += math.atan2(d.imag, d.real)
            t = kap * z[i] / d              # (no d * d: it underflows to 0 for tiny d)
            z[p] += t
            dz[p] += (c * z[i] + kap * dz[i]) / d - t * (dd / d)
        elif kd == BLADE:
            d = z[i]
            if d == 0.0:
                d = complex(1e-300, 0.0)
            dd = dz[i]
            ld += dd / d
            phase += math.atan2(d.imag, d.real)
            cpl = -s * s * tree.m_par[i]
            dcpl = -2.0 * s * tree.m_par[i]
            r = cpl / d                     # (no d * d: 1e-300 ** 2 underflows to 0)
            z[p] -= cpl * r
            dz[p] -= 2.0 * r * dcpl - r * r * dd
        else:
            d = z[i]
            if d == 0.0:
                d = complex(1e-300, 0.0)    # s is a root to the last bit
            ld += dz[i] / d
            phase += math.atan2(d.imag, d.real)
    return ld, phase


@kernel
def winding(tree, damp, center, radius, points, z, dz):
    """Zeros of det D(s) inside the circle |s - center| = radius (argument principle)."""
    total = 0.0
    prev = log_derivative(tree, damp, center + radius, z, dz)[1]
    for p in range(1, points + 1):
        t = 2.0 * math.pi * p / points
        s = center + radius * complex(math.cos(t), math.sin(t))
        ph = log_derivative(tree, damp, s, z, dz)[1]
        step = (ph - prev + math.pi) % (2.0 * math.pi) - math.pi
        total += step
        prev = ph
    return int(round(total / (2.0 * math.pi)))


@inlined
def unpack(ints, flts):
    """(FlatTree, FlatDamping) from the packed rows of ``Compiled.ints`` / ``flts`` (an
    entry kernel takes two arrays: a NamedTuple of nine costs ~5 us to dispatch). Inlined:
    a call of its own made and released the twelve views (~0.15 us of a 2.5 us solve)."""
    nf = ints.shape[1]
    ncomp = 0
    for i in range(nf):
        if ints[1, i] == TOP:
            ncomp += 1
    tree = FlatTree(ints[0], ints[1], flts[0], flts[1], flts[2], flts[3], ints[2],
                    ints[3, :ncomp], flts[4])
    return tree, FlatDamping(flts[5], flts[6], flts[7])
