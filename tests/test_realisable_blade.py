"""Issue #14 item 12: the free Table 13 blade is not a mass distribution (eq. 31-34); the
physically constrained fit (rotortrain.xv15.identify_xv15_realisable) beside it.

Truth: explicit point-mass sums of eq. 31-34, the Table 7 blade (a real mass distribution),
central differences of the residual, the TMM back-end re-solving the fitted model, and the
published Tables 13 / 17 at their printed digits."""
import math
from pathlib import Path

import numpy as np
import pytest

import rotortrain
from rotortrain.common import RotortrainError, get_parameter, with_parameters
from rotortrain.identify import chained_jacobian, identify, mapping_chain, predict
from rotortrain.xv15 import (REALISABLE_START, ROTORS, identify_xv15_realisable,
                             realisability, realisable_blade, realisable_mapping,
                             realisable_report, realisable_summary, realisable_unknowns,
                             table13_measurements)

# one xdist worker for the whole module (`make test`: --dist loadgroup): the constrained fit
# (summary, ~3 s) is shared by its tests
pytestmark = pytest.mark.xdist_group("test_realisable_blade")

BLADE = ("J_xixi", "J_xipsi", "J_psipsi", "S_xi")
README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.fixture(scope="module")
def summary():
    """One constrained fit from the neutral start (about 3 s warm; the whole module ~6 s)."""
    return realisable_summary(identify_xv15_realisable())


def test_shipped_free_blade_violates_eq_31_34():
    model = rotortrain.load("xv15_config2")
    free = {k: get_parameter(model, f"r1.{k}") for k in BLADE}
    e_r = get_parameter(model, "r1.root_radius")
    checks = realisability(**free, e_r=e_r)
    assert not checks["J_psipsi >= J_xixi"][2]
    assert not checks["J_xipsi >= J_xixi"][2]
    assert not checks["J_xipsi - J_xixi = e_r S_xi"][2]
    # J_psipsi = J_xixi + 2 e S + e^2 M with J_xixi > 0 bounds e S by J_psipsi / 2
    assert e_r * free["S_xi"] > free["J_psipsi"] / 2
    # no hinge offset of either sign reconciles it: e S from eq. 32 - 31 is negative, but the
    # lag stiffness e Omega^2 S of the fit is positive
    assert free["J_xipsi"] - free["J_xixi"] < 0 < e_r * free["S_xi"]
    for name in ("xv15_config2", "xv15_config1"):
        assert "NOT PHYSICALLY REALISABLE" in rotortrain.load(name).provenance


def test_realisable_blade_is_eq_31_34_of_point_masses():
    """Point masses m_i at r_i outboard of the hinge: eq. 31-34 are plain sums."""
    e, m, r = 0.35, np.array([4.0, 9.0, 2.5]), np.array([0.3, 2.1, 5.0])
    J, S, M = float(m @ r ** 2), float(m @ r), float(m.sum())
    truth = {"J_xixi": J, "J_xipsi": float(m @ (r * (e + r))),
             "J_psipsi": float(m @ (e + r) ** 2), "S_xi": S, "M_b": M}
    got = realisable_blade(J, e * S, S / math.sqrt(M * J), e)
    for k, v in truth.items():
        assert got[k] == pytest.approx(v, rel=1e-13), k
    assert all(ok for _, _, ok in realisability(*(got[k] for k in BLADE), e_r=e).values())
    # one point mass: Cauchy-Schwarz with equality (rho = 1), still realisable
    one = realisable_blade(9.0 * 2.1 ** 2, e * 9.0 * 2.1, 1.0, e)
    assert one["J_xipsi"] ** 2 == pytest.approx(one["J_xixi"] * one["J_psipsi"], rel=1e-13)


def test_a_real_mass_distribution_passes_every_check():
    """The Table 7 blade (segments, eq. 31-34 integrated by common.blade) is realisable."""
    rotor = rotortrain.load("table7_blade_hinged").rotors[0]
    b = rotortrain.common.blade.rigid_blade(rotor)
    checks = realisability(b.J_xixi, b.J_xipsi, b.J_psipsi, b.S_xi, rotor.root_radius)
    assert all(ok for _, _, ok in checks.values()), checks


def test_only_e_S_and_e2_M_enter_the_rigid_blade():
    """The hinge offset is a convention: e_r = 0.4 m and 0.8 m with the same e_r S_xi and
    e_r^2 M_b give the same frequencies (rounding only: 1e-10 relative)."""
    model = rotortrain.load("xv15_config2")
    values = {"J_xixi": 150.0, "e_S_xi": 6.0, "rho": 0.3}
    freqs = []
    for e_r in (0.4, 0.8):
        params = realisable_mapping(e_r)(values)
        params.update({f"{r}.root_radius": e_r for r in ROTORS})
        freqs.append(predict(with_parameters(model, params), table13_measurements()))
    np.testing.assert_allclose(freqs[0], freqs[1], rtol=1e-10)


def test_mapping_jacobian_is_central_differences():
    """identify's Jacobian through a mapping (eigen-sensitivities chained with the mapping's
    derivative) equals central differences of the residual; step 1e-6 on log / logit scales,
    truncation ~1e-12, so 1e-6 relative is margin for the eigen-solver's rounding."""
    model = rotortrain.load("xv15_config2")
    measured, unknowns = table13_measurements(), realisable_unknowns()
    mapping = realisable_mapping(0.4)
    x = np.array([u.to_free(v) for u, v in zip(unknowns, (150.0, 6.0, 0.3))])
    target = np.array([m.frequency_hz for m in measured])

    def rel(free):
        values = {u.name: u.from_free(v) for u, v in zip(unknowns, free)}
        return predict(with_parameters(model, mapping(values)), measured) / target

    values = {u.name: u.from_free(v) for u, v in zip(unknowns, x)}
    analytic = chained_jacobian(with_parameters(model, mapping(values)), measured,
                                mapping_chain(mapping, unknowns, x))
    h = 1e-6
    for j in range(len(x)):
        e = np.zeros(len(x))
        e[j] = h
        fd = (rel(x + e) - rel(x - e)) / (2 * h)
        np.testing.assert_allclose(analytic[:, j], fd, rtol=1e-6, atol=1e-9)


def test_mapping_inputs_are_checked():
    model = rotortrain.load("xv15_config2")
    measured = table13_measurements()
    with pytest.raises(RotortrainError, match="keys are not used"):
        identify(model, measured, [rotortrain.identify.Unknown("J", ("r1.J_xixi",), 150.0)],
                 mapping=lambda v: {"r1.J_xixi": v["J"]})
    with pytest.raises(RotortrainError, match="return J_xipsi"):
        identify(model, measured, [rotortrain.identify.Unknown("c", (), 0.5, "logit")],
                 mapping=lambda v: {"r1.coupling": v["c"]})
    with pytest.raises(RotortrainError, match="no element 'x'"):
        identify(model, measured, [rotortrain.identify.Unknown("J", (), 150.0)],
                 mapping=lambda v: {"x.J_xixi": v["J"]})


def test_constrained_fit_converges_from_a_neutral_start_to_a_realisable_blade(summary):
    res, blade = summary["result"], summary["blade"]
    assert res.success
    for u in res.unknowns:          # the start is not the answer: > ln 2 away on the fit's scale
        assert abs(u.to_free(res.values[u.name]) - u.to_free(REALISABLE_START[u.name])) \
            > math.log(2.0), (u.name, res.values[u.name])
    assert 0.0 < res.values["rho"] < 1.0 and res.values["e_S_xi"] > 0.0
    checks = summary["blade_checks"]
    assert all(ok for _, _, ok in checks.values()), checks
    for r in ROTORS:
        for k in BLADE:
            assert get_parameter(res.model, f"{r}.{k}") == pytest.approx(blade[k], rel=1e-14)
    # first-order optimality: the gradient J^T r of the least squares vanishes (the fit stops
    # on gtol = 1e-14; 1e-6 of |J| |r| is margin for the sensitivity Jacobian's rounding)
    free = [u.to_free(res.values[u.name]) for u in res.unknowns]
    jac = chained_jacobian(res.model, res.measured,
                           mapping_chain(realisable_mapping(summary["e_r"]), res.unknowns, free))
    grad = jac.T @ res.relative_error
    assert np.all(np.abs(grad) <= 1e-6 * np.linalg.norm(jac, axis=0)
                  * np.linalg.norm(res.relative_error))


def test_constrained_fit_is_recomputed_by_both_back_ends(summary):
    """The reported Table 13 fit and Table 17 prediction re-solved: FEM repeats them (1e-12),
    the TMM agrees to 1e-6 relative (its default resolution, measured ~1e-8)."""
    blade = summary["blade"]
    params = {f"{r}.{k}": blade[k] for r in ROTORS for k in BLADE}
    config2 = with_parameters(rotortrain.load("xv15_config2"), params)
    config1 = with_parameters(rotortrain.load("xv15_config1"), params)
    for model, measured, reported in ((config2, summary["table13"], summary["table13_blade"]),
                                      (config1, summary["table17"], summary["table17_blade"])):
        np.testing.assert_allclose(predict(model, measured), reported, rtol=1e-12)
        np.testing.assert_allclose(predict(model, measured, rotortrain.tmm.modes), reported,
                                   rtol=1e-6)


def _shift(measured, f):
    by = {(m.rpm, m.mode): x for m, x in zip(measured, f)}
    return np.array([by[(565.0, m.mode)] - by[(458.0, m.mode)] for m in measured
                     if m.rpm == 565.0])


def test_the_finding_about_the_seed_data(summary):
    """The constrained blade cannot meet Table 13's printed digits (half a unit: 5e-4 Hz), the
    free one can; the misfit is the 458 -> 565 rpm rise, which the realisable blade lacks."""
    pub, fit = summary["table13_published"], summary["table13_blade"]
    assert np.max(np.abs(summary["table13_free"] - pub)) <= 5e-4
    assert np.max(np.abs(fit - pub)) > 5e-4
    measured = summary["table13"]
    seed_rise, fit_rise = _shift(measured, pub), _shift(measured, fit)
    assert np.all(seed_rise[1:] >= 4e-3 - 1e-9)            # printed: +6, +4, +8 mHz
    assert np.all(np.abs(fit_rise) < 1e-3)
    mean = {m.mode: [] for m in measured}
    for m, p in zip(measured, pub):
        mean[m.mode].append(p)
    assert max(abs(x - np.mean(mean[m.mode])) for m, x in zip(measured, fit)) <= 5e-4
    # Table 17: the free blade predicts the rigid rows to their printed digits, the realisable
    # one does not (its misses are of the same 458-vs-565 kind)
    t17 = summary["table17_published"]
    assert np.max(np.abs(summary["table17_blade"] - t17)) > 5e-4


def test_report_provenance_and_readme_state_the_computed_figures(summary):
    text, finding = realisable_report(summary)
    pub, fit = summary["table13_published"], summary["table13_blade"]
    rel13 = f"{np.max(np.abs(fit / pub - 1)):.1e}"
    hz13 = f"{np.max(np.abs(fit - pub)) * 1e3:.1f} mHz"
    hz17 = f"{np.max(np.abs(summary['table17_blade'] - summary['table17_published'])) * 1e3:.1f}"
    assert f"to {rel13} relative ({hz13}" in finding and f"Table 17 to {hz17} mHz" in finding
    assert "its realisability conditions: all hold" in text
    short = rel13.replace("e-0", "e-")                     # 2.7e-04 -> 2.7e-4
    provenance = rotortrain.load("xv15_config2").provenance
    assert f"only to {short}\nrelative ({hz13}" in provenance
    assert f"predicts Table 17 to {hz17} mHz" in provenance
    assert f"predicts Table 17 only to {hz17} mHz" in rotortrain.load("xv15_config1").provenance
    readme = " ".join(README.read_text().split())
    assert f"only to {short} relative ({hz13}" in readme
    assert f"Table 17 to {hz17} mHz" in readme
    measured = summary["table13"]
    rise = _shift(measured, pub)[1:] * 1e3
    mean = {m.mode: [] for m in measured}
    for m, p in zip(measured, pub):
        mean[m.mode].append(p)
    mean_hz = max(abs(x - np.mean(mean[m.mode])) for m, x in zip(measured, fit)) * 1e3
    free, e_r = summary["free"], summary["e_r"]
    free17 = np.max(np.abs(summary["table17_free"] - summary["table17_published"])) * 1e3
    for figure in (f"over the two speeds to {mean_hz:.1f} mHz",
                   f"{min(rise):.0f}–{max(rise):.0f} mHz rise",
                   f"(the free blade: {free17:.1f} mHz)",
                   f"J_ξψ = {free['J_xipsi']:.4g} and J_ψψ = {free['J_psipsi']:.4g} below "
                   f"J_ξξ = {free['J_xixi']:.4g}",
                   f"e_r S_ξ = {e_r * free['S_xi']:.4g} kg m² > J_ψψ/2 = "
                   f"{free['J_psipsi'] / 2:.4g} kg m²"):
        assert figure in readme, figure
    provenance = " ".join(provenance.split())
    for figure in (f"e_r S_xi = {e_r * free['S_xi']:.5g} > J_psipsi / 2 = "
                   f"{free['J_psipsi'] / 2:.4g}", f"(this model: {free17:.1f} mHz)"):
        assert figure in provenance, figure
