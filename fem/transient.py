"""FEM transients (issue 15 item 3): the exact discretisation of the LTI state space of the
reduced M, C, K of ``fem.modes`` (``fem.modes.reduced_matrices``).

State x = [q, dq/dt] (reduced coordinates, eq. 7b-7c / 8), dx/dt = A x + B_s u(t) with
A = [[0, I], [-M^-1 K, -M^-1 C]] and B_s = [0; M^-1 E^T b] (b: the disks the torques act on).
Between two knots of the piecewise-linear input u (first-order hold), over a step h:

    x(t + h) = Phi x(t) + G0 u(t+) + G1 (u(t + h -) - u(t+)),

with Phi = e^{A h}, G0 = int_0^h e^{A tau} d tau B_s, G1 = int_0^h e^{A (h - tau)} B_s tau / h
d tau, all three read off ONE matrix exponential (scipy.linalg.expm) of the augmented
[[A h, B_s h, 0], [0, 0, I], [0, 0, 0]] per distinct step size: exact for that input at any
step (no integrator tolerance), rigid-body motion included (the exponential of its nilpotent
block is a polynomial). The steady state under constant torques is the Laurent polynomial at
s = 0 of H(s) = (C_q + s C_v)(s^2 M + s C + K)^-1 E^T b (common.time_response).
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from rotortrain.common import RotortrainError
from rotortrain.common import time_response as tr
from rotortrain.common.response import is_free

from . import distributed
from .beam import DEFAULT_ELEMENTS
from .modes import modes, reduced_matrices

MAX_TRANSIENT_DOF = 500        # reduced coordinates (state size 2 x that; dense expm)


def system(model, spec, rpm=0.0, rotor=None, blades="rigid", method="mcs",
           elements=DEFAULT_ELEMENTS):
    """(M, C, K, B [n, l], Cq [m, n], Cv [m, n]): reduced matrices, the torques' generalised
    forces (virtual work of a disk torque: T E[disk] dq) and the outputs y = Cq q + Cv dq/dt."""
    if distributed.has_inertia(model):
        raise RotortrainError("transients of shafts with inertia are not built (their TMM "
                              "has infinitely many modes to superpose): give the shafts "
                              "inertia = 0 or lump it on the disks")
    M, C, K, E, names = reduced_matrices(model, method, rpm, rotor, blades, elements)
    if M.shape[0] > MAX_TRANSIENT_DOF:
        raise RotortrainError(f"{M.shape[0]} reduced coordinates are above the transient "
                              f"limit of {MAX_TRANSIENT_DOF} (dense matrix exponentials)")
    row = {name: E[i] for i, name in enumerate(names)}
    B = np.column_stack([row[ld.element] for ld in spec.loads])
    shafts = {s.id: s for s in model.shafts}
    gears = {g.id: g for g in model.gears}
    Cq = np.zeros((len(spec.outputs), M.shape[0]))
    Cv = np.zeros_like(Cq)
    for j, (p, what) in enumerate(spec.outputs):
        if p.kind == "disk":
            (Cq if what == "angle" else Cv)[j] = row[p.id]
        elif p.kind == "shaft":
            s = shafts[p.id]
            twist = row[s.between[1]] - row[s.between[0]]
            Cq[j], Cv[j] = s.stiffness * twist, s.damping * twist
        else:
            g = gears[p.id]
            twist = row[g.between[1]] / g.ratio - row[g.between[0]]
            Cq[j], Cv[j] = g.mesh_stiffness * twist, g.mesh_damping * twist
    return M, C, K, B, Cq, Cv


def _state_space(M, C, K, B):
    n = M.shape[0]
    lu = scipy.linalg.lu_factor(M)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -scipy.linalg.lu_solve(lu, K)
    A[n:, n:] = -scipy.linalg.lu_solve(lu, C)
    Bs = np.zeros((2 * n, B.shape[1]))
    Bs[n:] = scipy.linalg.lu_solve(lu, B)
    return A, Bs


def propagators(A, Bs):
    """propagator(h) -> step(x, ua, ub): the exact first-order-hold step of size h (s)."""
    n2, nl = Bs.shape

    def propagator(h):
        Z = np.zeros((n2 + 2 * nl, n2 + 2 * nl))
        Z[:n2, :n2] = A * h
        Z[:n2, n2:n2 + nl] = Bs * h
        Z[n2:n2 + nl, n2 + nl:] = np.eye(nl)
        X = scipy.linalg.expm(Z)
        Phi, G0, G1 = X[:n2, :n2], X[:n2, n2:n2 + nl], X[:n2, n2 + nl:]

        def step(x, ua, ub):
            return Phi @ x + G0 @ ua + G1 @ (ub - ua)
        return step
    return propagator


def transfer_function(M, C, K, B, Cq, Cv):
    """H(s) [len(s), m, l] = (Cq + s Cv)(s^2 M + s C + K)^-1 B at complex s (1/s)."""
    def H(s):
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        out = np.empty((s.size, Cq.shape[0], B.shape[1]), dtype=complex)
        for i, si in enumerate(s):
            out[i] = (Cq + si * Cv) @ np.linalg.solve(si * si * M + si * C + K, B)
        return out
    return H


def laurent(model, H, poles):
    """(A_-3, A_-2, A_-1, A_0) [m, l] of H at s = 0: H(0) on a grounded model; else the
    contour |s| = half the smallest nonzero pole's modulus (common.time_response)."""
    if not is_free(model):
        a0 = H(np.zeros(1))[0]
        z = np.zeros_like(a0)
        return z, z, z, a0
    moduli = np.abs(poles)
    moduli = moduli[moduli > 0.0]
    radius = 0.5 * (float(np.min(moduli)) if moduli.size else 1.0)
    coefficients = tr.laurent_at_zero(H, radius)
    tr.check_laurent(coefficients, f"model {model.name!r}")
    return coefficients


def transient(model, torque, measure, time_s, steady=None, rpm=0.0, rotor=None,
              blades="rigid", speeds=False, fmax=None, method="mcs",
              elements=DEFAULT_ELEMENTS) -> tr.TimeResponse:
    """Transient response by FEM (exact discretisation of the state space).

    torque: {DISK: History | number (a step at t = 0, N m) | callable of t | (times,
    values)} or (DISK, History) pairs (``common.time_response``); measure: disk / shaft /
    elastic-mesh ids; time_s: output times, s (from 0; MAX_TIMES at most); steady: {DISK:
    N m} constant torques the model is in the steady state of at t = 0 (None: from rest);
    rpm (rev/min), rotor, blades, method, elements: as in ``fem.modes``; speeds: disk speeds
    too (rad/s); fmax (Hz): the highest mode the grid must resolve (default every mode).
    """
    spec = tr.prepare(model, torque, measure, time_s, steady, speeds)
    M, C, K, B, Cq, Cv = system(model, spec, rpm, rotor, blades, method, elements)
    listing = modes(model, rpm=rpm, method=method, rotor=rotor, blades=blades,
                    elements=elements)
    poles = np.asarray(listing.s)
    top = tr.check_resolution(spec.time_s, np.abs(poles.imag) / (2.0 * np.pi), fmax)
    A, Bs = _state_space(M, C, K, B)
    H = transfer_function(M, C, K, B, Cq, Cv)
    coefficients = laurent(model, H, poles)
    n = M.shape[0]
    Cx = np.hstack([Cq, Cv])

    def observe(x):
        return Cx @ x

    moved, sizes = tr.march(spec.time_s, spec.hist, propagators(A, Bs), observe,
                            np.zeros(2 * n))
    diagnostics = {"method": "exact discretisation (matrix exponential, first-order hold)",
                   "fem_method": method, "dof": int(n), "step_sizes": sizes,
                   "highest_mode_hz": top, "free": is_free(model)}
    return tr.finish(spec, model, "fem", rpm, moved, coefficients, diagnostics)
