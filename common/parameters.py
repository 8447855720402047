"""Named model parameters, keyed element-id.field (SI), for updating and sensitivities.

Keys: ``DISK.inertia``, ``DISK.damping``, ``SHAFT.stiffness``, ``SHAFT.damping``,
``GEAR.ratio``, ``GEAR.mesh_stiffness`` / ``GEAR.mesh_damping`` (elastic meshes only, N m/rad
and N m s/rad referred to the gear's first member), ``ROTOR.k_xi`` (lag_spring),
``ROTOR.c_xi`` (lag_damper, every blade),
``ROTOR.J_xixi`` / ``.J_xipsi`` / ``.J_psipsi`` / ``.S_xi`` (the rigid blade; a rotor given
by segments gets an equivalent ``rigid_blade`` from eq. 31-34 when one is set) and
``ROTOR.root_radius``, and the derived ``ROTOR.coupling`` = J_xipsi / sqrt(J_xixi J_psipsi)
(0 < coupling < 1 keeps a blade's own inertia positive definite; setting it changes J_xipsi
and is applied after the other keys).
"""
from __future__ import annotations

import dataclasses
import math
import re

from .blade import rigid_blade, rpm_to_rad_s
from .edit import replace_element, validated
from .errors import RotortrainError

_DISK = ("inertia", "damping")
_SHAFT = ("stiffness", "damping", "inertia")
_GEAR = ("ratio", "mesh_stiffness", "mesh_damping")
_MESH = ("mesh_stiffness", "mesh_damping")
_BLADE = ("J_xixi", "J_xipsi", "J_psipsi", "S_xi")
_ROTOR = ("k_xi", "c_xi", "root_radius") + _BLADE + ("coupling",)
_SEGMENT = ("mass", "lag_stiffness")
_SEGMENT_KEY = re.compile(r"segment([1-9][0-9]*)\Z")


def split_segment_key(key):
    """(rotor id, segment index 0-based, field) of ROTOR.segmentN.field, else None."""
    if not isinstance(key, str) or key.count(".") != 2:
        return None
    eid, seg, field = key.split(".")
    match = _SEGMENT_KEY.match(seg)
    if match is None:
        return None
    return eid, int(match.group(1)) - 1, field


def _split_segment(model, key):
    eid, seg, field = key.split(".")
    rotor = next((r for r in model.rotors if r.id == eid), None)
    if rotor is None:
        raise RotortrainError(f"parameter {key!r}: no rotor '{eid}' in model '{model.name}'")
    match = _SEGMENT_KEY.match(seg)
    if match is None:
        raise RotortrainError(f"parameter {key!r}: rotor '{eid}' has no part '{seg}' (blade "
                              "segments are ROTOR.segmentN.field, N = 1, 2, ... in file order)")
    if not rotor.segments:
        raise RotortrainError(f"parameter {key!r}: rotor '{eid}' has no [[rotor.segment]] "
                              "section data")
    n = int(match.group(1))
    if n > len(rotor.segments):
        raise RotortrainError(f"parameter {key!r}: rotor '{eid}' has {len(rotor.segments)} "
                              f"segments (segment1 .. segment{len(rotor.segments)})")
    if field not in _SEGMENT:
        raise RotortrainError(f"rotor '{eid}' segment{n} has no parameter '{field}' "
                              f"(parameters: {', '.join(_SEGMENT)})")
    return "segments", rotor, (n - 1, field)


def _split(model, key):
    if isinstance(key, str) and key.count(".") == 2:
        return _split_segment(model, key)
    if not isinstance(key, str) or key.count(".") != 1:
        raise RotortrainError(f"parameter key must be ELEMENT.field or ROTOR.segmentN.field "
                              f"(got {key!r})")
    eid, field = key.split(".")
    for kind, allowed in (("disks", _DISK), ("shafts", _SHAFT), ("gears", _GEAR),
                          ("rotors", _ROTOR)):
        for el in getattr(model, kind):
            if el.id == eid:
                if field not in allowed:
                    raise RotortrainError(f"{kind[:-1]} '{eid}' has no parameter '{field}' "
                                          f"(parameters: {', '.join(allowed)})")
                if field in _MESH and not el.elastic:
                    raise RotortrainError(f"gear '{eid}' is a rigid mesh: it has no parameter "
                                          f"'{field}' (give mesh_stiffness in the model file "
                                          "for an elastic mesh)")
                return kind, el, field
    raise RotortrainError(f"parameter {key!r}: no element '{eid}' in model '{model.name}'")


def parameter_keys(model) -> list[str]:
    """Every parameter of the model, in file order."""
    keys = [f"{d.id}.{f}" for d in model.disks for f in _DISK]
    keys += [f"{s.id}.{f}" for s in model.shafts for f in _SHAFT
             if f != "inertia" or s.inertia > 0]       # SHAFT.inertia: shafts with inertia
    keys += [f"{g.id}.{f}" for g in model.gears for f in _GEAR if g.elastic or f not in _MESH]
    keys += [f"{r.id}.{f}" for r in model.rotors for f in _ROTOR]
    keys += segment_keys(model)
    return keys


def segment_keys(model, fields=_SEGMENT) -> list[str]:
    """ROTOR.segmentN.field of every rotor's segments (file order)."""
    return [f"{r.id}.segment{n}.{f}" for r in model.rotors
            for n in range(1, len(r.segments) + 1) for f in _SEGMENT if f in fields]


def segment_mass_chain(rotor, index) -> dict:
    """d(J_xixi, J_xipsi, J_psipsi, S_xi)/d m of segment ``index`` (0-based) by eq. 31-34
    (kg m^2 and kg m per kg/m): with r = x - e_r over the segment, i_p = int r^p dr,
    dJ_xixi = i2, dJ_xipsi = i2 + e i1, dJ_psipsi = i2 + 2 e i1 + e^2 i0, dS_xi = i1.
    Zero when the rotor gives an explicit [rotor.rigid_blade] (the segments are then unused
    by the rigid-blade model)."""
    if rotor.rigid_blade is not None:
        return dict.fromkeys(_BLADE, 0.0)
    e = rotor.root_radius
    r0, r1 = (x - e for x in rotor.segments[index].span)
    i0, i1, i2 = ((r1 ** (p + 1) - r0 ** (p + 1)) / (p + 1) for p in range(3))
    return {"J_xixi": i2, "J_xipsi": i2 + e * i1, "J_psipsi": i2 + 2 * e * i1 + e * e * i0,
            "S_xi": i1}


def get_parameter(model, key: str) -> float:
    kind, el, field = _split(model, key)
    if kind == "segments":
        index, name = field
        return float(getattr(el.segments[index], name))
    if kind == "rotors":
        if field == "k_xi":
            return el.lag_spring
        if field == "c_xi":
            if not el.isotropic:
                raise RotortrainError(f"rotor '{el.id}': c_xi differs per blade")
            return el.lag_damper[0]
        if field in _BLADE:
            return getattr(rigid_blade(el), field)
        if field == "coupling":
            b = rigid_blade(el)
            return b.J_xipsi / math.sqrt(b.J_xixi * b.J_psipsi)
    return float(getattr(el, field))


def with_parameters(model, values: dict):
    """A copy of the model with the given parameters set, validated once with all of them
    applied (the result must be valid; the intermediate states need not be)."""
    ordered = sorted(values.items(), key=lambda kv: kv[0].endswith(".coupling"))
    for key, value in ordered:
        kind, el, field = _split(model, key)
        value = float(value)
        if kind == "segments":
            index, name = field
            if not value > 0:
                raise RotortrainError(f"parameter {key} must be > 0 (got {value!r})")
            el = next(r for r in model.rotors if r.id == el.id)     # earlier keys applied
            segments = list(el.segments)
            segments[index] = dataclasses.replace(segments[index], **{name: value})
            model = replace_element(model, el.id, validate=False, segments=tuple(segments))
            continue
        allow_zero = (field in ("damping", "c_xi", "k_xi", "root_radius", "mesh_damping")
                      or (kind == "shafts" and field == "inertia"))
        if not (value >= 0 if allow_zero else value > 0):
            raise RotortrainError(f"parameter {key} must be {'>= 0' if allow_zero else '> 0'} "
                                  f"(got {value!r})")
        if kind == "rotors":
            if field == "k_xi":
                changes = {"lag_spring": value}
            elif field == "c_xi":
                changes = {"lag_damper": (value,) * el.blades}
            elif field in _BLADE:
                changes = {"rigid_blade": dataclasses.replace(rigid_blade(el), **{field: value})}
            elif field == "coupling":
                b = rigid_blade(el)
                changes = {"rigid_blade": dataclasses.replace(
                    b, J_xipsi=value * math.sqrt(b.J_xixi * b.J_psipsi))}
            else:
                changes = {field: value}
        elif field == "ratio":
            changes = {"ratio": value, "teeth": None}
        else:
            changes = {field: value}
        model = replace_element(model, el.id, validate=False, **changes)
    return validated(model) if ordered else model


# --- eigen-sensitivity parameters (shared by fem.sensitivity and tmm.sensitivity) ----------
SENSITIVITY_FIELDS = ("inertia", "damping", "stiffness", "ratio", "J_xixi", "J_xipsi",
                      "J_psipsi", "S_xi", "k_xi", "c_xi", "speed", "mass", "lag_stiffness",
                      "mesh_stiffness", "mesh_damping")
_RIGID_ONLY = _BLADE                         # not used by a flexible blade


def _check_blades(blades):
    if blades not in (None, "rigid", "flexible"):
        raise RotortrainError(f"blades must be one of rigid, flexible (got {blades!r})")
    return blades or "rigid"


def _field(key):
    return key.split(".")[-1]


def sensitivity_keys(model, fields=None, blades="rigid") -> list[str]:
    """Parameter keys of the model whose eigenvalue sensitivities are defined (ELEMENT.field;
    ROTOR.speed is the rotor speed in rad/s; ROTOR.segmentN.mass / .lag_stiffness, see the
    module docstring for which enter with rigid and with flexible blades).
    fields: restrict to these field names."""
    blades = _check_blades(blades)
    keys = [k for k in parameter_keys(model) if k.count(".") == 1
            and _field(k) in SENSITIVITY_FIELDS
            and not (blades == "flexible" and _field(k) in _RIGID_ONLY)]
    keys += [f"{r.id}.speed" for r in model.rotors]
    for r in model.rotors:
        if blades == "flexible":
            keys += [k for k in segment_keys(model) if k.split(".")[0] == r.id]
        elif r.rigid_blade is None:
            keys += [k for k in segment_keys(model, ("mass",)) if k.split(".")[0] == r.id]
    if fields is not None:
        unknown = sorted(set(fields) - set(SENSITIVITY_FIELDS))
        if unknown:
            shown = ", ".join(u if len(u) <= 40 else u[:37] + "..." for u in unknown[:10])
            raise RotortrainError(f"unknown parameter field(s) {shown}; choose "
                                  f"from {', '.join(SENSITIVITY_FIELDS)}")
        keys = [k for k in keys if _field(k) in fields]
    return keys


def _why_not(model, key, blades):
    """The reason an existing parameter key has no sensitivity with these blades, or None."""
    try:
        kind, el, field = _split(model, key)
    except RotortrainError as exc:
        return str(exc)
    if kind == "segments":
        if blades == "rigid" and field[1] == "lag_stiffness":
            return (f"{key}: lag_stiffness has no effect on a rigid blade (use blades "
                    "'flexible', CLI --blades flexible)")
        if blades == "rigid" and el.rigid_blade is not None:
            return (f"{key}: rotor '{el.id}' gives an explicit [rotor.rigid_blade], so its "
                    "segment masses do not enter the rigid-blade model (use --blades flexible)")
    elif blades == "flexible" and field in _RIGID_ONLY:
        return (f"{key}: {field} is a rigid-blade property, not used by flexible blades (use "
                "ROTOR.segmentN.mass / .lag_stiffness)")
    return None


def resolve_params(model, params=None, blades="rigid") -> list[str]:
    """params: None (all), field names ('inertia', 'stiffness', 'mass', ...) or keys
    (ELEMENT.field, ROTOR.segmentN.field)."""
    blades = _check_blades(blades)
    if params is None:
        return sensitivity_keys(model, blades=blades)
    params = [p.strip() for p in params if p.strip()]
    keys = [p for p in params if "." in p]
    fields = [p for p in params if "." not in p]
    out = sensitivity_keys(model, fields, blades) if fields else []
    valid = set(sensitivity_keys(model, blades=blades))
    for k in keys:
        if k not in valid:
            reason = _why_not(model, k, blades)
            if reason:
                raise RotortrainError(f"no sensitivity parameter {k!r}: {reason}")
            raise RotortrainError(f"no sensitivity parameter {k!r} in model '{model.name}' "
                                  f"(see rotortrain sensitivity MODEL --json for the keys)")
        if k not in out:
            out.append(k)
    if not out:
        raise RotortrainError(f"no parameter of model '{model.name}' matches {params}")
    return out


def parameter_value(model, key, rpm=0.0) -> float:
    """The value of a sensitivity parameter: ROTOR.speed in rad/s at ``rpm``, else the model's."""
    if key.endswith(".speed"):
        return rpm_to_rad_s(rpm)
    return get_parameter(model, key)


def extended_selection(count, fmax):
    """(count + 1, fmax (1 + 1e-5)): the selection plus the modes a cluster (1e-6) at its
    edge may hold."""
    return (None if count is None else int(count) + 1,
            None if fmax is None else float(fmax) * (1.0 + 1e-5))


def trim_selection(modes, count, fmax):
    """Number of leading modes that make the requested selection (modes sorted)."""
    n = len(modes)
    if count is not None:
        n = min(n, int(count))
    if fmax is not None:
        n = min(n, sum(1 for m in modes if m.frequency_hz <= fmax))
    return n
