"""Hostile-input fuzzer of the CLI (issue #13): fixed seeds, mutated bundled models and options.

Every case must end with exit 0 and a result, or exit 2 and one error line that names the
element and field (model files) or the option (command line); never a traceback, each within
a time and a memory guard. A result with exit 0 must not be silently wrong: when both
back-ends answer an undamped rigid-blade model, their frequencies agree to 1e-8.

The CLI runs in-process (``rotortrain.cli.main``, output captured: ~20-200 ms a case); a few
cases run as real processes under ``resource.setrlimit`` (address space, CPU) and a timeout.
A failure in another part of issue #13 (damped FEM accuracy, huge TMM dampers, extreme gear
ratios, ids beginning with '_', size bounds of options, large models) is an xfail naming the
item (``_known``), decided from the case and the failure, never a pass.
"""
from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import random
import re
import resource
import signal
import subprocess
import sys
import time
import tomllib
import traceback
import warnings
from importlib import resources

import numpy as np
import pytest

from rotortrain.cli import main
from rotortrain.models import bundled_names

SEED = 20261213
N_MODEL_CASES = 300
N_OPTION_CASES = 150
TIME_GUARD_S = 30.0            # a warm case takes < 1 s; a hang or runaway loop is stopped
MEMORY_GUARD_KB = 1 << 20      # growth of the peak resident size during one case (1 GiB)
AGREE = 1e-8                   # FEM vs TMM frequencies, undamped rigid blades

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


# ---------------------------------------------------------------- running the CLI
class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout(f"over the {TIME_GUARD_S:g} s time guard")


def run_cli(argv):
    """(exit code, stdout, stderr, traceback or None, RuntimeWarnings, seconds, peak KB
    growth) of one in-process CLI call."""
    out, err = io.StringIO(), io.StringIO()
    tb, peak0 = None, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, TIME_GUARD_S)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                code = main(argv)
        except SystemExit as exc:            # argparse: usage error, exit 2
            code = exc.code
        except BaseException:                # noqa: BLE001 - the fuzzer's subject
            code, tb = None, traceback.format_exc()
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)
    grew = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - peak0
    noisy = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    return code, out.getvalue(), err.getvalue(), tb, noisy, time.perf_counter() - t0, grew


ELEMENT = re.compile(r"(disk|shaft|gear|rotor)s? ('[^']*'|#\d+)|symmetry|field '")


def _names(msg, expect):
    """Does the error line name what it must (a list of alternatives per requirement)?"""
    if expect is None:
        return True
    if expect == LOOSE:
        return bool(ELEMENT.search(msg) or re.search(r"line \d+|nested deeper|TOML syntax", msg))
    return all(any(alt in msg for alt in req) for req in expect)


def outcome(argv, expect=None, option=None):
    """Run one CLI call and return (code, stdout, problem or None)."""
    code, out, err, tb, noisy, secs, grew = run_cli(argv)
    last = err.strip().splitlines()[-1] if err.strip() else ""
    if tb is not None:
        return code, out, f"traceback:\n{tb}"
    if secs > TIME_GUARD_S or grew > MEMORY_GUARD_KB:
        return code, out, f"guard: {secs:.1f} s, peak resident +{grew / 1024:.0f} MiB"
    if noisy:
        return code, out, f"RuntimeWarning: {noisy[0]}"
    if code == 0:
        if not out.strip():
            return code, out, "exit 0 without a result"
        if "--json" in argv:
            json.loads(out)
        return code, out, None
    if code != 2:
        return code, out, f"exit {code!r}"
    if "Traceback" in err or not re.match(r"rotortrain( \w+)?: error: ", last):
        return code, out, f"not one error line: {err[-500:]!r}"
    if option is not None and option.lstrip("-") not in last:
        return code, out, f"error does not name {option}: {last}"
    if not _names(last, expect):
        return code, out, f"error does not name {expect}: {last}"
    return code, out, None


NUMERICAL = re.compile(r"numerical failure|not finite|did not converge|failed")


def _frequencies(out):
    doc = json.loads(out)
    return np.array(sorted(m["frequency_hz"] for m in doc["modes"])), doc


def cross_check(path, damped, extra=()):
    """FEM and TMM on one valid model: each answers or refuses cleanly; when both answer,
    the frequencies agree (AGREE undamped; damped: 1e-6, issue item 1)."""
    res, refused = {}, {}
    for solver in ("fem", "tmm"):
        code, out, problem = outcome(["modes", path, "--solver", solver, "--json", *extra],
                                     expect=None)
        if problem:
            return f"modes --solver {solver}: {problem}", solver
        if code == 0:
            res[solver] = _frequencies(out)[0]
        else:
            refused[solver] = run_cli(["modes", path, "--solver", solver])[2].strip()
    for solver, msg in refused.items():     # a numerical failure where the other answers
        if res and NUMERICAL.search(msg):
            return f"{solver.upper()} refuses, the other answers: {msg[-300:]}", solver
    if len(res) == 2:
        f, t = res["fem"], res["tmm"]
        if f.shape != t.shape:
            return f"FEM lists {f.size} modes, TMM {t.size}", "both"
        tol = (1e-6 if damped else AGREE) * np.abs(t) + 1e-12 * (np.abs(t).max() if t.size else 0)
        bad = np.flatnonzero(np.abs(f - t) > tol)
        if bad.size:
            k = bad[0]
            return (f"FEM {float(f[k])!r} Hz vs TMM {float(t[k])!r} Hz (mode {k + 1}, relative "
                    f"{abs(f[k] - t[k]) / max(abs(t[k]), 1e-300):.2g})", "both")
    return None, None


def _known(meta, problem, solver):
    """The issue #13 item (another helper's) a failure belongs to, or None (a defect here)."""
    damped = meta.get("damper") is not None
    if meta.get("underscore") and solver in ("fem", "both"):
        return "#13 item 4: FEM coordinate names collide with ids beginning with '_'"
    if damped and solver in ("tmm", "both") and "ZeroDivisionError" in problem:
        return "#13 item 2: TMM ZeroDivisionError with large dampers"
    if damped and ("FEM " in problem and "vs TMM" in problem):
        return "#13 item 1: damped FEM accuracy on graded models"
    if (damped or meta.get("scale") or meta.get("value") is not None) and solver == "fem" and (
            "numerical failure" in problem or "RuntimeWarning" in problem):
        return "#13 item 3: FEM numerical failure / RuntimeWarnings on a wide-range model"
    return None


# ---------------------------------------------------------------- the model cases
def _model_cases():
    rng = random.Random(SEED)
    names = sorted(MODELS)
    cases = []
    for k in range(N_MODEL_CASES):
        name = names[k % len(names)]
        text, what, expect, meta = mutate(rng, name)
        meta["extra"] = rng.choice(["roots", "sensitivity", "campbell", "mbc", "flexible",
                                    "none", "none"])
        meta["rpm"] = rng.choice([0.0, 0.0, 0.0, 300.0, 565.0])
        cases.append(pytest.param(text, expect, meta, id=f"{k:03d}-{name}-{what}"[:90]))
    return cases


@pytest.fixture(scope="module")
def warm():
    """Load every kernel once outside the time guard (cold compile is minutes, not a hang)."""
    for argv in (["modes", "leadlag_validation", "--solver", "tmm"],
                 ["sensitivity", "leadlag_validation", "--solver", "tmm", "--count", "3"],
                 ["roots", "wang_xia_2022"],
                 ["campbell", "wang_xia_2022", "--rpm", "0:100:2", "--solver", "tmm"],
                 ["modes", "table7_blade_hinged", "--blades", "flexible", "--solver", "tmm",
                  "--steps", "16"]):
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            main(argv)


def _extra_argv(meta, path, model_text):
    extra = meta["extra"]
    if extra == "roots":
        return ["roots", path, "--json"]
    if extra == "sensitivity":
        return ["sensitivity", path, "--solver", "tmm", "--count", "3", "--json"]
    if extra == "campbell":
        return ["campbell", path, "--rpm", "0:300:3", "--solver", "tmm", "--harmonics", "2",
                "--count", "4", "--json"]
    if extra == "mbc":
        return ["modes", path, "--rotor", "mbc", "--solver", "tmm", "--json"]
    if extra == "flexible" and "span" in str(model_text):
        return ["modes", path, "--blades", "flexible", "--solver", "tmm", "--steps", "16",
                "--json"]
    return None


@pytest.mark.parametrize("text, expect, meta", _model_cases())
def test_mutated_model(text, expect, meta, tmp_path, warm):
    path = tmp_path / "m.toml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    path = str(path)
    code, out, problem = outcome(["validate", path], expect=expect)
    if problem:
        pytest.fail(f"validate: {problem}")
    if code != 0:
        return
    assert out.startswith("ok: ")
    damped = meta.get("damper") is not None and meta["damper"] > 0
    problem, solver = cross_check(path, damped, ("--rpm", str(meta["rpm"])))
    if problem is None:
        argv = _extra_argv(meta, path, text)
        if argv is not None:
            _, _, problem = outcome(argv, expect=None)
            solver = "tmm"
    if problem:
        reason = _known(meta, problem, solver)
        if reason:
            pytest.xfail(f"{reason}: {problem[:300]}")
        pytest.fail(problem)


# ---------------------------------------------------------------- the option cases
INTS = ["0", "-1", "1", "2", "x", "1.5", "1e3", "", "-0", "007"]
FLOATS = ["0", "-0", "-1", "1e-308", "5e-324", "1e308", "inf", "-inf", "nan", "1e400", "abc",
          "", "1e30", "-1e30", "600"]
GRIDS = ["0:100:3", "100:0:3", "0:0:1", "0:100:0", "0:100:-1", "a:b:c", "0:1e308:3", "nan:1:3",
         "0:100", "0:100:3:4", "-1e7:0:3", "0:inf:3", "1e-300:2e-300:2", ""]
PLOTS = ["p.txt", "/", ".", "", "a/", "x.jpeg", "/dev/null/x.png", "p.tar.gz",
         "y" * 5000 + ".png"]   # all refused
VERBS = {      # verb: (base argv after the model, {option: values})
    "modes": (["--json"], {"--rpm": FLOATS, "--count": INTS + ["1000000000"], "--fmax": FLOATS,
                           "--solver": ["fem", "tmm", "x"], "--rotor": ["mbc", "blades", "x"],
                           "--method": ["rcs", "mcs", "x"], "--blades": ["rigid", "x"]}),
    "flexible": (["--json", "--blades", "flexible", "--count", "4"],
                 {"--elements": INTS[:5], "--steps": INTS[:5], "--rpm": FLOATS[:9],
                  "--solver": ["fem", "tmm"]}),
    "roots": (["--json"], {"--fmax": FLOATS, "--plot": PLOTS}),
    "sensitivity": (["--json", "--solver", "tmm", "--count", "3"],
                    {"--rpm": FLOATS, "--params": ["", ",", "inertia", "nope", "d1.nope",
                                                   "hub.inertia,,", "speed", "x" * 300],
                     "--fmax": FLOATS, "--rotor": ["mbc", "x"], "--plot": PLOTS}),
    "campbell": (["--json", "--solver", "tmm", "--count", "3"],
                 {"--rpm": GRIDS, "--harmonics": INTS, "--workers": ["0", "-1", "1", "x"],
                  "--count": INTS + ["1000000000"], "--plot": PLOTS}),
}
FEM_CAMPBELL = ["--solver", "fem", "--harmonics", "1"]


def _option_cases():
    rng = random.Random(SEED + 1)
    names = sorted(MODELS)
    cases = []
    for k in range(N_OPTION_CASES):
        verb = rng.choice(["modes", "modes", "flexible", "roots", "sensitivity", "campbell",
                           "campbell"])
        base, options = VERBS[verb]
        opt = rng.choice(sorted(options))
        value = rng.choice(options[opt])
        model = rng.choice(names)
        if verb == "flexible":
            verb, model = "modes", rng.choice(["table7_blade_hinged", "table7_blade_hingeless"])
        argv = [verb, model, *base]
        if verb == "campbell" and opt != "--rpm":
            argv += ["--rpm", "0:300:3"]
        if verb == "campbell" and rng.random() < 0.15 and opt not in ("--harmonics",):
            argv = [a for a in argv if a not in ("tmm",) and a != "--solver"] + FEM_CAMPBELL
        argv += [opt, value]
        name = f"{k:03d}-{' '.join(argv[:2])} {opt} {value!r:.12}"
        cases.append(pytest.param(argv, opt, id=name))
    return cases


@pytest.mark.parametrize("argv, option", _option_cases())
def test_hostile_option(argv, option, warm):
    code, out, problem = outcome(argv, option=option)
    if problem:
        pytest.fail(problem)
    assert code == 2 or "--plot" not in argv       # every PLOTS value is refused


@pytest.mark.parametrize("verb", [["validate"], ["modes", "--solver", "fem"],
                                  ["modes", "--solver", "tmm"], ["roots"], ["sensitivity"],
                                  ["campbell", "--rpm", "0:10:2"]])
def test_hostile_model_paths(verb, tmp_path, warm):
    """Paths that are not model files, for every verb: exit 2 naming what the path is."""
    import os

    fifo = str(tmp_path / "fifo.toml")
    os.mkfifo(fifo)
    (tmp_path / "dir.toml").mkdir()
    for path, needle in ((fifo, "FIFO"), (os.devnull, "character device"), ("/", "directory"),
                         (str(tmp_path / "dir.toml"), "directory"), ("", "empty"),
                         (str(tmp_path / "none.toml"), "no such model file"),
                         ("a\x00b.toml", "model file"), ("x" * 5000, "model file")):
        code, _, problem = outcome([verb[0], path, *verb[1:]], expect=[(needle,)])
        assert problem is None and code == 2, (path[:40], problem)


# ---------------------------------------------------------------- real processes
def _limits(address_space=3 << 30, cpu=20):
    def apply():
        resource.setrlimit(resource.RLIMIT_AS, (address_space, address_space))
        resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu))
    return apply


def _process(argv, cpu=20, timeout=60):
    proc = subprocess.run([sys.executable, "-m", "rotortrain.cli", *argv], capture_output=True,
                          text=True, preexec_fn=_limits(cpu=cpu), timeout=timeout)
    return proc.returncode, proc.stdout, proc.stderr


def test_real_processes(tmp_path):
    """A handful of mutated files in real processes (address space 3 GiB, CPU 20 s, 60 s
    wall): exit 0 or 2, one error line, no traceback."""
    deep = tmp_path / "deep.toml"
    deep.write_text('schema = 1\nname = "x"\nk = ' + "[" * 100_000 + "]" * 100_000 + "\n")
    text = TEXTS["wang_xia_2022"].replace("inertia = 111.45", "inertia = -0.0", 1)
    neg = tmp_path / "neg.toml"
    neg.write_text(text)
    for argv, want, needle in ((["validate", str(deep)], 2, "nested deeper than 32"),
                               (["modes", str(neg), "--solver", "tmm"], 2, "'inertia'"),
                               (["modes", "xv15_config2", "--solver", "tmm", "--count", "3"], 0,
                                "Hz"),
                               (["campbell", "wang_xia_2022", "--rpm", "0:10:3", "--plot",
                                 str(tmp_path)], 2, "is a directory")):
        code, out, err = _process(argv)
        assert code == want and "Traceback" not in err, (argv, code, err[-800:])
        assert needle in (out if want == 0 else err)


@pytest.mark.parametrize("argv, item", [
    (["modes", "table7_blade_hinged", "--blades", "flexible", "--elements", "1000000000"],
     "#13 item 9: --elements has no upper bound (24 GB)"),
    (["campbell", "wang_xia_2022", "--rpm", "0:100:3", "--harmonics", "1000000000", "--solver",
      "tmm"], "#13 item 9: --harmonics has no upper bound"),
])
def test_unbounded_option_sizes(argv, item):
    """Sizes without a bound (another helper's part of #13): in a real process under a 3 GiB
    address space and 3 CPU s, the CLI must refuse with exit 2 (it is killed or runs out of
    memory today: an xfail naming the item)."""
    try:
        code, _, err = _process(argv, cpu=3, timeout=30)
    except subprocess.TimeoutExpired:
        pytest.xfail(f"{item}: over 30 s")
    if code != 2 or "Traceback" in err:
        pytest.xfail(f"{item}: exit {code}")
    assert "rotortrain: error:" in err
