"""TMM eigen-sensitivities: implicit differentiation of the frequency function (seed eq. 10-14).

For a simple root s of F(s, p) = det D(s, p) -- the product of the pivots of the impedance
recursion -- ds/dp = -(dF/dp)/(dF/ds) = -(d log F/dp)/(d log F/ds). Both partials are
propagated forward through the jitted leaf-to-top recursion (kernel ``log_derivatives``),
with the tangents of the flat arrays from ``_compile.tangent`` (analytic, never differenced).
The 'mbc' cyclic pairs use their own determinant (N/2)^2 (a^2 + b^2) the same way.

Conventions, keys and output are those of ``rotortrain.fem.sensitivity``: keys ELEMENT.field
(``ROTOR.speed`` per rad/s), real modes d lambda/dp with lambda = -s^2 = w^2, modes with
complex shapes (damped or gyroscopic) ds/dp, normalised (p/lambda) d lambda/dp or (p/s) ds/dp.
A cluster of m roots within CLUSTER = 1e-6 (relative) has no unique derivative per root: its
branch derivatives are the eigenvalues of -(X^T D_s X)^-1 X^T D_p X (X the m TMM eigenvectors,
D_s and D_p the partials of the dynamic stiffness at the cluster mean, kernel
``cluster_forms``), reported in ascending order (real modes by d lambda/dp, else by
(Re, Im) of ds/dp), with a note, as FEM does.

Rigid blades and ROTOR.segmentN.mass: the tangent is the chain rule through eq. 31-34,
sum_f (dJ_f/dm) tangent(ROTOR.f) over f = J_xixi, J_xipsi, J_psipsi, S_xi
(``common.parameters.segment_mass_chain``). Flexible blades (``blades='flexible'``):
:mod:`rotortrain.tmm.flexible_sensitivity`.
"""
from __future__ import annotations

import numpy as np

from rotortrain.common import RotortrainError
from rotortrain.common.results import check_work
from rotortrain.common.parameters import (parameter_value, resolve_params, segment_mass_chain,
                                          split_segment_key)

from . import _coldstart
from ._compile import compile_model, station_values, tangent
from ._diagnostics import clusters
from .modes import modes as tmm_modes

CLUSTER = 1e-6
_FIELDS = ("k_par", "n_par", "inertia", "k_ground", "m_par", "c_par", "c_disk", "c_ground")


def _tangent_stack(cm, keys, model=None):
    nf = cm.tree.kind.shape[0]
    D = np.zeros((len(_FIELDS), len(keys), nf))
    dcyc = np.zeros((len(keys),) + cm.cyclic.shape)
    for k, key in enumerate(keys):
        seg = split_segment_key(key)
        if seg is None:
            parts = [(1.0, key)]
        else:
            rotor = next(r for r in model.rotors if r.id == seg[0])
            parts = [(c, f"{seg[0]}.{f}") for f, c in segment_mass_chain(rotor, seg[1]).items()]
        for c, part in parts:
            t_tree, t_damp, t_cyc = tangent(cm, part)
            for f, name in enumerate(_FIELDS):
                src = t_damp if name in t_damp._fields else t_tree
                D[f, k] += c * getattr(src, name)
            dcyc[k] += c * t_cyc
    return np.ascontiguousarray(D), np.ascontiguousarray(dcyc)


def _cyclic_row(cm, mode):
    """Row of cm.cyclic when the mode lives on one cyclic pair only, else None."""
    for j, row in enumerate(cm.cyclic):
        c, s_ = cm.names[int(row[5])], cm.names[int(row[6])]
        if mode.shape.get(c, 0) == 1.0 and all(v == 0 for k, v in mode.shape.items()
                                              if k not in (c, s_)):
            return j
    return None


def _radius(all_s, s0):
    """Radius of the mean-value circle around the root s0 (1/s): 1e-3 |s0| or 2 % of the
    distance to the nearest other root (its conjugate and s = 0 included)."""
    others = np.concatenate([all_s, np.conj(all_s), [0.0]])
    gaps = np.abs(others - s0)
    gaps = gaps[gaps > CLUSTER * abs(s0)]
    near = float(np.min(gaps)) if gaps.size else abs(s0)
    return min(1e-3 * abs(s0), 0.02 * near)


def sensitivity(model, rpm=0.0, params=None, rotor=None, count=None, fmax=None,
                blades="rigid", elements=None, steps=None, shaft_elements=None):
    """The modes of ``tmm.modes`` with every mode's eigenvalue sensitivities attached.

    Same signature, keys and output as ``rotortrain.fem.sensitivity``; blades='flexible'
    (``steps`` Magnus steps per blade): :func:`rotortrain.tmm.flexible_sensitivity.sensitivity`.
    ``elements`` (the FEM's mesh) is in the signature only so that both back-ends share it:
    the TMM has no mesh, and a value is an error (as through the registry); so is
    ``shaft_elements`` (the TMM's shafts with inertia are exact).
    """
    if shaft_elements is not None:
        raise RotortrainError("option 'shaft_elements' is not used by the tmm back-end's "
                              "sensitivity (it is an option of fem); the TMM's shafts with "
                              "inertia are exact, with no mesh")
    if elements is not None:
        raise RotortrainError("option 'elements' is not used by the tmm back-end's sensitivity "
                              "(it is an option of fem); the TMM blade resolution is set by "
                              "steps")
    from . import _sens_kernels as _kernels
    _coldstart.notice(_kernels.sensitivities)

    if model.rotors and (blades or "rigid") != "rigid":
        from rotortrain.common.blade import check_blade_model, choose_representation

        if check_blade_model(model, blades, choose_representation(model, rotor)) == "flexible":
            from .flexible_sensitivity import sensitivity as flexible_sensitivity

            return flexible_sensitivity(model, rpm=rpm, params=params, rotor=rotor,
                                        count=count, fmax=fmax, steps=steps)
    keys = resolve_params(model, params)
    cm = compile_model(model, rpm, rotor, distributed=True)
    check_work(len(_FIELDS) * len(keys) * cm.tree.kind.shape[0], "tmm.sensitivity",
               f"the tangent stack of {len(keys)} parameters", "give fewer parameters "
               "(--params / params=)")
    result = tmm_modes(model, rpm=rpm, count=count, fmax=fmax, rotor=rotor)
    D, dcyc = _tangent_stack(cm, keys, model)
    modes = result.modes
    source = [None if m.rigid_body else _cyclic_row(cm, m) for m in modes]
    tree_idx = [i for i, m in enumerate(modes)
                if not m.rigid_body and source[i] is None and m.eigenvalue != 0]
    cyc_idx = [i for i, m in enumerate(modes) if source[i] is not None]
    s_tree = np.array([modes[i].eigenvalue for i in tree_idx], dtype=complex)
    s_cyc = np.array([modes[i].eigenvalue for i in cyc_idx], dtype=complex)
    row_cyc = np.array([source[i] for i in cyc_idx], dtype=np.int64)
    radius = np.array([_radius(result.eigenvalues, s) for s in s_tree])
    ds_tree, ds_cyc = _kernels.sensitivities(cm.tree, cm.damping, D, s_tree, radius, cm.cyclic,
                                             dcyc, s_cyc, row_cyc)
    ds = [np.zeros(len(keys), complex) for _ in modes]
    for j, i in enumerate(tree_idx):
        ds[i] = ds_tree[j]
    if cm.distributed and (result.diagnostics.get("balanced_shapes")
                           or any(len(g) > 1 for g in clusters(result.eigenvalues,
                                                               result.rigid_body, CLUSTER))):
        from ._compile import refuse_distributed

        refuse_distributed(model, "tmm.sensitivity at repeated or slow (balanced) roots")
    _balanced_roots(cm, result, tree_idx, D, ds)
    for j, i in enumerate(cyc_idx):
        ds[i] = ds_cyc[j]
    repeated = [1] * len(modes)
    for group in clusters(result.eigenvalues, result.rigid_body, CLUSTER):
        if len(group) < 2:
            continue
        branches = _branches(cm, modes, group, source, ds, D, len(keys))
        s_mean = np.mean([modes[i].eigenvalue for i in group])
        undamped = abs(s_mean.real) <= 1e-12 * abs(s_mean)
        for k in range(len(keys)):
            vals = sorted(branches[k], key=(lambda z: (-2 * s_mean * z).real) if undamped
                          else (lambda z: (z.real, z.imag)))
            for pos, i in enumerate(group):
                ds[i][k] = vals[pos]
        for i in group:
            repeated[i] = len(group)
    values = {key: parameter_value(model, key, rpm) for key in keys}
    result.attach_sensitivities(np.array(ds, complex).reshape(len(modes), len(keys)), keys,
                                values, repeated)
    result.diagnostics["sensitivity_method"] = (
        "TMM implicit differentiation ds/dp = -F_p/F_s, both partials forward-propagated "
        "through the impedance recursion; clusters: eigenvalues of -(X^T D_s X)^-1 X^T D_p X")
    return result


def _balanced_roots(cm, result, tree_idx, D, ds):
    """ds/dp of the roots whose shapes ``slow_shapes`` balanced: eq. 14 on the tree,
    -(x^T D_p x) / (x^T D_s x) with that shape (kernel ``cluster_forms``, one column).

    Next to s = 0 the Cauchy mean of -F_p/F_s sums values of order 1/(J s) from the rigid
    root, which a ground damper or spring moves, into a result many decades smaller (the
    leadlag rotor with a lag damper of 1e25: 2.8e-20 for 6.1e-45); the eigenvector form
    has no such term, and its shape is the balanced one."""
    from . import _sens_kernels as _kernels

    balanced = result.diagnostics.get("balanced_shapes")
    if not balanced:
        return
    roots = {complex(re, im) for re, im in balanced["roots"]}
    col = {n: i for i, n in enumerate(result.coordinates)}
    take = [col[cm.names[c]] for c in cm.disk_of]
    for i in tree_idx:
        s = complex(result.eigenvalues[i])
        if s not in roots:
            continue
        X = station_values(cm, result.shapes[i][take].astype(complex).reshape(-1, 1))
        qs, qp = _kernels.cluster_forms(cm.tree, cm.damping, D, s, X)
        ds[i] = -qp[:, 0, 0] / qs[0, 0]
    result.diagnostics["sensitivity_balanced_roots"] = (
        "eq. 14 with the balanced shape (slow roots next to s = 0)")


def _branches(cm, modes, group, source, ds, D, nkeys):
    """Branch derivatives of one cluster per key: the tree members' eigenvalues of
    -(X^T D_s X)^-1 X^T D_p X, and the cyclic members' own (decoupled) derivatives."""
    from . import _sens_kernels as _kernels

    tree_members = [i for i in group if source[i] is None]
    out = [[] for _ in range(nkeys)]
    for i in group:
        if source[i] is not None:
            for k in range(nkeys):
                out[k].append(complex(ds[i][k]))
    if tree_members:
        s_mean = complex(np.mean([modes[i].eigenvalue for i in tree_members]))
        X = np.zeros((cm.tree.kind.shape[0], len(tree_members)), complex)
        for col, i in enumerate(tree_members):
            X[:, col] = [complex(modes[i].shape[cm.names[c]]) for c in cm.disk_of]
        X = station_values(cm, X)
        if s_mean == 0:
            raise RotortrainError("sensitivity of a repeated zero-frequency root is not defined")
        qs, qp = _kernels.cluster_forms(cm.tree, cm.damping, D, s_mean, np.ascontiguousarray(X))
        for k in range(nkeys):
            out[k] += list(np.linalg.eigvals(-np.linalg.solve(qs, qp[k])))
    return out
