"""FEM eigen-sensitivities (eq. 14c): classical formula, finite differences, seed findings."""
import json

import numpy as np
import pytest

import rotortrain
from rotortrain.cli import main
from rotortrain.common import get_parameter, loads, with_parameters
from rotortrain.fem.sensitivity import eigen_sensitivities, reduced_derivatives, sensitivity_keys
from rotortrain.sensitivity_report import finite_differences

from conftest import toml_model


def check_against_fd(model, rpm=0.0, rotor=None, keys=None, steps=(1e-4, 1e-5)):
    """FEM ds/dp against central differences at two steps (the better one counts: a large
    step suffers truncation, a small one the eigen-solver's rounding). Modes closer than 1e-3
    to a neighbour are left out: a finite step splits them beyond the linear range."""
    res, sens = eigen_sensitivities(model, rpm=rpm, keys=keys, rotor=rotor)
    s_all = res.eigenvalues
    checked = 0
    for key in keys or sensitivity_keys(model):
        fds = [finite_differences(model, key, rpm, rotor, step=h) for h in steps]
        if any(fd is None for fd in fds):
            continue
        p = abs(get_parameter(model, key)) if not key.endswith(".speed") else rpm * np.pi / 30
        for i, mode in enumerate(res.modes):
            gaps = [abs(z - mode.eigenvalue) for j, z in enumerate(s_all) if j != i]
            if mode.rigid_body or sens[i].repeated > 1 or \
                    min(gaps) < 1e-3 * abs(mode.eigenvalue):
                continue
            a = sens[i].ds[key]
            weight = p / abs(mode.eigenvalue)
            # 1e-5 relative on significant entries; on the others eigenvalue noise / step:
            # 1e-8 (SVD, ~1e-15) or 1e-6 (QZ, ~1e-11) of the normalised scale
            floor = 1e-6 if mode.damped else 1e-8
            err = min(abs(a - fd[i]) - 1e-5 * abs(fd[i]) for fd in fds)
            assert err <= floor / weight, (key, mode.index, a, [fd[i] for fd in fds])
            checked += 1
    return checked


def test_near_degenerate_pair_against_a_small_step():
    """xv15_config1's two lead-lag modes are 2e-6 apart: a step of 1e-9 stays linear."""
    model = rotortrain.load("xv15_config1")
    res, sens = eigen_sensitivities(model, rpm=458.0, keys=["r1.J_xixi"])
    fd = finite_differences(model, "r1.J_xixi", 458.0, step=1e-9)
    pair = [i for i, m in enumerate(res.modes) if 700 < m.omega_rad_s < 750]
    assert len(pair) == 2 and all(sens[i].repeated == 1 for i in pair)
    for i in pair:
        assert abs(sens[i].ds["r1.J_xixi"] - fd[i]) <= 1e-4 * abs(fd[i])


@pytest.mark.parametrize("name, rpm", [("wang_xia_2022", 0.0), ("xv15_config2_drivetrain", 0.0),
                                       ("xv15_config1_drivetrain", 0.0),
                                       ("leadlag_validation", 200.0), ("xv15_config2", 565.0),
                                       ("xv15_config1", 458.0)])
def test_fem_sensitivities_match_central_differences(name, rpm):
    assert check_against_fd(rotortrain.load(name), rpm) > 10


@pytest.mark.parametrize("rotor", ["collective", "mbc", "blades"])
def test_damped_rotor_sensitivities_match_differences(rotor):
    model = with_parameters(rotortrain.load("leadlag_validation"), {"r1.c_xi": 1000.0})
    assert check_against_fd(model, 300.0, rotor) > 10


def test_undamped_classical_formula():
    """d lambda/dp = phi^T (K_p - lambda M_p) phi / phi^T M phi on the reduced matrices."""
    model = rotortrain.load("wang_xia_2022")
    res = rotortrain.fem.sensitivity(model)
    Mq, _, Kq, _, _ = rotortrain.fem.reduced_matrices(model)
    roots = rotortrain.fem.mcs_projection(model)[1]
    for mode in res.modes[1:]:
        phi = np.array([mode.shape[r] for r in roots])
        lam = mode.omega_rad_s ** 2
        for key in ("d3.inertia", "s2.stiffness", "g2.ratio", "d9.inertia"):
            dM, _, dK = reduced_derivatives(model, key)
            classical = phi @ (dK - lam * dM) @ phi / (phi @ Mq @ phi)
            assert mode.sensitivity[key] == pytest.approx(classical, rel=1e-9, abs=1e-12)


def test_seed_findings_wang_xia():
    """Seed 4.1.2: disks 2, 3, 7 dominate (elastic) mode 3, disks 8, 9 mode 5."""
    res = rotortrain.fem.sensitivity(rotortrain.load("wang_xia_2022"), params=["inertia"])
    elastic = [m for m in res.modes if not m.rigid_body]
    for number, dominant in ((3, {"d2", "d3", "d7"}), (5, {"d8", "d9"})):
        norm = {k.split(".")[0]: abs(v) for k, v in elastic[number - 1].sensitivity_normalised.items()}
        top = sorted(norm, key=norm.get, reverse=True)[:len(dominant)]
        assert set(top) == dominant, (number, top)


def test_seed_finding_xv15_mode1_is_rotor_inertia():
    """Seed 5.1.5: among the inertias, mode 1 depends (almost) only on the rotor J_psipsi."""
    res = rotortrain.fem.sensitivity(rotortrain.load("xv15_config2"), rpm=565.0,
                                     params=["inertia", "J_xixi", "J_xipsi", "J_psipsi"])
    first = [m for m in res.modes if not m.rigid_body][0].sensitivity_normalised
    rotor = abs(first["r1.J_psipsi"]) + abs(first["r2.J_psipsi"])
    others = max(abs(v) for k, v in first.items() if "J_psipsi" not in k)
    assert rotor > 0.9 and others < 0.05 * rotor


def test_repeated_roots_report_branches():
    body = '[[disk]]\nid = "hub"\ninertia = 2.0\n'
    for i in range(3):
        body += (f'[[disk]]\nid = "b{i}"\ninertia = 0.5\n[[shaft]]\nid = "k{i}"\n'
                 f'between = ["hub", "b{i}"]\nstiffness = 50.0\n')
    model = loads(toml_model(body))
    res = rotortrain.fem.sensitivity(model, params=["b0.inertia"])
    double = [m for m in res.modes if abs(m.omega_rad_s - 10.0) < 1e-9]
    assert len(double) == 2 and all("repeated root" in m.sensitivity_note for m in double)
    # only branch 0 changes: one branch moves (d lambda/dJ0 = -lambda/J0 * 2/3 for the mode with
    # blade 0 in it, closed form for the star) and the other branch stays at k/J
    values = sorted(m.sensitivity["b0.inertia"] for m in double)
    assert values[1] == pytest.approx(0.0, abs=1e-9)
    # trace check: the sum of the branch derivatives equals the sum of phi^T(-lambda M_p)phi
    # over an M-orthonormal basis of the cluster; for this star it is -lambda * 2/3 / J0
    assert values[0] == pytest.approx(-100.0 * (2.0 / 3.0) / 0.5, rel=1e-9)


def test_cli_sensitivity_json_and_plot(tmp_path, capsys):
    png = tmp_path / "bars.png"
    assert main(["sensitivity", "wang_xia_2022", "--solver", "fem", "--params",
                 "inertia,stiffness", "--json", "--plot", str(png)]) == 0
    doc = json.loads(capsys.readouterr().out)
    mode = doc["modes"][3]
    assert set(mode["sensitivity"]) == {f"d{i}.inertia" for i in range(1, 11)} | \
        {f"s{i}.stiffness" for i in range(1, 7)}
    assert mode["sensitivity"]["d7.inertia"] < 0 < mode["sensitivity"]["s2.stiffness"]
    assert png.stat().st_size > 10_000


def test_cli_sensitivity_speed_key_and_bad_params(capsys):
    assert main(["sensitivity", "xv15_config2", "--rpm", "565", "--params", "speed", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["modes"][1]["sensitivity"]) == {"r1.speed", "r2.speed"}
    assert main(["sensitivity", "wang_xia_2022", "--params", "colour"]) == 2
    assert "colour" in capsys.readouterr().err


def test_damping_sensitivity_of_an_undamped_model_is_kept_complex():
    """A first damper moves Re s, not w^2: ds/dc is reported in sensitivity_damping and agrees
    with a central difference (both back-ends), Richardson-extrapolated.

    c < 0 is refused (c = 0 is the boundary), but the central difference needs no solve
    there: with no gyroscopic term (C = 0 at c = 0, asserted) Q(s; c) = s^2 M + s c C_c + K
    is real, so Q(-conj s; -c) = conj Q(s; c) and the branch through i w has
    s(-h) = -conj s(h). Hence (s(h) - s(-h)) / 2h = Re s(h) / h exactly (imaginary part 0),
    D(h) = ds/dc + O(h^2). The damped roots come from the TMM (its damped rigid-blade search
    resolves Re s to ~1e-13 of itself: D(h) - ds/dc falls exactly as h^2 down to 1e-12 at
    h = 0.5, measured; the FEM's QZ has ~1e-11 |s| of rounding on Re s, up to 5 % of these
    tiny Re s). Richardson R = (4 D(1) - D(2)) / 3 leaves O(h^4); the tolerance is the
    plain difference's truncation estimate |D(1) - D(2)| / 3 (3.5e-12 .. 1e-7 of R here,
    which R beats by the ratio h^2 again; measured |ds - R| <= 0.021 of it) plus a rounding
    floor of 1e-11 |R| (100 x the TMM roots' measured relative accuracy)."""
    from rotortrain.fem.modes import reduced_matrices

    model = rotortrain.load("xv15_config2")
    assert not np.any(reduced_matrices(model, "mcs", 565.0)[1])   # no gyroscopic term
    damped = {h: rotortrain.tmm.modes(with_parameters(model, {"r1.c_xi": h}),
                                      rpm=565.0).eigenvalues
              for h in (1.0, 2.0)}              # N m s/rad: small against critical damping
    for solve in (rotortrain.fem.sensitivity, rotortrain.tmm.sensitivity):
        res = solve(model, rpm=565.0, params=["r1.c_xi"])
        checked = 0
        for mode in res.modes:
            if mode.rigid_body or mode.sensitivity_note:
                continue
            assert mode.sensitivity["r1.c_xi"] == pytest.approx(0.0, abs=1e-12)
            ds = mode.sensitivity_damping["r1.c_xi"]
            d1, d2 = (damped[h][int(np.argmin(np.abs(damped[h] - mode.eigenvalue)))].real / h
                      for h in (1.0, 2.0))
            rich = (4.0 * d1 - d2) / 3.0
            assert rich < 0                     # a damper damps
            tol = abs(d1 - d2) / 3.0 + 1e-11 * abs(rich)
            assert abs(ds - rich) <= tol, (mode.index, ds, rich, tol)
            checked += 1
        assert checked >= 6
