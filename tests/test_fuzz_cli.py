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
import io
import json
import random
import re
import resource
import signal
import subprocess
import sys
import time
import traceback
import warnings

import numpy as np
import pytest

from rotortrain.cli import main

from fuzz_models import LOOSE, MODELS, TEXTS, mutate

SEED = 20261213
N_MODEL_CASES = 300
N_OPTION_CASES = 150
TIME_GUARD_S = 30.0            # a warm case takes < 1 s; a hang or runaway loop is stopped
MEMORY_GUARD_KB = 1 << 20      # growth of the peak resident size during one case (1 GiB)
AGREE = 1e-8                   # FEM vs TMM frequencies, undamped rigid blades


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
        tol = tol + _mesh_error(path, t) * np.abs(t)
        bad = np.flatnonzero(np.abs(f - t) > tol)
        if bad.size:
            k = bad[0]
            return (f"FEM {float(f[k])!r} Hz vs TMM {float(t[k])!r} Hz (mode {k + 1}, relative "
                    f"{abs(f[k] - t[k]) / max(abs(t[k]), 1e-300):.2g})", "both")
    return None, None


def _mesh_error(path, f_hz):
    """Per mode, twice the FEM's lumped-mass mesh error bound for shafts with inertia (0 for
    massless shafts): the FEM meshes each such shaft into N = DEFAULT_SHAFT_ELEMENTS elements,
    relative error beta^2 / (24 N^2) for wavenumber beta = omega sqrt(J / k) (fem/distributed.py),
    taken at the worst shaft; the TMM is exact, so this is the right reference gap."""
    import rotortrain
    from rotortrain.fem.distributed import DEFAULT_SHAFT_ELEMENTS as N

    ratios = [s.inertia / s.stiffness for s in rotortrain.load(path).shafts if s.inertia > 0]
    if not ratios:
        return 0.0
    beta2 = (2 * np.pi * np.abs(f_hz)) ** 2 * max(ratios)
    return 2.0 * beta2 / (24.0 * N * N)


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


def _write_model(text, tmp_path) -> str:
    """The mutated model file (text or bytes) as tmp_path / m.toml; its path."""
    path = tmp_path / "m.toml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return str(path)


@pytest.mark.parametrize("text, expect, meta", _model_cases())
def test_mutated_model(text, expect, meta, tmp_path, warm):
    path = _write_model(text, tmp_path)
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


# ---------------------------------------------------------------- issue 15's verbs
# response, orders and transient: hostile options on two bundled models (their own seed, so
# the cases above do not move), and the verbs on a share of the mutated models, FEM vs TMM.
N_RESPONSE_OPTION_CASES = 40
EVERY_NTH_MODEL = 6            # one mutated model in 6 also runs a response/orders/transient
AGREE_RESPONSE = 1e-6          # FEM vs TMM, relative to each curve's largest magnitude
EXCITES = ["", "=", "d1=", "d1=abc", "d1=nan", "d1=inf", "d1=1e400", "nope", "s1", "g1",
           "r9.lag", "d1.lag", "x" * 300, "d1=1e308"]
MEASURES = ["", ",", "d1,,", "d1,d1", "nope", "g1", "x" * 300, "d1," * 300]
ORDERS = ["d1", "d1:", "d1:0", "d1:-1", "d1:nan", "d1:inf", "d1:x", "nope:1", "s1:1",
          "d1:1=abc", "d1:1=nan", ":1", "d1:1e400"]
TORQUES = ["", "d1", "d1=", "d1=abc", "d1=nan", "d1=1@-1", "d1=1@nan", "d1=1@0/-1",
           "d1=1@0/0", "d1=1@0/nan", "nope=1", "s1=1", "d1=1@1e400", "d1=inf"]
STEADIES = ["", ",", "d1", "d1=x", "d1=nan", "nope=1", "s1=1", "d1=1,,"]
CSVS = ["/", ".", "", "a/", "/dev/null/x.csv"]          # all refused
NEW_VERBS = {  # verb: (base argv after the model, {option: values})
    "response": (["--excite", "d1", "--measure", "d2,s1", "--freq", "1:50:3", "--json"],
                 {"--excite": EXCITES, "--measure": MEASURES, "--freq": GRIDS,
                  "--rpm": FLOATS, "--modal-damping": FLOATS, "--solver": ["fem", "tmm", "x"],
                  "--rotor": ["mbc", "blades", "x"], "--blades": ["flexible", "x"],
                  "--plot": PLOTS, "--csv": CSVS, "--steps": INTS[:5],
                  "--elements": INTS[:5]}),
    "orders": (["--excite", "d1:1", "--measure", "s1", "--rpm", "100:600:3", "--json"],
               {"--excite": ORDERS, "--measure": MEASURES, "--rpm": GRIDS,
                "--modal-damping": FLOATS, "--solver": ["fem", "tmm", "x"],
                "--workers": ["0", "-1", "x", "1e3"], "--plot": PLOTS, "--csv": CSVS}),
    "transient": (["--torque", "d1=1@0.01", "--time", "0:0.1:400", "--measure", "d2,s1",
                   "--json"],
                  {"--torque": TORQUES, "--measure": MEASURES, "--steady": STEADIES,
                   "--time": GRIDS + ["0:1e9:3", "0:0.1:2", "0:1e-12:3"], "--fmax": FLOATS,
                   "--rpm": FLOATS, "--solver": ["fem", "tmm", "x"], "--plot": PLOTS,
                   "--csv": CSVS}),
}
# words an error may use for the option it is about (the API's own words)
OPTION_WORDS = {"--excite": ("excite", "excitation", "measure"),
                "--torque": ("torque", "excitation"), "--steady": ("steady", "excitation"),
                "--measure": ("measure",), "--modal-damping": ("modal damping", "modal-damping")}


def _response_option_cases():
    rng = random.Random(SEED + 3)
    cases = []
    for k in range(N_RESPONSE_OPTION_CASES):
        verb = rng.choice(sorted(NEW_VERBS))
        base, options = NEW_VERBS[verb]
        opt = rng.choice(sorted(options))
        value = rng.choice(options[opt])
        argv = [verb, "wang_xia_2022", *base, opt, value]
        cases.append(pytest.param(argv, opt, id=f"{k:03d}-{verb} {opt} {value!r:.12}"))
    return cases


def _names_option(last, option):
    return any(w in last for w in OPTION_WORDS.get(option, (option.lstrip("-"),)))


@pytest.mark.parametrize("argv, option", _response_option_cases())
def test_hostile_option_new_verbs(argv, option, tmp_path, warm, monkeypatch):
    """Exit 0 with a result or exit 2 with one line naming the option (or what the value
    names); every PLOTS / CSVS value is refused; nothing is written for a refused case."""
    monkeypatch.chdir(tmp_path)
    code, out, err, tb, noisy, secs, grew = run_cli(argv)
    last = err.strip().splitlines()[-1] if err.strip() else ""
    assert tb is None, tb
    assert secs < TIME_GUARD_S and grew < MEMORY_GUARD_KB, (secs, grew)
    assert not noisy, noisy[0]
    assert code in (0, 2), (code, err[-500:])
    if code == 0:
        doc = json.loads(out)
        assert doc["response"] and all(np.isfinite(np.array(v["values"], dtype=float)).all()
                                       or doc.get("diagnostics") for v in
                                       doc["response"].values())
    else:
        assert "Traceback" not in err and re.match(r"rotortrain( \w+)?: error: ", last), err
        assert _names_option(last, option), f"error does not name {option}: {last}"
    if option in ("--plot", "--csv"):
        assert code == 2 and not any(tmp_path.iterdir()), last


def _new_verb_argv(rng, verb, model, path, solver):
    """argv of one of issue 15's verbs on a (mutated, valid) model: a unit load on a free
    disk (or a rotor's lag couple), a disk angle and a shaft torque measured."""
    free = [d.id for d in model.disks if not d.grounded] or [model.disks[0].id]
    load = rng.choice(free + [f"{r.id}.lag" for r in model.rotors])
    measure = ",".join(dict.fromkeys([free[-1]] + [s.id for s in model.shafts[:1]]))
    if verb == "response":
        return ["response", path, "--excite", load, "--measure", measure, "--freq",
                "0.7:40:4", "--solver", solver, "--json"]
    if verb == "orders":
        return ["orders", path, "--excite", f"{load}:2", "--measure", measure, "--rpm",
                "120:600:3", "--no-critical", "--solver", solver, "--json"]
    return ["transient", path, "--torque", f"{free[0]}=1@0.01", "--time", "0:0.05:200",
            "--fmax", "500", "--measure", measure, "--solver", solver, "--json"]


def _values(out):
    doc = json.loads(out)
    return {k: np.array(v["values"], dtype=float) for k, v in doc["response"].items()}


@pytest.mark.parametrize("text, expect, meta", _model_cases()[::EVERY_NTH_MODEL])
def test_mutated_model_new_verbs(text, expect, meta, tmp_path, warm):
    """A valid mutated model through response / orders / transient with both back-ends: each
    answers or refuses cleanly (exit 2, one line); when both answer, they agree to
    AGREE_RESPONSE of each curve's largest magnitude (plus the FEM's shaft-mesh error)."""
    import rotortrain

    path = _write_model(text, tmp_path)
    if run_cli(["validate", path])[0] != 0:
        return
    model = rotortrain.load(path)
    verb = random.Random(f"{SEED}-{text[:200]!r}").choice(["response", "orders", "transient"])
    res, problem, solver = {}, None, None
    for solver in ("fem", "tmm"):
        argv = _new_verb_argv(random.Random(SEED + 5), verb, model, path, solver)
        code, out, problem = outcome(argv, expect=None)
        if problem:
            break
        if code == 0:
            res[solver] = _values(out)
    if problem is None and len(res) == 2:
        solver = "both"
        gap = AGREE_RESPONSE + _mesh_error(path, np.array([40.0 * 2]))
        for k, a in res["fem"].items():
            b = res["tmm"][k]
            ok = np.isfinite(a) & np.isfinite(b)
            if not np.array_equal(np.isfinite(a), np.isfinite(b)):
                problem = f"{verb} {k}: FEM and TMM flag different points"
            elif ok.any():
                scale = np.abs(a[ok]).max()
                diff = np.abs(a[ok] - b[ok]).max()
                if diff > gap * scale + 1e-300:
                    problem = (f"{verb} {k}: FEM vs TMM differ by {diff / max(scale, 1e-300):.2g}"
                               f" of the peak (FEM {a[ok][:2]}, TMM {b[ok][:2]})")
    if problem:
        reason = _known_new_verbs(meta, problem) or _known(meta, problem, solver)
        if reason:
            pytest.xfail(f"{reason}: {problem[:300]}")
        pytest.fail(f"{verb}: {problem}")


def _known_new_verbs(meta, problem):
    """A known gap found in issue 15's review (reported to the lead, not fixed here): on a free
    model far below its first elastic mode, shaft torques lose digits in BOTH back-ends (the
    angles are the rigid-body motion ~ F / (J omega^2), the twist ~ (f / f1)^2 smaller; against
    mpmath on xv15_config2: 1e-9 at f = 1e-3 f1, 1e-4 at 1e-5 f1). Seen here on the scaled
    models (inertia x 1e-3, stiffness x 1e9: modes x 1e6, the grid at ~1e-6 f1)."""
    if meta.get("scale") and "FEM vs TMM differ" in problem and ("orders K" in problem
                                                                or "response K" in problem):
        return "issue 15 review: shaft torques lose digits far below the first mode (free model)"
    return None


@pytest.mark.parametrize("verb", [["modes", "wang_xia_2022"],
                                  ["response", "wang_xia_2022", "--excite", "d1", "--measure",
                                   "s1", "--freq", "1:2:2"],
                                  ["orders", "wang_xia_2022", "--excite", "d1:1", "--measure",
                                   "s1", "--rpm", "100:200:2", "--no-critical"],
                                  ["transient", "wang_xia_2022", "--torque", "d1=1",
                                   "--measure", "s1", "--time", "0:0.1:400"]])
def test_csv_paths_refused_before_any_analysis(verb, tmp_path, monkeypatch):
    """--csv to a directory, a missing folder or an empty name: exit 2, one line naming
    --csv, no result printed (a directory gave a traceback after the result, issue 15)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d").mkdir()
    for path, needle in (("d", "is a directory"), ("a/", "is a directory"),
                         ("none/x.csv", "does not exist"), ("", "needs a file name")):
        code, out, err, tb, *_ = run_cli([*verb, "--csv", path])
        assert tb is None and code == 2 and out == "", (path, tb, out[:200])
        assert err.strip().startswith("rotortrain: error: --csv") and needle in err, err
