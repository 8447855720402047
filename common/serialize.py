"""A model back to the TOML layout (a dict), so derived models are validated like files."""
from __future__ import annotations


def model_to_dict(model) -> dict:
    """The schema-1 dict that ``schema.from_dict`` reads back into an equal model."""
    out = {"schema": 1, "name": model.name, "title": model.title}
    if model.provenance:
        out["provenance"] = model.provenance
    out["disk"] = []
    for d in model.disks:
        t = {"id": d.id, "inertia": d.inertia}
        if d.damping:
            t["damping"] = d.damping
        if d.grounded:
            t["grounded"] = True
        out["disk"].append(t)
    out["shaft"] = []
    for s in model.shafts:
        t = {"id": s.id, "between": list(s.between), "stiffness": s.stiffness}
        if s.damping:
            t["damping"] = s.damping
        if s.inertia:
            t["inertia"] = s.inertia
        out["shaft"].append(t)
    out["gear"] = [{"id": g.id, "between": list(g.between),
                    **({"teeth": list(g.teeth)} if g.teeth is not None else {"ratio": g.ratio}),
                    **({"mesh_stiffness": g.mesh_stiffness} if g.elastic else {}),
                    **({"mesh_damping": g.mesh_damping} if g.mesh_damping else {})}
                   for g in model.gears]
    out["rotor"] = []
    for r in model.rotors:
        t = {"id": r.id, "hub": r.hub, "blades": r.blades, "root": r.root,
             "root_radius": r.root_radius, "lag_spring": r.lag_spring,
             "lag_damper": r.lag_damper[0] if r.isotropic else list(r.lag_damper)}
        if r.segments:
            t["segment"] = [{"span": list(seg.span), "mass": seg.mass,
                             "lag_stiffness": seg.lag_stiffness} for seg in r.segments]
        if r.rigid_blade is not None:
            b = r.rigid_blade
            t["rigid_blade"] = {"J_xixi": b.J_xixi, "J_xipsi": b.J_xipsi,
                                "J_psipsi": b.J_psipsi, "S_xi": b.S_xi}
        out["rotor"].append(t)
    if model.symmetry:
        out["symmetry"] = {"pairs": [list(p) for p in model.symmetry]}
    return out
