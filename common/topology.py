"""Topology of the description: a tree of disks joined by shafts and gears.

Facts derived here are properties of the description, not of any solver:
which disks move together through gears (a *kinematic group*, one degree of
freedom, seed eq. 2-4), by what factor, which groups are grounded, and the
rigid-body motion of the free system.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from .errors import ModelError, RotortrainError


# Largest product of gear ratios along any path of the tree (and smallest, its inverse).
# Measured on geared chains against a 50-digit reference (tests/test_gear_ratio_limits.py;
# inertias and stiffnesses at the ends of their ranges, heavy end first or last in the file):
# undamped, both back-ends are within 3.1e-14 up to 1e120; at 1e125 the TMM drifts to
# 4.5e-13, at 1e130 it loses modes and at 1e150 the FEM's T^T M T overflows (J f^2 > 1.8e308).
# Damped, the TMM is within 4e-16 at 1e80 (43 configurations), 1e-6 off at 1e100 and gives
# non-finite shapes at 1e120 (|s|^2 J n^2, squared in the log-derivative, overflows). The
# limit keeps a factor >= 1e20 below the last clean figure: the product of two gears at the
# ends of the ratio range.
GEAR_PRODUCT_LIMIT = 1e60


@dataclass(frozen=True)
class KinematicGroup:
    """Disks locked together by ideal gears: angle(disk) = factor[disk] x angle(root)."""

    root: str
    factor: dict[str, float]
    grounded: bool


@dataclass(frozen=True)
class Spring:
    """A torsional spring of the description between disks a = between[0], b = between[1]:
    potential 1/2 stiffness (weight theta_b - theta_a)^2 (N m/rad) and the damper likewise
    (N m s/rad). A shaft has weight 1; an elastic gear mesh 1 / ratio (stiffness and damping
    referred to its first member)."""

    id: str
    kind: str              # "shaft" or "gear"
    between: tuple[str, str]
    stiffness: float
    damping: float
    weight: float


def springs(model) -> list[Spring]:
    """Every shaft (model order), then every elastic gear mesh (model order)."""
    out = [Spring(s.id, "shaft", s.between, s.stiffness, s.damping, 1.0) for s in model.shafts]
    out += [Spring(g.id, "gear", g.between, g.mesh_stiffness, g.mesh_damping, 1.0 / g.ratio)
            for g in model.gears if g.elastic]
    return out


def _edges(model):
    """(element id, kind, first disk, second disk, ratio) for every shaft and gear."""
    out = [(s.id, "shaft", s.between[0], s.between[1], 1.0) for s in model.shafts]
    out += [(g.id, "gear", g.between[0], g.between[1], g.ratio) for g in model.gears]
    return out


def _adjacency(model):
    adj = {d.id: [] for d in model.disks}
    for eid, kind, a, b, ratio in _edges(model):
        adj[a].append((b, eid, kind, ratio))
        adj[b].append((a, eid, kind, 1.0 / ratio))
    return adj


def check_topology(model) -> None:
    """Raise ModelError for a disconnected model or any closed loop."""
    parent = {d.id: d.id for d in model.disks}

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    tree_adj = {d.id: [] for d in model.disks}
    for eid, kind, a, b, _ in _edges(model):
        ra, rb = find(a), find(b)
        if ra == rb:
            loop = _path(tree_adj, a, b) + [eid]
            kinds = {e: k for e, k, *_ in _edges(model)}
            if any(kinds[e] == "gear" for e in loop):
                msg = ("closes a gear loop (a closed kinematic chain, which ideal gears lock "
                       f"or over-constrain) through {', '.join(loop)}")
            else:
                msg = (f"closes a loop of shafts through {', '.join(loop)}; rotortrain models "
                       "are trees (merge parallel shafts into one)")
            raise ModelError(msg, element=f"{kinds[eid]} '{eid}'", field="between",
                             source=model.source)
        parent[ra] = rb
        tree_adj[a].append((b, eid))
        tree_adj[b].append((a, eid))
    roots = {find(d.id) for d in model.disks}
    if len(roots) > 1:
        first = model.disks[0].id
        reached = set(_reach(tree_adj, first))
        missing = [d.id for d in model.disks if d.id not in reached]
        raise ModelError(f"the model is disconnected: disk(s) {', '.join(missing)} are not "
                         f"joined to '{first}' by any shaft or gear",
                         element=f"disk '{missing[0]}'", field=None, source=model.source)
    check_gear_products(model, tree_adj)


def check_gear_products(model, tree_adj) -> None:
    """Raise ModelError when the gear ratios multiply beyond GEAR_PRODUCT_LIMIT (or below its
    inverse) along a path of the tree (tree_adj: disk -> [(disk, element id)]).

    The rigid-rotation factor of every disk (gears scale the angle, shafts do not) is
    carried as log10 so that the check itself cannot overflow; the message names the gears
    on the path between the disks with the smallest and the largest factor and their product.
    """
    if not model.gears:
        return
    ratio = {g.id: abs(g.ratio) for g in model.gears}
    first = model.disks[0].id
    logf = {first: 0.0}
    todo = [first]
    sides = {g.id: g.between for g in model.gears}
    while todo:
        x = todo.pop()
        for y, eid in tree_adj[x]:
            if y in logf:
                continue
            step = 0.0
            if eid in ratio:
                step = math.log10(ratio[eid]) * (1.0 if sides[eid][0] == x else -1.0)
            logf[y] = logf[x] + step
            todo.append(y)
    lo = min(logf, key=logf.get)
    hi = max(logf, key=logf.get)
    spread = logf[hi] - logf[lo]
    limit = math.log10(GEAR_PRODUCT_LIMIT)
    if spread <= limit * (1.0 + 1e-12):
        return
    gears = [e for e in _path(tree_adj, lo, hi) if e in ratio]
    raise ModelError(f"the gear ratios multiply to 1e{spread:+.1f} between disk '{lo}' and disk "
                     f"'{hi}' (gears {', '.join(gears)}); the product of the ratios along any "
                     f"path must lie within 1e-{limit:.0f} ... 1e{limit:.0f}: beyond it the "
                     "referred inertias J n^2 overflow in both back-ends",
                     element=f"gear '{gears[-1]}'", field="ratio", source=model.source)


def _reach(adj, start):
    seen, todo = {start}, [start]
    while todo:
        x = todo.pop()
        for y, _ in adj[x]:
            if y not in seen:
                seen.add(y)
                todo.append(y)
    return seen


def _path(adj, a, b):
    """Element ids on the tree path from disk a to disk b."""
    prev = {a: None}
    todo = deque([a])
    while todo:
        x = todo.popleft()
        if x == b:
            break
        for y, eid in adj[x]:
            if y not in prev:
                prev[y] = (x, eid)
                todo.append(y)
    path, x = [], b
    while prev[x] is not None:
        x, eid = prev[x]
        path.append(eid)
    return path[::-1]


def kinematic_groups(model) -> list[KinematicGroup]:
    """Groups of disks joined by rigid gears (an elastic mesh is a spring: its two members
    move apart), in order of each group's first disk in the file.

    A group is grounded if any member disk is grounded (seed: every disk geared to a
    grounded one is fixed too). Computed once per model (a Model is immutable; a derived
    model is a new object) and returned as a new list of the same read-only groups.
    """
    cached = model.__dict__.get(_GROUPS_ATTR)
    if cached is None:
        cached = _kinematic_groups(model)
        object.__setattr__(model, _GROUPS_ATTR, cached)
    return list(cached)


_GROUPS_ATTR = "_rotortrain_kinematic_groups"


def _kinematic_groups(model) -> list[KinematicGroup]:
    grounded = {d.id for d in model.disks if d.grounded}
    gear_adj = {d.id: [] for d in model.disks}
    for g in model.gears:
        if g.elastic:
            continue
        a, b = g.between
        gear_adj[a].append((b, g.ratio))
        gear_adj[b].append((a, 1.0 / g.ratio))
    groups, assigned = [], set()
    for d in model.disks:
        if d.id in assigned:
            continue
        factor = {d.id: 1.0}
        todo = [d.id]
        while todo:
            x = todo.pop()
            for y, r in gear_adj[x]:
                if y not in factor:
                    factor[y] = factor[x] * r
                    todo.append(y)
        assigned.update(factor)
        groups.append(KinematicGroup(root=d.id, factor=factor,
                                     grounded=any(x in grounded for x in factor)))
    return groups


def rigid_body_shape(model) -> dict[str, float] | None:
    """The rigid-body rotation of a free model (angles, first disk = 1), or None if grounded.

    Shafts and elastic meshes carry no twist and gears scale the angle by their ratio. The
    model is a connected tree, so there is at most one rigid-body degree of freedom.
    """
    if any(d.grounded for d in model.disks):
        return None
    return speed_ratios(model, model.disks[0].id)


def speed_ratios(model, reference) -> dict[str, float]:
    """Each disk's speed relative to disk ``reference`` (rad/s per rad/s of the reference),
    from the gear ratios along the tree: shafts keep the speed, a gear multiplies it by its
    ratio (the rigid rotation of the train with the reference turning once; grounding is
    ignored). Referring to the reference (seed Table 4) divides a disk's angle by this and
    multiplies its inertia by the square."""
    adj = _adjacency(model)
    if reference not in adj:
        names = list(adj)
        raise RotortrainError(f"refer to {reference!r}: model '{model.name}' has no such disk "
                              f"(disks: {', '.join(names[:8])}{', ...' if len(names) > 8 else ''})")
    speed = {reference: 1.0}
    todo = [reference]
    while todo:
        x = todo.pop()
        for y, _, kind, ratio in adj[x]:
            if y not in speed:
                speed[y] = speed[x] * (ratio if kind == "gear" else 1.0)
                todo.append(y)
    return {d.id: speed[d.id] for d in model.disks}


def branches(model) -> list[list[str]]:
    """The tree cut into branches for drawing: the first is the longest path of disks (by
    elements, shafts and gears alike; its end first in the file leads), then every side
    branch is the longest path into what is left, starting at the disk it leaves from (so
    a branch shares its first disk with an earlier one). Found from the topology alone,
    whatever the ids; every disk is on exactly one branch apart from the junctions."""
    adj = {d: [y for y, *_ in v] for d, v in _adjacency(model).items()}
    order = {d.id: i for i, d in enumerate(model.disks)}

    def farthest(start, allowed):
        prev, todo, last = {start: None}, deque([start]), start
        while todo:
            x = todo.popleft()
            last = x
            for y in sorted(adj[x], key=order.get):
                if y in allowed and y not in prev:
                    prev[y] = x
                    todo.append(y)
        path = [last]
        while prev[path[-1]] is not None:
            path.append(prev[path[-1]])
        return path[::-1]            # start ... farthest

    every = set(adj)
    a = farthest(model.disks[0].id, every)[-1]
    main = farthest(a, every)
    if order[main[-1]] < order[main[0]]:
        main = main[::-1]
    out, seen = [main], set(main)
    k = 0
    while k < len(out):
        for x in out[k]:
            for y in sorted(adj[x], key=order.get):
                if y not in seen:
                    path = [x] + farthest(y, every - seen)
                    seen.update(path)
                    out.append(path)
        k += 1
    return out


def free_components(model) -> list[list[str]]:
    """The connected parts of the drive train that move: the disks outside the grounded
    kinematic groups, joined by shafts and gears (file order within and across parts).
    Without a grounded disk this is the whole model, one part with a rigid-body rotation;
    otherwise every part hangs from the disks at rest by shafts (no rigid-body mode)."""
    at_rest = {d for g in kinematic_groups(model) if g.grounded for d in g.factor}
    adj = _adjacency(model)
    parts, seen = [], set()
    for d in model.disks:
        if d.id in at_rest or d.id in seen:
            continue
        part, todo = {d.id}, [d.id]
        while todo:
            x = todo.pop()
            for y, *_ in adj[x]:
                if y not in at_rest and y not in part:
                    part.add(y)
                    todo.append(y)
        seen |= part
        parts.append([e.id for e in model.disks if e.id in part])
    return parts
