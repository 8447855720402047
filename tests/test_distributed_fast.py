"""Shafts with inertia through the TMM frequencies-only paths (issue 16, "every analysis"):
``tmm.frequencies``, ``tmm.frequencies_grid`` and ``rotortrain roots``, against the closed
forms of tests/test_distributed_shafts.py, ``tmm.modes`` and the FEM meshed model
(Richardson-extrapolated from two meshes: lumped-mass elements converge at h^2)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rotortrain import fem, tmm
from rotortrain.cli import main
from rotortrain.common import RotortrainError, loads
from rotortrain.tmm import fast
from rotortrain.tmm.distributed import MAX_ROOTS

from test_distributed_shafts import CASES, K, TREE, W0, shaft_model, shaft_text


@pytest.mark.parametrize("case", CASES)
def test_frequencies_equal_closed_form(case):
    kwargs, beta = CASES[case]
    free = not kwargs.get("grounded")
    f = tmm.frequencies(shaft_model(**kwargs), count=6 + free)
    np.testing.assert_allclose(f[free:] * 2 * math.pi, beta * W0, rtol=1e-10)
    assert (f[0] == 0.0) == free


def test_frequencies_listing_size_and_fmax():
    """Neither count nor fmax: the nominal listing of tmm.modes (disks + 5 per shaft with
    inertia); fmax: every root below it (more than the nominal size here), the same values
    as tmm.modes; count above the nominal size."""
    model = shaft_model()
    f = tmm.frequencies(model)
    m = tmm.modes(model)
    assert len(f) == len(m.s) == 7
    np.testing.assert_allclose(f, np.abs(m.s) / (2 * math.pi), rtol=1e-12, atol=0)
    top = 12.5 * W0 / (2 * math.pi)                       # beta = n pi <= 12.5: n <= 3
    f = tmm.frequencies(model, fmax=20 * top)             # beta <= 250: n <= 79
    np.testing.assert_allclose(f * 2 * math.pi, np.arange(80) * math.pi * W0, rtol=1e-10)
    np.testing.assert_allclose(f, np.abs(tmm.modes(model, fmax=20 * top).s) / (2 * math.pi),
                               rtol=1e-12, atol=0)
    f = tmm.frequencies(model, count=30)
    np.testing.assert_allclose(f * 2 * math.pi, np.arange(30) * math.pi * W0, rtol=1e-10)
    np.testing.assert_allclose(tmm.natural_frequencies(model, count=30), f * 2 * math.pi,
                               rtol=1e-12)
    assert fast.evaluations(model)["uncertified_roots"] == 0
    # the back-end contract: fem.frequencies meshes it by default (first three within 1e-5)
    g = fem.frequencies(model, count=4)
    np.testing.assert_allclose(g[1:], f[1:4], rtol=1e-5)
    assert np.max(np.abs(g[1:] - f[1:4]) / f[1:4]) > 1e-9        # a mesh, not the exact field


def test_frequencies_tree_equal_modes_and_fem_richardson():
    """A geared tree with shafts with inertia both ways and to a disk at rest: the fast path
    equals tmm.modes to 1e-12 (measured: equal) and the Richardson extrapolation of the FEM
    (200 / 400 elements per shaft) to 2e-9 (measured 2.5e-10: the h^4 term; 400 elements
    alone: 1.1e-5)."""
    model = loads(TREE)
    f = tmm.frequencies(model, count=6)
    np.testing.assert_allclose(f, tmm.modes(model, count=6).s.imag / (2 * math.pi),
                               rtol=1e-12)
    f1, f2 = (fem.modes(model, count=6, shaft_elements=n).s.imag / (2 * math.pi)
              for n in (200, 400))
    rich = (4.0 * f2 - f1) / 3.0
    assert np.max(np.abs(f2 - f) / f) > 1e-6            # the mesh alone is not there yet
    np.testing.assert_allclose(rich, f, rtol=2e-9)


def test_grid_over_shaft_inertia_and_stiffness():
    """Row p = the closed form beta_n = n pi at that J (or k), and = tmm.frequencies of the
    per-point model; fmax rows padded with NaN."""
    model = shaft_model()
    js = np.array([0.5, 1.0, 2.0, 4.0])
    g = tmm.frequencies_grid(model, "s.inertia", js, count=5)
    exact = np.arange(5)[None, :] * math.pi * np.sqrt(K / js)[:, None] / (2 * math.pi)
    np.testing.assert_allclose(g, exact, rtol=1e-10, atol=1e-12)
    g = tmm.frequencies_grid(model, "s.stiffness", [1e4, 4e4], fmax=100.0)
    # W0 / 2 = 35.36 Hz per step at k = 1e4, 70.71 Hz at 4e4
    np.testing.assert_allclose(g[0], [0.0, 35.35533906, 70.71067812], rtol=1e-9)
    assert np.isnan(g[1, 2]) and abs(g[1, 1] - 70.71067812) < 1e-6
    tree = loads(TREE)
    g = tmm.frequencies_grid(tree, "s2.inertia", [0.5, 1.1, 3.0], count=4)
    from rotortrain.common import with_parameters
    for row, v in zip(g, (0.5, 1.1, 3.0)):
        np.testing.assert_array_equal(
            row, tmm.frequencies(with_parameters(tree, {"s2.inertia": v}), count=4))


def test_refusals_of_an_infinite_spectrum():
    model = shaft_model()
    with pytest.raises(RotortrainError, match="shaft 's': field 'inertia': fmax = inf"):
        tmm.frequencies(model, fmax=math.inf)
    with pytest.raises(RotortrainError, match=f"at most {MAX_ROOTS}"):
        tmm.frequencies(model, count=MAX_ROOTS + 1)
    with pytest.raises(RotortrainError, match=f"shaft 's': field 'inertia'.*at most {MAX_ROOTS}"):
        tmm.frequencies(model, fmax=1e9)
    with pytest.raises(RotortrainError, match=f"at most {MAX_ROOTS}"):
        tmm.modes(model, count=MAX_ROOTS + 1)


def test_roots_cli_with_shafts_with_inertia(tmp_path, capsys):
    """rotortrain roots lists the certified roots (= the closed form) and the poles (the
    model with its top disk clamped: clamped-free with a tip disk); damped: the table of
    winding numbers and the Newton steps."""
    path = tmp_path / "m.toml"
    path.write_text(shaft_text(ja=1.3, jb=0.7))
    assert main(["roots", str(path), "--fmax", "200", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    beta = CASES["free-free, end disks"][1]
    got = [r["frequency_hz"] for r in report["diagnostics"]["roots"]]
    want = beta[beta * W0 / (2 * math.pi) <= 200] * W0 / (2 * math.pi)
    np.testing.assert_allclose(got, want, rtol=1e-10)
    poles = np.array(report["poles_hz"])          # the top disk a clamped: b a tip disk
    clamped = CASES["clamped-free, tip disk"][1] * W0 / (2 * math.pi)
    np.testing.assert_allclose(poles, clamped[:len(poles)], rtol=1e-9)
    assert len(poles) == np.sum(clamped <= report["diagnostics"]["search_range_hz"][1])
    assert report["diagnostics"]["certificate_ok"]
    path.write_text(shaft_text(ja=1.3, jb=0.7, damping=2.0))
    assert main(["roots", str(path), "--fmax", "200"]) == 0
    out = capsys.readouterr().out
    assert "winding around all roots" in out and "certificate: ok" in out, out


def test_gyroscopic_mbc_with_shafts_with_inertia():
    """'mbc' at 565 rpm (gyroscopic cyclic pairs) with inertia on the interconnect shafts of
    xv15_config1: the tree's roots + the pairs, certified; = the FEM Richardson-extrapolated
    from 50 / 100 elements to 3e-9 (measured 4e-10); the first-end torques of the simple
    modes = the FEM's at 100 elements to 1e-5 of the mode's largest (up to the sign of the
    L-inf normalisation, which ties between the two symmetric rotors); tmm.sensitivity's
    d s / d KCG1.inertia = central differences of the TMM's roots to 1e-6."""
    import rotortrain
    from rotortrain.common import with_parameters

    model = with_parameters(rotortrain.load("xv15_config1"),
                            {"KCG1.inertia": 0.07875, "KCG2.inertia": 0.07875})
    a = tmm.modes(model, rpm=565.0, count=12, rotor="mbc")
    assert a.diagnostics["certificate_ok"] and a.diagnostics["cyclic_pairs"]["certificate_ok"]
    b1, b2 = (fem.modes(model, rpm=565.0, count=12, shaft_elements=n, rotor="mbc")
              for n in (50, 100))
    w = a.s.imag[1:]
    rich = (4.0 * b2.s.imag[1:] - b1.s.imag[1:]) / 3.0
    assert np.max(np.abs(b2.s.imag[1:] - w) / w) > 1e-7          # the mesh alone is not
    np.testing.assert_allclose(rich, w, rtol=3e-9)
    gap = np.minimum(np.diff(w, prepend=0.0), np.diff(w, append=np.inf)) / w
    scale = np.abs(a.shaft_torques).max(axis=1)
    for j in np.flatnonzero(gap > 1e-3) + 1:
        ta, tb = a.shaft_torques[j], b2.shaft_torques[j]
        err = min(np.max(np.abs(tb - ta)), np.max(np.abs(tb + ta))) / scale[j]
        assert err < 1e-5, (j, err)
    assert a.diagnostics["cyclic_pairs"]["roots"]
    # sensitivities through the gyroscopic path: SHAFT.inertia = central differences
    r = tmm.sensitivity(model, rpm=565.0, count=3, rotor="mbc")
    ds = r.ds[:, list(r.sensitivity_parameters).index("KCG1.inertia")]
    h = 1e-5 * 0.07875
    sp, sm = (tmm.modes(with_parameters(model, {"KCG1.inertia": 0.07875 + e}), rpm=565.0,
                        count=3, rotor="mbc").s for e in (h, -h))
    np.testing.assert_allclose(ds[1:].imag, ((sp - sm) / (2 * h))[1:].imag, rtol=1e-6)


@pytest.mark.parametrize("rotor", ["mbc", "collective"])
def test_damped_gyroscopic_and_symmetric_rotors_with_shafts_with_inertia(rotor):
    """Damped modes at 565 rpm (lag dampers c_xi = 2000 N m s/rad on both rotors) with
    inertia on the interconnect shafts of xv15_config1: 'mbc' takes the tree's damped roots
    plus the gyroscopic cyclic pairs; the two symmetric rotors' nearly repeated modes (two
    predictors once converged to one root, refused by the certificate) are found apart by
    the deflated Newton. Certified; = the FEM Richardson-extrapolated from 50 / 100
    elements to 3e-9 below 1500 rad/s (measured 4.9e-10), which the 100-element mesh alone
    is not."""
    import rotortrain
    from rotortrain.common import with_parameters

    base = rotortrain.load("xv15_config1")
    params = {"KCG1.inertia": 0.07875, "KCG2.inertia": 0.07875}
    params.update({f"{r.id}.c_xi": 2000.0 for r in base.rotors})
    model = with_parameters(base, params)
    a = tmm.modes(model, rpm=565.0, count=12, rotor=rotor)
    assert a.diagnostics["certificate_ok"]
    if rotor == "mbc":
        assert a.diagnostics["cyclic_pairs"]["certificate_ok"]
        assert a.diagnostics["cyclic_pairs"]["roots"]
    b1, b2 = (fem.modes(model, rpm=565.0, count=12, shaft_elements=n, rotor=rotor)
              for n in (50, 100))
    low = np.flatnonzero((np.abs(a.s) > 0) & (np.abs(a.s) < 1500.0))  # below the shafts'
    #                  own modes (~2000 rad/s), where 50 / 100 elements extrapolate to 1e-9
    assert len(low) >= 7
    rich = (4.0 * b2.s[low] - b1.s[low]) / 3.0
    scale = np.abs(a.s[low])
    assert np.max(np.abs(b2.s[low] - a.s[low]) / scale) > 1e-7      # the mesh alone is not
    assert np.max(np.abs(rich - a.s[low]) / scale) < 3e-9
