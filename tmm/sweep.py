"""The frequency function on the real axis, for plots and checks (undamped skeleton).

F(omega) is the product of the component top pivots of the Riccati (impedance) sweep
(N m/rad per component): it changes sign at every natural frequency *and* at every pole
(a natural frequency of the system with the tops clamped). The counts N (eigenvalues
below omega^2) and C (clamped count) tell the two apart: N steps at roots only.
Rotor models are swept at ``rpm`` (default 0, at rest) in the representation ``rotor``
(default: ``choose_representation``); a clamped blade is a pole of its hub's impedance. The
'mbc' cyclic pairs at speed are gyroscopic and not part of the tree (the frequency
function covers the rest). A shaft with inertia is its exact field (kinds DSHAFT / DGROUND
of ``_compile``): its clamped-clamped modes are poles, counted by the Wittrick-Williams J0.
"""
from __future__ import annotations

import numpy as np

from . import _coldstart
from ._compile import compile_model


def frequency_function(model, omega, rpm=0.0, rotor=None):
    """(sign, log10 |F|, N, C) at each omega (rad/s, 1-D array); damping is ignored.
    rpm: rotor speed, rev/min; rotor: representation (as for ``modes``)."""
    from . import _tree_kernels as _kernels
    _coldstart.notice(_kernels.frequency_function)

    omega = np.ascontiguousarray(omega, dtype=np.float64).reshape(-1)
    return _kernels.frequency_function(compile_model(model, rpm, rotor, distributed=True).tree, omega)


def poles(model, omega_lo, omega_hi, rtol=1e-12, rpm=0.0, rotor=None):
    """Poles of F in (omega_lo, omega_hi] rad/s: (omega, multiplicity), by count bisection.
    rpm: rotor speed, rev/min; rotor: representation (as for ``modes``)."""
    from . import _tree_kernels as _kernels
    _coldstart.notice(_kernels.clamped_jumps)

    return _kernels.clamped_jumps(compile_model(model, rpm, rotor, distributed=True).tree, float(omega_lo),
                                  float(omega_hi), float(rtol))
