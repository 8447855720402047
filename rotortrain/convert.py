"""Other tools' model files: openTorsion (0.3.2) in and out, and schema 1 as TOML or JSON.

openTorsion describes a drive train as an ``Assembly`` of lumped elements on numbered nodes:
``Disk(node, I, c, k)``, ``Shaft(nl, nr, k, c, I)``, ``Gear(node, I, R, parent)`` and
``ElasticGear(node, I, R, k, c, parent)``. Two file forms are read:

- its TORS JSON (``{"structure": ..., "components": ...}``, read by openTorsion's own
  ``Parser.from_tors``, so this one needs the package: ``pip install opentorsion``), and
- the *assembly form* written by ``--to opentorsion`` (no openTorsion needed):
  ``{"format": "opentorsion-assembly", "disks": [{"node", "I", "c", "k"}], "shafts":
  [{"nl", "nr", "k", "c", "I"}], "gears": [{"node", "I", "R", "parent"}],
  "elastic_gears": [...]}`` with ``parent`` the index of the parent gear in ``gears``
  (null for a driving gear); ``to_assembly(model)`` builds the openTorsion objects.

Import: node N becomes disk ``nN`` (inertia: the disks' and gears' I on it, damping: the
disks' c), shaft i becomes ``si`` (k, c), a child gear becomes a gear between its parent's
and its own node with ratio R_parent / R_child (``teeth`` when both are whole numbers).
openTorsion's constraint is R_p theta_p + R_c theta_c = 0 (an external mesh reverses the
sense); rotortrain's is theta_c = ratio theta_p: the frequencies are the same and the
child's mode-shape entries change sign. An elastic child gear (k, c) becomes an elastic mesh
with mesh_stiffness = k and mesh_damping = c referred to the parent's node (openTorsion's
ElasticGear.K is k u u^T, u = (1, R_child / R_parent)). A shaft's I (kg m^2) maps to the
shaft's ``inertia`` both ways: the same uniform shaft (openTorsion discretises it as one
consistent-mass element, rotortrain solves the torsional wave equation exactly in the TMM
and with ``shaft_elements`` elements in the FEM, so the frequencies differ by openTorsion's
discretisation error). Refused, naming the element: a disk's stiffness to ground ``k``, a
node without inertia (unless a shaft with I joins it). Export refuses rotors and grounded
disks (no openTorsion counterpart).
"""
from __future__ import annotations

import json
import math
import re

from rotortrain.common import ModelError, from_dict, model_to_dict

ASSEMBLY_FORMAT = "opentorsion-assembly"
_ASSEMBLY_KEYS = {"format", "name", "title", "disks", "shafts", "gears", "elastic_gears"}
MAX_NODE = 10 ** 6

# openTorsion's Shaft(nl, nr, k=..., I=...) has the mass matrix I [[2, 1], [1, 2]] (its
# `mass` = I; with geometry it sets mass = rho J_p L / 6): one consistent-mass element of
# total polar inertia 6 I. rotortrain's `inertia` is the shaft's total polar inertia J (kg m^2),
# so J = 6 I on import and I = J / 6 on export (the same uniform shaft both ways).
OT_SHAFT_INERTIA = 6.0


# ---------------------------------------------------------------- openTorsion -> rotortrain
def from_assembly(assembly, name="opentorsion_model", title=""):
    """The rotortrain Model of an openTorsion ``Assembly`` (or any object with its
    ``disk_elements``, ``shaft_elements``, ``gear_elements``, ``elastic_gear_elements``)."""
    return from_assembly_dict(assembly_dict(assembly, name, title))


def assembly_dict(assembly, name="opentorsion_model", title="") -> dict:
    """The assembly form (module docstring) of an openTorsion ``Assembly`` object."""
    gears = list(getattr(assembly, "gear_elements", None) or [])
    elastic = list(getattr(assembly, "elastic_gear_elements", None) or [])

    def parent(g, pool):
        p = getattr(g, "parent", None)
        if p is None:
            return None
        # Assembly() keeps shallow copies of the gears: the parent is found by identity or,
        # failing that, as the gear on the same node with the same R and I
        for same in (lambda q: q is p, lambda q: (q.node, q.R, q.I) == (p.node, p.R, p.I)):
            index = next((i for i, q in enumerate(pool) if same(q)), None)
            if index is not None:
                return index
        raise ModelError(f"openTorsion gear on node {g.node}: its parent gear (node "
                         f"{p.node}) is not in the assembly", field="parent")

    return {
        "format": ASSEMBLY_FORMAT, "name": name, "title": title,
        "disks": [{"node": d.node, "I": d.I, "c": d.c, "k": d.k}
                  for d in getattr(assembly, "disk_elements", None) or []],
        "shafts": [{"nl": s.nl, "nr": s.nr, "k": s.k, "c": s.c, "I": s.mass}
                   for s in getattr(assembly, "shaft_elements", None) or []],
        "gears": [{"node": g.node, "I": g.I, "R": g.R, "parent": parent(g, gears)}
                  for g in gears],
        "elastic_gears": [{"node": g.node, "I": g.I, "R": g.R, "k": g.k, "c": g.c,
                           "parent": parent(g, elastic + gears)} for g in elastic],
    }


def _num(table, key, element, default=None):
    value = table.get(key, default)
    if value is None and default is not None:
        value = default
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ModelError(f"must be a finite number (got {str(value)[:40]!r})",
                         element=element, field=key)
    return value


def _node(table, key, element):
    value = table.get(key)
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= MAX_NODE:
        raise ModelError(f"must be a node number 0 ... {MAX_NODE} (got {str(value)[:40]!r})",
                         element=element, field=key)
    return value


def _items(data, key):
    value = data.get(key) or []
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise ModelError(f"must be a list of objects (got {type(value).__name__})",
                         element="openTorsion assembly", field=key)
    return value


def from_assembly_dict(data, source=None):
    """The rotortrain Model of the assembly form (module docstring), validated by the
    schema; what rotortrain cannot represent is refused, naming the openTorsion element."""
    if not isinstance(data, dict) or data.get("format") != ASSEMBLY_FORMAT:
        raise ModelError(f"not an openTorsion assembly file: 'format' must be "
                         f"{ASSEMBLY_FORMAT!r} (or give openTorsion's TORS JSON)", source=source)
    extra = sorted(set(data) - _ASSEMBLY_KEYS)
    if extra:
        raise ModelError(f"unknown key(s) {', '.join(map(repr, extra[:10]))}; allowed: "
                         f"{', '.join(sorted(_ASSEMBLY_KEYS))}", source=source)
    elastic = _items(data, "elastic_gears")
    inertia, damping = {}, {}
    for i, d in enumerate(_items(data, "disks"), start=1):
        el = f"openTorsion disk #{i}"
        node = _node(d, "node", el)
        if _num(d, "k", el, 0.0) != 0:
            raise ModelError("a stiffness to ground has no rotortrain counterpart (ground a "
                             "disk and join it with a shaft instead)", element=el, field="k")
        inertia[node] = inertia.get(node, 0.0) + _num(d, "I", el)
        damping[node] = damping.get(node, 0.0) + _num(d, "c", el, 0.0)
    gears = _items(data, "gears")
    for i, g in enumerate(gears, start=1):
        node = _node(g, "node", f"openTorsion gear #{i}")
        inertia[node] = inertia.get(node, 0.0) + _num(g, "I", f"openTorsion gear #{i}", 0.0)
    for i, g in enumerate(elastic, start=1):
        el = f"openTorsion elastic gear #{i}"
        node = _node(g, "node", el)
        inertia[node] = inertia.get(node, 0.0) + _num(g, "I", el, 0.0)
    shafts, carried = [], set()
    for i, s in enumerate(_items(data, "shafts"), start=1):
        el = f"openTorsion shaft #{i}"
        ends = (_node(s, "nl", el), _node(s, "nr", el))
        shaft_inertia = OT_SHAFT_INERTIA * _num(s, "I", el, 0.0)
        for n in ends:
            inertia.setdefault(n, 0.0)
            if shaft_inertia > 0:
                carried.add(n)
        shafts.append({"id": f"s{i}", "between": [f"n{n}" for n in ends],
                       "stiffness": _num(s, "k", el), "damping": _num(s, "c", el, 0.0),
                       "inertia": shaft_inertia})
    out_gears = []
    for i, g in enumerate(gears, start=1):
        p = g.get("parent")
        if p is None:
            continue
        el = f"openTorsion gear #{i}"
        if isinstance(p, bool) or not isinstance(p, int) or not 0 <= p < len(gears):
            raise ModelError(f"must be the index of another gear, 0 ... {len(gears) - 1}, or "
                             f"null (got {str(p)[:40]!r})", element=el, field="parent")
        rp, rc = _num(gears[p], "R", f"openTorsion gear #{p + 1}"), _num(g, "R", el)
        out_gears.append({"id": f"g{i}", "between": [f"n{gears[p]['node']}", f"n{g['node']}"],
                          **_ratio(rp, rc)})
    out_gears += _elastic_meshes(elastic, gears)
    for node, value in sorted(inertia.items()):
        if value == 0 and node not in carried:
            raise ModelError("has no inertia (no disk or gear I on it); rotortrain needs an "
                             "inertia > 0 at every node", element=f"openTorsion node {node}",
                             field="I")
    disks = [{"id": f"n{n}", "inertia": inertia[n],
              **({"damping": damping[n]} if damping.get(n) else {})} for n in sorted(inertia)]
    name = data.get("name") or "opentorsion_model"
    name = re.sub(r"[^A-Za-z0-9_\-]", "_", str(name))[:80] or "opentorsion_model"
    model = {"schema": 1, "name": name, "title": str(data.get("title") or ""),
             "provenance": "converted from openTorsion by rotortrain convert",
             "disk": disks, "shaft": [{k: v for k, v in s.items() if k not in ("damping", "inertia") or v}
                                      for s in shafts], "gear": out_gears}
    return from_dict(model, source=source)


def _ratio(rp, rc):
    whole = all(float(r).is_integer() and 0 < r < 1e9 for r in (rp, rc))
    return {"teeth": [int(rp), int(rc)]} if whole else {"ratio": rp / rc if rc else math.inf}


def _elastic_meshes(elastic, gears):
    """The schema-1 gears of openTorsion's elastic child gears: ElasticGear.K is
    k [[1, R], [R, R^2]] on (parent node, child node) with R = R_child / R_parent, the
    potential 1/2 k (theta_p + theta_c R_c / R_p)^2; with the child's angle reversed as for a
    rigid gear (module docstring) that is rotortrain's 1/2 K (theta_c / ratio - theta_p)^2
    with K = k, ratio = R_p / R_c and mesh_damping = c, referred to the parent (between[0]).
    ``parent`` indexes elastic_gears + gears (the order ``assembly_dict`` writes)."""
    pool = list(elastic) + list(gears)
    out = []
    for i, g in enumerate(elastic, start=1):
        p = g.get("parent")
        if p is None:
            continue                              # a driving gear: its inertia only
        el = f"openTorsion elastic gear #{i}"
        if isinstance(p, bool) or not isinstance(p, int) or not 0 <= p < len(pool):
            raise ModelError(f"must be the index of another gear, 0 ... {len(pool) - 1} "
                             f"(elastic gears, then gears), or null (got {str(p)[:40]!r})",
                             element=el, field="parent")
        parent = pool[p]
        rp, rc = _num(parent, "R", "openTorsion parent gear"), _num(g, "R", el)
        if g.get("k") is None:
            raise ModelError("has a parent but no mesh stiffness k (N m/rad)", element=el,
                             field="k")
        out.append({"id": f"e{i}", "between": [f"n{parent['node']}", f"n{g['node']}"],
                    **_ratio(rp, rc), "mesh_stiffness": _num(g, "k", el),
                    **({"mesh_damping": _num(g, "c", el, 0.0)} if g.get("c") else {})})
    return out


def read_opentorsion(path):
    """The rotortrain Model of an openTorsion file: the assembly form or TORS JSON."""
    from rotortrain.common.source import check_text, parse_json, read_model_text

    text = read_model_text(path)
    check_text(text, str(path))
    data = parse_json(text, str(path))
    stem = re.sub(r"\.(json|tors)$", "", str(path).replace("\\", "/").rsplit("/", 1)[-1])
    if "structure" in data or "components" in data:
        try:
            from opentorsion import Parser
        except ImportError:
            raise ModelError("reading openTorsion's TORS JSON needs the opentorsion package: "
                             "pip install opentorsion", source=str(path)) from None
        try:
            assembly = Parser.from_tors(data)[0]
        except Exception as exc:        # noqa: BLE001 - openTorsion's own parse errors
            raise ModelError(f"openTorsion could not read the TORS file: "
                             f"{type(exc).__name__}: {str(exc)[:200]}", source=str(path)) from None
        data = assembly_dict(assembly, name=stem)
    data.setdefault("name", stem)
    return from_assembly_dict(data, source=str(path))


# ---------------------------------------------------------------- rotortrain -> openTorsion
def to_assembly_dict(model) -> dict:
    """The assembly form of a lumped rotortrain model (node = disk index in file order)."""
    if model.rotors:
        raise ModelError("has rotors, which openTorsion cannot describe; export the "
                         "drive train alone", element=f"rotor '{model.rotors[0].id}'")
    for d in model.disks:
        if d.grounded:
            raise ModelError("is grounded, which openTorsion cannot describe (no fixed "
                             "node)", element=f"disk '{d.id}'", field="grounded")
    node = {d.id: i for i, d in enumerate(model.disks)}
    gears, elastic = [], []
    for g in model.gears:
        rp, rc = g.teeth if g.teeth is not None else (g.ratio, 1.0)
        if g.elastic:                     # K referred to the parent: openTorsion's k (above)
            elastic.append({"node": node[g.between[0]], "I": 0.0, "R": rp, "k": None,
                            "c": None, "parent": None})
            elastic.append({"node": node[g.between[1]], "I": 0.0, "R": rc,
                            "k": g.mesh_stiffness, "c": g.mesh_damping,
                            "parent": len(elastic) - 1})
            continue
        gears.append({"node": node[g.between[0]], "I": 0.0, "R": rp, "parent": None})
        gears.append({"node": node[g.between[1]], "I": 0.0, "R": rc, "parent": len(gears) - 1})
    return {"format": ASSEMBLY_FORMAT, "name": model.name, "title": model.title,
            "disks": [{"node": i, "I": d.inertia, "c": d.damping, "k": 0.0}
                      for i, d in enumerate(model.disks)],
            "shafts": [{"nl": node[s.between[0]], "nr": node[s.between[1]], "k": s.stiffness,
                        "c": s.damping, "I": s.inertia / OT_SHAFT_INERTIA}
                       for s in model.shafts],
            "gears": gears, "elastic_gears": elastic}


def to_assembly(model_or_dict):
    """An openTorsion ``Assembly`` of a lumped model (or of the assembly form)."""
    import opentorsion as ot

    data = model_or_dict if isinstance(model_or_dict, dict) else to_assembly_dict(model_or_dict)
    disks = [ot.Disk(d["node"], d["I"], c=d["c"], k=d["k"]) for d in data["disks"]]
    shafts = [ot.Shaft(s["nl"], s["nr"], k=s["k"], c=s["c"], I=s["I"]) for s in data["shafts"]]
    gears = []
    for g in data["gears"]:
        parent = None if g["parent"] is None else gears[g["parent"]]
        gears.append(ot.Gear(g["node"], g["I"], g["R"], parent=parent))
    elastic = []                      # (parents among the elastic gears: to_assembly_dict's)
    for g in data.get("elastic_gears") or []:
        parent = None if g["parent"] is None else elastic[g["parent"]]
        elastic.append(ot.ElasticGear(g["node"], g["I"], g["R"], k=g["k"], c=g["c"],
                                      parent=parent))
    return ot.Assembly(shafts, disk_elements=disks, gear_elements=gears or None,
                       elastic_gear_elements=elastic or None)


# ---------------------------------------------------------------- schema 1 as text
def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    return "[" + ", ".join(_toml_value(x) for x in v) + "]"


def _toml_table(header, table):
    lines = [header]
    subs = []
    for k, v in table.items():
        if isinstance(v, dict):
            subs.append((k, [v], False))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            subs.append((k, v, True))
        elif isinstance(v, list) and not v and k in ("disk", "shaft", "gear", "rotor"):
            continue                    # an empty array of tables: the key is optional
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    return lines, subs


def model_toml(model) -> str:
    """The schema-1 TOML text of a model (``schema.loads`` reads it back to an equal model)."""
    data = model_to_dict(model)
    lines, subs = _toml_table(None, data)
    lines = lines[1:]
    for key, items, is_array in subs:
        for item in items:
            head, nested = _toml_table(f"\n[[{key}]]" if is_array else f"\n[{key}]", item)
            lines += head
            for sub, sitems, sarray in nested:
                for s in sitems:
                    lines += _toml_table(f"[[{key}.{sub}]]" if sarray else f"[{key}.{sub}]",
                                         s)[0]
    return "\n".join(lines) + "\n"


def model_json(model) -> str:
    """The schema-1 JSON text of a model (same layout as the TOML)."""
    return json.dumps(model_to_dict(model), indent=1, allow_nan=False) + "\n"


def convert(source, origin="rotortrain", target="toml") -> str:
    """The text of ``source`` (a path, or a bundled name when origin is rotortrain) in
    ``target`` form: 'toml' or 'json' (schema 1) or 'opentorsion' (the assembly form)."""
    if origin == "opentorsion":
        model = read_opentorsion(source)
    else:
        import rotortrain

        model = rotortrain.load(source)
    if target == "opentorsion":
        return json.dumps(to_assembly_dict(model), indent=1, allow_nan=False) + "\n"
    return model_json(model) if target == "json" else model_toml(model)


def write_text(path, text):
    """Write ``text`` to ``path``; an unwritable path is a RotortrainError naming it."""
    from rotortrain.common import RotortrainError

    try:
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text)
    except (OSError, ValueError) as exc:
        raise RotortrainError(f"--out {str(path)[:80]}: cannot write "
                              f"({getattr(exc, 'strerror', None) or exc})") from None
