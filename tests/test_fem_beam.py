"""Rotating lag beam (eq. 51-52, Hermite elements): closed forms, h^4 rate, rigid limit."""
import math

import numpy as np
import pytest

import rotortrain
from rotortrain.common.blade import rigid_blade
from rotortrain.fem.beam import blade_lag_frequencies

from conftest import uniform_blade_rotor

BETA_L = (1.875104068711961, 4.694091132974175, 7.854757438237613, 10.99554073487547)


def uniform_blade(root="hingeless", ei=2.0e6, spring=0.0, e=0.5, length=4.0, m=10.0):
    return uniform_blade_rotor(root=root, ei=ei, spring=spring, e=e, length=length, m=m, segments=2)


def test_non_rotating_cantilever_closed_form():
    """w_n = (beta_n L)^2 sqrt(EI / (m L^4))."""
    ei, m, L = 2.0e6, 10.0, 4.0
    w = blade_lag_frequencies(uniform_blade(ei=ei, m=m, length=L), 0.0, count=4)
    exact = np.array(BETA_L) ** 2 * math.sqrt(ei / (m * L ** 4))
    np.testing.assert_allclose(w, exact, rtol=1e-6)


def test_h4_convergence():
    blade = uniform_blade()
    exact = BETA_L[1] ** 2 * math.sqrt(2.0e6 / (10.0 * 4.0 ** 4))
    sizes = np.array([4, 8, 16, 32])
    err = [abs(blade_lag_frequencies(blade, 0.0, elements=int(n), count=2)[1] / exact - 1)
           for n in sizes]
    rate = -np.polyfit(np.log(sizes), np.log(err), 1)[0]
    assert 3.7 < rate < 4.3, (rate, err)


@pytest.mark.parametrize("rpm", [0.0, 300.0, 565.0])
def test_stiff_hinged_blade_tends_to_the_rigid_blade(rpm):
    """EI -> infinity: the hinged beam's first mode is the rigid blade of eq. 35,
    w^2 = (k_xi + e_r Omega^2 S_xi) / J_xixi: a check of P(x) and of -m Omega^2 V together.
    The flexible correction falls as 1/EI (2.4e-5 at EI = 1e9); EI = 1e11 on two elements
    keeps it and the rounding of the stiff pencil below 1e-6."""
    blade = uniform_blade(root="hinged", ei=1.0e11, spring=5.0e4)
    om = rpm * math.pi / 30
    b = rigid_blade(blade)
    expected = math.sqrt((5.0e4 + 0.5 * om ** 2 * b.S_xi) / b.J_xixi)
    got = blade_lag_frequencies(blade, om, elements=2, count=1)[0]
    assert got == pytest.approx(expected, rel=1e-6)


def test_free_hinge_without_offset_is_a_zero_frequency_mode():
    blade = uniform_blade(root="hinged", e=0.0)
    assert blade_lag_frequencies(blade, 30.0, count=1)[0] == pytest.approx(0.0, abs=1e-3)


def test_table8_rotating_cantilever_variant_within_4e_4():
    """Seed Table 8 follows k_xi = J_xixi w_c(Omega)^2 without e_r Omega^2 S_xi (issue 4)."""
    from rotortrain.compare import rotating_cantilever_spring
    from rotortrain.published import TABLE_8

    model = rotortrain.load("leadlag_validation")
    for label, values in TABLE_8.rows.items():
        if "Present" not in label:
            continue
        rpm = TABLE_8.speed(label)
        res = rotortrain.fem.modes(rotating_cantilever_spring(model, rpm), rpm=rpm)
        f = [m.frequency_hz for m in res.modes if not m.rigid_body]
        np.testing.assert_allclose(f, values, rtol=4.2e-4)


def test_rigid_blade_only_rotor_cannot_be_flexible():
    from rotortrain.common import RotortrainError

    rotor = rotortrain.load("xv15_config2").rotors[0]
    with pytest.raises(RotortrainError, match="segment"):
        blade_lag_frequencies(rotor, 10.0)



@pytest.mark.parametrize("name", ["table7_blade_hinged", "table7_blade_hingeless"])
def test_default_mesh_within_1e_6_on_the_first_five_lag_modes(name):
    """README: '--elements N, default 96 per blade, <= 1e-6 on the first five lag modes'.
    The default mesh (fem.beam.DEFAULT_ELEMENTS, the one fem.modes uses) against the TMM
    blade chain (default steps, ~1e-9 of its converged roots: tests/test_tmm_blade.py), at
    rest and at 600 rpm. Measured 2.8e-7 (hinged) and 4.2e-7 (hingeless)."""
    from rotortrain.fem.beam import DEFAULT_ELEMENTS
    from rotortrain.tmm import blade as tmm_blade

    assert DEFAULT_ELEMENTS == 96
    rotor = rotortrain.load(name).rotors[0]
    for rpm in (0.0, 600.0):
        om = rpm * math.pi / 30
        f = blade_lag_frequencies(rotor, om, count=5)
        t = tmm_blade.blade_lag_frequencies(rotor, om, count=5)
        zero = t == 0.0                       # the free hinge at rest (exactly 0 in both)
        assert np.all(f[zero] == 0.0) and zero.sum() == (name.endswith("hinged") and rpm == 0)
        np.testing.assert_allclose(f[~zero], t[~zero], rtol=1e-6, atol=0.0)
