"""The canonical form of a model: the FEM assembles in an order set by the structure alone.

The FEM's arithmetic follows the order of the coordinates (the disks, the kinematic-group
roots, the shaft-twist basis, the null space of the RCS constraints), so a model written in
another order, with its ``between`` pairs reversed or its ids renamed, would give results
that differ by rounding -- on the sensitive paths (flexible blades, first-order solves) by up
to 1e-10. ``canonical(model)`` is an equal model (same ids, same physics) whose elements are
listed by a traversal of the tree that reads no id and no file position:

* every disk carries a label of its values (inertia, damping, grounded, the rotor on it) and
  every shaft or gear one of its values as seen from its parent (stiffness and damping; the
  ratio and the teeth in the parent -> child direction);
* the root is the centre of the tree (the middle of a longest path); of two centres, the one
  whose rooted tree has the smaller canonical code (AHU: subtrees ranked level by level by
  their label and their children's ranks, ranks from sorting, never from ids);
* the disks are listed breadth-first from the root, children in rank order; every shaft and
  gear is oriented parent -> child (a reversed gear's ratio is 1 / ratio, its teeth swapped),
  listed with its child; rotors follow their hubs.

Subtrees of equal rank are identical in structure and values, so whichever of them comes
first, the assembled matrices are the same numbers: two files of one model (any element
order, any ``between`` order, any ids) give bit-identical FEM arithmetic, and results that
differ only where a symmetry of the model leaves them free (which of two mirror disks is the
first of a tied pair). A gear given by ``ratio`` and written reversed as 1/ratio is another
model by the rounding of that decimal (1 ulp).
"""
from __future__ import annotations

import dataclasses
from collections import deque

_ATTR = "_rotortrain_fem_canonical"


def canonical(model):
    """The canonical form of ``model`` (cached on it; the canonical form is its own)."""
    cached = model.__dict__.get(_ATTR)
    if cached is None:
        cached = _build(model)
        object.__setattr__(model, _ATTR, cached)
        if cached is not model:
            object.__setattr__(cached, _ATTR, cached)
    return cached


def _rotor_label(r):
    b = r.rigid_blade
    return (r.blades, r.root, r.root_radius, r.lag_spring, tuple(r.lag_damper),
            tuple((seg.span, seg.mass, seg.lag_stiffness) for seg in r.segments),
            () if b is None else (b.J_xixi, b.J_xipsi, b.J_psipsi, b.S_xi))


def _edge_label(kind, el, forward):
    """Values of a shaft or gear seen from its parent end (forward: parent is between[0])."""
    if kind == "shaft":
        return (0, el.stiffness, el.damping, 0.0, ())
    ratio = el.ratio if forward else 1.0 / el.ratio
    teeth = () if el.teeth is None else (tuple(el.teeth) if forward else tuple(el.teeth[::-1]))
    if el.elastic:       # the mesh referred to the parent: K / ratio^2 from the second member
        scale = 1.0 if forward else 1.0 / el.ratio ** 2
        return (2, el.mesh_stiffness * scale, el.mesh_damping * scale, ratio, teeth)
    return (1, 0.0, 0.0, ratio, teeth)


def _build(model):
    n = len(model.disks)
    index = {d.id: i for i, d in enumerate(model.disks)}
    rotor_on = {r.hub: r for r in model.rotors}
    label = [(d.inertia, d.damping, bool(d.grounded),
              () if d.id not in rotor_on else _rotor_label(rotor_on[d.id]))
             for d in model.disks]
    adj = [[] for _ in range(n)]
    for kind, elements in (("shaft", model.shafts), ("gear", model.gears)):
        for el in elements:
            a, b = index[el.between[0]], index[el.between[1]]
            adj[a].append((b, kind, el, True))
            adj[b].append((a, kind, el, False))
    order, parent_edge = _traversal(adj, label, _centres(adj))
    disks = tuple(model.disks[i] for i in order)
    shafts, gears = [], []
    for i in order[1:]:
        p, kind, el, forward = parent_edge[i]          # forward: between = [parent, child]
        if not forward and not (kind == "gear" and el.elastic):   # (an elastic mesh keeps its
            if kind == "shaft":                                   # file reference side)
                el = dataclasses.replace(el, between=el.between[::-1])
            elif el.teeth is not None:
                el = dataclasses.replace(el, between=el.between[::-1], teeth=el.teeth[::-1],
                                         ratio=el.teeth[1] / el.teeth[0])
            else:
                el = dataclasses.replace(el, between=el.between[::-1], ratio=1.0 / el.ratio)
        (shafts if kind == "shaft" else gears).append(el)
    position = {d.id: k for k, d in enumerate(disks)}
    rotors = tuple(sorted(model.rotors, key=lambda r: position[r.hub]))
    out = dataclasses.replace(model, disks=disks, shafts=tuple(shafts), gears=tuple(gears),
                              rotors=rotors)
    return model if out == model and _same_order(out, model) else out


def _same_order(a, b):
    return all(x is y for kind in ("disks", "shafts", "gears", "rotors")
               for x, y in zip(getattr(a, kind), getattr(b, kind)))


def _centres(adj):
    """The one or two centres of a tree (leaves stripped layer by layer)."""
    n = len(adj)
    if n <= 2:
        return list(range(n))
    degree = [len(a) for a in adj]
    layer = [i for i in range(n) if degree[i] <= 1]
    left = n
    while left > 2:
        left -= len(layer)
        nxt = []
        for i in layer:
            for j, *_ in adj[i]:
                degree[j] -= 1
                if degree[j] == 1:
                    nxt.append(j)
        layer = nxt
    return layer


def _traversal(adj, label, centres):
    """(disk order, parent edge per disk) of the canonical traversal. With two centres the
    central edge is cut, both halves are ranked together, and the root is the centre of
    the smaller rank (equal ranks: equal halves, either)."""
    n = len(adj)
    parent_edge = [None] * n
    seen = [False] * n
    bfs = list(centres)
    for c in centres:
        seen[c] = True
    for i in bfs:                                   # grows while iterating
        for j, kind, el, forward in adj[i]:
            if not seen[j]:
                seen[j] = True
                parent_edge[j] = (i, kind, el, forward)
                bfs.append(j)
    children = [[] for _ in range(n)]
    for j in bfs[len(centres):]:
        children[parent_edge[j][0]].append(j)
    height = [0] * n
    for i in reversed(bfs):
        for j in children[i]:
            height[i] = max(height[i], height[j] + 1)
    edge = [None] * n
    for j in bfs[len(centres):]:
        _, kind, el, forward = parent_edge[j]
        edge[j] = _edge_label(kind, el, forward)
    rank = [0] * n
    by_height = {}
    for i in bfs:
        by_height.setdefault(height[i], []).append(i)
    for h in sorted(by_height):
        keys = {i: (label[i], tuple(sorted((edge[j], height[j], rank[j])
                                           for j in children[i]))) for i in by_height[h]}
        level = sorted(by_height[h], key=keys.__getitem__)
        r = 0
        for k, i in enumerate(level):
            if k and keys[i] != keys[level[k - 1]]:
                r += 1
            rank[i] = r
    root = min(centres, key=lambda c: (height[c], rank[c]))
    if len(centres) == 2:
        other = centres[1] if root == centres[0] else centres[0]
        for j, kind, el, forward in adj[root]:
            if j == other:
                parent_edge[other] = (root, kind, el, forward)
                edge[other] = _edge_label(kind, el, forward)
        children[root].append(other)
    order = []
    todo = deque([root])
    while todo:
        i = todo.popleft()
        order.append(i)
        todo.extend(sorted(children[i], key=lambda j: (edge[j], height[j], rank[j])))
    return order, parent_edge
