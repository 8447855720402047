"""rotortrain.tmm: the branched transfer-matrix back-end (never reads FEM matrices).

Reads only the ``rotortrain.common`` description. ``_compile`` turns a model into flat
arrays once (the one flattening of every solve). Numba kernels by layer: ``_tree_kernels``
(Riccati / impedance form of the disk, shaft and gear transfer matrices, seed eq. 2-3, with
the Sturm / Wittrick-Williams count that certifies the roots), ``_shape_kernels`` (solves with
D(s): inverse iteration, residual), ``_root_kernels`` (root finding: one Laguerre search),
``_undamped_kernels`` / ``_damped_kernels`` / ``_cyclic_kernels`` (drivers: one solve is one
compiled call), ``_sens_kernels`` (forward-mode sensitivities), ``_grid_kernels`` (prange
grids); the flexible blade's in ``_blade_kernels`` and ``_flex_*``. ``modes`` maps the kernel
output to a ModalResult; ``fast`` / ``grid`` are the frequencies-only paths; ``sweep``
evaluates the frequency function and its poles for plots; ``sensitivity`` differentiates the
frequency function implicitly. Numba is imported by the kernel modules only, on the first
solve.
"""
from .fast import frequencies
from .flexible_fast import flexible_frequencies
from .grid import frequencies_grid
from .modes import modes, natural_frequencies
from .response import response, transfer
from .sensitivity import sensitivity
from .sweep import frequency_function, poles

__all__ = ["frequencies", "frequencies_grid", "modes", "natural_frequencies", "sensitivity", "frequency_function", "poles", "response", "transfer"]
