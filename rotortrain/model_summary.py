"""``rotortrain validate``: what the model file describes, in words and speed ratios.

The summary shows the kinematics a user must get right before any mode means anything:
each kinematic group (disks locked by gears, one degree of freedom) with every disk's speed
relative to a reference member, each gear as a speed ratio (reduction / step-up), the rigid
blades (given or derived from the segments, seed eq. 31-34) and which parts move freely
and which are held by grounded disks. Text only; nothing is solved.
"""
from __future__ import annotations

from rotortrain.common import RotortrainError, kinematic_groups, rigid_body_shape
from rotortrain.common.blade import rigid_blade
from rotortrain.common.topology import free_components, speed_ratios
from rotortrain.textout import number

MAX_GROUPS = 40          # kinematic groups listed one per line; the rest are counted
MAX_PER_LINE = 12        # disks listed per group line; the rest are counted


def reference_disk(model, refer_to=None) -> tuple[str, str]:
    """(disk id, why) of the speed reference: ``refer_to`` (a disk, or a rotor: its hub),
    else the first rotor's hub (``--rpm`` is its speed), else the first disk of the file."""
    if refer_to is not None:
        hubs = {r.id: r.hub for r in model.rotors}
        if refer_to in hubs:
            return hubs[refer_to], f"hub of rotor {refer_to}"
        if refer_to not in model.disk_ids:
            raise RotortrainError(f"--refer-to {refer_to!r}: no disk or rotor of that id in "
                                  f"{model.name} (disks: {', '.join(model.disk_ids[:8])}"
                                  f"{', ...' if len(model.disks) > 8 else ''})")
        return refer_to, "--refer-to"
    if model.rotors:
        r = model.rotors[0]
        return r.hub, f"hub of rotor {r.id}; --rpm is its speed"
    return model.disks[0].id, "first disk of the file"


def gear_text(g) -> str:
    """'g1  d2 -> d3  ratio 2.31818 (teeth 51/22): d3 turns 2.31818 x as fast as d2 (1:2.31818
    step-up)'; a ratio below 1 reads as an n:1 reduction."""
    a, b = g.between
    r = g.ratio
    teeth = f" (teeth {g.teeth[0]}/{g.teeth[1]})" if g.teeth else ""
    turn = " in the opposite direction" if r < 0 else ""
    m = abs(r)
    if m == 1.0:
        how = f"{b} turns as fast as {a}{turn} (1:1)"
    elif m < 1.0:
        how = f"{b} turns {number(1 / m)} x slower than {a}{turn} ({number(1 / m)}:1 reduction)"
    else:
        how = f"{b} turns {number(m)} x as fast as {a}{turn} (1:{number(m)} step-up)"
    mesh = ""
    if g.elastic:
        mesh = f"; elastic mesh {number(g.mesh_stiffness)} N m/rad"
        if g.mesh_damping:
            mesh += f", {number(g.mesh_damping)} N m s/rad"
        mesh += f" (referred to {a})"
    return f"{g.id}  {a} -> {b}  ratio {number(r)}{teeth}: {how}{mesh}"


def summary(model, refer_to=None) -> str:
    """The validate text: the one-line 'ok' of the model, then groups, gears, rotors and
    free / grounded parts (speeds relative to ``reference_disk``)."""
    groups = kinematic_groups(model)
    dof = sum(1 for g in groups if not g.grounded)
    rigid = 0 if rigid_body_shape(model) is None else 1
    lines = [f"ok: {model.name}: {len(model.disks)} disks, {len(model.shafts)} shafts, "
             f"{len(model.gears)} gears, {len(model.rotors)} rotors; {dof} drive-train "
             f"degrees of freedom, {rigid} rigid-body mode"
             f"{'' if rigid == 1 else 's'}{'; damped' if model.damped else ''}"]
    ref, why = reference_disk(model, refer_to)
    speed = speed_ratios(model, ref)
    lines.append(f"speeds relative to {ref} ({why}): speed of the disk / speed of {ref}")
    lines.append("kinematic groups (disks locked together by gears; one degree of freedom "
                 "each unless grounded):")
    for i, g in enumerate(groups[:MAX_GROUPS], 1):
        members = list(g.factor)
        cells = [f"{d} {number(speed[d])}" for d in members[:MAX_PER_LINE]]
        more = f", ... {len(members) - MAX_PER_LINE} more" if len(members) > MAX_PER_LINE else ""
        state = "grounded" if g.grounded else "free"
        lines.append(f"  {i:>4}  {state:<8}  {', '.join(cells)}{more}")
    if len(groups) > MAX_GROUPS:
        lines.append(f"  ... {len(groups) - MAX_GROUPS} more groups")
    if model.gears:
        lines.append("gears (ratio = speed of the 2nd disk / speed of the 1st = N1/N2 of "
                     "teeth = [N1, N2]; angle of 2nd = ratio x angle of 1st):")
        lines += [f"  {gear_text(g)}" for g in model.gears[:MAX_GROUPS]]
        if len(model.gears) > MAX_GROUPS:
            lines.append(f"  ... {len(model.gears) - MAX_GROUPS} more gears")
    lines += _rotor_lines(model, speed)
    lines.append(_parts_line(model, groups))
    return "\n".join(lines)


def _rotor_lines(model, speed) -> list[str]:
    if not model.rotors:
        return []
    out = ["rotors (--rpm sets the speed of every rotor):"]
    for r in model.rotors:
        damper = ", ".join(number(c) for c in sorted(set(r.lag_damper)))
        out.append(f"  {r.id} on {r.hub} (speed {number(speed[r.hub])}): {r.blades} "
                   f"{r.root} blades, root radius {number(r.root_radius)} m, lag spring "
                   f"{number(r.lag_spring)} N m/rad, lag damper {damper} N m s/rad")
        b = rigid_blade(r)
        origin = ("given ([rotor.rigid_blade])" if r.rigid_blade is not None else
                  f"derived from {len(r.segments)} segment(s), eq. 31-34")
        if r.rigid_blade is not None and r.segments:
            origin += f"; its {len(r.segments)} segment(s) serve --blades flexible"
        out.append(f"      rigid blade, {origin}: J_xixi {number(b.J_xixi)}, J_xipsi "
                   f"{number(b.J_xipsi)}, J_psipsi {number(b.J_psipsi)} kg m^2, S_xi "
                   f"{number(b.S_xi)} kg m")
    hubs = {r.hub: speed[r.hub] for r in model.rotors}
    if len({abs(v) for v in hubs.values()}) > 1:
        out.append("  note: the rotor hubs turn at different speeds here ("
                   + ", ".join(f"{h} {number(v)}" for h, v in hubs.items())
                   + "), but --rpm gives every rotor the same speed")
    return out


def _parts_line(model, groups) -> str:
    parts = free_components(model)
    at_rest = [d for g in groups if g.grounded for d in g.factor]
    if not at_rest:
        return (f"components: {len(parts)} free (rigid-body rotation of the whole drive "
                "train); grounded disks: none")
    shown = ", ".join(at_rest[:MAX_PER_LINE]) + (f", ... {len(at_rest) - MAX_PER_LINE} more"
                                                 if len(at_rest) > MAX_PER_LINE else "")
    return (f"components: {len(parts)} moving part(s), each held by shafts to the disks at "
            f"rest (no rigid-body mode); grounded disks (and every disk geared to one): "
            f"{shown}")
