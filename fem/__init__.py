"""rotortrain.fem: the FEM / multiblade-coordinate back-end (never calls rotortrain.tmm)."""
from .assemble import physical_matrices
from .fast import frequencies
from .flexible_fast import flexible_frequencies
from .constraints import mcs_projection, rcs_jacobian, rcs_null_space
from .modes import modes, reduced_matrices
from .response import response, transfer
from .sensitivity import sensitivity, sensitivity_keys

__all__ = ["frequencies", "modes", "response", "transfer", "sensitivity", "sensitivity_keys", "reduced_matrices", "physical_matrices", "mcs_projection",
           "rcs_jacobian", "rcs_null_space"]
