"""Frequencies-only TMM speed sweep with flexible blades: ``rotortrain.tmm.flexible_frequencies``.

The same discrete problem as ``tmm.modes(..., blades='flexible')`` (drive-train impedance
tree of :mod:`rotortrain.tmm.flexible`, Magnus-Riccati blades of
:mod:`rotortrain.tmm.blade`), solved for all speeds by one compiled kernel per chunk
(:func:`rotortrain.tmm._flex_fast_kernels.sweep_speeds`): contiguous chunks of the speed
grid run on parallel threads (the kernel releases the GIL), each speed's roots start from an extrapolation of the
previous speeds' roots and are refined by Brent's method on the pole-free log-determinant,
every root certified by the Wittrick-Williams count at both ends of its final bracket
(width <= 1e-13 relative in lam = omega^2, the tolerance of ``tmm.modes``; its absolute
floor 1e-15 x scale only for roots at ~0, e.g. the rigid-body mode).

The blade step layout does not depend on the rotor speed except through the J0 = 0 step
refinement (``tmm.blade.discretize``): it is built once for the top of the search range at
the highest speed, which is finer than or equal to the layout ``tmm.modes`` uses per point
(``info['refined']`` says whether any step was added; with the default steps none is for
the bundled models). A point whose search fails (count at the bounds) is solved by
``tmm.modes`` instead and marked in ``info['path']``.
"""
from __future__ import annotations

import math

import numpy as np

from rotortrain.common import RotortrainError
from rotortrain.common.blade import check_blade_model, choose_representation, rpm_to_rad_s
from rotortrain.common.limits import MAX_STEPS, check_size
from rotortrain.common.results import check_rpm

from . import _coldstart
from . import _flex_setup as fs
from ._diagnostics import check_certificate
from .flexible import result as flexible_result

RTOL = fs.RTOL
_TWO_PI = 2.0 * math.pi


def _check_args(model, rpm_values, count, steps):
    if not model.rotors:
        raise RotortrainError(f"tmm.flexible_frequencies: model '{model.name}' has no rotor "
                              "(use rotortrain.tmm.frequencies for lumped trees)")
    if model.damped:
        raise RotortrainError(f"tmm.flexible_frequencies: model '{model.name}' has dampers "
                              "(complex modes); this frequencies-only path is undamped: use "
                              "rotortrain.tmm.modes (damped flexible blades)")
    rpm = np.array([float(rpm_values)]) if isinstance(rpm_values, (int, float)) \
        else np.asarray(rpm_values, dtype=float)
    if rpm.ndim != 1 or rpm.size == 0:
        raise RotortrainError("tmm.flexible_frequencies: rpm_values must be a non-empty 1-D "
                              "list of speeds (rev/min)")
    for r in rpm:
        check_rpm(float(r))
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise RotortrainError(f"count must be a whole number >= 1 (got {count!r})")
    if steps is not None:
        check_size("steps", steps, MAX_STEPS, "--steps")
    fs.check_mode_count(int(count))
    return rpm


def _pack(model, st, omega, lam_max):
    """Blade arrays of every rotor (one layout for all speeds) and the sharing map rep[r]:
    the first rotor with identical arrays and root data (one elimination serves both)."""
    arrs, packed = fs.pack_blades(model, fs.with_speed(st, omega), lam_max)
    rep = np.arange(len(arrs), dtype=np.int64)
    for r, a in enumerate(arrs):
        for q in range(r):
            b = arrs[q]
            if (rep[q] == q and a.root == b.root and a.kroot == b.kroot and a.rtip == b.rtip
                    and a.xa.shape == b.xa.shape and np.array_equal(a.xa, b.xa)
                    and np.array_equal(a.h, b.h) and np.array_equal(a.m, b.m)
                    and np.array_equal(a.ei, b.ei) and np.array_equal(a.pc, b.pc)):
                rep[r] = q
                break
    return arrs, packed, rep


def _upper_bound(model, st, want, omega):
    """lam_hi with N(lam_hi) >= want at rotor speed omega (grown by 4 as tmm.modes does)."""
    return fs.upper_bound(model, fs.with_speed(st, omega), want)[0]


def _threads():
    import numba

    return int(numba.get_num_threads())


class FlexibleSweep:
    """The compiled arrays of one model for repeated sweeps (``run``) and single speeds
    started from known roots (``at``, used to refine Campbell crossings)."""

    def __init__(self, model, count, steps=None, representation=None, rpm_max=0.0,
                 threads=None):
        rep = choose_representation(model, representation)
        check_blade_model(model, "flexible", rep)
        self.model, self.want, self.steps, self.rep = model, int(count), steps, rep
        st = fs.setup(model, 0.0, rep, steps, distributed=True)   # shafts with inertia too
        self.st = st
        top = rpm_to_rad_s(float(rpm_max))
        self.lam_top = max(_upper_bound(model, st, self.want, top),
                           _upper_bound(model, st, self.want, 0.0))
        self.omega_top = top
        self.arrs, self.packed, self.share = _pack(model, st, top, self.lam_top)
        self.threads = _threads() if threads is None else max(1, int(threads))
        self.atol = 1e-15 * st.scale
        self.floor = 1e-8 * st.scale

    def _kernel(self, om2s, chunks, g_ext, w_ext):
        from . import _flex_fast_kernels as fk
        _coldstart.notice(fk, "_flex_fast_kernels")

        st, t = self.st, self.st.cm.tree
        seg, xa, h, m, ei, pc, _, roots, kroots, order, _ = self.packed
        n, want = len(om2s), self.want
        lam = np.zeros((n, want))
        lam_a = np.zeros((n, want))
        lam_b = np.zeros((n, want))
        mult = np.zeros((n, want), np.int64)
        status = np.zeros(n, np.int64)
        evals = np.zeros(n, np.int64)
        fk.sweep_speeds(om2s, chunks, want, -(om2s + 1e-9 * st.scale), np.full(n, self.lam_top),
                        RTOL, self.atol, t, st.hubs, st.wz, st.wc, self.share, seg, xa, h, m,
                        ei, pc, roots, kroots, order, g_ext, w_ext, lam, lam_a, lam_b, mult,
                        status, evals)
        return lam, lam_a, lam_b, mult, status, evals

    def _hz(self, lam):
        x = lam.copy()
        x[np.abs(x) <= self.floor] = 0.0
        return np.sqrt(np.maximum(x, 0.0)) / _TWO_PI

    def run(self, rpm):
        """(frequencies [point, root] Hz, lam [point, root], diagnostics) over the grid."""
        from . import _flex_fast_kernels as fk
        _coldstart.notice(fk, "_flex_fast_kernels")

        omegas = np.array([rpm_to_rad_s(float(r)) for r in rpm])
        if np.max(omegas) > self.omega_top * (1.0 + 1e-12):
            raise RotortrainError("FlexibleSweep: speed above the one it was built for")
        order_idx = np.argsort(rpm, kind="stable")
        om2s = np.ascontiguousarray(omegas[order_idx] ** 2)
        n, want = len(rpm), self.want
        nch = max(1, min(self.threads, n))
        chunks = np.linspace(0, n, nch + 1).round().astype(np.int64)
        zeros = np.zeros((n, want))
        lam, lam_a, lam_b, mult, status, evals = self._kernel(om2s, chunks, zeros, zeros)
        out = np.zeros((n, want))
        lam_out = np.zeros((n, want))
        path = ["fast"] * n
        certified = status == fk.OK
        for pos, i in enumerate(order_idx):
            if status[pos] == fk.OK:
                out[i] = self._hz(lam[pos])
                lam_out[i] = lam[pos]
            else:
                res = flexible_result(self.model, float(rpm[i]), want, None, self.rep,
                                      self.steps)
                check_certificate(res.diagnostics, f"{self.model.name}: flexible "
                                  f"frequencies at {float(rpm[i]):g} rpm")
                out[i] = res.frequencies_hz
                lam_out[i] = np.array([np.sign(f) * (_TWO_PI * f) ** 2 for f in out[i]])
                path[i] = "modes"
                certified[pos] = bool(res.diagnostics.get("certificate_ok", False))
        inv = np.empty(n, np.int64)
        inv[order_idx] = np.arange(n)
        fast = status == fk.OK
        diag = {
            "path": path,
            "evaluations": evals[inv],
            "certified": certified[inv],
            "lam_bracket": np.stack([lam_a, lam_b], axis=2)[inv],
            "multiplicity": mult[inv],
            "evaluations_per_root": float(evals[fast].sum() / max(1, fast.sum() * want)),
            "threads": nch,
            "steps_per_blade": [int(a.xa.shape[0]) for a in self.arrs],
            "refined": bool(any(a.refined for a in self.arrs)),
            "shared_blades": int(np.count_nonzero(self.share != np.arange(len(self.share)))),
            "representation": self.rep,
        }
        return out, lam_out, diag

    def at(self, rpm, lam_start):
        """Frequencies (Hz) at one speed, the search started from lam_start (the roots at a
        nearby speed; each bracketed by steps of 1e-4 relative)."""
        from . import _flex_fast_kernels as fk
        _coldstart.notice(fk, "_flex_fast_kernels")

        omega = rpm_to_rad_s(float(rpm))
        if omega > self.omega_top * (1.0 + 1e-12):
            raise RotortrainError("FlexibleSweep: speed above the one it was built for")
        g = np.ascontiguousarray(np.asarray(lam_start, float)[:self.want])
        w = 1e-4 * np.abs(g) + 1e3 * self.atol
        st, t = self.st, self.st.cm.tree
        seg, xa, h, m, ei, pc, _, roots, kroots, order, _ = self.packed
        lam, lo, hi = (np.zeros((1, self.want)) for _ in range(3))
        mult = np.zeros((1, self.want), np.int64)
        status, evals = np.zeros(1, np.int64), np.zeros(1, np.int64)
        om2 = np.array([omega ** 2])
        # a one-point chunk: fk.solve_speed from the start values g, w
        fk.sweep_chunk(0, om2, np.array([0, 1], np.int64), self.want, -(om2 + 1e-9 * st.scale),
                       np.array([self.lam_top]), RTOL, self.atol, t, st.hubs, st.wz, st.wc,
                       self.share, seg, xa, h, m, ei, pc, roots, kroots, order, g[None, :],
                       w[None, :], lam, lo, hi, mult, status, evals)
        lam = lam[0]
        if status[0] != fk.OK:
            res = flexible_result(self.model, float(rpm), self.want, None, self.rep,
                                  self.steps)
            check_certificate(res.diagnostics, f"{self.model.name}: flexible frequencies at "
                              f"{float(rpm):g} rpm")
            return res.frequencies_hz
        return self._hz(lam)


def flexible_frequencies(model, rpm_values, count, steps=None, representation=None,
                         info=False, threads=None):
    """Natural frequencies (Hz, ascending, rigid and divergent modes as 0) of ``model`` with
    flexible blades at every rotor speed of ``rpm_values`` (rev/min): ndarray
    [len(rpm_values), count], equal per point to ``tmm.modes(model, rpm, count=count,
    blades='flexible', steps=steps, rotor=representation)``.

    steps: integration steps per blade (default tmm.blade.DEFAULT_STEPS); representation:
    'collective' or 'blades' (None: as tmm.modes). threads: chunks run in parallel (default
    the Numba thread count). info=True returns (frequencies, diagnostics): per point
    'path' ('fast', or 'modes' where tmm.modes had to be used), 'evaluations'
    (frequency-function evaluations), 'certified', 'lam_bracket' [point, root, 2],
    'multiplicity'; 'evaluations_per_root', 'threads', 'steps_per_blade', 'refined'.
    """
    rpm = _check_args(model, rpm_values, count, steps)
    sw = FlexibleSweep(model, count, steps, representation, float(np.max(rpm)), threads)
    out, _, diag = sw.run(rpm)
    return (out, diag) if info else out
