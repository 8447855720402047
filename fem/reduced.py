"""The reduced matrices of a model (eq. 4-9) and the speed-independent pieces of its solve.

An :class:`Assembly` holds what ``fem.modes`` derives from the model alone: the coordinate
names, the expansion E (T of eq. 4, or the null-space basis Z of eq. 8), the disks' and
shafts' matrices, the reduced inertia M_r (no rotor's inertia depends on the speed: eq.
35/41, and H of eq. 43 at t = 0), the damping when no speed enters it (every representation
but 'mbc'), the twist basis, the rigid-body vector, the shaft rows of the stiffness factor
and the index work of the expansion to the file's coordinates. Per speed only the rotors'
local blocks are assembled again (k_xi + e_r Omega^2 S_xi, eq. 35; the mbc terms of H'
and H'', eq. 46) and projected. For rigid blades the assembly is built once per (method,
representation) and cached on the model (a private attribute, as ``fem.lumped``), so a
speed sweep, a Campbell diagram and the Brent refinement of its critical speeds repeat no
validation, projection or index work; models without rotors (no speed enters), above
CACHE_MAX coordinates, or with flexible blades (dense matrices up to
MAX_FLEXIBLE_COORDINATES rows) build one per call: nothing large is kept.

Every number is the one of the plain assembly: the same operations in the same order
(the disks and shafts first, then each rotor's block added; E^T M E etc.).
"""
from __future__ import annotations

from functools import cached_property

import numpy as np

from rotortrain.common import RotortrainError, kinematic_groups, rigid_body_shape
from rotortrain.common.blade import choose_representation, check_blade_model

from .assemble import add_rotors, base_matrices, coordinate_names
from .beam import DEFAULT_ELEMENTS, is_internal
from .constraints import mcs_projection, rcs_jacobian, rcs_null_space
from .eigen import _norm2
from .twist import physical_shaft_rows, shaft_factor_rows, twist_basis, with_blade_rows

METHODS = ("mcs", "rcs")
_ATTR = "_fem_rigid_assemblies"
CACHE_MAX = 500     # coordinates: a larger assembly (dense, 4 x 8 n^2 bytes) is not kept


class Assembly:
    """The speed-independent pieces of ``model`` (its canonical form in ``fem.modes``)
    for one method, representation and blade model; ``file_model``: the model as given
    (its coordinate order is the one reported). ``reduced(omega)`` -> (M, C, K, K_phys)."""

    def __init__(self, file_model, model, method, representation, blades="rigid",
                 elements=DEFAULT_ELEMENTS, omega=0.0):
        self.file_model, self.model = file_model, model
        self.method, self.representation = method, representation
        self.blades, self.elements = blades, elements
        self.mass_checked = False                # fem.modes: M_r positive definite
        self.shafts = None                       # fem.modes: shaft_arrays of the report
        self.names = coordinate_names(model, representation, blades, elements)
        n = len(self.names)
        self.n_extra = n - len(model.disks)
        M, C, K = base_matrices(model, n)
        self._base = (C, K)
        # the inertia never depends on the speed; the damping only in 'mbc' (Coriolis)
        # and, to be safe, with flexible blades (assembled per call: nothing is cached)
        self._c_fixed = blades == "rigid" and representation != "mbc"
        add_rotors(model, (M, None, None), omega, representation, blades, elements, (0,))
        E = (mcs_projection(model, self.n_extra)[0] if method == "mcs"
             else rcs_null_space(model, self.n_extra))
        self.E = E
        self.M = E.T @ M @ E
        self.C = None
        if self._c_fixed:
            Cp = C.copy()
            add_rotors(model, (None, Cp, None), omega, representation, blades, elements, (1,))
            self.C = E.T @ Cp @ E
        self.first_order = bool(np.any(self.C != 0.0)) if self._c_fixed else None

    def reduced(self, omega):
        """(M_r, C_r, K_r, K_phys) at rotor speed omega (rad/s): the reduced matrices of
        ``fem.modes.reduced_matrices`` and the physical stiffness."""
        C0, K0 = self._base
        K = K0.copy()
        if self._c_fixed:
            add_rotors(self.model, (None, None, K), omega, self.representation, self.blades,
                       self.elements, (2,))
            Cr = self.C
        else:
            C = C0.copy()
            add_rotors(self.model, (None, C, K), omega, self.representation, self.blades,
                       self.elements, (1, 2))
            Cr = self.E.T @ C @ self.E
        return self.M, Cr, self.E.T @ K @ self.E, K

    # -- pieces of the solve, built on first use ------------------------------------------
    @cached_property
    def basis(self):
        """The twist basis (fem.twist; MCS only, else None)."""
        return twist_basis(self.model, self.n_extra) if self.method == "mcs" else None

    @cached_property
    def rigid_phys(self):
        return rigid_body_shape(self.model)

    @cached_property
    def rigid_q(self):
        """The exact rigid-body vector in the solve's coordinates q (None: grounded)."""
        rigid = self.rigid_phys
        if rigid is None:
            return None
        if self.method == "mcs":
            roots = mcs_projection(self.model, self.n_extra)[1]
            return np.array([rigid[r] for r in roots] + [0.0] * self.n_extra)
        x = np.array([rigid.get(name, 0.0) for name in self.names])
        return self.E.T @ x                      # E = Z is orthonormal

    @cached_property
    def shaft_rows(self):
        """(rows, width) of the stiffness factor's shaft rows (MCS: in q; RCS: physical)."""
        rows, width = (shaft_factor_rows if self.method == "mcs" else physical_shaft_rows)(
            self.model, self.n_extra)
        return np.array(rows, float).reshape(len(rows), width), width

    def factor(self, Kr, K_phys):
        """F with K_r = F^T F (fem.twist), or None when the blade block is indefinite."""
        rows, width = self.shaft_rows
        if self.method == "mcs":
            return with_blade_rows(rows, width, self.n_extra, Kr)
        F = with_blade_rows(rows, width, self.n_extra, K_phys)
        return None if F is None else F @ self.E

    @cached_property
    def mass_factor(self):
        """(Cholesky factor of M_r, spectral norm of M_r): for the Jacobi SVD."""
        return np.linalg.cholesky(self.M), _norm2(self.M)

    @cached_property
    def expansion(self):
        """(grounded rows, reported rows, reported names): X = E q, the rows of the
        grounded disks set to 0, then the rows of the file's non-internal coordinates."""
        grounded = {d for g in kinematic_groups(self.model) if g.grounded for d in g.factor}
        zero = [i for i, name in enumerate(self.names) if name in grounded]
        row = {name: i for i, name in enumerate(self.names)}
        reported = [name for name in coordinate_names(
            self.file_model, self.representation, self.blades, self.elements)
            if not is_internal(name)]                   # the file's order
        return zero, [row[name] for name in reported], reported

    @cached_property
    def constraints(self):
        return int(rcs_jacobian(self.model).shape[0]) if self.method == "rcs" else 0


def check_method(method):
    if method not in METHODS:
        raise RotortrainError(f"method must be one of {', '.join(METHODS)} (got {method!r})")


def assembly(file_model, model, method, rotor, blades, elements=DEFAULT_ELEMENTS, omega=0.0):
    """The :class:`Assembly` of ``model`` (checked method, representation, blades): cached
    on ``file_model`` for rigid blades, a new one (at ``omega``) for flexible blades."""
    check_method(method)
    representation = choose_representation(model, rotor)
    blades = check_blade_model(model, blades, representation)
    if blades != "rigid" or not model.rotors or \
            len(model.disks) + 2 * sum(r.blades for r in model.rotors) > CACHE_MAX:
        return Assembly(file_model, model, method, representation, blades, elements, omega)
    cache = file_model.__dict__.get(_ATTR)
    if cache is None:
        cache = {}
        object.__setattr__(file_model, _ATTR, cache)
    # one slot per (method, representation) for the model itself and one for its canonical
    # form (fem.modes assembles that one, fem.reduced_matrices the model as given)
    key = (method, representation, model is file_model)
    a = cache.get(key)
    if a is None or a.model is not model:
        a = cache[key] = Assembly(file_model, model, method, representation)
    if isinstance(rotor, str) or rotor is None:
        cache[("given", method, rotor, model is file_model)] = a   # cached_assembly's key
    return a


def cached_assembly(file_model, model, method, rotor, blades):
    """The rigid-blade :class:`Assembly` already cached on ``file_model`` for these
    arguments (exactly as given: rotor None and 'collective' are two keys), else None."""
    cache = file_model.__dict__.get(_ATTR)
    if cache is None or (blades or "rigid") != "rigid" or not isinstance(method, str) \
            or not (rotor is None or isinstance(rotor, str)):
        return None                          # (a bad argument is refused by assembly())
    a = cache.get(("given", method, rotor, model is file_model))
    return a if a is not None and a.model is model else None
