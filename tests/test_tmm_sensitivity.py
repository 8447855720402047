"""TMM eigen-sensitivities (implicit differentiation of the frequency function) against FEM
(bordered system eq. 14c), central differences and closed forms."""
import inspect
import json

import numpy as np
import pytest

import rotortrain
from rotortrain.cli import main
from rotortrain.common import get_parameter, loads, with_parameters
from rotortrain.common.parameters import sensitivity_keys
from rotortrain.sensitivity_report import comparison_table

from conftest import toml_model
from test_tmm_random_trees import random_tree

ROTOR_MODELS = ["leadlag_validation", "xv15_config2", "xv15_config1"]
# lumped: no rotors, massless shafts (the FEM's sensitivities of a shaft with inertia are on
# a mesh: held against the TMM and central differences in test_distributed_shafts.py)
LUMPED = [n for n in rotortrain.bundled_models() if not rotortrain.load(n).rotors
          and not any(s.inertia > 0 for s in rotortrain.load(n).shafts)]


def assert_same_sensitivities(tmm, fem, only=None, rtol=1e-6):
    """rtol (1e-6) relative on the normalised sensitivities (p/lambda) dlambda/dp or (p/s) ds/dp,
    with 1e-9 absolute below |normalised| = 1e-3 (there both carry their eigen-solver's
    rounding); repeated roots (a documented cluster in both) are left out, and so are
    complex modes within 1e-4 of another root, where FEM's first-order bordered system
    loses digits (checked against 40-digit arithmetic in test_near_degenerate_damped_pair).
    Returns the number of entries checked."""
    assert len(tmm) == len(fem)
    checked = 0
    s = fem.eigenvalues
    for i, (a, b) in enumerate(zip(tmm.modes, fem.modes)):
        if only is not None and i not in only:
            continue
        others = np.delete(np.concatenate([s, s.conj()]), [i, len(s) + i])
        if b.damped and len(others) and np.min(np.abs(others - s[i])) < 1e-4 * abs(s[i]):
            continue    # FEM's first-order bordered system: see test_near_degenerate_damped_pair
        assert a.sensitivity.keys() == b.sensitivity.keys()
        assert bool(a.sensitivity_note) == bool(b.sensitivity_note), i
        if a.rigid_body or a.sensitivity_note:
            continue
        for key, y in b.sensitivity_normalised.items():
            x = a.sensitivity_normalised[key]
            assert abs(complex(x) - complex(y)) <= rtol * max(abs(y), 1e-3), (key, i, x, y)
            checked += 1
    return checked


@pytest.mark.parametrize("name", LUMPED)
def test_lumped_models_fem_equals_tmm(name):
    model = rotortrain.load(name)
    tmm, fem = rotortrain.tmm.sensitivity(model), rotortrain.fem.sensitivity(model)
    assert tmm.solver == "tmm" and assert_same_sensitivities(tmm, fem) > 20
    assert json.dumps(tmm.to_dict(), allow_nan=False)


@pytest.mark.parametrize("name", ROTOR_MODELS)
@pytest.mark.parametrize("rpm", [0.0, 458.0, 565.0])
@pytest.mark.parametrize("damper", [0.0, 1000.0])
def test_rotor_models_fem_equals_tmm(name, rpm, damper):
    """Every parameter incl. the rotor's and ROTOR.speed, in 'collective' and 'blades'; 'mbc'
    against FEM 'collective' on the drive-train-coupled modes (the same physical roots) and
    against FEM 'mbc' on roots separated by more than 1e-3 relative. FEM's QZ on the
    gyroscopic form loses digits on close pairs: on xv15_config2's 59.97/59.98 Hz rotor pair
    (2e-4 apart) at 565 rpm its dlambda/dE1.inertia is 2.9e-6 off, while the TMM's equals a
    central difference (h = 1e-5, 2e-5, Richardson) to 3e-10; such pairs are held to the
    collective FEM in the loop below instead."""
    model = rotortrain.load(name)
    if damper:
        model = with_parameters(model, {f"{r.id}.c_xi": damper for r in model.rotors})
    for rep in ("collective", "blades"):
        tmm = rotortrain.tmm.sensitivity(model, rpm=rpm, rotor=rep)
        fem = rotortrain.fem.sensitivity(model, rpm=rpm, rotor=rep)
        assert assert_same_sensitivities(tmm, fem) > 20
    col = rotortrain.fem.sensitivity(model, rpm=rpm, rotor="collective")
    mbc_t = rotortrain.tmm.sensitivity(model, rpm=rpm, rotor="mbc")
    mbc_f = rotortrain.fem.sensitivity(model, rpm=rpm, rotor="mbc")
    s = mbc_f.eigenvalues
    separated = {i for i in range(len(s))
                 if np.min(np.abs(np.delete(s, i) - s[i])) > 1e-3 * abs(s[i])}
    # damped 'mbc' at speed: FEM's bordered solve (eq. 14c) on the damped gyroscopic first-order
    # form is good to ~1.2e-6 only (measured worst 1.16e-6: xv15_config1, c_xi = 1000, 458 rpm,
    # the 1.07 Hz mode's r1.J_xipsi, where the TMM equals a Richardson central difference to
    # 5e-9); 2e-6 there, 1e-6 everywhere else (worst 3.7e-7)
    assert_same_sensitivities(mbc_t, mbc_f, only=separated,
                              rtol=2e-6 if damper and rpm else 1e-6)
    sc = col.eigenvalues
    for i, ref in enumerate(col.modes):
        others = np.delete(np.concatenate([sc, sc.conj()]), [i, len(sc) + i])
        if ref.rigid_body or ref.sensitivity_note or \
                (ref.damped and np.min(np.abs(others - sc[i])) < 1e-4 * abs(sc[i])):
            continue
        m = min(mbc_t.modes, key=lambda x: abs(x.eigenvalue - ref.eigenvalue))
        for key, y in ref.sensitivity.items():
            x = m.sensitivity[key]
            if m.damped and not ref.damped:          # gyroscopic form: ds/dp
                x = float((-2.0 * m.eigenvalue * x).real)
            p = abs(rpm * np.pi / 30 if key.endswith(".speed") else get_parameter(model, key))
            scale = p / (abs(ref.eigenvalue) if ref.damped else abs(ref.eigenvalue) ** 2)
            assert abs(x - y) * scale <= 1e-6 * max(abs(y) * scale, 1e-3), (key, ref.index, x, y)


@pytest.mark.parametrize("name", [n for n in rotortrain.bundled_models()
                                  if rotortrain.load(n).rotors and n not in ROTOR_MODELS])
@pytest.mark.parametrize("rpm", [0.0, 565.0])
def test_other_bundled_rotor_models_fem_equals_tmm(name, rpm):
    """The README's 'every bundled model and parameter': the Table 7 models with rigid blades
    (eq. 31-34 from their segments; segment masses are parameters), default representation.
    No dampers: the Table 7 blades alone have lag_spring 0 (a damped free hinge at rest is
    refused by the TMM). Measured: every entry within the 1e-6 of assert_same_sensitivities."""
    model = rotortrain.load(name)
    tmm = rotortrain.tmm.sensitivity(model, rpm=rpm)
    fem = rotortrain.fem.sensitivity(model, rpm=rpm)
    checked = assert_same_sensitivities(tmm, fem)
    # measured 480 / 416 entries (xv15_config2/1_table7), 15 (a blade alone at speed); a
    # blade alone at rest has only its free-hinge 0 Hz mode, noted and not compared
    if model.rotors[0].blades > 1:
        assert checked > 100
    else:
        assert checked > 10 if rpm else checked == 0


def test_anisotropic_rotor_fem_equals_tmm():
    from rotortrain.common import replace_element

    model = replace_element(rotortrain.load("leadlag_validation"), "r1",
                            lag_damper=(800.0, 800.0, 0.0))
    keys = [k for k in sensitivity_keys(model) if not k.endswith(".c_xi")]
    tmm = rotortrain.tmm.sensitivity(model, rpm=400.0, params=keys)
    fem = rotortrain.fem.sensitivity(model, rpm=400.0, params=keys)
    assert assert_same_sensitivities(tmm, fem) > 10


def tmm_differences(model, key, h):
    p = get_parameter(model, key)
    hi = rotortrain.tmm.modes(with_parameters(model, {key: p * (1 + h)})).eigenvalues
    lo = rotortrain.tmm.modes(with_parameters(model, {key: p * (1 - h)})).eigenvalues
    return (hi - lo) / (2 * h * p) if len(hi) == len(lo) else None


@pytest.mark.parametrize("damped", [False, True])
def test_random_geared_trees_fem_equals_tmm_equals_differences(damped):
    """Random geared trees with random parameters: FEM = TMM (1e-6) and TMM = central
    differences of the TMM eigenvalues (1e-5 with step 1e-4 p: count-bisected roots carry
    1e-13) on roots separated by 1e-3."""
    rng = np.random.default_rng(11 if damped else 5)
    checked = 0
    for case in range(25 if damped else 40):
        model = random_tree(rng, n_max=9, damped=damped, decades=2.0)
        keys = list(rng.choice(sensitivity_keys(model), size=min(4, len(sensitivity_keys(model))),
                               replace=False))
        keys = [k for k in keys if get_parameter(model, k) > 0]
        if not keys:
            continue
        tmm = rotortrain.tmm.sensitivity(model, params=keys)
        fem = rotortrain.fem.sensitivity(model, params=keys)
        assert_same_sensitivities(tmm, fem)
        s = tmm.eigenvalues
        for key in keys:
            fd = tmm_differences(model, key, 1e-4)
            if fd is None:
                continue
            p = get_parameter(model, key)
            for i, m in enumerate(tmm.modes):
                gaps = np.abs(np.delete(np.concatenate([s, s.conj()]), i) - s[i])
                if m.rigid_body or m.sensitivity_note or np.min(gaps) < 1e-3 * abs(s[i]):
                    continue
                x = m.sensitivity[key]
                y = fd[i] if m.damped else float((-2 * s[i] * fd[i]).real)
                scale = p / (abs(s[i]) if m.damped else abs(s[i]) ** 2)
                assert abs(x - y) * scale <= 1e-5 * max(abs(y) * scale, 1e-3), \
                    (case, key, i, x, y)
                checked += 1
    assert checked > 100


def test_repeated_roots_give_fems_branches():
    """Star of three identical branches: a double root; only branch 0 moves with J_b0."""
    body = '[[disk]]\nid = "hub"\ninertia = 2.0\n'
    for i in range(3):
        body += (f'[[disk]]\nid = "b{i}"\ninertia = 0.5\n[[shaft]]\nid = "k{i}"\n'
                 f'between = ["hub", "b{i}"]\nstiffness = 50.0\n')
    model = loads(toml_model(body))
    res = rotortrain.tmm.sensitivity(model, params=["b0.inertia", "k1.stiffness"])
    double = [m for m in res.modes if abs(m.omega_rad_s - 10.0) < 1e-9]
    assert len(double) == 2 and all("repeated root" in m.sensitivity_note for m in double)
    values = sorted(m.sensitivity["b0.inertia"] for m in double)
    assert values[1] == pytest.approx(0.0, abs=1e-9)
    assert values[0] == pytest.approx(-100.0 * (2.0 / 3.0) / 0.5, rel=1e-9)
    fem = rotortrain.fem.sensitivity(model, params=["b0.inertia", "k1.stiffness"])
    for a, b in zip(res.modes, fem.modes):
        for k in a.sensitivity:
            assert a.sensitivity[k] == pytest.approx(b.sensitivity[k], rel=1e-9, abs=1e-9)


def test_identical_blades_cluster_matches_fem():
    """'blades': the N - 1 hub-at-rest roots form a cluster; its branch derivatives (and
    the rest) agree with FEM, undamped and damped."""
    base = rotortrain.load("leadlag_validation")
    for model in (base, with_parameters(base, {"r1.c_xi": 1000.0})):
        tmm = rotortrain.tmm.sensitivity(model, rpm=458.0, rotor="blades")
        fem = rotortrain.fem.sensitivity(model, rpm=458.0, rotor="blades")
        assert_same_sensitivities(tmm, fem)
        cluster = [(a, b) for a, b in zip(tmm.modes, fem.modes) if a.sensitivity_note]
        assert len(cluster) == 2
        for a, b in cluster:
            for k, y in b.sensitivity_normalised.items():
                assert abs(complex(a.sensitivity_normalised[k]) - complex(y)) <= \
                    1e-6 * max(abs(y), 1e-3), k


def test_same_signature_and_seed_finding():
    assert inspect.signature(rotortrain.tmm.sensitivity).parameters.keys() == \
        inspect.signature(rotortrain.fem.sensitivity).parameters.keys()
    res = rotortrain.tmm.sensitivity(rotortrain.load("wang_xia_2022"), params=["inertia"])
    elastic = [m for m in res.modes if not m.rigid_body]
    norm = {k.split(".")[0]: abs(v) for k, v in elastic[4].sensitivity_normalised.items()}
    assert set(sorted(norm, key=norm.get, reverse=True)[:2]) == {"d8", "d9"}


def test_cli_tmm_sensitivity_and_comparison(capsys):
    assert main(["sensitivity", "xv15_config2", "--solver", "tmm", "--rpm", "565", "--params",
                 "inertia,speed", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["solver"] == "tmm" and "r1.speed" in doc["modes"][1]["sensitivity"]
    assert main(["sensitivity", "wang_xia_2022", "--solver", "tmm", "--compare",
                 "--params", "stiffness"]) == 0
    out = capsys.readouterr().out
    line = [x for x in out.splitlines() if x.startswith("FEM vs TMM")][0]
    assert float(line.split("difference ")[1].split()[0]) < 1e-6
    text = comparison_table(rotortrain.load("leadlag_validation"), 300.0, ["k_xi", "speed"])
    assert "TMM not shown" not in text and "FEM vs TMM" in text


def test_near_degenerate_damped_pair_against_40_digits():
    """xv15_config1 with lag dampers: the two rotors' lead-lag roots are 1.7e-6 apart. TMM's
    ds/dp against central differences of the 40-digit eigenvalues of the first-order form
    (mpmath, step 1e-12 on the inertia entry): 1e-9 relative. (FEM's bordered system is off
    by about 2e-5 there.)"""
    import mpmath as mp
    from rotortrain.fem.sensitivity import reduced_derivatives

    mp.mp.dps = 40
    model = with_parameters(rotortrain.load("xv15_config1"), {"r1.c_xi": 1000.0,
                                                               "r2.c_xi": 1000.0})
    key, rpm = "PG1.inertia", 458.0
    M, C, K = rotortrain.fem.reduced_matrices(model, rpm=rpm)[:3]
    dM = reduced_derivatives(model, key, rpm)[0]
    n = len(M)

    def eigs(t):
        Mi = mp.inverse(mp.matrix(M.tolist()) + t * mp.matrix(dM.tolist()))
        A = mp.zeros(2 * n, 2 * n)
        KK, CC = -Mi * mp.matrix(K.tolist()), -Mi * mp.matrix(C.tolist())
        for i in range(n):
            A[i, n + i] = 1
            for j in range(n):
                A[n + i, j], A[n + i, n + j] = KK[i, j], CC[i, j]
        return mp.eig(A)[0]

    h = mp.mpf("1e-12")
    lo, hi = eigs(-h), eigs(h)
    tmm = rotortrain.tmm.sensitivity(model, rpm=rpm, params=[key])
    pair = [m for m in tmm.modes if 700 < m.omega_rad_s < 750]
    assert len(pair) == 2 and abs(pair[0].eigenvalue - pair[1].eigenvalue) < 2e-6 * 730
    for m in pair:
        up = min(hi, key=lambda z: abs(complex(z) - m.eigenvalue))
        down = min(lo, key=lambda z: abs(complex(z) - m.eigenvalue))
        exact = complex((up - down) / (2 * h))
        assert abs(m.sensitivity[key] - exact) <= 1e-9 * abs(exact)
