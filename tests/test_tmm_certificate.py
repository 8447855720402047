"""A huge fmax means "every mode" in the TMM, and a failed certificate is never a result
(issue #13, TMM part).

Truth: the FEM (the other back-end) and the TMM's own all-modes solve. Before the fix,
`modes wang_xia_2022 --solver tmm --fmax 1e300` printed 2 of its 7 modes with exit 0 (the
count was taken at (2 pi 1e300)^2 = inf, certificate_ok False, residual 2.1e-7), and
`tmm.frequencies(model, fmax=1e300)` raised OverflowError. The refusal path is checked with
a forged failed certificate (no known model fails it any more). Cost: ~5 s warm.
"""
import importlib
import json
import sys

import numpy as np
import pytest

import rotortrain
from rotortrain import fem, tmm
from rotortrain.common import RotortrainError, from_dict, with_parameters
from rotortrain.tmm._diagnostics import certificate_failures, check_certificate

tmm_modes_module = importlib.import_module("rotortrain.tmm.modes")   # not tmm.modes()
HUGE = (1e5, 1e100, 1e154, 1e155, 1e300, 1.7e308)


def _damped_chain():
    disks = [{"id": f"d{i}", "inertia": j} for i, j in enumerate((1.0, 0.5, 2.0, 0.1))]
    shafts = [{"id": f"s{i}", "between": [f"d{i}", f"d{i + 1}"], "stiffness": k}
              for i, k in enumerate((3e4, 1e5, 2e3))]
    shafts[1]["damping"] = 20.0
    return from_dict({"schema": 1, "name": "damped4", "disk": disks, "shaft": shafts})


CASES = [("wang_xia_2022", {}), ("xv15_config1", {}),
         ("xv15_config1", {"rotor": "mbc", "rpm": 565.0}),
         ("xv15_config2", {"rotor": "blades", "rpm": 458.0})]


@pytest.mark.parametrize("name,kw", CASES)
def test_huge_fmax_is_every_mode(name, kw):
    model = rotortrain.load(name)
    every = tmm.modes(model, **kw)
    ref = fem.modes(model, **kw)
    assert len(every.s) == len(ref.s)
    for fmax in HUGE:
        got = tmm.modes(model, fmax=fmax, **kw)
        assert got.diagnostics["certificate_ok"], (name, fmax)
        assert len(got.s) == len(ref.s), (name, fmax)
        np.testing.assert_allclose(got.s.imag, ref.s.imag, rtol=1e-9, atol=1e-9)
        np.testing.assert_array_equal(got.s, every.s)   # the same solve as "all modes"
    sens = tmm.sensitivity(model, fmax=1e300, **kw)
    assert len(sens.s) == len(ref.s)
    if not kw:
        np.testing.assert_array_equal(tmm.natural_frequencies(model, fmax=1e300),
                                      tmm.natural_frequencies(model))


def test_huge_fmax_damped():
    model = _damped_chain()
    every = tmm.modes(model)
    ref = fem.modes(model)
    for fmax in (1e300, 1.7e308):
        got = tmm.modes(model, fmax=fmax)
        assert got.diagnostics["certificate_ok"]
        np.testing.assert_array_equal(got.s, every.s)
        np.testing.assert_allclose(np.sort_complex(got.s), np.sort_complex(ref.s), rtol=1e-9,
                                   atol=1e-9)


def test_fast_frequencies_huge_fmax_no_overflow():
    model = rotortrain.load("wang_xia_2022")
    ref = fem.frequencies(model)
    for fmax in HUGE:
        np.testing.assert_allclose(tmm.frequencies(model, fmax=fmax), ref, rtol=1e-9, atol=0)
    grid = tmm.frequencies_grid(model, "s1.stiffness", [1e6, 2e6], fmax=1e300)
    assert grid.shape == (2, len(ref)) and not np.any(np.isnan(grid))
    np.testing.assert_allclose(grid[0], tmm.frequencies(
        with_parameters(model, {"s1.stiffness": 1e6})), rtol=1e-12)
    # a cap inside the spectrum still cuts (the guess path is unchanged)
    cut = tmm.frequencies(model, fmax=50.0)
    np.testing.assert_allclose(cut, ref[ref <= 50.0], rtol=1e-9, atol=0)


def test_cli_huge_fmax_lists_every_mode(capsys):
    from rotortrain.cli import main

    # in this process (the CLI's real-process exits are tests/test_validation_cli.py's)
    assert main(["modes", "wang_xia_2022", "--solver", "tmm", "--fmax", "1e300",
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["modes"]) == 7 and data["diagnostics"]["certificate_ok"]
    hz = [m["frequency_hz"] for m in data["modes"]]
    np.testing.assert_allclose(hz, fem.frequencies(rotortrain.load("wang_xia_2022")),
                               rtol=1e-9)


def _forged(monkeypatch):
    real = tmm_modes_module.solve

    def solve(*a, **k):
        res = real(*a, **k)
        res.diagnostics["certificate_ok"] = False
        res.diagnostics["roots"][0]["found"] = 0
        return res
    monkeypatch.setattr(tmm_modes_module, "solve", solve)


def test_failed_certificate_is_refused_by_name(monkeypatch):
    model = rotortrain.load("wang_xia_2022")
    _forged(monkeypatch)
    with pytest.raises(RotortrainError, match=r"wang_xia_2022: modes \(TMM\): the certificate "
                       r"failed: the count jumps by 1 at the root 3\.67488.* Hz found with "
                       r"multiplicity 0"):
        tmm.modes(model)
    with pytest.raises(RotortrainError, match="the certificate failed"):
        tmm.sensitivity(model)


def test_failed_certificate_cli_exit_2(monkeypatch, capsys):
    from rotortrain.cli import main

    _forged(monkeypatch)
    assert main(["modes", "wang_xia_2022", "--solver", "tmm"]) == 2
    err = capsys.readouterr().err
    assert "the certificate failed" in err and "Traceback" not in err
    assert main(["roots", "wang_xia_2022"]) == 2      # shown, flagged, exit 2
    cap = capsys.readouterr()
    assert "certificate: FAILED" in cap.out
    assert "rotortrain: error: the TMM certificate failed: the count jumps by 1" in cap.err


def test_certificate_phrases():
    assert certificate_failures({"search_range_hz": [0.5, 2.0]}) == [
        "the eigenvalue count over the search range [0.5, 2] Hz (a root missed or a false one)"]
    assert certificate_failures({"lam_bounds": [-1.0, 4e6], "count_at_upper_bound": 9,
                                 "count_at_lower_bound": 0}) == [
        "the count 9 at lam = 4e+06 rad^2/s^2 against the roots bracketed (count 0 at the "
        "lower bound)"]
    check_certificate({"certificate_ok": True}, "x")
    diag = {"certificate_ok": False, "degree": {"expected": 8, "winding_total": 7},
            "roots_at_zero": {"expected": 2, "winding": 2}, "max_relative_residual": 1e-3}
    with pytest.raises(RotortrainError, match=r"^m: modes \(TMM\): the certificate failed: "
                       r"7 roots inside the contour, 8 expected; max relative residual "
                       r"0\.001"):
        check_certificate(diag, "m: modes")


# --- flexible TMM: a count rounded inside a near-double root (issue #13) ------------------

def test_merge_noisy_brackets_observed_staircase():
    """The brackets bisect_roots gave on xv15_config1_table7 at 768 steps (N = 17, 18, 17,
    19 across three touching brackets at 4257.29 rad/s): one cluster of 2 between the exact
    outer counts; clean brackets and an isolated bad one are left alone."""
    from rotortrain.tmm._flex_setup import merge_noisy_brackets

    lo = [9131424.2137137353, 18124530.141953032, 18124530.14195431, 18124530.141955584,
          32338336.617560953]
    hi = [9131424.2137143742, 18124530.14195431, 18124530.141955584, 18124530.141956862,
          32338336.617563505]
    a, b, j = merge_noisy_brackets(lo, hi, [1, 1, -1, 2, 2])
    assert list(j) == [1, 2, 2]
    assert a[1] == lo[1] and b[1] == hi[3]
    assert list(merge_noisy_brackets(lo, hi, [1, 1, 1, 1, 2])[2]) == [1, 1, 1, 1, 2]
    assert list(merge_noisy_brackets([0.0, 2.0], [1.0, 3.0], [1, -1])[2]) == [1, -1]


def test_flexible_near_double_root_at_768_steps():
    """xv15_config1_table7, flexible blades, 768 steps (the `converge` reference of --count
    19 and up): was "multiplicity -1 at 4257.29 rad/s"; now the 21 modes are certified, the
    pair at 677.569 Hz is one cluster of 2 and agrees with 96 steps to 1e-12 and with the
    FEM (192 elements) to its discretisation error (1.3e-7 at most, measured 6.7e-10 there)."""
    model = rotortrain.load("xv15_config1_table7")
    got = tmm.modes(model, count=21, blades="flexible", steps=768)
    assert got.diagnostics["certificate_ok"]
    f = got.frequencies_hz
    assert len(f) == 21
    pair = [r for r in got.diagnostics["roots"] if abs(r["frequency_hz"] - 677.569) < 0.01]
    assert sum(r["multiplicity"] for r in pair) == 2
    coarse = tmm.modes(model, count=21, blades="flexible", steps=96).frequencies_hz
    np.testing.assert_allclose(f, coarse, rtol=1e-12, atol=1e-9)
    ref = fem.modes(model, count=21, blades="flexible", elements=192).frequencies_hz
    np.testing.assert_allclose(f, ref, rtol=2e-7, atol=1e-9)


def test_fmax_above_the_guess_below_the_top_mode():
    """A hub (1 kg m^2) with 10 branches (1 N m/rad to 1 kg m^2): the search guess
    sqrt(4 k / J) = 2 rad/s is below the top mode sqrt(11) rad/s (0.528 Hz); fmax 0.45 Hz lies
    between, so the cap is approached from the guess and must cut there: the rigid mode and
    the 9-fold branch mode at 1 rad/s, as the FEM gives them."""
    disks = [{"id": "hub", "inertia": 1.0}] + [{"id": f"b{i}", "inertia": 1.0}
                                                for i in range(10)]
    shafts = [{"id": f"s{i}", "between": ["hub", f"b{i}"], "stiffness": 1.0} for i in range(10)]
    model = from_dict({"schema": 1, "name": "star10", "disk": disks, "shaft": shafts})
    ref = fem.frequencies(model)
    assert ref[-1] == pytest.approx(np.sqrt(11.0) / (2 * np.pi), rel=1e-12)
    for got in (tmm.modes(model, fmax=0.45).frequencies_hz, tmm.frequencies(model, fmax=0.45)):
        np.testing.assert_allclose(got, ref[ref <= 0.45], rtol=1e-12, atol=1e-15)
        assert len(got) == 10
    assert tmm.modes(model, fmax=0.45).diagnostics["certificate_ok"]
