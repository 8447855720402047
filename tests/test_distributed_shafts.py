"""Shafts with inertia (issue 16 item 2): the TMM's exact field transfer against closed forms,
the FEM's shaft elements converging to it, sensitivities against central differences, and
the validation of ``[[shaft]] inertia``.

Closed forms (uniform shaft, stiffness k = GJ/L, polar inertia J, beta = omega sqrt(J / k),
end disks J_a at x = 0 and J_b at x = L, r_a = J_a / J, r_b = J_b / J), from the dynamic
stiffness (k beta / sin beta) [[cos beta, -1], [-1, cos beta]] - omega^2 diag(J_a, J_b):

* free-free, no disks: beta = n pi;  clamped-free, no disk: beta = (n - 1/2) pi;
* free-free with disks: sin beta (r_a r_b beta^2 - 1) - beta cos beta (r_a + r_b) = 0;
* clamped at x = 0, tip disk J_b: beta tan beta = 1 / r_b.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from rotortrain import fem, tmm
from rotortrain.cli import main
from rotortrain.common import RotortrainError, loads, with_parameters

K, J = 1.0e4, 2.0
W0 = math.sqrt(K / J)            # omega = beta W0


def shaft_text(ja=0.0, jb=0.0, grounded=False, damping=0.0, reverse=False, inertia=J):
    """TOML of disks a, b joined by the shaft s (``inertia`` as written, e.g. 'nan')."""
    ends = '["b", "a"]' if reverse else '["a", "b"]'
    return f'''schema = 1
name = "uniform"
[[disk]]
id = "a"
inertia = {ja}
{"grounded = true" if grounded else ""}
[[disk]]
id = "b"
inertia = {jb}
[[shaft]]
id = "s"
between = {ends}
stiffness = {K}
inertia = {inertia}
damping = {damping}
'''


def shaft_model(**kwargs):
    return loads(shaft_text(**kwargs))


def _roots(f, n, step=0.05):
    """The first n roots beta > 0 of f, bracketed on a grid and polished by brentq."""
    out, b = [], 1e-6
    while len(out) < n:
        if f(b) * f(b + step) < 0:
            r = brentq(f, b, b + step, xtol=1e-15, rtol=1e-15)
            if abs(f(r)) < 1e-6:          # a root, not a pole of tan
                out.append(r)
        b += step
    return np.array(out)


def _free_free_disks(ra, rb):
    return lambda b: (math.sin(b) * (ra * rb * b * b - 1) - b * math.cos(b) * (ra + rb)) / b


def _clamped_tip(rb):
    return lambda b: b * math.sin(b) - math.cos(b) / rb


CASES = {
    "free-free": (dict(), np.arange(1, 7) * math.pi),
    "clamped-free": (dict(grounded=True), (np.arange(1, 7) - 0.5) * math.pi),
    "free-free, end disks": (dict(ja=1.3, jb=0.7), _roots(_free_free_disks(0.65, 0.35), 6)),
    "clamped-free, tip disk": (dict(grounded=True, jb=0.7), _roots(_clamped_tip(0.35), 6)),
}


@pytest.mark.parametrize("case", CASES)
def test_tmm_equals_closed_form(case):
    kwargs, beta = CASES[case]
    model = shaft_model(**kwargs)
    r = tmm.modes(model, count=6 + (0 if kwargs.get("grounded") else 1))
    omega = r.s.imag[~r.rigid_body]
    np.testing.assert_allclose(omega, beta * W0, rtol=1e-10)
    assert r.rigid_body.sum() == (0 if kwargs.get("grounded") else 1)


def test_tmm_clamped_free_shape_and_torque():
    """theta(x) = sin(beta x / L): tip 1, root 0; the torque at the clamped end (first of
    ``between``) k beta cos 0 / sin beta = +-k beta; both orientations of ``between``."""
    r = tmm.modes(shaft_model(grounded=True), count=3)
    beta = (np.arange(1, 4) - 0.5) * math.pi
    np.testing.assert_allclose(r.shapes, [[0.0, 1.0]] * 3, atol=1e-12)
    np.testing.assert_allclose(r.shaft_torques[:, 0], K * beta / np.sin(beta), rtol=1e-9)
    # first end at the free tip: the torque there is 0 (free end, no disk)
    r2 = tmm.modes(shaft_model(grounded=True, reverse=True), count=3)
    assert np.max(np.abs(r2.shaft_torques)) < 1e-9 * K


def test_fem_default_within_1e5_of_exact():
    for kwargs, beta in CASES.values():
        model = shaft_model(**kwargs)
        r = fem.modes(model, count=3 + (0 if kwargs.get("grounded") else 1))
        omega = r.s.imag[~r.rigid_body]
        err = np.abs(omega - beta[:3] * W0) / (beta[:3] * W0)
        assert err.max() < 1e-5, (kwargs, err)


def test_fem_converges_at_second_order():
    """Lumped-mass elements: error ~ beta^2 / (24 N^2); doubling N divides it by 4."""
    model = shaft_model(ja=1.3, jb=0.7)
    exact = tmm.modes(model, count=4).s.imag[1:]
    errs = [np.abs(fem.modes(model, count=4, shaft_elements=n).s.imag[1:] - exact) / exact
            for n in (20, 40, 80)]
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    np.testing.assert_allclose(rates, 2.0, atol=0.02)


TREE = '''schema = 1
name = "tree"
[[disk]]
id = "g"
inertia = 1.0
grounded = true
[[disk]]
id = "a"
inertia = 0.5
[[disk]]
id = "b"
inertia = 0.8
[[disk]]
id = "c"
inertia = 0.3
[[disk]]
id = "d"
inertia = 0.2
[[shaft]]
id = "s1"
between = ["g", "a"]
stiffness = 2e4
inertia = 0.4
[[shaft]]
id = "s2"
between = ["b", "a"]
stiffness = 1e4
inertia = 1.1
[[gear]]
id = "m"
between = ["b", "c"]
ratio = 2.0
[[shaft]]
id = "s3"
between = ["c", "d"]
stiffness = 5e3
'''


def test_fem_refined_equals_tmm_shapes_and_torques():
    """A tree: gear, massless shaft, shafts with inertia in both orientations (child end
    first and parent end first), to a disk at rest too; FEM at 1600 elements = TMM to the
    FEM's h^2 error."""
    model = loads(TREE)
    a = tmm.modes(model, count=6)
    b = fem.modes(model, count=6, shaft_elements=1600)
    np.testing.assert_allclose(b.s.imag, a.s.imag, rtol=2e-6)
    assert a.coordinates == b.coordinates and a.shafts == b.shafts
    np.testing.assert_allclose(b.shapes, a.shapes, atol=2e-5)
    scale = np.abs(a.shaft_torques).max(axis=1, keepdims=True)
    np.testing.assert_allclose(b.shaft_torques / scale, a.shaft_torques / scale, atol=2e-4)
    assert a.diagnostics["certificate_ok"]


@pytest.mark.parametrize("kwargs", [dict(ja=1.3, jb=0.7, damping=2.0),
                                    dict(jb=0.7, grounded=True, damping=5.0)])
def test_tmm_damped_certified_and_fem_converges_to_it(kwargs):
    """Kelvin-Voigt shaft (kappa = k + s c): the TMM's damped roots (Newton from the undamped
    ones, winding 1 around each and around all of them) are the limit of the FEM's complex
    roots, which approach them at the h^2 rate; shapes and first-end torques agree."""
    model = shaft_model(**kwargs)
    a = tmm.modes(model, count=5)
    assert a.diagnostics["certificate_ok"] and a.diagnostics["max_relative_residual"] < 1e-10
    osc = a.s[a.s.imag > 0][:3]
    errs = []
    for n in (20, 40):
        b = fem.modes(model, fmax=float(osc[-1].imag) / (2 * np.pi) * 1.01, shaft_elements=n)
        errs.append(np.abs(b.s[b.s.imag > 0][:3] - osc) / np.abs(osc))
    np.testing.assert_allclose(np.log2(errs[0] / errs[1]), 2.0, atol=0.1)
    assert errs[1].max() < 3e-3
    ia, ib = np.flatnonzero(a.s.imag > 0)[:3], np.flatnonzero(b.s.imag > 0)[:3]
    np.testing.assert_allclose(b.shapes[ib], a.shapes[ia], atol=2e-3)
    scale = np.abs(a.shaft_torques[ia]).max()
    np.testing.assert_allclose(b.shaft_torques[ib] / scale, a.shaft_torques[ia] / scale,
                               atol=2e-2)


def test_fem_sensitivity_equals_central_differences():
    """FEM analytic ds/dp of SHAFT.inertia, SHAFT.stiffness and a disk = central differences
    of the FEM on the same mesh (to 1e-6), and = the TMM's central differences to the mesh
    error."""
    model = shaft_model(ja=1.3, jb=0.7)
    keys = ["s.inertia", "s.stiffness", "a.inertia"]
    r = fem.sensitivity(model, count=4, params=keys, shaft_elements=80)
    lam_s = -2.0 * r.s[1:, None] * r.ds[1:]        # d lambda/dp, lambda = omega^2
    h = 1e-5
    for q, key in enumerate(keys):
        v = {"s.inertia": J, "s.stiffness": K, "a.inertia": 1.3}[key]
        lam = [fem.modes(with_parameters(model, {key: v * f}), count=4,
                         shaft_elements=80).s.imag[1:] ** 2 for f in (1 + h, 1 - h)]
        fd = (lam[0] - lam[1]) / (2 * h * v)
        np.testing.assert_allclose(lam_s[:, q].real, fd, rtol=1e-6)
        lam_t = [tmm.modes(with_parameters(model, {key: v * f}), count=4).s.imag[1:] ** 2
                 for f in (1 + h, 1 - h)]
        np.testing.assert_allclose(lam_s[:, q].real, (lam_t[0] - lam_t[1]) / (2 * h * v),
                                   rtol=5e-3)


@pytest.mark.parametrize("kwargs", [dict(ja=1.3, jb=0.7), dict(jb=0.7, grounded=True),
                                    dict(ja=1.3, jb=0.7, damping=2.0)])
def test_tmm_sensitivity_equals_central_differences(kwargs):
    """TMM forward mode through the field transfer (d/dk, d/dc, d/dJ of the wave terms):
    ds/dp = central differences of the TMM's own roots to 1e-7 (undamped and damped)."""
    model = shaft_model(**kwargs)
    keys = ["s.inertia", "s.stiffness", "b.inertia"] + (["s.damping"] if kwargs.get("damping")
                                                        else [])
    r = tmm.sensitivity(model, count=4, params=keys)
    moving = ~r.rigid_body
    h = 1e-6
    for q, key in enumerate(keys):
        v = {"s.inertia": J, "s.stiffness": K, "b.inertia": 0.7,
             "s.damping": kwargs.get("damping")}[key]
        s = [tmm.modes(with_parameters(model, {key: v * f}), count=4).s for f in (1 + h, 1 - h)]
        fd = (s[0] - s[1]) / (2 * h * v)
        np.testing.assert_allclose(r.ds[moving, q], fd[moving], rtol=1e-7,
                                   atol=1e-9 * np.abs(fd[moving]).max())


@pytest.mark.parametrize("value, words", [
    ("-1.0", "shaft 's': field 'inertia': must be >= 0"),
    ("nan", "shaft 's': field 'inertia': must be finite"),
    ("true", "shaft 's': field 'inertia': must be a number"),
])
def test_bad_inertia_exit_2(tmp_path, capsys, value, words):
    path = tmp_path / "bad.toml"
    path.write_text(shaft_text(1.0, 1.0, inertia=value))
    assert main(["modes", str(path)]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err, err


def test_massless_disk_needs_a_shaft_with_inertia():
    with pytest.raises(RotortrainError, match="disk 'b': field 'inertia': must be > 0"):
        loads(shaft_text(1.0, 0, inertia=0))


def test_refusals_name_the_shaft(tmp_path, capsys):
    """What the TMM does not take is refused naming shaft and field (never a massless
    answer); --shaft-elements is FEM-only; a bad element count is refused."""
    damped = shaft_model(ja=1.0, jb=1.0, damping=1.0)
    with pytest.raises(RotortrainError, match="shaft_elements.*800 \\(the default\\).*"
                                              "above the limit of 500.*--solver tmm"):
        fem.modes(damped, count=3)
    with pytest.raises(RotortrainError, match="shaft 's': field 'inertia': fmax = inf"):
        tmm.frequencies(shaft_model(ja=1.0, jb=1.0), fmax=math.inf)
    with pytest.raises(RotortrainError, match="shaft_elements"):
        fem.modes(shaft_model(ja=1.0, jb=1.0), count=3, shaft_elements=0)
    with pytest.raises(RotortrainError, match="shaft 's': field 'inertia': a shaft with"):
        fem.physical_matrices(shaft_model(ja=1.0, jb=1.0))
    path = tmp_path / "m.toml"
    path.write_text(shaft_text(1.0, 1.0))
    assert main(["modes", str(path), "--solver", "tmm", "--shaft-elements", "10"]) == 2
    err = capsys.readouterr().err
    assert "--shaft-elements is not used by the tmm back-end" in err, err
    assert main(["modes", str(path), "--solver", "fem", "--shaft-elements", "40",
                 "--count", "3"]) == 0
    assert main(["modes", str(path), "--solver", "tmm", "--count", "3"]) == 0
    assert main(["sensitivity", str(path), "--count", "3", "--shaft-elements", "40"]) == 0
    assert main(["roots", str(path), "--fmax", "1e12"]) == 2
    assert "the TMM lists at most 100000" in capsys.readouterr().err


def test_opentorsion_shaft_inertia_round_trip():
    from rotortrain import convert

    model = shaft_model(ja=1.0, jb=0.5)
    data = convert.to_assembly_dict(model)
    assert data["shafts"][0]["I"] == J / 6       # openTorsion's mass matrix I [[2, 1], [1, 2]]
    back = convert.from_assembly_dict(data)
    assert back.shafts[0].inertia == J and back.shafts[0].stiffness == K


def test_interconnect_example():
    """The bundled xv15_config1_interconnect: TMM = FEM (default mesh) to 2e-5 on its
    default listing (drive train + 5 per shaft); the massless limit (J x 1e-9) is the bundled
    xv15_config1_drivetrain to 1e-10; the shifts its provenance states."""
    import rotortrain

    model = rotortrain.load("xv15_config1_interconnect")
    base = tmm.modes(rotortrain.load("xv15_config1_drivetrain")).frequencies_hz
    a, b = tmm.modes(model), fem.modes(model)
    assert len(a.s) == len(b.s) == 7 + 2 * 5
    np.testing.assert_allclose(b.frequencies_hz, a.frequencies_hz, rtol=2e-5)
    small = with_parameters(model, {"KCG1.inertia": 0.07875e-9, "KCG2.inertia": 0.07875e-9})
    np.testing.assert_allclose(tmm.modes(small, count=7).frequencies_hz, base, rtol=1e-10)
    shift = a.frequencies_hz[1:7] / base[1:7] - 1.0
    assert np.all(np.abs(shift[:4]) < 0.005) and -0.05 < shift[4] < -0.03, shift
    assert abs(a.frequencies_hz[5] - 129.2) < 0.05
    clamped = np.sqrt(3.17e4 / 0.07875) / 2.0       # pi sqrt(k / J) / (2 pi), Hz
    assert np.any(np.abs(a.frequencies_hz / clamped - 1.0) < 0.01)


def test_converge_shows_the_fem_rate(capsys):
    assert main(["converge", "xv15_config1_interconnect", "--count", "3"]) == 0
    out = capsys.readouterr().out
    assert "observed rate: h^2.0" in out, out


def test_rotor_model_with_shafts_with_inertia():
    """xv15_config1 (rotors, collective) with inertia on its interconnect shafts, at rest and
    at 565 rpm: TMM = FEM (100 elements, below the damped/rotor mesh limit) to its h^2 error."""
    import rotortrain

    model = with_parameters(rotortrain.load("xv15_config1"),
                            {"KCG1.inertia": 0.07875, "KCG2.inertia": 0.07875})
    for rpm in (0.0, 565.0):
        a = tmm.modes(model, rpm=rpm, count=8)
        b = fem.modes(model, rpm=rpm, count=8, shaft_elements=100)
        assert a.diagnostics["certificate_ok"]
        np.testing.assert_allclose(b.s.imag, a.s.imag, rtol=3e-6)


def test_campbell_cli_with_shafts_with_inertia(tmp_path, capsys):
    """rotortrain campbell on a rotor model with shafts with inertia: TMM (exact) and FEM
    (--shaft-elements 30) give the same critical speeds to the FEM's mesh error; the TMM
    refuses --shaft-elements (exit 2)."""
    import json

    import rotortrain
    from rotortrain.common import model_to_dict

    model = with_parameters(rotortrain.load("xv15_config1"),
                            {"KCG1.inertia": 0.07875, "KCG2.inertia": 0.07875})
    path = tmp_path / "m.json"
    path.write_text(json.dumps(model_to_dict(model)))
    crit = {}
    for solver, extra in (("tmm", []), ("fem", ["--shaft-elements", "30"])):
        assert main(["campbell", str(path), "--rpm", "0:600:2", "--count", "4", "--solver",
                     solver, "--json"] + extra) == 0
        doc = json.loads(capsys.readouterr().out)
        crit[solver] = sorted(c["rpm"] for c in doc["critical_speeds"])
    np.testing.assert_allclose(crit["fem"], crit["tmm"], rtol=1e-5)
    assert main(["campbell", str(path), "--rpm", "0:600:3", "--solver", "tmm",
                 "--shaft-elements", "10"]) == 2
    assert "--shaft-elements is not used by the tmm back-end" in capsys.readouterr().err
