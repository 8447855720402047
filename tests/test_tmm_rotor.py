"""TMM rotors (frequency-dependent hub element) against FEM, closed forms and certificates.

Truth: the FEM of the same description (fem.rotor matrices, eq. 41 / 46 / 47), the closed
forms of a clamped rotor (rotating-frame lag frequency, mbc cyclic shift by +- k Omega0) and
the count / argument-principle certificates.
"""
import dataclasses
import json
import math

import numpy as np
import pytest

import rotortrain
from rotortrain.cli import main
from rotortrain.common import RotortrainError, replace_element, with_parameters
from rotortrain.common.blade import rigid_blade

from test_fem_rotor import rotor_model

# every bundled multi-blade rotor model (rigid blades; the _table7 ones from their segments,
# eq. 31-34); the two Table 7 blades alone have one blade (no mbc) and lag_spring 0 (a damped
# free hinge at rest is refused by the TMM)
ROTOR_MODELS = ["leadlag_validation", "xv15_config2", "xv15_config1", "xv15_config2_table7",
                "xv15_config1_table7"]
REPS = ["collective", "mbc", "blades"]


def with_dampers(model, c):
    if c == 0.0:
        return model
    return with_parameters(model, {f"{r.id}.c_xi": c for r in model.rotors})


def mac(u, v):
    return abs(np.vdot(u, v)) ** 2 / (np.vdot(u, u).real * np.vdot(v, v).real)


def assert_agree(tmm, fem, rel, check_shapes=True):
    """Same number of modes, eigenvalues within rel (of |s|), identical shape keys, L-inf
    normalised shapes, MAC >= 0.999999 on every simple root (no other root within 1e-6)."""
    assert len(tmm) == len(fem)
    a, b = tmm.eigenvalues, fem.eigenvalues
    err = np.abs(a - b) / np.maximum(np.abs(b), 1e-300)
    assert np.all(err <= rel), (np.max(err), a[np.argmax(err)], b[np.argmax(err)])
    for i, (x, y) in enumerate(zip(tmm, fem)):
        assert list(x.shape) == list(y.shape)
        assert x.damped == y.damped and x.rigid_body == y.rigid_body
        assert max(abs(v) for v in x.shape.values()) == 1.0
        others = np.delete(b, i)
        simple = not len(others) or np.min(np.abs(others - b[i])) > 1e-6 * abs(b[i])
        if check_shapes and simple:
            u = np.array([complex(x.shape[k]) for k in x.shape])
            v = np.array([complex(y.shape[k]) for k in x.shape])
            assert mac(u, v) >= 0.999999, (i, mac(u, v))


@pytest.mark.parametrize("rep", REPS)
@pytest.mark.parametrize("name", ROTOR_MODELS)
def test_bundled_rotor_models_match_fem(name, rep):
    """Every bundled multi-blade rotor model, 0 / 458 / 565 rpm, lag dampers 0, 1, 1000,
    4000 N m s/rad: undamped eigenvalues to 1e-9 (also the gyroscopic 'mbc' form at speed:
    measured 5.3e-10 at worst, xv15_config2_table7 at 565 rpm, FEM's QZ rounding), damped
    eigenvalues to 1e-8."""
    base = rotortrain.load(name)
    for c in (0.0, 1.0, 1000.0, 4000.0):
        model = with_dampers(base, c)
        for rpm in (0.0, 458.0, 565.0):
            tmm = rotortrain.tmm.modes(model, rpm=rpm, rotor=rep)
            fem = rotortrain.fem.modes(model, rpm=rpm, rotor=rep)
            assert tmm.diagnostics["certificate_ok"], (c, rpm)
            assert tmm.diagnostics["rotor"] == rep
            gyro = rep == "mbc" and rpm > 0
            if c == 0.0 and not gyro:
                np.testing.assert_allclose(tmm.frequencies_hz, fem.frequencies_hz,
                                           rtol=1e-9, atol=0.0)
            assert_agree(tmm, fem, 1e-9 if c == 0.0 else 1e-8)


def test_default_representation_is_fems():
    model = rotortrain.load("xv15_config2")
    tmm, fem = rotortrain.tmm.modes(model, rpm=565.0), rotortrain.fem.modes(model, rpm=565.0)
    assert tmm.diagnostics["rotor"] == fem.diagnostics["rotor"] == "collective"
    assert_agree(tmm, fem, 1e-9)


@pytest.mark.parametrize("name", ROTOR_MODELS)
@pytest.mark.parametrize("rpm", [0.0, 565.0])
def test_one_damper_inoperative_blades_only(name, rpm):
    base = rotortrain.load(name)
    model = base
    for r in base.rotors[:1]:                 # one rotor anisotropic (the other, if any, not)
        model = replace_element(model, r.id, lag_damper=(1000.0, 1000.0, 0.0))
    tmm = rotortrain.tmm.modes(model, rpm=rpm)
    fem = rotortrain.fem.modes(model, rpm=rpm)
    assert tmm.diagnostics["rotor"] == "blades" and tmm.diagnostics["certificate_ok"]
    assert_agree(tmm, fem, 1e-8)
    for rep in ("collective", "mbc"):
        with pytest.raises(RotortrainError, match="not isotropic"):
            rotortrain.tmm.modes(model, rpm=rpm, rotor=rep)


@pytest.mark.parametrize("blades", [2, 3, 4, 5])
@pytest.mark.parametrize("damper", [0.0, 300.0])
@pytest.mark.parametrize("rep", REPS)
def test_blade_counts_match_fem(blades, damper, rep):
    model = rotor_model(blades=blades, dampers=damper)
    for rpm in (0.0, 400.0):
        tmm = rotortrain.tmm.modes(model, rpm=rpm, rotor=rep)
        fem = rotortrain.fem.modes(model, rpm=rpm, rotor=rep)
        assert tmm.diagnostics["certificate_ok"]
        assert_agree(tmm, fem, 1e-9 if tmm.modes[0].damped is False else 1e-8)


@pytest.mark.parametrize("blades", [3, 4])
@pytest.mark.parametrize("grounded", [False, True])
def test_soft_in_plane_mbc_is_certified(blades, grounded):
    """Rotating lag frequency w_r below Omega0: the cyclic pairs' Hermitian D(i w) has two
    negative eigenvalues at w -> 0+ although no root lies below, so the symmetric count
    would be wrong; the argument principle certifies them, and they sit at |w_r -+ Omega0|
    (closed form) and match FEM."""
    rpm, spring = 400.0, 2.0e3
    om = rpm * math.pi / 30
    model = rotor_model(blades=blades, rpm_spring=spring, hub_grounded=grounded)
    b = rigid_blade(model.rotors[0])
    w_r = math.sqrt((spring + 0.3 * om ** 2 * b.S_xi) / b.J_xixi)
    assert w_r < om
    tmm = rotortrain.tmm.modes(model, rpm=rpm, rotor="mbc")
    fem = rotortrain.fem.modes(model, rpm=rpm, rotor="mbc")
    assert_agree(tmm, fem, 1e-8)
    cyc = tmm.diagnostics["cyclic_pairs"]
    assert tmm.diagnostics["certificate_ok"] and cyc["certificate_ok"]
    assert all(p["soft_in_plane"] and p["symmetric_count_at_0"] == 2
               and p["winding_all_roots"] == 4 for p in cyc["pairs"])
    pair = sorted(r["s"][1] for r in cyc["roots"])
    np.testing.assert_allclose(pair, [om - w_r, om + w_r], rtol=1e-13)
    at_rest = [m for m in tmm if abs(m.shape["hub"]) == 0.0 and abs(m.shape["engine"]) == 0.0
               and not m.rigid_body]
    assert len(at_rest) >= 2
    # the blades frame counts all N - 1 rotating-frame hub-at-rest roots at w_r
    blades_frame = rotortrain.tmm.modes(model, rpm=rpm, rotor="blades")
    mult = [r["multiplicity"] for r in blades_frame.diagnostics["roots"]
            if abs(2 * math.pi * r["frequency_hz"] - w_r) < 1e-9 * w_r]
    assert mult == [blades - 1] if not grounded else mult == [blades]


def test_soft_in_plane_damped_mbc():
    model = rotor_model(blades=3, rpm_spring=2.0e3, dampers=40.0)
    tmm = rotortrain.tmm.modes(model, rpm=400.0, rotor="mbc")
    fem = rotortrain.fem.modes(model, rpm=400.0, rotor="mbc")
    assert tmm.diagnostics["certificate_ok"]
    assert_agree(tmm, fem, 1e-8)


@pytest.mark.parametrize("blades", [3, 4, 5])
def test_identical_blades_hub_at_rest_found_with_independent_shapes(blades):
    """'blades', undamped isotropic: N - 1 modes with the hub at rest at w_r (a pole-zero
    cancellation in the hub impedance), found by the count with independent shapes."""
    rpm = 100.0
    model = rotor_model(blades=blades)
    tmm = rotortrain.tmm.modes(model, rpm=rpm, rotor="blades")
    fem = rotortrain.fem.modes(model, rpm=rpm, rotor="blades")
    assert_agree(tmm, fem, 1e-9)
    b = rigid_blade(model.rotors[0])
    om = rpm * math.pi / 30
    w_r = math.sqrt((2.0e5 + 0.3 * om ** 2 * b.S_xi) / b.J_xixi)
    roots = tmm.diagnostics["roots"]
    cancelled = [r for r in roots if r["multiplicity"] == blades - 1]
    assert len(cancelled) == 1 and cancelled[0]["method"] == (
        "count-bisection" if blades > 2 else "laguerre")
    # a cluster is bisected on the count to 1e-13 (README), a simple root polished by Laguerre
    assert 2 * math.pi * cancelled[0]["frequency_hz"] == pytest.approx(w_r, rel=1e-13)
    at_rest = [m for m in tmm if not m.rigid_body and abs(m.shape["hub"]) < 1e-10]
    assert len(at_rest) == blades - 1
    shapes = np.array([[m.shape[f"r1.blade{i}"] for i in range(1, blades + 1)] for m in at_rest])
    assert np.linalg.matrix_rank(shapes, tol=1e-8) == blades - 1
    np.testing.assert_allclose(shapes.sum(axis=1), 0, atol=1e-10)


def test_damped_identical_blades_multiple_root_certified():
    model = rotor_model(blades=4, dampers=500.0)
    tmm = rotortrain.tmm.modes(model, rpm=300.0, rotor="blades")
    fem = rotortrain.fem.modes(model, rpm=300.0, rotor="blades")
    assert_agree(tmm, fem, 1e-8)
    cert = tmm.diagnostics["winding_certificate"]
    assert max(c["multiplicity"] for c in cert) == 3
    assert all(c["multiplicity"] == c["winding"] for c in cert)


def test_grounded_hub_clamped_blades_closed_form():
    """Hub grounded: each blade is a clamped oscillator at w_r; the engine on the mast."""
    rpm = 300.0
    model = rotor_model(blades=3, hub_grounded=True)
    b = rigid_blade(model.rotors[0])
    om = rpm * math.pi / 30
    w_r = math.sqrt((2.0e5 + 0.3 * om ** 2 * b.S_xi) / b.J_xixi)
    for rep in REPS:
        tmm = rotortrain.tmm.modes(model, rpm=rpm, rotor=rep)
        fem = rotortrain.fem.modes(model, rpm=rpm, rotor=rep)
        assert_agree(tmm, fem, 1e-8)
        if rep != "mbc":
            expected = sorted([w_r] * (3 if rep == "blades" else 1) + [math.sqrt(4.0e5 / 6.0)])
            np.testing.assert_allclose(sorted(m.omega_rad_s for m in tmm), expected, rtol=1e-12)


def test_selection_and_json_layout_match_fem(capsys):
    model = rotortrain.load("xv15_config1")
    for kw in ({"count": 4}, {"fmax": 60.0}):
        for rep in REPS:
            t = rotortrain.tmm.modes(model, rpm=458.0, rotor=rep, **kw)
            f = rotortrain.fem.modes(model, rpm=458.0, rotor=rep, **kw)
            assert [m.index for m in t] == [m.index for m in f]
            np.testing.assert_allclose(t.frequencies_hz, f.frequencies_hz, rtol=1e-8)
    assert main(["modes", "xv15_config2", "--solver", "tmm", "--rotor", "mbc", "--rpm", "565",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    ref = rotortrain.fem.modes(rotortrain.load("xv15_config2"), rpm=565.0, rotor="mbc").to_dict()
    assert [m["shape"].keys() for m in doc["modes"]] == [m["shape"].keys() for m in ref["modes"]]
    assert "r2.xi1s" in doc["modes"][1]["shape"]


def test_bad_representation_and_indefinite_inertia():
    model = rotortrain.load("leadlag_validation")
    with pytest.raises(RotortrainError, match="representation"):
        rotortrain.tmm.modes(model, rotor="cyclic")
    with pytest.raises(RotortrainError, match="rotor 'r1'.*not positive definite"):
        with_parameters(model, {"r1.J_xipsi": 1.0e4})      # refused by validation
    rotor = model.rotors[0]     # built in code, unvalidated: the solvers refuse it too
    bad = dataclasses.replace(model, rotors=(dataclasses.replace(
        rotor, rigid_blade=dataclasses.replace(rotortrain.common.blade.rigid_blade(rotor),
                                               J_xipsi=1.0e4)),))
    with pytest.raises(RotortrainError, match="not positive definite"):
        rotortrain.tmm.modes(bad)
    with pytest.raises(RotortrainError, match="not positive definite"):
        rotortrain.fem.modes(bad)
