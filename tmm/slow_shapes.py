"""Shapes of damped roots next to s = 0: the rigid rotation kept out (issue 13).

A free drive train (no ground spring) has the rigid rotation x_r at s = 0, and every other
eigenvector x of s^2 M + s C + K satisfies x_r^T (s M + C) x = 0 (angular momentum balance,
``_balance_kernels.rigid_defect``). Next to s = 0 -- a slow damper root s ~ -k/c of a
damper-locked shaft or lag hinge -- D(s) x_r = s^2 M x_r lies below the rounding of the
stiffness terms, and inverse iteration returns a mix of x_r and the mode (the 3-disk chain
with a shaft damper of 1e16: the rigid rotation instead of the mode) with a residual of
round-off size. Such a shape is recomputed by the two-pass impedance sweep
(``_balance_kernels.null_vector``), which never forms k + s c where it cancels, and kept
only if it balances; a root whose shape cannot be made to balance is refused.
"""
from __future__ import annotations

import numpy as np

from rotortrain.common import RotortrainError

# momentum defect (relative to the sum of its terms) up to which a shape is taken as it is;
# a correct shape reads about the unit roundoff (<= 3e-16 on the bundled models and tests)
DEFECT_TOL = 1e-12
# a shape is refused above this defect (after the two-pass sweep has been tried)
REFUSE_TOL = 1e-8


def balance_shapes(cm, s, mult, vec, res):
    """Replace in ``vec`` [stations, sum(mult)] (in place) the shapes of the roots ``s``
    whose momentum defect exceeds DEFECT_TOL, and their residuals in ``res``; returns the
    list of (s, defect before, defect after) of the roots so treated. A simple root takes
    the two-pass sweep's shape; a root of multiplicity m (identical blades, each locked by
    its damper) keeps the m - 1 combinations of its block with no rigid part and adds the
    sweep's shape (the one with the hub moving). Raises RotortrainError naming the root
    where no shape balances to REFUSE_TOL."""
    from . import _balance_kernels as _kernels
    from ._shape_kernels import residual

    treated = []
    if not cm.n_rigid:
        return treated
    tree, damp = cm.tree, cm.damping
    col = 0
    for root, m in zip(s, mult):
        m = int(m)
        if root == 0:
            col += m
            continue
        block = vec[:, col:col + m]
        before = max(_kernels.rigid_defect(tree, damp, root, np.ascontiguousarray(block[:, q]))
                     for q in range(m))
        if before > DEFECT_TOL:
            new = _balanced_block(tree, damp, root, block)
            after = max(_kernels.rigid_defect(tree, damp, root, np.ascontiguousarray(new[:, q]))
                        for q in range(m))
            if after < before and np.all(np.isfinite(new)):
                vec[:, col:col + m] = new
                for q in range(m):
                    res[col + q] = residual(tree, damp, root,
                                                     np.ascontiguousarray(new[:, q]))
            if min(before, after) > REFUSE_TOL:
                raise RotortrainError(
                    f"tmm: the shape of the root s = {complex(root):.6g} 1/s next to the rigid "
                    f"rotation (s = 0) does not balance: its angular momentum defect "
                    f"|x_r^T (s M + C) x| is {min(before, after):.2g} of its terms (a slow "
                    f"damper root whose shape the transfer sweep cannot separate from the "
                    f"rigid rotation); the eigenvalues are given by `rotortrain roots`; "
                    f"use --solver fem for the shapes")
            treated.append((complex(root), float(before), float(min(before, after))))
        col += m
    return treated


def _blades_apart(tree, damp, root, m):
    """The m - 1 shapes with the hub at rest of a root of multiplicity m where m identical
    blades of one hub sit at their own pivot's zero (each locked by its damper): blades
    c0 and cj in opposition, m_c0 theta_c0 + m_cj theta_cj = 0, so the hub's balance holds
    exactly and every other station stays at rest. None where the root is not of that form."""
    from ._compile import BLADE

    s = complex(root)
    groups = {}
    for i in np.flatnonzero(tree.kind == BLADE):
        local = (tree.k_ground[i] + s * (damp.c_ground[i] + damp.c_disk[i])
                 + s * s * tree.inertia[i])
        scale = (tree.k_ground[i] + abs(s) * (damp.c_ground[i] + damp.c_disk[i])
                 + abs(s) ** 2 * tree.inertia[i])
        if abs(local) <= 1e-6 * scale:
            groups.setdefault(int(tree.parent[i]), []).append(int(i))
    if m < 2 or len(groups) != 1:
        return None
    (blades,) = groups.values()
    if len(blades) != m:
        return None
    out = []
    c0 = blades[0]
    for cj in blades[1:]:
        y = np.zeros(tree.kind.shape[0], complex)
        y[c0] = 1.0 / tree.m_par[c0]
        y[cj] = -1.0 / tree.m_par[cj]
        out.append(y)
    return out


def _balanced_block(tree, damp, root, block):
    """The two-pass sweep's shape plus, for a multiple root, the blades-apart shapes
    (``_blades_apart``) or else the block's columns with the rigid part taken out (m - 1
    combinations where the form x_r^T (s M + C) x vanishes), orthonormal in the
    kinetic-energy inner product sum J conj(x) y as inverse iteration leaves them."""
    from . import _balance_kernels as _kernels

    n, m = block.shape
    x = np.zeros(n, complex)
    _kernels.null_vector(tree, damp, root, x)
    cols = [x]
    apart = _blades_apart(tree, damp, root, m)
    if apart is not None:
        cols += apart
    elif m > 1:
        a = np.array([_kernels.rigid_moment(tree, damp, root, np.ascontiguousarray(block[:, q]))
                      for q in range(m)])
        piv = int(np.argmax(np.abs(a)))
        for q in range(m):
            if q != piv:
                cols.append(block[:, q] - (a[q] / a[piv]) * block[:, piv])
    out = np.array(cols).T
    for q in range(m):          # L-inf scaled first: a sweep's shape may span 1e200
        big = np.max(np.abs(out[:, q]))
        if big > 0 and np.isfinite(big):
            out[:, q] /= big
    weight = np.sqrt(tree.inertia)
    for q in range(m):          # modified Gram-Schmidt, the sweep's shape first
        for r in range(q):
            out[:, q] -= np.vdot(weight * out[:, r], weight * out[:, q]) * out[:, r]
        norm = np.linalg.norm(weight * out[:, q])
        if norm > 0:
            out[:, q] /= norm
    return out
