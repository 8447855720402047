"""TMM flexible rotating blade (seed eq. 51): a 4-state Riccati transfer chain over the
``[[rotor.segment]]`` data, independent of any FEM mesh.

Physics as fem/beam.py: EI V'''' - (P V')' - m Omega^2 V - m omega^2 V = 0 in lag
(``flap=True`` drops -m Omega^2 V), P(x) = Omega^2 int_x^R m x' dx' exact (quadratic per
segment), x from the rotation axis; roots 'hingeless' (clamped at root_radius) and 'hinged'
(V = 0, root moment = lag_spring x V'; 0 = free hinge). Each segment is split into
integration steps (``steps`` per blade, by length, >= 1 per segment); each step's transfer
is one Magnus exponential of order ``order`` (2, 4 or 6). The count of eigenvalues below a
trial frequency is the Wittrick-Williams count of the Riccati recursion (derivation in
:mod:`rotortrain.tmm._blade_kernels`); steps are refined automatically (never coarsened)
where a step would be too long for J0 = 0 at the largest frequency searched, and this is
reported in the diagnostics.

Public API
----------
blade_lag_frequencies(rotor, omega, steps=None, root=None, count=5, flap=False) -> rad/s
lag_search(...)                 -> (frequencies, diagnostics dict)
count_below(rotor, omega, w)    -> number of blade-alone modes below w (rad/s)
frequency_function(rotor, omega, ws) -> tip dynamic stiffness d, N, N_pinned
hub_impedance(rotor, omega, w)  -> (Z N m/rad, clamped-blade count) for the tree search
mode_shape(rotor, omega, w)     -> {'ROTOR.V1': ..., 'ROTOR.Vn': ...} (blade alone)
hub_forced_shape(rotor, omega, w) -> V per unit hub angle at the segment ends (m/rad)
convergence(rotor, omega, steps_list) -> error versus steps

Reads only :mod:`rotortrain.common`; Numba is loaded on the first solve.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rotortrain.common import RotortrainError
from rotortrain.common.limits import MAX_REFINED_STEPS, MAX_STEPS, check_size

from . import _coldstart

DEFAULT_STEPS = 32          # per blade (Magnus 6): <= 1e-6 on 5 lag modes of Table 7, 0-600 rpm
DEFAULT_ORDER = 6
RTOL = 1e-13                # bracket width on lam = omega^2 (omega: 5e-14 relative)
KAPPA_MAX = 125.0           # keep in step with _blade_kernels.KAPPA_MAX


@dataclass(frozen=True)
class BladeArrays:
    """Flat step arrays of one blade at one rotor speed (the kernels' input)."""

    xa: np.ndarray
    h: np.ndarray
    m: np.ndarray
    ei: np.ndarray
    pc: np.ndarray
    om2: float
    sigma: float
    root: int
    kroot: float
    order: int
    rtip: float
    j_axis: float
    segment_end_step: np.ndarray     # index of the step ending at each segment end
    refined: bool                    # True when steps were added for J0 = 0

    def args(self):
        return (self.xa, self.h, self.m, self.ei, self.pc, self.om2, self.sigma, self.root,
                self.kroot, self.order, self.rtip)


def _check(rotor, steps, order, root):
    if not rotor.segments:
        raise RotortrainError(f"rotor '{rotor.id}': a flexible blade needs [[rotor.segment]] "
                              "section data (a [rotor.rigid_blade] alone is not enough)")
    check_size("steps", steps, MAX_STEPS, "--steps")
    if order not in (2, 4, 6):
        raise RotortrainError(f"order must be 2, 4 or 6 (got {order!r})")
    if root not in ("hingeless", "hinged"):
        raise RotortrainError(f"root must be 'hingeless' or 'hinged' (got {root!r})")


def discretize(rotor, omega, steps=None, root=None, flap=False, order=DEFAULT_ORDER,
               lam_max=0.0):
    """BladeArrays of ``rotor`` at rotor speed ``omega`` (rad/s).

    ``steps`` per blade are shared among the segments by length (>= 1 each); a segment is
    further split so that every step has h^4 m (lam_max + sigma Omega^2) / EI <= KAPPA_MAX
    (J0 = 0 up to lam_max, rad^2/s^2)."""
    steps = DEFAULT_STEPS if steps is None else steps
    root = root or rotor.root
    _check(rotor, steps, order, root)
    segs = rotor.segments
    total = segs[-1].span[1] - segs[0].span[0]
    om2 = float(omega) ** 2
    sigma = 0.0 if flap else 1.0
    outer = [0.0] * len(segs)            # int over the segments outboard of each one
    acc = 0.0
    for i in range(len(segs) - 1, -1, -1):
        outer[i] = acc
        a, b = segs[i].span
        acc += segs[i].mass * (b * b - a * a) / 2.0
    xa, hh, mm, ee, pc, ends = [], [], [], [], [], []
    shift = max(lam_max + sigma * om2, 0.0)
    counts = [_segment_steps(seg, steps, total, shift) for seg in segs]
    refined = any(r for _, r in counts)
    total_steps = sum(n for n, _ in counts)
    if total_steps > MAX_REFINED_STEPS:                   # before any array is built
        raise RotortrainError(
            f"rotor '{rotor.id}': modes up to {math.sqrt(max(lam_max, 0.0)) / (2 * math.pi):.3g}"
            f" Hz (count / fmax) need {total_steps:.3g} Magnus steps per blade "
            f"(J0 = 0 at every step), above the limit of {MAX_REFINED_STEPS}: ask for fewer "
            "modes (--count) or a lower --fmax")
    for i, (seg, (n, _)) in enumerate(zip(segs, counts)):
        a, b = seg.span
        edges = np.linspace(a, b, n + 1)
        for k in range(n):
            xa.append(edges[k])
            hh.append(edges[k + 1] - edges[k])
            mm.append(seg.mass)
            ee.append(seg.lag_stiffness)
            pc.append(outer[i] + seg.mass * b * b / 2.0)
        ends.append(len(xa) - 1)
    j_axis = sum(s.mass * (s.span[1] ** 3 - s.span[0] ** 3) / 3.0 for s in segs)
    f = lambda v: np.ascontiguousarray(v, dtype=np.float64)
    return BladeArrays(f(xa), f(hh), f(mm), f(ee), f(pc), om2, sigma,
                       0 if root == "hingeless" else 1,
                       0.0 if root == "hingeless" else float(rotor.lag_spring), int(order),
                       float(segs[-1].span[1]), float(j_axis), np.array(ends, np.int64),
                       refined)


def _segment_steps(seg, steps, total, shift):
    """(steps of segment ``seg``, refined?): its share of ``steps`` by length (>= 1), or more
    so that h^4 m shift / EI <= KAPPA_MAX (shift = lam_max + sigma Omega^2, rad^2/s^2)."""
    a, b = seg.span
    n = max(1, int(round(steps * (b - a) / total)))
    if shift > 0.0:
        hmax = (KAPPA_MAX * seg.lag_stiffness / (seg.mass * shift)) ** 0.25
        need = (b - a) / hmax * (1.0 + 1e-12) if hmax > 0.0 else math.inf
        if need > n:
            return (int(math.ceil(need)) if need < 2 ** 62 else 2 ** 62), True
    return n, False


def _kernels():
    from . import _blade_kernels
    _coldstart.notice(_blade_kernels)
    return _blade_kernels


def _lam_scale(rotor):
    segs = rotor.segments
    length = segs[-1].span[1] - segs[0].span[0]
    return max(s.lag_stiffness / s.mass for s in segs) / length ** 4


def count_below(rotor, omega, w, steps=None, root=None, flap=False, order=DEFAULT_ORDER):
    """Number of blade-alone lag (or flap) modes with frequency below w (rad/s), certified
    by the Wittrick-Williams count (the steps are refined for J0 = 0 up to w)."""
    lam = float(w) ** 2
    arr = discretize(rotor, omega, steps, root, flap, order, lam_max=lam)
    n, _, _ = _kernels().sweep(lam, *arr.args(), np.empty((1, 2, 2)))
    return int(n)


def frequency_function(rotor, omega, ws, steps=None, root=None, flap=False,
                       order=DEFAULT_ORDER):
    """(d, N, N_pinned) at each w (rad/s): d the tip-deflection dynamic stiffness (N/m),
    zero at the blade-alone frequencies and infinite at those of the tip-pinned blade."""
    ws = np.asarray(ws, dtype=np.float64)
    lams = np.ascontiguousarray(np.sign(ws) * ws * ws)
    arr = discretize(rotor, omega, steps, root, flap, order, lam_max=float(np.max(lams)))
    return _kernels().frequency_function(lams, *arr.args())


def lag_search(rotor, omega, steps=None, root=None, count=5, flap=False, order=DEFAULT_ORDER):
    """First ``count`` blade-alone frequencies (rad/s) and diagnostics.

    Search on lam = omega^2 from lam_lo = -(sigma Omega^2 + 1e-9 scale) (no eigenvalue can
    lie below -sigma Omega^2: the bending and centrifugal terms are non-negative), checked
    by N(lam_lo) = 0; the upper bound is grown until N(lam_hi) >= count with the
    discretisation refined for J0 = 0 up to lam_hi. A mode with lam <= 0 beyond the
    tolerance is a divergence (stability loss): listed at 0 rad/s and flagged."""
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise RotortrainError(f"count must be a whole number >= 1 (got {count!r})")
    k = _kernels()
    scale = _lam_scale(rotor)
    om2 = float(omega) ** 2
    sigma = 0.0 if flap else 1.0
    lam_lo = -(sigma * om2 + 1e-9 * scale)
    lam_hi = scale * (math.pi * (count + 1)) ** 4 / 16.0 + om2
    dummy = np.empty((1, 2, 2))
    for _ in range(60):
        arr = discretize(rotor, omega, steps, root, flap, order, lam_max=lam_hi)
        n_hi, _, _ = k.sweep(lam_hi, *arr.args(), dummy)
        if n_hi >= count:
            break
        lam_hi *= 4.0
    else:
        raise RotortrainError("blade root search: no upper bound found")
    n_lo, _, _ = k.sweep(lam_lo, *arr.args(), dummy)
    if n_lo != 0:
        raise RotortrainError(f"blade count certificate failed: N({lam_lo}) = {n_lo} != 0")
    atol = 1e-24 * scale
    lams, lo, hi, nev, meth = k.search(int(count), lam_lo, lam_hi, RTOL, atol, *arr.args())
    # |lam| below floor is a zero-frequency mode (a free hinge at rest): the rounding of d
    # near lam = 0 leaves ~1e-12 scale there; scale = max(EI/m)/L^4, the first cantilever
    # mode is ~12 scale, so the floor is ~1e-9 of it
    floor = 1e-8 * scale
    divergent = lams < -floor
    w = np.sqrt(np.clip(lams, 0.0, None))
    w[np.abs(lams) <= floor] = 0.0
    # certificate: the count just below/above each bracket
    cert_lo = np.array([k.sweep(x, *arr.args(), dummy)[0] for x in lo])
    cert_hi = np.array([k.sweep(x, *arr.args(), dummy)[0] for x in hi])
    diag = dict(lam=lams, bracket=np.stack([lo, hi], axis=1), evaluations=nev,
                method=np.where(meth == 1, "brent", "bisection"), count_lo=cert_lo,
                count_hi=cert_hi, certified=bool(np.all(cert_lo == np.arange(count))
                                                 and np.all(cert_hi >= np.arange(1, count + 1))),
                divergent=divergent, steps=int(arr.xa.shape[0]), refined=arr.refined,
                order=int(order), lam_lo=lam_lo, lam_hi=lam_hi)
    return w, diag


def blade_lag_frequencies(rotor, omega, steps=None, root=None, count=5, flap=False,
                          order=DEFAULT_ORDER):
    """Lag (``flap=True``: flap) natural frequencies (rad/s) of one blade on a fixed hub,
    ascending, the first ``count``; omega = rotor speed (rad/s); root default the rotor's."""
    return lag_search(rotor, omega, steps, root, count, flap, order)[0]


def mode_shape(rotor, omega, w, steps=None, root=None, flap=False, order=DEFAULT_ORDER):
    """Blade-alone mode at frequency w (rad/s, a root of the search): lag deflection V at
    each segment end, keys 'ROTOR.V1' ... 'ROTOR.Vn' (the last is the tip), scaled to
    max |V| = 1 with the largest entry positive."""
    lam = float(w) ** 2
    arr = discretize(rotor, omega, steps, root, flap, order, lam_max=lam)
    u = _kernels().mode_shape(lam, *arr.args())
    v = u[arr.segment_end_step, 0]
    v = v / v[np.argmax(np.abs(v))]
    return {f"{rotor.id}.V{j}": float(x) for j, x in enumerate(v, start=1)}


def hub_impedance(rotor, omega, w, steps=None, root=None, order=DEFAULT_ORDER, arrays=None):
    """(Z, N_c) of one blade at trial frequency w (rad/s); see
    :func:`rotortrain.tmm._blade_kernels.hub_impedance`. Z in N m/rad is the blade's
    contribution to the hub's diagonal of K - w^2 M (add N_b Z for N_b blades), N_c the
    number of clamped-blade (hub at rest) modes below w (add N_b N_c in the 'blades'
    representation, N_c in 'collective'). ``arrays``: a BladeArrays from discretize(...,
    lam_max >= w^2) to reuse."""
    lam = float(w) ** 2
    arr = arrays or discretize(rotor, omega, steps, root, False, order, lam_max=lam)
    z, n = _kernels().hub_impedance(lam, *arr.args(), np.empty((0, 2)))
    return float(z), int(n)


def hub_forced_shape(rotor, omega, w, steps=None, root=None, order=DEFAULT_ORDER):
    """Blade deflection V (m per rad of hub angle) at each segment end when the hub turns
    harmonically at w (rad/s): the blade part of a coupled mode, keys 'ROTOR.V1'..."""
    lam = float(w) ** 2
    arr = discretize(rotor, omega, steps, root, False, order, lam_max=lam)
    shape = np.zeros((arr.xa.shape[0], 2))
    _kernels().hub_impedance(lam, *arr.args(), shape)
    v = shape[arr.segment_end_step, 0]
    return {f"{rotor.id}.V{j}": float(x) for j, x in enumerate(v, start=1)}


def convergence(rotor, omega, steps_list=(6, 12, 24, 48), root=None, count=5, flap=False,
                order=DEFAULT_ORDER, reference=None):
    """Relative frequency error versus integration steps.

    reference: frequencies to compare with (rad/s); default the same solver at 8 x the
    largest steps. Returns dict(steps, frequencies (len(steps) x count), reference, error
    (max relative error over the modes per steps), rate (least-squares slope of log error
    versus log steps, over the errors above 1e-13))."""
    steps_list = [int(s) for s in steps_list]
    if reference is None:
        reference = blade_lag_frequencies(rotor, omega, 8 * max(steps_list), root, count, flap,
                                          order)
    reference = np.asarray(reference, dtype=float)
    freqs = np.array([blade_lag_frequencies(rotor, omega, s, root, count, flap, order)
                      for s in steps_list])
    nz = reference > 0
    err = np.max(np.abs(freqs[:, nz] / reference[nz] - 1.0), axis=1)
    ok = err > 1e-13
    rate = (-np.polyfit(np.log(np.array(steps_list)[ok]), np.log(err[ok]), 1)[0]
            if ok.sum() >= 2 else float("nan"))
    return dict(steps=np.array(steps_list), frequencies=freqs, reference=reference,
                error=err, rate=float(rate))
