"""Read the TOML model format (schema 1; JSON with the same layout) into a validated :class:`Model`.

Every error names the element and the field; extra keys are errors.
"""
from __future__ import annotations

import math
import re
import reprlib
import tomllib
from dataclasses import replace

from .blade import rigid_blade
from .elements import BladeSegment, Disk, Gear, Model, RigidBlade, Rotor, Shaft
from .errors import ModelError
from .source import check_text, parse_json, read_model_text
from .topology import check_topology, kinematic_groups
from .units import UnitError, to_si

SCHEMA_VERSION = 1
_TOP_KEYS = {"schema", "name", "title", "provenance", "disk", "shaft", "gear", "rotor",
             "symmetry"}
_DISK_KEYS = {"id", "inertia", "damping", "grounded"}
_SHAFT_KEYS = {"id", "between", "stiffness", "damping", "inertia"}
_GEAR_KEYS = {"id", "between", "teeth", "ratio", "mesh_stiffness", "mesh_damping"}
_ROTOR_KEYS = {"id", "hub", "blades", "root", "root_radius", "lag_spring", "lag_damper",
               "segment", "rigid_blade"}
_SEGMENT_KEYS = {"span", "mass", "lag_stiffness"}
_RIGID_BLADE_KEYS = {"J_xixi", "J_xipsi", "J_psipsi", "S_xi"}
_ROOTS = ("hingeless", "hinged")
_NAME = re.compile(r"[A-Za-z0-9_\-]+")
MAX_VALUE = 1e30     # |physical value| in SI; beyond this the double-precision algebra fails
MIN_POSITIVE = 1e-30
MAX_TEETH = 10 ** 9
MAX_BLADES = 1000


def load_file(path) -> Model:
    """Load and validate a model file (schema 1): TOML, or JSON with the same layout when
    the name ends in ``.json``."""
    if str(path).lower().endswith(".json"):
        return loads_json(read_model_text(path), source=str(path))
    return loads(read_model_text(path), source=str(path))


def loads_json(text: str, source: str | None = None) -> Model:
    """Parse and validate a model from JSON text (the TOML layout as JSON objects/arrays)."""
    if not isinstance(text, str):
        raise ModelError(f"model text must be a str (got {type(text).__name__})", source=source)
    check_text(text, source)
    return from_dict(parse_json(text, source), source=source)


def loads(text: str, source: str | None = None) -> Model:
    """Parse and validate a model from TOML text."""
    if not isinstance(text, str):
        raise ModelError(f"model text must be a str (got {type(text).__name__})", source=source)
    check_text(text, source)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"TOML syntax error: {exc}", source=source) from None
    except RecursionError:      # check_text bounds the nesting; this is a last guard
        raise ModelError("the TOML is nested too deeply to parse", source=source) from None
    except ValueError as exc:   # an integer of more than 4300 digits (Python's str limit)
        long = re.search(r"\d{4000,}", text)
        if long is None:
            raise ModelError(f"a value cannot be read: {exc}", source=source) from None
        line = text.count("\n", 0, long.start()) + 1
        raise ModelError(f"line {line}: an integer of more than 4000 digits is out of range "
                         f"(|value| <= {MAX_VALUE:g})", source=source) from None
    return from_dict(data, source=source)


def from_dict(data: dict, source: str | None = None) -> Model:
    """Validate a dict with the TOML layout and build the model."""
    ctx = _Context(source)
    ctx.extra_keys(data, _TOP_KEYS, None)
    if "schema" not in data:
        raise ctx.error("is required (schema = 1)", None, "schema")
    if type(data["schema"]) is not int or data["schema"] != SCHEMA_VERSION:
        raise ctx.error(f"must be {SCHEMA_VERSION} (got {_show(data['schema'])})", None, "schema")
    name = ctx.string(data, "name", None, required=True)
    if not _NAME.fullmatch(name):
        raise ctx.error(f"must be letters, digits, '_' or '-' (got {_show(name)})", None, "name")
    title = ctx.string(data, "title", None, default="")
    provenance = ctx.string(data, "provenance", None, default="")

    seen: dict[str, str] = {}
    disks = tuple(_disk(ctx, d, seen, i)
                  for i, d in enumerate(ctx.table_list(data, "disk", None), start=1))
    if not disks:
        raise ctx.error("the model has no disk: give at least one [[disk]]", None, "disk")
    disk_ids = {d.id for d in disks}
    shafts = tuple(_shaft(ctx, s, seen, disk_ids, i)
                   for i, s in enumerate(ctx.table_list(data, "shaft", None), start=1))
    _check_massless_disks(ctx, disks, shafts)
    gears = tuple(_gear(ctx, g, seen, disk_ids, i)
                  for i, g in enumerate(ctx.table_list(data, "gear", None), start=1))
    rotors = tuple(_rotor(ctx, r, seen, disk_ids, i)
                   for i, r in enumerate(ctx.table_list(data, "rotor", None), start=1))
    hubs = {}
    for r in rotors:
        if r.hub in hubs:
            raise ctx.error(f"disk '{r.hub}' already carries rotor '{hubs[r.hub]}'",
                            f"rotor '{r.id}'", "hub")
        hubs[r.hub] = r.id
    symmetry = _symmetry(ctx, data.get("symmetry"), {d.id for d in disks},
                         {r.id for r in rotors})
    model = Model(name=name, title=title, disks=disks, shafts=shafts, gears=gears,
                  rotors=rotors, provenance=provenance, symmetry=symmetry, source=source)
    check_topology(model)
    _check_free_and_positive(ctx, model)
    return model


PIVOT_TOLERANCE = 1e-12   # inertia pivots below this fraction of their scale: refused


def _check_free_and_positive(ctx, model):
    """Something must be free to move, and the inertia matrix must be positive definite.

    The inertia matrix in minimal coordinates is block-diagonal over the free kinematic
    groups, each bordered by its rotors' blade coordinates; eliminating the blades (pivots
    N J_xixi > 0) leaves one pivot per free group, in units of its largest gear factor f:
    sum_d f_d^2 J_d + sum_rotors f_hub^2 N (J_psipsi - J_xipsi^2 / J_xixi) (seed eq. 35, 47).
    It must exceed PIVOT_TOLERANCE x its positive terms (below that its sign is rounding).
    """
    groups = kinematic_groups(model)
    if not model.rotors and all(g.grounded for g in groups):
        held = [d.id for d in model.disks if d.grounded]
        raise ctx.error(f"nothing is free to move: every disk is grounded ({', '.join(held)}) or "
                        "geared to a grounded disk, and there is no rotor; a modal analysis "
                        "needs a free disk or a rotor", f"disk '{held[0]}'", "grounded")
    inertia = {d.id: d.inertia for d in model.disks}
    for g in groups:
        rotors = [r for r in model.rotors if r.hub in g.factor]
        if g.grounded or not rotors:
            continue
        top = max(abs(f) for f in g.factor.values())
        if not math.isfinite(top) or top == 0.0:
            continue                    # gear products out of range: refused elsewhere
        scale = pivot = sum((f / top) ** 2 * inertia[d] for d, f in g.factor.items())
        for r in rotors:
            b, w = rigid_blade(r), (g.factor[r.hub] / top) ** 2 * r.blades
            scale += w * b.J_psipsi
            pivot += w * (b.J_psipsi - b.J_xipsi ** 2 / b.J_xixi)
        if not pivot > PIVOT_TOLERANCE * scale:
            raise _pivot_error(ctx, g, rotors, pivot, scale)


def _pivot_error(ctx, group, rotors, pivot, scale):
    """The message for a non-positive inertia pivot: indefinite rigid_blade data, or (always
    for blades from segments, which are positive by Cauchy-Schwarz) a pivot lost in rounding."""
    names = ", ".join(f"'{r.id}'" for r in rotors)
    element = f"rotor{'s' if len(rotors) > 1 else ''} {names}"
    hub = f"J_hub + N (J_psipsi - J_xipsi^2 / J_xixi) = {pivot:.3g} kg m^2"
    given = [r for r in rotors if r.rigid_blade is not None]
    if given and pivot < -PIVOT_TOLERANCE * scale:
        return ctx.error(f"the inertia matrix is not positive definite (negative kinetic energy): "
                         f"a rigid blade needs J_xipsi^2 < J_xixi (J_psipsi + J_hub / N); here "
                         f"{hub}, J_hub the inertia of the hub's gear group "
                         f"({', '.join(sorted(group.factor))})", element,
                         "rigid_blade J_xixi, J_xipsi, J_psipsi")
    fields = "rigid_blade J_xixi, J_xipsi, J_psipsi" if given else "segment span, mass"
    return ctx.error(f"the hub's net inertia {hub} is lost in the rounding of the blade inertia "
                     f"({scale:.3g} kg m^2; below {PIVOT_TOLERANCE:g} of it): the blades are too "
                     "large for the hub's inertia in double precision", element, fields)


def position(kind, number) -> str:
    """'disk #3 (the 3rd [[disk]])': an element named by its place in the file."""
    tail = "th" if 10 <= number % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(number % 10, "th")
    return f"{kind} #{number} (the {number}{tail} [[{kind}]])"


_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = _REPR.maxlong = 40
_REPR.maxlevel = 3


def _show(value) -> str:
    """repr(value), shortened (a hostile file's values can be huge or deeply nested)."""
    return _REPR.repr(value)


class _Context:
    """Field readers that raise ModelError naming the element and field."""

    def __init__(self, source):
        self.source = source

    def error(self, message, element, field):
        return ModelError(message, element=element, field=field, source=self.source)

    def extra_keys(self, table, allowed, element):
        extra = sorted(set(table) - allowed)
        if extra:
            raise self.error(f"unknown key(s) {', '.join(_show(k) for k in extra[:10])}"
                             f"{' ...' if len(extra) > 10 else ''}; "
                             f"allowed: {', '.join(sorted(allowed))}", element, None)

    def table_list(self, data, key, element):
        value = data.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error(f"must be an array of tables ([[{key}]])", element, key)
        return value

    def string(self, table, key, element, required=False, default=None):
        if key not in table:
            if required:
                raise self.error("is required", element, key)
            return default
        value = table[key]
        if not isinstance(value, str) or (required and not value.strip()):
            raise self.error(f"must be a non-empty string (got {_show(value)})", element, key)
        return value

    def number(self, table, key, element, required=True, default=0.0, minimum="positive"):
        """A finite float; minimum is 'positive' (> 0) or 'nonnegative' (>= 0)."""
        if key not in table:
            if required:
                raise self.error("is required", element, key)
            return default
        return self.check_number(table[key], key, element, minimum)

    def check_number(self, value, key, element, minimum):
        if isinstance(value, str):      # a number with a unit (common.units), to SI
            try:
                value = to_si(value, key)
            except UnitError as exc:
                raise self.error(str(exc), element, key) from None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(f"must be a number (got {_show(value)})", element, key)
        try:
            value = float(value)
        except OverflowError:
            raise self.error(f"is out of range (|value| <= {MAX_VALUE:g})", element, key) from None
        if not math.isfinite(value):
            raise self.error(f"must be finite (got {_show(value)})", element, key)
        if abs(value) > MAX_VALUE or (value != 0 and abs(value) < MIN_POSITIVE):
            raise self.error(f"is out of range: {_show(value)} (allowed {MIN_POSITIVE:g} <= "
                             f"|value| <= {MAX_VALUE:g} in SI units, or 0 where zero is allowed)",
                             element, key)
        if minimum == "positive" and not value > 0:
            raise self.error(f"must be > 0 (got {_show(value)})", element, key)
        if minimum == "nonnegative" and value < 0:
            raise self.error(f"must be >= 0 (got {_show(value)})", element, key)
        return value

    def element_id(self, table, kind, seen, number):
        where = position(kind, number)
        if "id" not in table:
            raise self.error("is required", where, "id")
        eid = table["id"]
        if not isinstance(eid, str) or not eid.strip():
            raise self.error(f"must be a non-empty string (got {_show(eid)})", where, "id")
        if not _NAME.fullmatch(eid):
            raise self.error(f"must be letters, digits, '_' or '-' (got {_show(eid)})", where,
                             "id")
        if eid in seen:
            raise self.error(f"duplicate id: {where} reuses the id of a {seen[eid]}",
                             f"{kind} '{eid}'", "id")
        seen[eid] = kind
        return eid

    def between(self, table, element, disk_ids):
        if "between" not in table:
            raise self.error("is required", element, "between")
        pair = table["between"]
        if (not isinstance(pair, list) or len(pair) != 2
                or not all(isinstance(p, str) for p in pair)):
            raise self.error(f"must be two disk ids, e.g. [\"d1\", \"d2\"] (got {_show(pair)})",
                             element, "between")
        for p in pair:
            if p not in disk_ids:
                raise self.error(f"unknown disk {_show(p)}", element, "between")
        if pair[0] == pair[1]:
            raise self.error(f"connects disk '{pair[0]}' to itself", element, "between")
        return (pair[0], pair[1])


def _symmetry(ctx, table, disk_ids, rotor_ids):
    """[symmetry] pairs = [["H1", "H2"], ...]: mirror pairs of disks or of rotors."""
    if table is None:
        return ()
    if not isinstance(table, dict):
        raise ctx.error("must be a table with 'pairs'", None, "symmetry")
    ctx.extra_keys(table, {"pairs"}, "symmetry")
    pairs = table.get("pairs", [])
    if not isinstance(pairs, list):
        raise ctx.error("must be a list of [id, id] pairs", "symmetry", "pairs")
    used, out = set(), []
    for pair in pairs:
        if (not isinstance(pair, list) or len(pair) != 2
                or not all(isinstance(p, str) for p in pair) or pair[0] == pair[1]):
            raise ctx.error(f"each pair must be two different ids (got {_show(pair)})", "symmetry",
                            "pairs")
        for p in pair:
            if p not in disk_ids and p not in rotor_ids:
                raise ctx.error(f"'{p}' is neither a disk nor a rotor", "symmetry", "pairs")
            if p in used:
                raise ctx.error(f"'{p}' appears in two pairs", "symmetry", "pairs")
            used.add(p)
        if (pair[0] in disk_ids) != (pair[1] in disk_ids):
            raise ctx.error(f"pair {_show(pair)} mixes a disk and a rotor", "symmetry", "pairs")
        out.append((pair[0], pair[1]))
    return tuple(out)


def _disk(ctx, t, seen, number):
    eid = ctx.element_id(t, "disk", seen, number)
    el = f"disk '{eid}'"
    ctx.extra_keys(t, _DISK_KEYS, el)
    grounded = t.get("grounded", False)
    if not isinstance(grounded, bool):
        raise ctx.error(f"must be true or false (got {_show(grounded)})", el, "grounded")
    return Disk(id=eid,
                inertia=ctx.number(t, "inertia", el, minimum="nonnegative"
                                   if _exact_zero(t.get("inertia")) else "positive"),
                damping=ctx.number(t, "damping", el, required=False, minimum="nonnegative"),
                grounded=grounded)


def _exact_zero(value) -> bool:
    """True for a plain number 0 (a disk's inertia 0: see ``_check_massless_disks``)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and value == 0


def _check_massless_disks(ctx, disks, shafts):
    """A disk of inertia 0 is allowed only where a shaft with inertia joins it (its mass is
    then the shaft's); elsewhere inertia must be > 0, as before."""
    carried = {e for s in shafts if s.inertia > 0 for e in s.between}
    for d in disks:
        if d.inertia == 0 and d.id not in carried:
            raise ctx.error("must be > 0 (got 0): inertia 0 is allowed only at a disk joined "
                            "by a shaft with inertia", f"disk '{d.id}'", "inertia")


def _shaft(ctx, t, seen, disk_ids, number):
    eid = ctx.element_id(t, "shaft", seen, number)
    el = f"shaft '{eid}'"
    ctx.extra_keys(t, _SHAFT_KEYS, el)
    return Shaft(id=eid, between=ctx.between(t, el, disk_ids),
                 stiffness=ctx.number(t, "stiffness", el),
                 damping=ctx.number(t, "damping", el, required=False, minimum="nonnegative"),
                 inertia=ctx.number(t, "inertia", el, required=False, minimum="nonnegative"))


def _gear(ctx, t, seen, disk_ids, number):
    eid = ctx.element_id(t, "gear", seen, number)
    el = f"gear '{eid}'"
    ctx.extra_keys(t, _GEAR_KEYS, el)
    between = ctx.between(t, el, disk_ids)
    has_teeth, has_ratio = "teeth" in t, "ratio" in t
    if has_teeth == has_ratio:
        raise ctx.error("give exactly one of 'teeth' = [N1, N2] or 'ratio'", el,
                        "teeth" if has_teeth else "ratio")
    mesh = {}
    if "mesh_stiffness" in t:
        mesh["mesh_stiffness"] = ctx.number(t, "mesh_stiffness", el)
        mesh["mesh_damping"] = ctx.number(t, "mesh_damping", el, required=False,
                                          minimum="nonnegative")
    elif "mesh_damping" in t:
        raise ctx.error("is given without 'mesh_stiffness': a rigid mesh has no damper (give "
                        "mesh_stiffness = K, N m/rad, for an elastic mesh)", el, "mesh_damping")
    if has_ratio:
        return Gear(id=eid, between=between, ratio=ctx.number(t, "ratio", el), **mesh)
    teeth = t["teeth"]
    if (not isinstance(teeth, list) or len(teeth) != 2
            or not all(isinstance(n, int) and not isinstance(n, bool) for n in teeth)):
        raise ctx.error(f"must be two whole numbers [N1, N2] (got {_show(teeth)})", el, "teeth")
    if not all(0 < n <= MAX_TEETH for n in teeth):
        raise ctx.error(f"tooth counts must be > 0 and <= {MAX_TEETH} (got {_show(teeth)})", el,
                        "teeth")
    return Gear(id=eid, between=between, ratio=teeth[0] / teeth[1], teeth=(teeth[0], teeth[1]),
                **mesh)


def _rotor(ctx, t, seen, disk_ids, number):
    eid = ctx.element_id(t, "rotor", seen, number)
    el = f"rotor '{eid}'"
    ctx.extra_keys(t, _ROTOR_KEYS, el)
    hub = t.get("hub")
    if hub is None:
        raise ctx.error("is required", el, "hub")
    if not isinstance(hub, str) or hub not in disk_ids:
        what = seen.get(hub) if isinstance(hub, str) else None
        detail = f"'{hub}' is a {what}, not a disk" if what else f"unknown disk {_show(hub)}"
        raise ctx.error(f"must name a disk: {detail}", el, "hub")
    blades = t.get("blades")
    if blades is None:
        raise ctx.error("is required", el, "blades")
    if isinstance(blades, bool) or not isinstance(blades, int) or not 1 <= blades <= MAX_BLADES:
        raise ctx.error(f"must be a whole number >= 1 and <= {MAX_BLADES} (got {_show(blades)})",
                        el, "blades")
    root = t.get("root", "hinged")
    if root not in _ROOTS:
        raise ctx.error(f"must be one of {', '.join(_ROOTS)} (got {_show(root)})", el, "root")
    root_radius = ctx.number(t, "root_radius", el, minimum="nonnegative")
    lag_spring = ctx.number(t, "lag_spring", el, required=False, minimum="nonnegative")
    damper = t.get("lag_damper", 0.0)
    if isinstance(damper, list):
        if len(damper) != blades:
            raise ctx.error(f"has {len(damper)} values for {blades} blades", el, "lag_damper")
        dampers = tuple(ctx.check_number(v, "lag_damper", el, "nonnegative") for v in damper)
    else:
        dampers = (ctx.check_number(damper, "lag_damper", el, "nonnegative"),) * blades
    segments = tuple(_segment(ctx, s, el, i) for i, s in
                     enumerate(ctx.table_list(t, "segment", el), start=1))
    _check_segments(ctx, segments, root_radius, el)
    rigid = None
    if "rigid_blade" in t:
        rb = t["rigid_blade"]
        rel = f"{el} rigid_blade"
        if not isinstance(rb, dict):
            raise ctx.error("must be a table", el, "rigid_blade")
        ctx.extra_keys(rb, _RIGID_BLADE_KEYS, rel)
        rigid = RigidBlade(J_xixi=ctx.number(rb, "J_xixi", rel),
                           J_xipsi=ctx.number(rb, "J_xipsi", rel),
                           J_psipsi=ctx.number(rb, "J_psipsi", rel),
                           S_xi=ctx.number(rb, "S_xi", rel))
    _check_blade_range(ctx, segments, root_radius, el)
    if not segments and rigid is None:
        raise ctx.error("has no blade data: give [[rotor.segment]] sections or "
                        "[rotor.rigid_blade]", el, "segment")
    return Rotor(id=eid, hub=hub, blades=blades, root=root, root_radius=root_radius,
                 lag_spring=lag_spring, lag_damper=dampers, segments=segments, rigid_blade=rigid)


def _segment(ctx, t, rotor_el, i):
    el = f"{rotor_el} segment #{i}"
    ctx.extra_keys(t, _SEGMENT_KEYS, el)
    span = t.get("span")
    if (not isinstance(span, list) or len(span) != 2
            or not all(isinstance(v, (int, float, str)) and not isinstance(v, bool)
                       for v in span)):
        raise ctx.error(f"must be two radii [r_start, r_end] in m (got {_show(span)})", el, "span")
    r0, r1 = (ctx.check_number(v, "span", el, "nonnegative") for v in span)
    if not r1 > r0 >= 0:
        raise ctx.error(f"must satisfy 0 <= r_start < r_end (got {_show(span)})", el, "span")
    return BladeSegment(span=(r0, r1), mass=ctx.number(t, "mass", el),
                        lag_stiffness=ctx.number(t, "lag_stiffness", el))


def _check_blade_range(ctx, segments, root_radius, rotor_el):
    """The rigid-blade properties integrated from the segments (eq. 31-34) must be in the
    range of a given value (MIN_POSITIVE ... MAX_VALUE); the message names the segment that
    contributes most."""
    if not segments:
        return
    rotor = Rotor(id="", hub="", blades=1, root="hinged", root_radius=root_radius,
                  lag_spring=0.0, lag_damper=(0.0,), segments=segments)
    props = rigid_blade(rotor)
    for name, unit in (("J_xixi", "kg m^2"), ("J_xipsi", "kg m^2"), ("J_psipsi", "kg m^2"),
                       ("S_xi", "kg m")):
        value = getattr(props, name)
        if MIN_POSITIVE <= abs(value) <= MAX_VALUE:
            continue
        parts = [abs(getattr(rigid_blade(replace(rotor, segments=(seg,))), name))
                 for seg in segments]
        i = max(range(len(parts)), key=lambda k: parts[k] if math.isfinite(parts[k]) else 1e308)
        raise ctx.error(f"the blade's {name} integrated from the segments (eq. 31-34) is "
                        f"{value:.3g} {unit}, out of range ({MIN_POSITIVE:g} ... {MAX_VALUE:g}); "
                        "check span and mass", f"{rotor_el} segment #{i + 1}", "span")


def _check_segments(ctx, segments, root_radius, rotor_el):
    """Segments must run contiguously outward from the blade root."""
    expected = root_radius
    for i, seg in enumerate(segments, start=1):
        start, end = seg.span
        tol = 1e-9 * max(1.0, abs(expected))
        if start < expected - tol:
            raise ctx.error(f"starts at {start} m, overlapping the previous section "
                            f"(which ends at {expected} m)", f"{rotor_el} segment #{i}", "span")
        if start > expected + tol:
            what = "the blade root (root_radius)" if i == 1 else "the previous section"
            raise ctx.error(f"starts at {start} m, leaving a gap after {what} at {expected} m",
                            f"{rotor_el} segment #{i}", "span")
        expected = end
