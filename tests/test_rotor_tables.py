"""Seed Tables 8, 13 (fit) and 17 (prediction); the identification is reproducible."""
import numpy as np
import pytest

import rotortrain
from rotortrain.common import RotortrainError, get_parameter, loads, with_parameters
from rotortrain.identify import Measured, Unknown, identify, predict
from rotortrain.published import TABLE_8, TABLE_13, TABLE_17

from conftest import toml_model


def rows(table, kind):
    return {table.speed(label): np.array(values) for label, values in table.rows.items()
            if kind in label}


def elastic(model, rpm, modes):
    f = [m.frequency_hz for m in rotortrain.fem.modes(model, rpm=rpm) if not m.rigid_body]
    return np.array([f[i - 1] for i in modes])


@pytest.mark.parametrize("rpm", [565.0, 458.0])
def test_table13_rigid_blade_rows_at_printed_digits(rpm):
    model = rotortrain.load("xv15_config2")
    published = rows(TABLE_13, "Rigid Blade")[rpm]
    got = elastic(model, rpm, TABLE_13.mode_indices())
    assert np.all(np.abs(got - published) <= 5e-4), got - published


@pytest.mark.parametrize("rpm", [565.0, 458.0])
def test_table17_predicted_at_printed_digits(rpm):
    """Configuration 1 with the rotor fitted to configuration 2: a genuine prediction."""
    model = rotortrain.load("xv15_config1")
    published = rows(TABLE_17, "Rigid Blade")[rpm]
    got = elastic(model, rpm, TABLE_17.mode_indices())
    # half a unit of the last printed digit; "28.0" at 565 rpm is printed with one decimal
    allowed = np.array([5e-4, 5e-4, 0.05, 5e-4] if rpm == 565.0 else [5e-4] * 4)
    assert np.all(np.abs(got - published) <= allowed), got - published


def test_both_configurations_carry_the_same_rotor():
    a, b = rotortrain.load("xv15_config2"), rotortrain.load("xv15_config1")
    assert [r.rigid_blade for r in a.rotors] == [r.rigid_blade for r in b.rotors]
    assert len(a.rotors) == 2 and a.rotors[0].lag_spring == 2.4318e6


def test_identification_from_neutral_start_reproduces_shipped_blade():
    """Re-fit from a neutral start: Table 13 at its printed digits, the shipped values within
    the fit's own 1-sigma, and the refitted rotor still predicts Table 17."""
    from rotortrain.xv15 import identify_xv15_rotor

    result = identify_xv15_rotor()
    assert result.success
    published = np.array([m.frequency_hz for m in result.measured])
    assert np.all(np.abs(result.fitted_hz - published) <= 5e-4)
    shipped = rotortrain.load("xv15_config2")
    for u in result.unknowns:
        value, sigma = result.values[u.name], result.standard_error[u.name]
        ship = get_parameter(shipped, f"r1.{u.name}")
        distance = abs(u.to_free(ship) - u.to_free(value))
        assert distance <= max(sigma, 1e-6), (u.name, ship, value, sigma)
    assert result.standard_error["J_psipsi"] < 1e-3        # the well-determined one
    # and the rest is not: README "Jacobian condition number ≈ 3e3" (one significant digit;
    # measured 3326)
    assert 2.5e3 <= result.condition_number < 3.5e3
    refit_config1 = rotortrain.load("xv15_config1")
    blade = result.model.rotors[0].rigid_blade
    for r in refit_config1.rotors:
        refit_config1 = rotortrain.common.replace_element(refit_config1, r.id, rigid_blade=blade)
    for rpm, published in rows(TABLE_17, "Rigid Blade").items():
        allowed = np.array([5e-4, 5e-4, 0.05, 5e-4] if rpm == 565.0 else [5e-4] * 4)
        got = elastic(refit_config1, rpm, TABLE_17.mode_indices())
        assert np.all(np.abs(got - published) <= allowed), (rpm, got - published)


def test_table8_printed_spring_is_not_reproduced_and_the_fitted_one_is_at_0_rpm():
    model = rotortrain.load("leadlag_validation")
    pub = rows(TABLE_8, "Present")
    printed = elastic(model, 0.0, (1, 2))
    assert 96.0 < printed[1] < 98.0                     # far from 76.7735
    fitted = with_parameters(model, {"r1.k_xi": 1.50978e6})
    np.testing.assert_allclose(elastic(fitted, 0.0, (1, 2)), pub[0.0], rtol=1e-5)
    for rpm in (200.0, 350.0):                           # constant k_xi cannot follow
        assert abs(elastic(fitted, rpm, (1, 2))[1] / pub[rpm][1] - 1) > 0.01


def test_table8_no_constant_spring_reproduces_the_rotating_rows():
    """README: 'no constant k_xi reproduces the rotating rows'. f2 rises with k_xi at every
    speed, so the k_xi that reproduces Table 8's f2 at 0 rpm and the one at 350 rpm bound
    every candidate; the best constant k_xi balances the two errors, and that smallest
    possible worst error is far above the table's printed digits (measured: k_xi 1.510e6
    vs 1.748e6, balanced error 3.5 %)."""
    import scipy.optimize

    model = rotortrain.load("leadlag_validation")
    pub = rows(TABLE_8, "Present")

    def f2(k, rpm):
        return elastic(with_parameters(model, {"r1.k_xi": k}), rpm, (2,))[0]

    k_at = {rpm: scipy.optimize.brentq(lambda k: f2(k, rpm) - pub[rpm][1], 1e5, 3e6,
                                       xtol=1.0) for rpm in (0.0, 350.0)}
    assert k_at[350.0] / k_at[0.0] > 1.1
    err = {rpm: (lambda k, rpm=rpm: f2(k, rpm) / pub[rpm][1] - 1) for rpm in (0.0, 350.0)}
    best = scipy.optimize.brentq(lambda k: err[0.0](k) + err[350.0](k), k_at[0.0],
                                 k_at[350.0], xtol=1.0)
    assert err[0.0](best) > 0.01 and err[350.0](best) < -0.01


def two_disk(k):
    return loads(toml_model(f"""
        [[disk]]
        id = "a"
        inertia = 3.0
        [[disk]]
        id = "b"
        inertia = 5.0
        [[shaft]]
        id = "s"
        between = ["a", "b"]
        stiffness = {k}
        """))


def test_identify_recovers_a_closed_form_stiffness():
    truth = 7.0e4
    f = np.sqrt(truth * 8.0 / 15.0) / (2 * np.pi)
    res = identify(two_disk(1.0e3), [Measured(0.0, 1, f)], [Unknown("k", ("s.stiffness",), 1e3)])
    assert res.values["k"] == pytest.approx(truth, rel=1e-10)
    assert get_parameter(res.model, "s.stiffness") == pytest.approx(truth, rel=1e-10)


def test_identify_refuses_bad_problems():
    model = two_disk(1.0)
    with pytest.raises(RotortrainError, match="under-determined"):
        identify(model, [Measured(0.0, 1, 1.0)],
                 [Unknown("k", ("s.stiffness",), 1.0), Unknown("j", ("a.inertia",), 1.0)])
    with pytest.raises(RotortrainError, match="no element 'x'"):
        identify(model, [Measured(0.0, 1, 1.0)], [Unknown("k", ("x.stiffness",), 1.0)])
    with pytest.raises(RotortrainError, match="2 elastic modes|1 elastic modes"):
        predict(model, [Measured(0.0, 3, 1.0)])


def test_identification_jacobian_is_the_sensitivities():
    """identify's Jacobian comes from the eigen-sensitivities (eq. 14c), chain rule through
    the tied keys and the coupling parameter: it equals central differences."""
    from rotortrain.identify import frequency_jacobian
    from rotortrain.xv15 import blade_unknowns, table13_measurements

    model = rotortrain.load("xv15_config2")
    measured, unknowns = table13_measurements(), blade_unknowns()
    analytic = frequency_jacobian(model, measured, unknowns)
    x = np.array([u.to_free(get_parameter(model, u.keys[0])) for u in unknowns])
    target = np.array([m.frequency_hz for m in measured])

    def rel(free):
        values = {k: u.from_free(v) for u, v in zip(unknowns, free) for k in u.keys}
        return predict(with_parameters(model, values), measured) / target

    h = 1e-6
    for j in range(len(x)):
        e = np.zeros(len(x))
        e[j] = h
        fd = (rel(x + e) - rel(x - e)) / (2 * h)
        np.testing.assert_allclose(analytic[:, j], fd, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("measured, unknowns, needle", [
    ([Measured(565.0, 1, -1.0)], [Unknown("J", ("r1.J_psipsi",), 250.0)], "frequency_hz"),
    ([Measured(565.0, 1, 0.0)], [Unknown("J", ("r1.J_psipsi",), 250.0)], "frequency_hz"),
    ([Measured(565.0, 1, float("nan"))], [Unknown("J", ("r1.J_psipsi",), 250.0)],
     "frequency_hz"),
    ([Measured(565.0, 1.5, 1.0)], [Unknown("J", ("r1.J_psipsi",), 250.0)], "mode"),
    ([Measured(565.0, 1, 1.0)], [Unknown("J", (), 250.0)], "keys"),
    ([Measured(565.0, 1, 1.0)], [Unknown("J", ("r1.J_psipsi",), -5.0)], "initial"),
    ([Measured(565.0, 1, 1.0), Measured(565.0, 2, 11.0)],
     [Unknown("a", ("r1.J_psipsi",), 250.0), Unknown("b", ("r1.J_psipsi",), 260.0)],
     "two unknowns"),
])
def test_identify_bad_inputs_are_clear_errors(measured, unknowns, needle):
    with pytest.raises(RotortrainError, match=needle):
        identify(rotortrain.load("xv15_config2"), measured, unknowns)
