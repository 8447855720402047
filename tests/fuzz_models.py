"""Mutations of the bundled model files for tests/test_fuzz_cli.py (a helper module, no
tests): a small TOML writer and ``mutate(rng, name)``, which returns the mutated file (text
or bytes), a description, the names its error must contain and facts about the case."""
from __future__ import annotations

import copy
import json
import math
import random
import re
import tomllib
from importlib import resources

from rotortrain.models import bundled_names

TEXTS = {n: (resources.files("rotortrain.models") / f"{n}.toml").read_text()
         for n in bundled_names()}
MODELS = {n: tomllib.loads(t) for n, t in TEXTS.items()}
SECTIONS = ("disk", "shaft", "gear", "rotor")
LIMITS = [0, 0.0, -0.0, 1e-308, 5e-324, -5e-324, 1e308, -1e308, math.inf, -math.inf, math.nan,
          1e30, -1e30, 1e-30, 1e31, 1e-31, 2 ** 53 + 1, 2 ** 63, 10 ** 30, 10 ** 31, 10 ** 400,
          -1, 1, 0.5, 7]
WRONG_TYPES = [True, False, "1.0", "", "δ", [1.0], [], {}, {"a": 1}, [[1.0, 2.0]]]
IDS = ["", " ", "_", "_x", "a b", "δ1", "d1\n", "x" * 5000, 5, 1.5, True, ["d1"], {"a": 1}]


# ---------------------------------------------------------------- a small TOML writer
def _key(k):
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k, ensure_ascii=False)


def _val(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_val(x) for x in v) + "]"
    return "{" + ", ".join(f"{_key(k)} = {_val(x)}" for k, x in v.items()) + "}"


def dumps(data: dict) -> str:
    """TOML text of a model dict: scalars first, then tables and arrays of tables (nested
    tables inline)."""
    lines, tables = [], []
    for k, v in data.items():
        if isinstance(v, dict) or (isinstance(v, list) and v and all(isinstance(x, dict)
                                                                     for x in v)):
            tables.append((k, v))
        else:
            lines.append(f"{_key(k)} = {_val(v)}")
    for k, v in tables:
        for item in (v if isinstance(v, list) else [v]):
            lines.append(f"[[{_key(k)}]]" if isinstance(v, list) else f"[{_key(k)}]")
            lines += [f"{_key(a)} = {_val(b)}" for a, b in item.items()]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- model mutations
def _label(data, section, i):
    """The names a message may use for element i of a section: 'kind 'id'' and 'kind #n'."""
    el = data[section][i]
    out = [f"{section} #{i + 1}"]
    if isinstance(el.get("id"), str):
        out.append(f"{section} '{el['id']}'")
    return tuple(out)


def _elements(data):
    return [(s, i) for s in SECTIONS if isinstance(data.get(s), list)
            for i in range(len(data[s]))]


def _rename(data, old, new):
    """Rename an id everywhere it is referenced (between, hub, symmetry pairs)."""
    for s in SECTIONS:
        for el in data.get(s, []):
            if el.get("id") == old:
                el["id"] = new
            if "between" in el:
                el["between"] = [new if x == old else x for x in el["between"]]
            if el.get("hub") == old:
                el["hub"] = new
    if "symmetry" in data:
        data["symmetry"]["pairs"] = [[new if x == old else x for x in p]
                                     for p in data["symmetry"]["pairs"]]


LOOSE = "loose"      # a structural change: any element (or a line) may be the one named


def mutate(rng: random.Random, name: str):
    """(TOML text, description, expected names, meta) for one random mutation of a model."""
    data = copy.deepcopy(MODELS[name])
    els = _elements(data)
    kind = rng.choice(["value", "value", "value", "type", "remove_key", "add_key", "id",
                       "id", "nest", "remove_section", "duplicate_element", "duplicate_line",
                       "truncate", "top", "between", "segment", "scale", "scale", "shuffle",
                       "ground", "damp", "damp", "extreme", "extreme", "extreme", "extreme",
                       "bytes"])
    meta = {"kind": kind, "model": name}
    sec, i = rng.choice(els)
    el = data[sec][i]
    label = _label(data, sec, i)
    if kind in ("value", "type", "remove_key", "nest"):
        target, where = el, label
        if sec == "rotor" and rng.random() < 0.5:
            if el.get("segment") and rng.random() < 0.6:
                j = rng.randrange(len(el["segment"]))
                target = el["segment"][j]
                where = tuple(f"{w} segment #{j + 1}" for w in label if "'" in w)
            elif "rigid_blade" in el:
                target, where = el["rigid_blade"], tuple(f"{w} rigid_blade" for w in label
                                                         if "'" in w)
        fields = [f for f in target if f not in ("segment", "rigid_blade")]
        field = rng.choice(fields)
        meta["field"] = field
        if kind == "value":
            v = rng.choice(LIMITS)
            if isinstance(target[field], list) and target[field] and rng.random() < 0.7:
                target[field] = list(target[field])
                target[field][rng.randrange(len(target[field]))] = v
            else:
                target[field] = v
            meta["value"] = v
        elif kind == "type":
            target[field] = rng.choice(WRONG_TYPES)
        elif kind == "remove_key":
            del target[field]
        else:
            depth = rng.choice([1, 2, 40])
            for _ in range(depth):
                target[field] = [target[field]]
            if depth > 32:
                return dumps(data), f"{kind} {sec}[{i}].{field} x{depth}", ["nested deeper"], meta
        expect = [where, (f"'{field}'", f"({field})")]
        return dumps(data), f"{kind} {sec}[{i}].{field}", expect, meta
    if kind == "add_key":
        el["colour"] = "red"
        return dumps(data), f"add key {sec}[{i}].colour", [label, ("'colour'",)], meta
    if kind == "id":
        old = el.get("id")
        new = rng.choice(IDS + ["_" + str(old), "dup", "δ" + str(old), None])
        if new == "dup":
            others = [e.get("id") for s, j in els for e in [data[s][j]] if (s, j) != (sec, i)]
            new = rng.choice(others)
            el["id"] = new      # the old id's references dangle, and may be met first
            return dumps(data), f"duplicate id {sec}[{i}]", [
                (f"'{new}'", f"'{old}'"), ("duplicate", "unknown disk", "must name a disk")], meta
        if new is None:
            del el["id"]
            return dumps(data), f"remove id {sec}[{i}]", [(f"{sec} #{i + 1}",), ("'id'",)], meta
        consistent = rng.random() < 0.6
        if consistent and isinstance(new, str):
            _rename(data, old, new)
        else:
            el["id"] = new
        meta["underscore"] = isinstance(new, str) and new.startswith("_")
        valid_name = isinstance(new, str) and re.fullmatch(r"[A-Za-z0-9_-]+", new)
        expect = LOOSE if valid_name else [(f"{sec} #{i + 1}",), ("'id'",)]
        how = "all refs" if consistent else "alone"
        return dumps(data), f"id {sec}[{i}] -> {new!r:.20} ({how})", expect, meta
    if kind == "remove_section":
        victim = rng.choice([s for s in SECTIONS if s in data] + ["symmetry", "schema", "name"])
        data.pop(victim, None)
        return dumps(data), f"remove {victim}", LOOSE, meta
    if kind == "duplicate_element":
        data[sec].insert(rng.randrange(len(data[sec]) + 1), copy.deepcopy(el))
        return dumps(data), f"duplicate {sec}[{i}]", [("duplicate",)], meta
    text = TEXTS[name]
    if kind == "bytes":     # the file's bytes: other encodings, binary data, flipped bytes
        raw = text.encode("utf-8")
        k = rng.randrange(len(raw))
        how = rng.choice(["utf-16", "nul", "latin-1", "flip", "bom8"])
        if how == "utf-16":
            raw = text.encode("utf-16")
        elif how == "nul":
            raw = raw[:k] + b"\x00" + raw[k:]
        elif how == "latin-1":
            raw = raw[:k] + b"\xe9" + raw[k:]
        elif how == "flip":
            raw = raw[:k] + bytes([raw[k] ^ (1 << rng.randrange(8))]) + raw[k + 1:]
        else:
            raw = b"\xef\xbb\xbf" + raw        # a UTF-8 BOM is allowed
        expect = LOOSE if how in ("flip", "bom8") else [("UTF-16", "binary", "UTF-8")]
        return raw, f"bytes {how} at {k}", expect, meta
    if kind == "duplicate_line":
        lines = text.splitlines()
        k = rng.choice([j for j, ln in enumerate(lines) if " = " in ln and not ln.startswith(" ")])
        lines.insert(k + 1, lines[k])
        return "\n".join(lines) + "\n", f"duplicate line {k + 1}", [("TOML syntax error",)], meta
    if kind == "truncate":
        cut = rng.randrange(len(text))
        return text[:cut], f"truncate at {cut}", LOOSE, meta
    if kind == "top":
        field, v = rng.choice([("schema", 2), ("schema", "1"), ("schema", 1.0), ("name", ""),
                               ("name", "a b"), ("name", 5), ("title", 5), ("provenance", [])])
        data[field] = v
        return dumps(data), f"top {field} = {v!r}", [(f"'{field}'",)], meta
    if kind == "between":
        cands = [(s, j) for s, j in els if s in ("shaft", "gear")]
        if not cands:
            return dumps(data), "no-op", None, meta
        sec, i = rng.choice(cands)
        el, label = data[sec][i], _label(data, sec, i)
        a = el["between"][0]
        el["between"] = rng.choice([[a, a], [a], [a, a, a], [1, 2], [a, "nowhere"], a, []])
        return dumps(data), f"between {sec}[{i}]", [label, ("'between'",)], meta
    if kind == "segment":
        rotors = [r for r in data.get("rotor", []) if r.get("segment")]
        if not rotors:
            return dumps(data), "no-op", None, meta
        r = rng.choice(rotors)
        j = rng.randrange(len(r["segment"]))
        lo, hi = r["segment"][j]["span"]
        r["segment"][j]["span"] = rng.choice([[hi, lo], [lo, lo], [lo + 1e-3, hi], [lo, 1e29],
                                              [lo, hi * 1e6], [-1.0, hi]])
        return dumps(data), f"segment {r['id']} #{j + 1} span", [(f"rotor '{r['id']}'",),
                                                                  ("'span'", "segment")], meta
    if kind == "scale":     # a valid graded model: every inertia / stiffness scaled
        fi, fk = 10.0 ** rng.randint(-12, 12), 10.0 ** rng.randint(-12, 12)
        for d in data["disk"]:
            d["inertia"] *= fi
        for s in data.get("shaft", []):
            s["stiffness"] *= fk
        for r in data.get("rotor", []):
            r["lag_spring"] = r.get("lag_spring", 0.0) * fk
            for seg in r.get("segment", []):
                seg["mass"] *= fi
                seg["lag_stiffness"] *= fk
            if "rigid_blade" in r:
                r["rigid_blade"] = {k: v * fi for k, v in r["rigid_blade"].items()}
        meta["scale"] = (fi, fk)
        return dumps(data), f"scale inertia x{fi:g}, stiffness x{fk:g}", LOOSE, meta
    if kind == "shuffle":
        for s in SECTIONS:
            if s in data:
                rng.shuffle(data[s])
        return dumps(data), "shuffle element order", LOOSE, meta
    if kind == "ground":
        for j in rng.sample(range(len(data["disk"])), rng.randint(1, len(data["disk"]))):
            data["disk"][j]["grounded"] = True
        return dumps(data), "ground disks", [("grounded", "disk")], meta
    if kind == "extreme":   # one value at a valid limit of the range (validation accepts it)
        numeric = [(s, j, f) for s, j in els for f, v in data[s][j].items()
                   if isinstance(v, float) and f not in ("damping", "lag_damper")]
        if not numeric:
            return dumps(data), "no-op", None, meta
        s, j, f = rng.choice(numeric)
        v = rng.choice([1e-30, 1e30, 1e-20, 1e20, 3e-13, 3e13, 1e-8, 1e8])
        data[s][j][f] = v
        meta.update(field=f, value=v)
        return dumps(data), f"extreme {s}[{j}].{f} = {v:g}", LOOSE, meta
    # damp: a damper of a random size on a random shaft / disk / rotor
    size = 10.0 ** rng.randint(-3, 30)
    target = rng.choice([(s, j) for s, j in els if s != "gear"])
    field = "lag_damper" if target[0] == "rotor" else "damping"
    data[target[0]][target[1]][field] = size
    meta.update(damper=size, field=field)
    return dumps(data), f"{field} = {size:g} on {target[0]}[{target[1]}]", LOOSE, meta
