"""FEM transients (issue 15 item 3): the exact discretisation of the LTI state space of the
reduced M, C, K of ``fem.modes`` (through the forced response's assembly,
fem/response_system.py: the same loads and probes as ``fem.response``).

State x = [q, dq/dt] (reduced coordinates, eq. 7b-7c / 8), dx/dt = A x + B_s u(t) with
A = [[0, I], [-M^-1 K, -M^-1 C]] and B_s = [0; M^-1 E^T f] (f: the loads' generalised
forces on the physical coordinates, one column per load).
Between two knots of the piecewise-linear input u (first-order hold), over a step h:

    x(t + h) = Phi x(t) + G0 u(t+) + G1 (u(t + h -) - u(t+)),

with Phi = e^{A h}, G0 = int_0^h e^{A tau} d tau B_s, G1 = int_0^h e^{A (h - tau)} B_s tau / h
d tau, all three read off ONE matrix exponential (scipy.linalg.expm) of the augmented
[[A h, B_s h, 0], [0, 0, I], [0, 0, 0]] per distinct step size: exact for that input at any
step (no integrator tolerance), rigid-body motion included (the exponential of its nilpotent
block is a polynomial). The steady state under constant torques is the Laurent polynomial at
s = 0 of the transfer functions of ``fem.transfer`` (the same system at complex s;
common.time_response).
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from rotortrain.common import RotortrainError
from rotortrain.common import time_response as tr

from .beam import DEFAULT_ELEMENTS
from .modes import modes
from .response import transfer
from .response_system import load_vector, probe_rows, system as response_system

MAX_TRANSIENT_DOF = 500        # reduced coordinates (state size 2 x that; dense expm)


def _dense(x):
    return x.toarray() if hasattr(x, "toarray") else np.asarray(x)


def system(model, spec, rpm=0.0, rotor=None, blades="rigid", method="mcs",
           elements=DEFAULT_ELEMENTS, shaft_elements=None):
    """(M, C, K, B [n, l], Cq, Cv, Ca [m, n]): the reduced matrices of the forced response
    (fem/response_system.py: the same assembly as ``fem.modes``), the loads' generalised
    forces E^T f per load, and the outputs y = Cq q + Cv dq/dt + Ca d2q/dt2 (disk angles and
    speeds; shaft and mesh torques; a shaft with inertia's first-end torque has an inertia
    term)."""
    sys_ = response_system(model, method, rpm, rotor, blades, elements, shaft_elements)
    if sys_.phi is not None or sys_.dof > MAX_TRANSIENT_DOF:
        hint = (f" (shafts with inertia: {sys_.n_el} elements each; give fewer with "
                "shaft_elements)" if sys_.model is not model else "")
        raise RotortrainError(f"{sys_.dof} reduced coordinates are above the transient limit "
                              f"of {MAX_TRANSIENT_DOF} (dense matrix exponentials){hint}")
    M, C, K, E = (_dense(x) for x in (sys_.M, sys_.C, sys_.K, sys_.E))
    B = np.column_stack([E.T @ load_vector(sys_, (ld,)).real for ld in spec.loads])
    A_, B_, G_ = (_dense(x) @ E for x in probe_rows(sys_, spec.probes, model))
    where = {p.id: i for i, p in enumerate(spec.probes)}
    rows = [where[p.id] for p, _ in spec.outputs]
    speed = np.array([what == "speed" for _, what in spec.outputs])
    Cq, Cv, Ca = A_[rows], B_[rows], G_[rows]
    Cv[speed], Cq[speed] = Cq[speed], 0.0            # a disk's speed: its angle row on dq/dt
    return M, C, K, B, Cq, Cv, Ca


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


def transient(model, torque, measure, time_s, steady=None, rpm=0.0, rotor=None,
              blades="rigid", speeds=False, fmax=None, method="mcs",
              elements=DEFAULT_ELEMENTS, shaft_elements=None) -> tr.TimeResponse:
    """Transient response by FEM (exact discretisation of the state space).

    torque: {ID: History | number (a step at t = 0, N m) | callable of t | (times, values)}
    or (ID, History) pairs, ID a disk, ROTOR.lag or ROTOR.bladeK (``common.time_response``);
    measure: disk / shaft / elastic-mesh ids; time_s: output times, s (from 0; MAX_TIMES at
    most); steady: {ID: N m} constant loads the model is in the steady state of at t = 0
    (None: from rest); rpm (rev/min), rotor, blades, method, elements, shaft_elements: as in
    ``fem.modes``; speeds: disk speeds too (rad/s); fmax (Hz): the highest mode the grid
    must resolve (default every mode ``fem.modes`` lists).
    """
    spec = tr.prepare(model, torque, measure, time_s, steady, speeds)
    M, C, K, B, Cq, Cv, Ca = system(model, spec, rpm, rotor, blades, method, elements,
                                    shaft_elements)
    listing = modes(model, rpm=rpm, method=method, rotor=rotor, blades=blades,
                    elements=elements, shaft_elements=shaft_elements)
    poles = np.asarray(listing.s)
    top = tr.check_resolution(spec.time_s, np.abs(poles.imag) / (2.0 * np.pi), fmax)
    has_zero = bool(np.any(listing.rigid_body) or np.any(poles == 0))
    A, Bs = _state_space(M, C, K, B)
    H = tr.transfer_matrix(lambda excite, ids, s: transfer(
        model, excite, ids, s, rpm=rpm, rotor=rotor, blades=blades, method=method,
        elements=elements, shaft_elements=shaft_elements), spec)
    coefficients = tr.steady_coefficients(H, poles, has_zero, f"model {model.name!r}")
    n = M.shape[0]
    Cx = np.hstack([Cq, Cv]) + Ca @ A[n:]              # acceleration = A[n:] x + Bs[n:] u
    Du = Ca @ Bs[n:]

    def observe(x, u):
        return Cx @ x + Du @ u

    moved, sizes = tr.march(spec.time_s, spec.hist, propagators(A, Bs), observe,
                            np.zeros(2 * n))
    diagnostics = {"method": "exact discretisation (matrix exponential, first-order hold)",
                   "fem_method": method, "dof": int(n), "step_sizes": sizes,
                   "highest_mode_hz": top, "rigid_body": has_zero}
    return tr.finish(spec, model, "fem", rpm, moved, coefficients, diagnostics)
