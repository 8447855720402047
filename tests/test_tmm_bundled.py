"""TMM vs FEM on every bundled lumped model: frequencies, shapes, selection, damped variants."""
import json
import math
import tomllib
from importlib import resources

import numpy as np
import pytest

import rotortrain
from rotortrain.common import RotortrainError, from_dict

# lumped: no rotors, massless shafts (FEM = TMM exactly). A model with shafts with inertia is
# a mesh in the FEM (h^2 error, test_distributed_shafts.py::test_interconnect_example holds
# the bundled one: TMM = FEM to 2e-5, massless limit = xv15_config1_drivetrain to 1e-10)
LUMPED = [n for n in rotortrain.bundled_models() if not rotortrain.load(n).rotors
          and not any(s.inertia > 0 for s in rotortrain.load(n).shafts)]
ROTOR = [n for n in rotortrain.bundled_models() if rotortrain.load(n).rotors]


def bundled_dict(name):
    return tomllib.loads((resources.files("rotortrain.models") / f"{name}.toml").read_text())


def damped_variant(name, shaft_loss=0.0, disk_damper=0.0):
    """Shaft dampers c = shaft_loss x k (s); disk dampers to ground on the first two disks."""
    data = bundled_dict(name)
    for s in data.get("shaft", []):
        if shaft_loss:
            s["damping"] = shaft_loss * s["stiffness"]
    for d in data["disk"][:2]:
        if disk_damper:
            d["damping"] = disk_damper
    data["name"] = f"{name}_damped"
    return from_dict(data)


def shape_vector(mode, model):
    return np.array([complex(mode.shape[d]) for d in model.disk_ids])


def mac(u, v):
    return abs(np.vdot(u, v)) ** 2 / (np.vdot(u, u).real * np.vdot(v, v).real)


def assert_same_modes(model, tmm, fem, rel):
    assert len(tmm) == len(fem)
    a, b = tmm.eigenvalues, fem.eigenvalues
    scale = np.maximum(np.abs(b), 1e-300)
    assert np.all(np.abs(a - b) <= rel * scale), np.max(np.abs(a - b) / scale)
    for x, y in zip(tmm, fem):
        assert x.rigid_body == y.rigid_body
        assert mac(shape_vector(x, model), shape_vector(y, model)) >= 0.999999


@pytest.mark.parametrize("name", LUMPED)
def test_frequencies_and_shapes_match_fem(name):
    model = rotortrain.load(name)
    tmm, fem = rotortrain.tmm.modes(model), rotortrain.fem.modes(model)
    assert tmm.solver == "tmm" and len(tmm) == len(fem)
    f_t, f_f = tmm.frequencies_hz, fem.frequencies_hz
    np.testing.assert_allclose(f_t, f_f, rtol=1e-9, atol=0.0)
    assert_same_modes(model, tmm, fem, 1e-9)
    assert tmm.diagnostics["certificate_ok"]


@pytest.mark.parametrize("name", LUMPED)
def test_json_layout_and_conventions_match_fem(name):
    model = rotortrain.load(name)
    t, f = rotortrain.tmm.modes(model).to_dict(), rotortrain.fem.modes(model).to_dict()
    json.dumps(t)                                            # diagnostics are plain types
    assert t.keys() == f.keys() and t["solver"] == "tmm"
    for mt, mf in zip(t["modes"], f["modes"]):
        assert mt.keys() == mf.keys()
        assert mt["index"] == mf["index"] and mt["rigid_body"] == mf["rigid_body"]
        assert mt["shape"].keys() == mf["shape"].keys()
        assert mt["shaft_torque"].keys() == mf["shaft_torque"].keys()
        assert max(abs(v) for v in mt["shape"].values()) == 1.0      # eq. 13
        # a symmetric mode has two entries of magnitude 1: the sign is a free choice
        sign = np.sign(sum(mt["shape"][k] * mf["shape"][k] for k in mt["shape"]))
        for sid, tq in mt["shaft_torque"].items():
            ref = mf["shaft_torque"][sid] * sign
            assert tq == pytest.approx(ref, rel=1e-6, abs=1e-6 * max(1.0, abs(ref)))
    rigid = [m for m in t["modes"] if m["rigid_body"]]
    assert len(rigid) == 1 and rigid[0]["eigenvalue"] == [0.0, 0.0]


@pytest.mark.parametrize("name", LUMPED)
def test_count_and_fmax_select_like_fem(name):
    model = rotortrain.load(name)
    for kw in ({"count": 1}, {"count": 3}, {"count": 50}, {"fmax": 40.0}, {"fmax": 1e-3}):
        t, f = rotortrain.tmm.modes(model, **kw), rotortrain.fem.modes(model, **kw)
        assert [m.index for m in t] == [m.index for m in f]
        np.testing.assert_allclose(t.frequencies_hz, f.frequencies_hz, rtol=1e-9, atol=0.0)
    omega = rotortrain.tmm.natural_frequencies(model, count=4)
    np.testing.assert_allclose(omega, [m.omega_rad_s for m in rotortrain.fem.modes(model, count=4)],
                               rtol=1e-9, atol=0.0)


DAMPED = [(n, loss, disk) for n in LUMPED
          for loss, disk in ((1e-3, 0.0), (1e-2, 5.0), (0.0, 50.0), (0.2, 0.0))]


@pytest.mark.parametrize("name,loss,disk", DAMPED)
def test_damped_variants_match_fem(name, loss, disk):
    model = damped_variant(name, loss, disk)
    fem, tmm = rotortrain.fem.modes(model), rotortrain.tmm.modes(model)
    assert tmm.diagnostics["certificate_ok"]
    assert all(m.eigenvalue.imag >= 0.0 for m in tmm)
    assert_same_modes(model, tmm, fem, 1e-8)


def test_overdamped_roots_are_separate_real_entries():
    model = damped_variant("xv15_config2_drivetrain", 0.2, 0.0)
    tmm = rotortrain.tmm.modes(model)
    real = [m for m in tmm if not m.rigid_body and m.eigenvalue.imag == 0.0]
    assert len(real) >= 2 and all(m.eigenvalue.real < 0 for m in real)
    assert all(m.frequency_hz == 0.0 and m.damping_ratio == 1.0 for m in real)


def test_rotor_models_are_solved_like_fem():
    """Every rotor model (the Table 7 blades alone included) at rest in its default
    representation: frequencies to 1e-9, shapes MAC >= 0.999999 over every coordinate (the
    README's 'every bundled model'; the full check with speeds and dampers: test_tmm_rotor)."""
    from test_tmm_rotor import assert_agree

    for name in ROTOR:
        model = rotortrain.load(name)
        tmm, fem = rotortrain.tmm.modes(model), rotortrain.fem.modes(model)
        np.testing.assert_allclose(tmm.frequencies_hz, fem.frequencies_hz, rtol=1e-9, atol=0.0)
        assert_agree(tmm, fem, 1e-9)


@pytest.mark.parametrize("kw", [{"rpm": -1.0}, {"rpm": math.nan}, {"rpm": True},
                                {"count": 0}, {"fmax": -2.0}, {"count": 2, "fmax": 3.0}])
def test_bad_arguments_raise(kw):
    with pytest.raises(RotortrainError):
        rotortrain.tmm.modes(rotortrain.load("wang_xia_2022"), **kw)


def test_rpm_is_accepted_and_unused_for_lumped_models():
    model = rotortrain.load("wang_xia_2022")
    a, b = rotortrain.tmm.modes(model, rpm=1500.0), rotortrain.tmm.modes(model)
    assert a.rpm == 1500.0
    np.testing.assert_array_equal(a.frequencies_hz, b.frequencies_hz)
