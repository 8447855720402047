"""TMM flexible blades in the drive-train tree (tmm/flexible.py) against converged FEM
(fem.modes with blades='flexible', Richardson-extrapolated in h^4 from two meshes: the
Hermite elements' h^4 rate, tests/test_fem_beam.py), the blade-alone chain and the count."""
import json
import math

import numpy as np
import pytest

import rotortrain
from rotortrain.common import RotortrainError, replace_element

RTOL = 1e-6


def fem_converged(model, rpm, count, rotor=None, elements=(32, 64)):
    """FEM frequencies (Hz) on two meshes, extrapolated: f = f2 + (f2 - f1) / 15."""
    f1, f2 = (rotortrain.fem.modes(model, rpm=rpm, count=count, blades="flexible",
                                   elements=e, rotor=rotor).frequencies_hz for e in elements)
    return f2 + (f2 - f1) / 15.0


def assert_close(tmm, fem):
    tmm, fem = np.asarray(tmm), np.asarray(fem)
    zero = fem < 1e-6
    assert np.all(tmm[zero] == 0.0)
    np.testing.assert_allclose(tmm[~zero], fem[~zero], rtol=RTOL)


@pytest.mark.parametrize("name", ["table7_blade_hinged", "table7_blade_hingeless"])
@pytest.mark.parametrize("rpm", [0.0, 300.0, 600.0])
def test_blade_alone_tmm_equals_converged_fem(name, rpm):
    model = rotortrain.load(name)
    res = rotortrain.tmm.modes(model, rpm=rpm, blades="flexible", count=5)
    assert res.diagnostics["certificate_ok"]
    assert_close(res.frequencies_hz, fem_converged(model, rpm, 5, elements=(32, 64)))
    # the coupled path on a grounded hub is the blade chain alone (forward count search)
    alone = rotortrain.tmm.blade.blade_lag_frequencies(model.rotors[0], rpm * math.pi / 30,
                                                       count=5)
    np.testing.assert_allclose([m.omega_rad_s for m in res], alone, rtol=1e-12, atol=1e-9)
    assert set(res.modes[0].shape) == {"hub"} | {f"r1.V{j}" for j in range(1, 7)}
    assert res.modes[1].shape["hub"] == 0.0


@pytest.mark.parametrize("name", ["xv15_config2_table7", "xv15_config1_table7",
                                  "leadlag_validation"])
@pytest.mark.parametrize("rpm", [0.0, 458.0, 565.0])
def test_drive_train_tmm_equals_converged_fem(name, rpm):
    model = rotortrain.load(name)
    res = rotortrain.tmm.modes(model, rpm=rpm, blades="flexible", count=7)
    assert res.diagnostics["certificate_ok"]
    assert res.modes[0].rigid_body and res.modes[0].eigenvalue == 0
    assert_close(res.frequencies_hz, fem_converged(model, rpm, 7))


def test_blades_representation_multiplicities_match_fem():
    """'blades': N_b - 1 blade-differential modes with the hub at rest at every clamped-blade
    frequency (multiplicity from the count), the rest as in 'collective'."""
    model = rotortrain.load("leadlag_validation")
    res = rotortrain.tmm.modes(model, rpm=458.0, blades="flexible", rotor="blades", count=10)
    assert res.diagnostics["certificate_ok"]
    f = res.frequencies_hz
    assert_close(f, fem_converged(model, 458.0, 10, rotor="blades"))
    alone = rotortrain.tmm.blade.blade_lag_frequencies(model.rotors[0], 458 * math.pi / 30,
                                                       count=3) / (2 * math.pi)
    for fc in alone:     # each clamped frequency twice, the hub at rest, blades summing to 0
        pair = [m for m in res if abs(m.frequency_hz / fc - 1) < 1e-9]
        assert len(pair) == 2
        for m in pair:
            assert m.shape["hub"] == 0.0 and m.shape["engine"] == 0.0
            tip = sum(m.shape[f"r1.blade{i}.V6"] for i in (1, 2, 3))
            assert abs(tip) < 1e-12
    col = rotortrain.tmm.modes(model, rpm=458.0, blades="flexible", count=4).frequencies_hz
    for fz in col:
        assert np.min(np.abs(f - fz)) <= 1e-12 * max(fz, 1.0)


def test_shapes_match_fem_with_the_fem_keys():
    model = rotortrain.load("xv15_config2_table7")
    tmm = rotortrain.tmm.modes(model, rpm=565.0, blades="flexible", count=9)
    fem = rotortrain.fem.modes(model, rpm=565.0, blades="flexible", count=9, elements=64)
    keys = sorted(fem.modes[0].shape)
    assert sorted(tmm.modes[0].shape) == keys
    f = tmm.frequencies_hz
    for j, (a, b) in enumerate(zip(tmm, fem)):
        if j == 0 or min(abs(f[j] - f[k]) for k in range(len(f)) if k != j) < 1e-3 * f[j]:
            continue                      # rigid mode; near-degenerate pairs are subspaces
        x = np.array([a.shape[k] for k in keys])
        y = np.array([b.shape[k] for k in keys])
        assert max(abs(x)) == 1.0
        assert (x @ y) ** 2 / (x @ x) / (y @ y) > 1 - 1e-6
        torque = {k: v for k, v in a.shaft_torque.items()}
        assert set(torque) == {s.id for s in model.shafts}


def test_count_certificate_twenty_blade_modes_and_the_drive_train_count():
    """20 blade-alone modes: the coupled search on a grounded hub (backward elimination
    count) gives the blade chain's forward-count roots; on a drive train the total count
    below each root equals the number of roots found below it."""
    model = rotortrain.load("table7_blade_hingeless")
    res = rotortrain.tmm.modes(model, rpm=458.0, blades="flexible", count=20)
    alone = rotortrain.tmm.blade.blade_lag_frequencies(model.rotors[0], 458 * math.pi / 30,
                                                       count=20)
    np.testing.assert_allclose([m.omega_rad_s for m in res], alone, rtol=1e-12)
    dt = rotortrain.tmm.modes(rotortrain.load("leadlag_validation"), rpm=565.0,
                              blades="flexible", count=12)
    d = dt.diagnostics
    assert d["certificate_ok"] and d["count_at_lower_bound"] == 0
    assert sum(r["multiplicity"] for r in d["roots"]) == 12


def test_zero_frequency_modes_of_a_free_hinge_at_rest():
    base = rotortrain.load("leadlag_validation")
    model = replace_element(base, "r1", root="hinged", lag_spring=0.0)
    res = rotortrain.tmm.modes(model, blades="flexible", count=4)
    fem = fem_converged(model, 0.0, 4)
    assert [m.frequency_hz for m in res][:2] == [0.0, 0.0]
    assert sum(m.rigid_body for m in res) == 1
    hinge = [m for m in res if m.frequency_hz == 0.0 and not m.rigid_body][0]
    assert hinge.shape["hub"] == 0.0 and abs(hinge.shape["r1.V6"]) == 1.0
    assert_close(res.frequencies_hz, fem)


def test_refusals():
    with pytest.raises(RotortrainError, match="section data"):
        rotortrain.tmm.modes(rotortrain.load("xv15_config2"), blades="flexible")
    with pytest.raises(RotortrainError, match="mbc"):
        rotortrain.tmm.modes(rotortrain.load("leadlag_validation"), blades="flexible",
                             rotor="mbc")
    # dampers are solved by tmm/flexible_damped.py; a damped free hinge at rest is refused
    damped = replace_element(rotortrain.load("table7_blade_hinged"), "r1", lag_damper=(50.0,))
    with pytest.raises(RotortrainError, match="free hinge at rest"):
        rotortrain.tmm.modes(damped, blades="flexible", count=2)


def test_cli_flexible_tmm(capsys):
    # in process (the real-process CLI: tests/test_validation_cli.py, the README blocks)
    from rotortrain.cli import main

    assert main(["modes", "xv15_config2_table7", "--blades", "flexible", "--solver", "tmm",
                 "--rpm", "565", "--count", "8", "--steps", "40", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    ref = rotortrain.tmm.modes(rotortrain.load("xv15_config2_table7"), rpm=565.0,
                               blades="flexible", count=8, steps=40).frequencies_hz
    np.testing.assert_allclose([m["frequency_hz"] for m in data["modes"]], ref, rtol=1e-14)
    assert "r1.V6" in data["modes"][1]["shape"]


def test_convergence_study_rates_and_agreement(tmp_path, capsys):
    """FEM converges like h^4, TMM (Magnus 6) like h^6, and FEM's Richardson limit meets the
    TMM reference to ~1e-7 (rotortrain converge; README). Measured on these meshes: rates
    4.11 and 6.91 (the fit over 12/24/48 steps is pre-asymptotic, above 6), agreement
    1.34e-7 (5.9e-8 for the README's hingeless 565 rpm command on the default meshes)."""
    from rotortrain.converge import convergence

    model = rotortrain.load("table7_blade_hinged")
    st = convergence(model, rpm=458.0, count=4, elements=(12, 24, 48), steps=(12, 24, 48))
    assert 3.5 < st.rates["fem"] < 4.5
    assert st.rates["tmm"] is not None and 5.5 < st.rates["tmm"] < 7.5
    assert st.tmm_error[-1] < 1e-9 and st.fem_error[-1] < 1e-5
    assert st.agreement < 2e-7
    png = tmp_path / "conv.png"
    from rotortrain.cli import main

    assert main(["converge", "table7_blade_hinged", "--rpm", "458", "--count", "3", "--json",
                 "--plot", str(png)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["fem_richardson_vs_tmm"] < RTOL and png.stat().st_size > 1000
