"""The back-end contract (issue #12 item 3): ``rotortrain.backends`` is the one place the
solver names are listed and every caller goes through it; an option the chosen back-end
does not use is an error naming the option and the back-end (API: RotortrainError; CLI:
exit 2, one line, no traceback); every caller accepts both back-ends and gets the same
numbers from each; rpm is converted to rad/s by one function."""
import io
import math
import pathlib
import tokenize

import numpy as np
import pytest

import rotortrain
from rotortrain import backends
from rotortrain.backends import BACKENDS, SOLVERS
from rotortrain.cli import main
from rotortrain.common import RotortrainError, with_parameters
from rotortrain.common.blade import harmonic_hz, rad_s_to_rpm, rpm_to_rad_s

ROOT = pathlib.Path(__file__).resolve().parents[1]
# module names, not solver choices (rotortrain.fem / rotortrain.tmm attributes), and the
# TMM's own root-search diagnostics (``rotortrain roots``: tmm.modes + tmm.poles)
NAME_EXEMPT = {"backends.py", "__init__.py", "roots.py"}


def _code_tokens(path):
    """(type, string, line) of every token of a module except comments."""
    with open(path, "rb") as fh:
        return [(t.type, t.string, t.start[0]) for t in tokenize.tokenize(fh.readline)
                if t.type != tokenize.COMMENT]


def _docstring_lines(path):
    import ast

    tree = ast.parse(path.read_text())
    lines = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                and isinstance(getattr(body[0], "value", None), ast.Constant) \
                and isinstance(body[0].value.value, str):
            lines.update(range(body[0].lineno, body[0].end_lineno + 1))
    return lines


def test_solver_names_are_listed_in_the_registry_only():
    assert SOLVERS == ("fem", "tmm") and tuple(BACKENDS) == SOLVERS
    offenders = []
    for path in sorted((ROOT / "rotortrain").glob("*.py")):
        if path.name in NAME_EXEMPT:
            continue
        for kind, text, line in _code_tokens(path):
            if kind == tokenize.STRING and text.strip("\"'") in SOLVERS:
                offenders.append(f"{path.name}:{line}: {text}")
    assert not offenders, offenders


def test_callers_do_not_call_the_back_end_entry_points_directly():
    """The contract functions (modes, frequencies, sensitivity, flexible_frequencies) are
    called through the registry only; back-end internals (fem.beam, tmm.poles) are free."""
    contract = {"modes", "frequencies", "sensitivity", "flexible_frequencies"}
    offenders = []
    for path in sorted((ROOT / "rotortrain").glob("*.py")):
        if path.name in {"backends.py", "roots.py"}:
            continue
        toks = [t for t in _code_tokens(path) if t[0] not in (tokenize.NL, tokenize.NEWLINE)]
        for i in range(len(toks) - 5):
            a, dot1, b, dot2, c, paren = (t[1] for t in toks[i:i + 6])
            if (a, dot1, dot2, paren) == ("rotortrain", ".", ".", "(") and b in SOLVERS \
                    and c in contract:
                offenders.append(f"{path.name}:{toks[i][2]}")
        text = path.read_text()
        for solver in SOLVERS:
            for name in contract:
                if f"from rotortrain.{solver} import {name}" in text:
                    offenders.append(f"{path.name}: imports {solver}.{name}")
    assert not offenders, offenders


def test_no_inline_speed_conversion():
    """rpm -> rad/s (and back, and the n/rev line) only in common/blade.py."""
    import re

    pattern = re.compile(r"pi\s*/\s*30\b|/\s*60(\.0*)?\b|30(\.0*)?\s*/\s*(np\.|math\.)?pi")
    offenders = []
    for folder in ("rotortrain", "common"):
        for path in sorted((ROOT / folder).glob("*.py")):
            if path.name == "blade.py" and folder == "common":
                continue
            docs = _docstring_lines(path)
            lines = {}
            for kind, text, line in _code_tokens(path):
                if kind != tokenize.STRING and line not in docs:
                    lines.setdefault(line, []).append(text)
            for line, parts in lines.items():
                if pattern.search(" ".join(parts)):
                    offenders.append(f"{folder}/{path.name}:{line}")
    assert not offenders, offenders


def test_speed_conversions():
    assert rpm_to_rad_s(60.0) == pytest.approx(2.0 * math.pi, rel=1e-15)   # 1 rev/s
    assert rpm_to_rad_s(565.0) == pytest.approx(565.0 * math.pi / 30.0, rel=1e-15)
    assert rad_s_to_rpm(rpm_to_rad_s(458.0)) == pytest.approx(458.0, rel=1e-15)
    assert harmonic_hz(600.0, 3) == 30.0
    assert np.array_equal(harmonic_hz(np.array([0.0, 120.0]), 2), [0.0, 4.0])


# -- unused options: API --------------------------------------------------------------
def _foreign(backend, function):
    """{option: value} of every option some back-end takes and ``backend`` does not."""
    values = {"method": "rcs", "elements": 8, "steps": 8, "threads": 1, "shaft_elements": 8}
    theirs = {o for b in BACKENDS.values() for o in b.options[function]}
    return {o: values[o] for o in sorted(theirs - set(backend.options[function]))}


CASES = [(name, fn) for name in SOLVERS for fn in ("modes", "sensitivity", "flexible")]


@pytest.mark.parametrize("name, function", CASES)
def test_unused_option_is_an_error_naming_option_and_back_end(name, function):
    backend = BACKENDS[name]
    foreign = _foreign(backend, function)
    assert foreign or function == "sensitivity"       # fem has elements, tmm steps
    model = rotortrain.load("table7_blade_hinged")
    call = {"modes": lambda **o: backend.modes(model, blades="flexible", count=3, **o),
            "sensitivity": lambda **o: backend.sensitivity(model, blades="flexible", count=3,
                                                           **o),
            "flexible": lambda **o: backend.flexible_frequencies(model, [0.0, 100.0], 3, **o)
            }[function]
    for option, value in foreign.items():
        with pytest.raises(RotortrainError) as err:
            call(**{option: value})
        assert f"'{option}'" in str(err.value) and f"the {name} back-end" in str(err.value)
    with pytest.raises(RotortrainError, match="'elemnts' is not an option of any back-end"):
        call(elemnts=8)


def test_each_back_end_takes_its_own_options():
    assert BACKENDS["fem"].options["modes"] == ("method", "elements", "shaft_elements")
    assert BACKENDS["tmm"].options["modes"] == ("steps",)
    model = rotortrain.load("wang_xia_2022")
    for name in SOLVERS:                                 # None counts as not given
        assert len(BACKENDS[name].modes(model, count=3, method=None, elements=None,
                                        steps=None)) == 3
    with pytest.raises(RotortrainError, match="'elements' applies to flexible blades only"):
        BACKENDS["fem"].modes(model, elements=8)
    with pytest.raises(RotortrainError, match="'steps' applies to flexible blades only"):
        BACKENDS["tmm"].sensitivity(model, steps=8)
    with pytest.raises(RotortrainError, match="solver must be one of fem, tmm"):
        backends.get("ansys")


@pytest.mark.parametrize("argv", [
    ["modes", "wang_xia_2022", "--solver", "tmm", "--method", "rcs"],
    ["modes", "wang_xia_2022", "--solver", "tmm", "--method", "mcs"],
    ["modes", "table7_blade_hinged", "--blades", "flexible", "--solver", "fem", "--steps", "8"],
    ["modes", "table7_blade_hinged", "--blades", "flexible", "--solver", "tmm",
     "--elements", "8"],
    ["sensitivity", "table7_blade_hinged", "--blades", "flexible", "--solver", "fem",
     "--steps", "8"],
    ["sensitivity", "table7_blade_hinged", "--blades", "flexible", "--solver", "tmm",
     "--elements", "8"],
])
def test_cli_unused_option_exits_2_with_one_line(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    flag = next(a for a in argv if a in ("--method", "--steps", "--elements"))
    solver = argv[argv.index("--solver") + 1]
    assert code == 2 and out == ""
    assert err == (f"rotortrain: error: {flag} is not used by the {solver} back-end "
                   f"(--solver {solver}); it is an option of "
                   f"{'fem' if solver == 'tmm' else 'tmm'}\n")


def test_cli_resolution_option_needs_flexible_blades(capsys):
    assert main(["modes", "wang_xia_2022", "--elements", "8"]) == 2
    assert capsys.readouterr().err == ("rotortrain: error: --elements applies to flexible "
                                       "blades only (add --blades flexible)\n")


# -- the contract's hooks and units -----------------------------------------------------
def test_frequencies_are_hz_in_both_and_match_modes():
    model = rotortrain.load("wang_xia_2022")
    ref = BACKENDS["fem"].modes(model).frequencies_hz
    for name in SOLVERS:
        b = BACKENDS[name]
        np.testing.assert_allclose(b.frequencies(model), ref, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(b.modes(model).frequencies_hz, ref, rtol=1e-10, atol=1e-12)
    # tmm.natural_frequencies is rad/s (documented; not the registry's hook)
    np.testing.assert_allclose(rotortrain.tmm.natural_frequencies(model) / (2 * math.pi), ref,
                               rtol=1e-10, atol=1e-12)


def test_backends_pickle_by_name():
    import pickle

    for name in SOLVERS:
        assert pickle.loads(pickle.dumps(BACKENDS[name])) is BACKENDS[name]


# -- every caller, both back-ends ----------------------------------------------------------
def test_sweep_stores_the_result_arrays_for_both_back_ends():
    from rotortrain.sweep import sweep

    model = rotortrain.load("leadlag_validation")
    grid = np.array([0.0, 300.0, 565.0])
    out = {}
    for name in SOLVERS:
        sw = sweep(model, grid, solver=name)
        res = BACKENDS[name].modes(model, rpm=0.0)
        assert sw.solver == name and sw.coordinates == list(res.coordinates)
        assert np.array_equal(sw.eigenvalues[0], res.s)       # the arrays, as stored
        assert np.array_equal(sw.shapes[0], res.shapes.astype(complex))
        assert np.array_equal(sw.shaft_torque[0], res.shaft_torques.astype(complex))
        assert np.array_equal(sw.rigid, res.rigid_body)
        out[name] = sw
    np.testing.assert_allclose(out["tmm"].frequencies_hz, out["fem"].frequencies_hz,
                               rtol=1e-9, atol=1e-9)
    with pytest.raises(RotortrainError, match="'steps' is not used by the fem back-end"):
        sweep(model, grid, solver="fem", steps=8)


def test_identify_with_either_back_end():
    from rotortrain.identify import Measured, Unknown, identify

    model = rotortrain.load("wang_xia_2022")
    truth = with_parameters(model, {"s1.stiffness": 7.0e5})
    f = BACKENDS["fem"].modes(truth).frequencies_hz
    measured = [Measured(rpm=0.0, mode=k, frequency_hz=float(f[k])) for k in (1, 2)]
    unknowns = [Unknown("k1", ("s1.stiffness",), 5.0e5)]
    for kw in ({"solver": "fem"}, {"solver": "tmm"}, {"solve": rotortrain.tmm.modes}):
        fit = identify(model, measured, unknowns, **kw)
        assert fit.jacobian == "sensitivity"
        assert fit.values["k1"] == pytest.approx(7.0e5, rel=1e-8)
    with pytest.raises(RotortrainError, match="'method' is not used by the tmm back-end"):
        identify(model, measured, unknowns, solver="tmm", method="rcs")


def test_compare_mode_table_and_options_cover_both_back_ends():
    from rotortrain import compare, sensitivity_report, studies

    assert [label for label, _ in compare.solvers()] == ["FEM (MCS)", "FEM (RCS)", "TMM"]
    model = rotortrain.load("xv15_config2")
    tables = [studies.drive_train_modes(model, 565.0, count=4, solver=name) for name in SOLVERS]
    np.testing.assert_allclose([m.frequency_hz for m in tables[1].modes],
                               [m.frequency_hz for m in tables[0].modes], rtol=1e-9)
    assert tables[0].kinds == tables[1].kinds
    opts = sensitivity_report.solver_options(model, "flexible", count=3, elements=8, steps=9)
    assert set(opts) == set(SOLVERS) | {"compare"}
    assert opts["fem"]["elements"] == 8 and "steps" not in opts["fem"]
    assert opts["tmm"]["steps"] == 9 and "elements" not in opts["tmm"]


def test_fem_sensitivity_called_directly_refuses_the_tmm_steps():
    """fem.sensitivity keeps ``steps`` in its signature (shared with tmm.sensitivity) but a
    value is an error, as through the registry, not silently ignored."""
    model = rotortrain.load("wang_xia_2022")
    with pytest.raises(RotortrainError, match="'steps' is not used by the fem back-end"):
        rotortrain.fem.sensitivity(model, steps=8)


def test_tmm_sensitivity_called_directly_refuses_the_fem_elements():
    """tmm.sensitivity keeps ``elements`` in its signature (shared with fem.sensitivity) but a
    value is an error, not silently ignored."""
    model = rotortrain.load("wang_xia_2022")
    with pytest.raises(RotortrainError, match="'elements' is not used by the tmm back-end"):
        rotortrain.tmm.sensitivity(model, elements=16)
