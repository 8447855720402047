"""Nothing changes in the numbers (issue #12 item 6): every case recorded by
`tests/golden/record.py` (the public CLI JSON of `modes`, `sensitivity` and `campbell` over the
bundled models, both solvers, every rotor representation, rpm 0 / 458 / 565, rigid and flexible
blades; see its docstring) is re-run and compared with its golden.

What is held:
  - the exit code; for a refusal, the exact message;
  - the JSON structure: the same keys in every object (a key added or removed fails), the same
    list lengths, hence the same mode count, and the same order: modes are compared index by
    index, so a reordering (or a swap of two modes) fails;
  - every string, bool and int exactly (mode index, rigid_body, certificate_ok,
    multiplicity, expected / found, counts at the bounds, dof, harmonics, names, methods);
  - every float to RTOL = 1e-12 relative; 1e-10 for the flexible-blade cases, damped models
    (no bundled model is damped) and first-order solves (`diagnostics.first_order`: the
    gyroscopic mbc representation in rotation: a non-symmetric first-order eigenproblem, the
    numerical class of the damped one). Measured on the goldens' own matrix: the two exact FEM
    formulations `--method mcs` and `--method rcs` agree within these rules on every
    second-order case (57 of 66), while on the first-order ones they differ by up to 1.9e-10
    relative in frequency (xv15_config1 mbc 565 rpm, mode 3; 4e-11 typically) and pick other
    bases for the cyclic pairs: a change of formulation in the first-order FEM path would
    trip this test and must be judged (and re-recorded) deliberately. An absolute floor
    applies only where the scale of the quantity says the golden is zero or round-off noise:
      * mode vectors are held normwise, |new - golden| <= RTOL * scale, per component, with
        scale = max|shape| of that mode (1 by the normalisation), |s| for `eigenvalue`
        = [Re s, Im s], 1 for `damping_ratio` (= -Re s / |s|), and the largest |torque| of
        the case for `shaft_torque` (a torque is k times a twist of the unit-normalised shape,
        so its round-off is eps times the stiffest shaft, in every mode: a mode that does not
        load a shaft carries ~1e-10 N m of noise there). An eigenvector is computed to a
        normwise accuracy, a backward error of ~eps |q|: a component 1e-6 of the largest
        carries an absolute round-off of eps * max|q| like every other, so holding it to 1e-12
        of itself (1e-18 of the vector) would fail any reordering of the arithmetic, while a
        change of more than 1e-12 of the vector's largest entry in any component still fails.
        Re s of an undamped mode is an exact 0 held to 1e-12 |s|. The shapes are compared
        exactly as stored, with their normalisation and sign: a flipped mode fails (its change
        is 2 max|shape|), and so does another basis of a repeated pair (mcs and rcs pick
        different bases for the mbc cyclic pairs: that is NOT accepted here).
      * every other float is held to RTOL * |golden| relative; only where |golden| <=
        RTOL * (the largest |value| of the same field in the same case: the same key over all
        modes, rpm points, roots; e.g. one parameter's sensitivity over all modes, all
        frequencies of a Campbell curve set) is the golden taken as zero or round-off noise
        and held to that absolute floor. A value above the floor is held relatively, so the
        floor hides nothing larger than a part in 1e12 of its own field.
      * residuals (`max_relative_residual`, the cyclic-pair `relative_residual`) are backward
        errors of round-off size: new <= max(10 x golden, 10 eps), not an equality.

Excluded keys (not results, and issue #12's refactor is meant to change them):
  - `function_evaluations`, `evaluations_per_root`, `certificate_evaluations` and each root's
    `evaluations`: search cost (issue #12 wants fewer evaluations per root);
  - each TMM root's `method` ('brent' / 'count-bisection'), `bracket_hz` and `lam_bracket`,
    and the counts `brackets`, `bisection_roots`, `poles_rejected`: the state and path of the
    root search (which brackets the scan formed and how each root was polished), not the
    root; the roots themselves (`frequency_hz`, `multiplicity`, `certificate_hz`,
    `expected`, `found`, `cancelled_roots`, `certificate_ok`) are held.
Added keys: `certificate` and `approaches` at the root of a `campbell` case (the certified
Campbell diagram of issue 15, the CLI default since; recorded before it) are dropped from the
new JSON when the golden lacks them (CAMPBELL_ADDED_KEYS); any other added key, or these two in
another verb or deeper in the object, still fails.
Timing never appears in these JSON objects (nothing to exclude).

The goldens are a same-host contract: their last digits depend on the OpenBLAS kernel and the
CPU Numba compiles for (under OPENBLAS_CORETYPE=Prescott 135 of 369 cases differ: FEM values
by up to ~3e-10 relative, and some shapes of (near-)degenerate pairs flip sign or take another
basis of the pair). A case
whose golden was recorded on another host fingerprint (`record.host()`) is skipped, with the
reason; re-record on the host that checks the refactor, before it.

`ROTORTRAIN_GOLDEN_DIR=DIR` compares against the goldens in DIR instead (e.g. a perturbed
scratch copy, to see the test fail).

Cost: 384 cases re-run (the first recording's 369 and xv15_config1_interconnect's 15, about 6 s
of them); see the report / commit for the measured warm time.
Re-record (`.venv/bin/python tests/golden/record.py`) only when a change of numbers is
intended, and say so in the commit.
"""
import copy
import functools
import importlib.util
import json
import math
import os
import pathlib
import re

import pytest

HERE = pathlib.Path(__file__).resolve().parent / "golden"
GOLDEN = pathlib.Path(os.environ.get("ROTORTRAIN_GOLDEN_DIR", HERE))   # a scratch copy to try
EPS = 2.220446049250313e-16
RTOL = 1e-12
RTOL_LOOSE = 1e-10                 # flexible blades, damped models, first-order solves
RESIDUAL_KEYS = {"max_relative_residual", "relative_residual"}
EXCLUDED_KEYS = {"function_evaluations", "evaluations_per_root", "certificate_evaluations",
                 "evaluations", "bracket_hz", "lam_bracket", "brackets",
                 "bisection_roots", "poles_rejected"}


# keys the certified Campbell diagram (issue 15 item 2, the CLI default since) adds at the top
# level of a campbell case's JSON; the goldens were recorded without them. Only these two,
# only in campbell cases, only at the root: every recorded key is still held.
CAMPBELL_ADDED_KEYS = ("certificate", "approaches")


def without_added_keys(argv, golden: dict, new: dict) -> dict:
    """``new`` less the CAMPBELL_ADDED_KEYS the golden of a campbell case does not have."""
    if argv[0] != "campbell":
        return new
    return {k: v for k, v in new.items() if k in golden or k not in CAMPBELL_ADDED_KEYS}


def _recorder():
    spec = importlib.util.spec_from_file_location("golden_record", HERE / "record.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_RECORDED_HOSTS = []        # the host fingerprint of every golden file read


def _golden_cases():
    out = []
    for path in sorted(GOLDEN.glob("*.json")):
        doc = json.loads(path.read_text())
        _RECORDED_HOSTS.append(doc.get("host") or {})
        for case in doc["cases"]:
            out.append(pytest.param(dict(case, host=doc.get("host")), id=" ".join(case["argv"])))
    return out


_HOST = None


def _excluded(path, key) -> bool:
    """A search-cost key; a root's `method` only inside diagnostics.roots[] (the top-level
    diagnostics `method` names the algorithm and is held)."""
    if key in EXCLUDED_KEYS:
        return True
    return key == "method" and len(path) >= 2 and path[-2] == "roots"


def _leaves(obj, path=()):
    """(path, value) of every number, with list indices kept; structure is checked apart."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            if not _excluded(path, k):
                yield from _leaves(v, path + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _leaves(v, path + (i,))
    elif isinstance(obj, float) or (isinstance(obj, int) and not isinstance(obj, bool)):
        yield path, obj


def _structure(golden, new, path, problems):
    """Same keys, lengths, types; strings, bools, ints and None equal exactly."""
    where = "/".join(map(str, path)) or "<root>"
    if isinstance(golden, dict):
        if not isinstance(new, dict):
            problems.append(f"{where}: object became {type(new).__name__}")
            return
        gk = {k for k in golden if not _excluded(path, k)}
        nk = {k for k in new if not _excluded(path, k)}
        if gk != nk:
            problems.append(f"{where}: keys removed {sorted(gk - nk)}, added {sorted(nk - gk)}")
        for k in sorted(gk & nk):
            _structure(golden[k], new[k], path + (k,), problems)
    elif isinstance(golden, list):
        if not isinstance(new, list) or len(new) != len(golden):
            problems.append(f"{where}: list of {len(golden)} became "
                            f"{len(new) if isinstance(new, list) else type(new).__name__}")
            return
        for i, (g, n) in enumerate(zip(golden, new)):
            _structure(g, n, path + (i,), problems)
    elif isinstance(golden, float):
        if not isinstance(new, (float, int)) or isinstance(new, bool):
            problems.append(f"{where}: number {golden!r} became {new!r}")
    elif type(golden) is not type(new) or golden != new:      # str, bool, int, None
        problems.append(f"{where}: {golden!r} became {new!r}")


def _column(path):
    return tuple("*" if isinstance(p, int) else p for p in path)


def _normwise_group(path):
    """The scale group of a number held normwise (see the module docstring), or None."""
    for i, p in enumerate(path):
        if p in ("shape", "eigenvalue"):
            return path[:i + 1]                    # this mode's vector
        if p == "shaft_torque":
            return ("shaft_torque",) + _column(path[:i])    # every torque of the case
    if "damping_ratio" in path:
        return "damping_ratio"                     # natural scale 1
    return None


def compare(golden: dict, new: dict, rtol: float) -> list[str]:
    """Every difference of `new` from `golden` beyond the rules of the module docstring."""
    problems: list[str] = []
    _structure(golden, new, (), problems)
    gl = dict(_leaves(golden))
    nl = dict(_leaves(new))
    vec_scale: dict = {"damping_ratio": 1.0}
    col_scale: dict = {}
    for path, g in gl.items():
        v = _normwise_group(path)
        if v is not None:
            vec_scale[v] = max(vec_scale.get(v, 0.0), abs(g))
        c = _column(path)
        col_scale[c] = max(col_scale.get(c, 0.0), abs(g))
    for path, g in gl.items():
        if path not in nl or not isinstance(g, float):
            continue                       # missing: reported by _structure; ints: exact
        a = float(nl[path])
        where = "/".join(map(str, path))
        if not math.isfinite(a):
            problems.append(f"{where}: {g!r} became {a!r}")
            continue
        if path[-1] in RESIDUAL_KEYS:
            if a > max(10 * g, 10 * EPS):
                problems.append(f"{where}: residual {g!r} became {a!r} (> 10x)")
            continue
        v = _normwise_group(path)
        if v is not None:
            tol = rtol * vec_scale[v]
        else:
            floor = rtol * col_scale[_column(path)]
            tol = floor if abs(g) <= floor else rtol * abs(g)
        if abs(a - g) > tol:
            rel = abs(a - g) / abs(g) if g else math.inf
            problems.append(f"{where}: {g!r} became {a!r} (|diff| {abs(a - g):.3g}, "
                            f"relative {rel:.3g}, allowed {tol:.3g})")
    return problems


def case_rtol(case) -> float:
    """1e-10 for flexible blades, damped models and first-order (gyroscopic) solves, else
    1e-12."""
    if "flexible" in case["argv"]:
        return RTOL_LOOSE
    if case["exit"] == 0 and case["json"].get("diagnostics", {}).get("first_order"):
        return RTOL_LOOSE
    return RTOL_LOOSE if _damped(case["argv"][1]) else RTOL


@functools.lru_cache(maxsize=None)
def _damped(name) -> bool:
    """Whether bundled model ``name`` is damped (parsed once per model, not per case)."""
    from rotortrain.models import load_bundled

    return load_bundled(name).damped


_RECORDER = None


@pytest.fixture(scope="module", autouse=True)
def recorded_blas_threads():
    """The BLAS thread count the goldens were recorded with (tests/conftest.py puts the rest
    of the suite on one thread; another count moves 42 cases by 1e-12..1e-10)."""
    from conftest import blas_threads

    counts = {n for host in _RECORDED_HOSTS for n in host.get("openblas_threads", [])}
    if len(counts) != 1:          # no goldens or mixed recordings: leave the threads alone
        yield
        return
    with blas_threads(counts.pop()):
        yield


@pytest.mark.parametrize("case", _golden_cases())
def test_golden(case):
    global _RECORDER
    if _RECORDER is None:
        _RECORDER = _recorder()
    global _HOST
    if _HOST is None:
        import rotortrain.fem  # noqa: F401  (load the BLAS libraries the fingerprint reads)

        _HOST = _RECORDER.host()
    if case["host"] != _HOST:
        pytest.skip(f"goldens recorded on {case['host']}, this host is {_HOST}: "
                    "re-record with tests/golden/record.py here before a refactor")
    new = _RECORDER.run(case["argv"])
    assert new["exit"] == case["exit"], (case["exit"], new.get("error"))
    if case["exit"] != 0:
        assert new["error"] == case["error"]
        return
    problems = compare(case["json"], without_added_keys(case["argv"], case["json"],
                                                         new["json"]), case_rtol(case))
    assert not problems, "\n".join(problems[:20]) + (
        f"\n... {len(problems)} differences" if len(problems) > 20 else "")


def test_golden_cover_the_matrix():
    """The goldens hold every case the recorder's matrix lists (none lost or stale), and
    every bundled model."""
    from rotortrain.models import bundled_names

    recorded = {tuple(c.values[0]["argv"]) for c in _golden_cases()}
    wanted = {tuple(a) for argvs in _recorder().cases().values() for a in argvs}
    assert recorded == wanted
    assert {a[1] for a in wanted if a[0] == "modes"} == set(bundled_names())
    assert {a[1] for a in wanted if a[0] == "sensitivity"} == set(bundled_names())
    assert re.search("0:600:13", " ".join(" ".join(a) for a in wanted if a[0] == "campbell"))


def _a_case(argv):
    for p in _golden_cases():
        if p.values[0]["argv"] == argv:
            return p.values[0]
    raise KeyError(argv)


def test_compare_catches_changes():
    """The comparison itself (no solver run): identity passes; a frequency moved by 1e-9
    relative, a swap of two modes, a shape sign flip, a 2e-12 change of a shape's largest
    entry, a changed rigid flag and a removed key all fail."""
    golden = _a_case(["modes", "xv15_config2", "--solver", "tmm", "--rpm", "565",
                      "--rotor", "collective"])["json"]
    assert compare(golden, copy.deepcopy(golden), RTOL) == []
    changes = []
    new = copy.deepcopy(golden)
    new["modes"][3]["frequency_hz"] *= 1 + 1e-9
    changes.append(new)
    new = copy.deepcopy(golden)
    new["modes"][2], new["modes"][3] = new["modes"][3], new["modes"][2]
    changes.append(new)
    new = copy.deepcopy(golden)
    new["modes"][4]["shape"] = {k: -v for k, v in new["modes"][4]["shape"].items()}
    changes.append(new)
    new = copy.deepcopy(golden)
    shape = new["modes"][5]["shape"]
    big = max(shape, key=lambda k: abs(shape[k]))
    shape[big] *= 1 + 2e-12
    changes.append(new)
    new = copy.deepcopy(golden)
    new["modes"][0]["rigid_body"] = False
    changes.append(new)
    new = copy.deepcopy(golden)
    del new["diagnostics"]["certificate_ok"]
    changes.append(new)
    for new in changes:
        assert compare(golden, new, RTOL)
    new = copy.deepcopy(golden)                  # search cost may change
    new["diagnostics"]["function_evaluations"] += 50
    new["diagnostics"]["roots"][0]["bracket_hz"] = [0.0, 1.0]
    assert compare(golden, new, RTOL) == []


def test_only_the_certificate_keys_are_ignored():
    """The two keys of the certified Campbell diagram are dropped in campbell cases only;
    another added key there, or the same keys in a modes case, still fail (no solver run)."""
    golden = _a_case(["campbell", "xv15_config1", "--solver", "tmm", "--rpm", "0:600:13"])
    argv, doc = golden["argv"], golden["json"]
    added = dict(copy.deepcopy(doc), certificate={"agree": True}, approaches=[])
    assert compare(doc, without_added_keys(argv, doc, added), RTOL) == []
    other = dict(copy.deepcopy(doc), certified=True)
    assert compare(doc, without_added_keys(argv, doc, other), RTOL)
    deeper = copy.deepcopy(doc)
    deeper["modes"][0]["certificate"] = {}
    assert compare(doc, without_added_keys(argv, doc, deeper), RTOL)
    modes = _a_case(["modes", "xv15_config2", "--solver", "tmm", "--rpm", "565",
                     "--rotor", "collective"])
    mdoc = modes["json"]
    madded = dict(copy.deepcopy(mdoc), certificate={})
    assert compare(mdoc, without_added_keys(modes["argv"], mdoc, madded), RTOL)
