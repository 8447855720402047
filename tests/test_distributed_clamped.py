"""A shaft with inertia between two disks at rest (issue 16's remaining TMM gap (b),
``tmm/isolated.py``): it hangs alone, clamped at both ends, and its modes are the wave
shaft's own clamped-member modes omega_n = n pi sqrt(k / J) (k = GJ/L, J the shaft's total
polar inertia), merged in frequency order with the rest of the model.

Independent truth: the closed form, and the FEM's meshed shaft (``fem/distributed.py``),
which converges to it at the h^2 rate (observed from two meshes).
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from rotortrain import fem, tmm
from rotortrain.cli import main
from rotortrain.common import RotortrainError, loads, with_parameters

K, J, KT, JA = 1.0e4, 2.0, 3.0e4, 1.5


def clamped_text(reverse=False, damping=0.0):
    """Disks g1, g2 at rest joined by the shaft s with inertia; the free disk a on g2 by t."""
    ends = '["g2", "g1"]' if reverse else '["g1", "g2"]'
    return f'''schema = 1
name = "clamped"
[[disk]]
id = "g1"
inertia = 1.0
grounded = true
[[disk]]
id = "g2"
inertia = 1.0
grounded = true
[[disk]]
id = "a"
inertia = {JA}
[[shaft]]
id = "s"
between = {ends}
stiffness = {K}
inertia = {J}
damping = {damping}
[[shaft]]
id = "t"
between = ["g2", "a"]
stiffness = {KT}
'''


@pytest.mark.parametrize("reverse", [False, True])
def test_tmm_equals_closed_form(reverse):
    """The listing: the free disk's mode sqrt(k_t / J_a) and the shaft's clamped modes
    n pi sqrt(k / J), in order, to 1e-12; the nominal size 1 + 5; shapes 0 on every disk,
    torque n pi k at the first end of the shaft (none in t); count and fmax select."""
    model = loads(clamped_text(reverse))
    a = tmm.modes(model)
    w1 = math.pi * math.sqrt(K / J)
    exact = np.sort(np.concatenate([[math.sqrt(KT / JA)], w1 * np.arange(1, 6)]))
    np.testing.assert_allclose(a.s.imag, exact, rtol=1e-12)
    assert np.all(a.s.real == 0.0) and a.diagnostics["certificate_ok"]
    iso = np.flatnonzero(np.isclose(a.s.imag % w1, 0.0, atol=1e-9 * w1)
                         | np.isclose(a.s.imag % w1, w1, rtol=1e-9))
    assert len(iso) == 5 and np.all(a.shapes[iso] == 0.0)
    h, t = a.shafts.index("s"), a.shafts.index("t")
    np.testing.assert_allclose(a.shaft_torques[iso, h], math.pi * K * np.arange(1, 6),
                               rtol=1e-12)
    assert np.all(a.shaft_torques[iso, t] == 0.0)
    np.testing.assert_allclose(tmm.modes(model, count=3).s.imag, exact[:3], rtol=1e-12)
    np.testing.assert_allclose(tmm.modes(model, fmax=2.5 * w1 / (2 * math.pi)).s.imag,
                               exact[exact < 2.5 * w1], rtol=1e-12)


def test_fem_converges_to_it_at_second_order():
    """The FEM's first three clamped modes approach n pi sqrt(k/J) at h^2 (observed rate
    2.00 +- 0.05 from 40 / 80 elements) and its first-end torques approach n pi k at h^2 too
    (up to the sign of its mesh's L-inf tie); its zero rows raise no warning."""
    model = loads(clamped_text())
    a = tmm.modes(model, count=4)
    errs, torque = [], []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for n in (40, 80):
            b = fem.modes(model, count=4, shaft_elements=n)
            errs.append(np.abs(b.s.imag[1:] - a.s.imag[1:]) / a.s.imag[1:])
            torque.append(np.abs(b.shaft_torques[1:, b.shafts.index("s")]))
            assert np.all(b.shapes[1:] == 0.0)
    np.testing.assert_allclose(np.log2(errs[0] / errs[1]), 2.0, atol=0.05)
    assert errs[1].max() < 2e-3
    exact = a.shaft_torques[1:, a.shafts.index("s")]
    terr = [np.abs(x - exact) / exact for x in torque]
    np.testing.assert_allclose(np.log2(terr[0] / terr[1]), 2.0, atol=0.05)
    assert terr[1].max() < 3e-3


def test_damped_rest_and_refusals(tmp_path, capsys):
    """A damper on the rest of the model: its damped roots with the shaft's undamped
    clamped modes; a damper on the clamped shaft itself is refused naming shaft and field
    'damping'; analyses other than tmm.modes refuse naming shaft and field 'inertia'
    (exit 2); a Campbell diagram (tmm.modes per speed) tracks the clamped modes."""
    model = loads(clamped_text())
    damped = with_parameters(model, {"t.damping": 30.0})
    a = tmm.modes(damped)
    assert a.diagnostics["certificate_ok"]
    w1 = math.pi * math.sqrt(K / J)
    np.testing.assert_allclose(a.s[1:].imag, w1 * np.arange(1, 6), rtol=1e-12)
    # the rest alone: J_a s^2 + c s + k_t = 0
    np.testing.assert_allclose(a.s[0], complex(-10.0, math.sqrt(KT / JA - 100.0)), rtol=1e-12)
    with pytest.raises(RotortrainError, match="shaft 's': field 'damping': a damped shaft "
                                              "with inertia between two disks at rest"):
        tmm.modes(loads(clamped_text(damping=1.0)))
    with pytest.raises(RotortrainError, match="shaft 's': field 'inertia': .*tmm.modes only"):
        tmm.sensitivity(model, count=3)
    with pytest.raises(RotortrainError, match="shaft 's': field 'inertia'"):
        tmm.frequencies(model)
    path = tmp_path / "m.toml"
    path.write_text(clamped_text())
    assert main(["modes", str(path), "--solver", "tmm"]) == 0
    assert "(every coordinate at rest: inside a shaft) s 3.14e+04" in capsys.readouterr().out
    assert main(["sensitivity", str(path), "--solver", "tmm", "--count", "3"]) == 2
    assert "shaft 's': field 'inertia'" in capsys.readouterr().err
    # Campbell tracks the zero-shape modes by their eigenvalue (MAC of two zero shapes: 1)
    assert main(["campbell", str(path), "--solver", "tmm", "--rpm", "0:100:2"]) == 0
    assert "weak MAC" not in capsys.readouterr().out


def test_flexible_blades_refused_never_dropped():
    """With flexible blades (whose setup compiles the drive train itself) such a shaft is
    refused naming it, never dropped from the listing."""
    from importlib import resources

    text = (resources.files("rotortrain.models") / "xv15_config1_table7.toml").read_text()
    text += '''
[[disk]]
id = "gz1"
inertia = 1.0
grounded = true
[[disk]]
id = "gz2"
inertia = 1.0
grounded = true
[[shaft]]
id = "sz"
between = ["gz1", "gz2"]
stiffness = 1.0e4
inertia = 2.0
[[shaft]]
id = "sg"
between = ["gz2", "E"]
stiffness = 1.0e5
'''
    model = loads(text)
    match = "shaft 'sz': field 'inertia': a shaft with inertia between two disks at rest"
    with pytest.raises(RotortrainError, match=match):
        tmm.modes(model, blades="flexible", count=3)
    with pytest.raises(RotortrainError, match=match):
        tmm.flexible_frequencies(model, [0.0, 300.0], count=3)


def test_campbell_certificate_states_the_count_it_cannot_make(tmp_path, capsys):
    """The default certificate of such a model by the TMM: its count refuses the clamped
    shaft, so every speed is stated as not certified with that reason (exit 0, the diagram
    itself as before); the FEM's inertia count covers it and agrees."""
    import json

    path = tmp_path / "m.toml"
    path.write_text(clamped_text())
    assert main(["campbell", str(path), "--solver", "tmm", "--rpm", "0:100:2", "--json"]) == 0
    cert = json.loads(capsys.readouterr().out)["certificate"]
    assert not cert["certified"] and len(cert["points"]) == 2
    assert all("TMM count is not available" in p["reason"] and "field 'inertia'" in p["reason"]
               for p in cert["points"])
    assert main(["campbell", str(path), "--solver", "fem", "--rpm", "0:100:2", "--json"]) == 0
    cert = json.loads(capsys.readouterr().out)["certificate"]
    assert cert["certified"] and cert["agree"]
