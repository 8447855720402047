"""Eigen-sensitivities to blade segment mass and lag stiffness (issue #6 item 5).

Keys ROTOR.segmentN.mass (kg/m) and ROTOR.segmentN.lag_stiffness (EI, N m^2). Checked:
FEM (analytic dK/dp, dM/dp of the Hermite beam) against central differences of its own
eigenvalues; TMM (Rayleigh quotient of the Magnus-Riccati mode) against the converged FEM
(Richardson limit of two uniformly refined meshes, h^4); exact scaling identities of the
equations of motion; the rigid-blade chain rule through eq. 31-34 against re-solved models;
and the errors for bad keys.
"""
import functools
import json
import math

import numpy as np
import pytest

import rotortrain
from rotortrain.cli import main
from rotortrain.common import RotortrainError, get_parameter, loads, parameter_keys
from rotortrain.common import with_parameters
from rotortrain.common.parameters import (parameter_value, resolve_params, segment_mass_chain,
                                          sensitivity_keys)

from conftest import toml_model

# one xdist worker for the whole module (`make test`: --dist loadgroup): the lru-cached FEM / TMM
# flexible sensitivities are shared by its tests
pytestmark = pytest.mark.xdist_group("test_segment_sensitivity")

MODELS = {"table7_blade_hinged": 5, "table7_blade_hingeless": 5, "leadlag_validation": 7,
          "xv15_config2_table7": 14}       # modes compared: the 5 first lag modes at least
RPMS = (0.0, 565.0)
# The Table 7 segments (0.3, 0.2, 0.2, 0.5, 3.6, 0.4 m of 5.2 m) get exactly 3, 2, 2, 5, 36, 4
# elements out of 52 and twice as many out of 104: a uniform refinement, so the h^4 error of
# the FEM cancels in the Richardson limit (16 F_104 - F_52) / 15.
COARSE, FINE = 52, 104
TMM_STEPS = 64          # Magnus 6: converged far below 1e-6 on these modes


@functools.lru_cache(maxsize=None)
def _model(name):
    return rotortrain.load(name)


@functools.lru_cache(maxsize=None)
def fem_flex(name, rpm, elements, rotor=None):
    return rotortrain.fem.sensitivity(_model(name), rpm=rpm, blades="flexible",
                                      count=MODELS[name], elements=elements, rotor=rotor)


@functools.lru_cache(maxsize=None)
def tmm_flex(name, rpm, steps, rotor=None):
    return rotortrain.tmm.sensitivity(_model(name), rpm=rpm, blades="flexible",
                                      count=MODELS[name], steps=steps, rotor=rotor)


def _gap(modes, i):
    s = modes[i].eigenvalue
    others = [abs(m.eigenvalue - s) for j, m in enumerate(modes) if j != i]
    return min(others) / abs(s) if others else math.inf


# --- TMM = FEM ----------------------------------------------------------------------------

@pytest.mark.parametrize("rpm", RPMS)
@pytest.mark.parametrize("name", list(MODELS))
def test_tmm_equals_converged_fem(name, rpm):
    """Every default key, every elastic mode: TMM = FEM Richardson limit to 1e-6 relative
    (entries below 1e-1 in (p/lambda) d lambda/dp: to 1e-7 on that normalised scale).
    Modes of a near-degenerate pair (the two rotors of the tiltrotor, gap < 1e-3) are
    compared through the pair's sum, which the mixing of the two shapes -- ill-determined
    in the 400-DOF FEM pencil at 1e-4 gaps -- leaves unchanged; clusters within 1e-6 by
    their branch derivatives."""
    model = _model(name)
    coarse, fine = fem_flex(name, rpm, COARSE), fem_flex(name, rpm, FINE)
    tmm = tmm_flex(name, rpm, TMM_STEPS)
    assert len(tmm.modes) == len(fine.modes) == MODELS[name]
    keys = list(fine.modes[0].sensitivity)
    assert keys == list(tmm.modes[0].sensitivity) == sensitivity_keys(model, blades="flexible")
    pair_sums = {}
    checked = 0
    for i, (c, f, t) in enumerate(zip(coarse.modes, fine.modes, tmm.modes)):
        assert f.frequency_hz == pytest.approx(t.frequency_hz, rel=1e-6, abs=1e-9)
        if f.rigid_body:
            assert all(t.sensitivity[k] == 0 for k in keys)    # the rigid mode stays at 0
            continue
        if f.eigenvalue == 0:
            # a free hinge at rest: not d lambda/dp for k_xi (lambda ~ k_xi / J): flagged
            assert "NOT d lambda/dp" in f.sensitivity_note and \
                "NOT d lambda/dp" in t.sensitivity_note
            continue
        assert (f.sensitivity_note is None) == (t.sensitivity_note is None)
        lam = f.omega_rad_s ** 2
        near = f.sensitivity_note is None and _gap(fine.modes, i) < 1e-3
        for key in keys:
            limit = (16.0 * f.sensitivity[key] - c.sensitivity[key]) / 15.0
            if near:
                group = pair_sums.setdefault((round(f.frequency_hz, 1), key), [0.0, 0.0, 0])
                group[0] += limit
                group[1] += t.sensitivity[key]
                group[2] = max(group[2], abs(f.sensitivity_normalised[key]))
                continue
            weight = abs(parameter_value(model, key, rpm)) / lam
            # 1e-6 relative, with a floor of 1e-7 on the normalised scale for the entries
            # near zero (FEM rounding: a nearly rigid shape's curvature from nodal values)
            err = abs(limit - t.sensitivity[key])
            assert err <= 1e-6 * abs(t.sensitivity[key]) + 1e-7 / max(weight, 1e-300), \
                (key, f.index, limit, t.sensitivity[key])
            if weight * abs(limit) >= 1e-2:
                checked += 1
    for (freq, key), (a, b, size) in pair_sums.items():
        if size >= 1e-2:        # measured: 1.1e-6 (xv15_config2_table7, 565 rpm, 32.1 Hz)
            assert b == pytest.approx(a, rel=3e-6), (freq, key)
    assert checked >= 10


def test_blade_representation_clusters():
    """'blades': the blade-differential modes (hub at rest) are double roots; every branch
    derivative of a segment key equals in FEM and TMM (defaults: 96 elements, 32 steps)."""
    fem = fem_flex("leadlag_validation", 565.0, 96, "blades")
    tmm = tmm_flex("leadlag_validation", 565.0, None, "blades")
    doubles = [m for m in fem.modes if m.sensitivity_note]
    assert len(doubles) >= 4
    for f, t in zip(fem.modes, tmm.modes):
        assert (f.sensitivity_note is None) == (t.sensitivity_note is None)
        for key in ("r1.segment5.mass", "r1.segment5.lag_stiffness", "r1.speed"):
            if abs(f.sensitivity_normalised[key]) >= 1e-2:
                assert t.sensitivity[key] == pytest.approx(f.sensitivity[key], rel=2e-5)


_GEARED = """
[[disk]]
id = "engine"
inertia = 4.0
[[disk]]
id = "pinion"
inertia = 0.5
[[disk]]
id = "bull"
inertia = 2.0
[[disk]]
id = "hub"
inertia = 10.0
[[shaft]]
id = "s1"
between = ["engine", "pinion"]
stiffness = 2.0e5
[[gear]]
id = "g1"
between = ["pinion", "bull"]
ratio = 0.25
[[shaft]]
id = "mast"
between = ["bull", "hub"]
stiffness = 1.0e6
[[rotor]]
id = "r1"
hub = "hub"
blades = 3
root = "hinged"
root_radius = 0.4
lag_spring = 5.0e4
lag_damper = 0.0
[[rotor.segment]]
span = [0.4, 1.6]
mass = 20.0
lag_stiffness = 2.0e6
[[rotor.segment]]
span = [1.6, 5.6]
mass = 10.0
lag_stiffness = 1.0e6
"""


def test_geared_hinged_flexible_rotor():
    """A gear (ratio 0.25) between engine and mast, hinged blades with a root spring, at
    400 rpm: every key -- g1.ratio (TMM: the second side of the gear scaled, FEM: dT/dn),
    r1.k_xi, segments, shafts, disks -- TMM = FEM Richardson limit (1.2 and 4.0 m of 5.2 m:
    12 and 40 elements of 52) to 1e-6; FEM's ratio and k_xi = central differences."""
    model = loads(toml_model(_GEARED, "geared"))
    kw = dict(rpm=400.0, blades="flexible", count=7)
    coarse = rotortrain.fem.sensitivity(model, elements=52, **kw)
    fine = rotortrain.fem.sensitivity(model, elements=104, **kw)
    tmm = rotortrain.tmm.sensitivity(model, steps=TMM_STEPS, **kw)
    keys = list(fine.modes[0].sensitivity)
    assert "g1.ratio" in keys and "r1.k_xi" in keys
    for c, f, t in zip(coarse.modes, fine.modes, tmm.modes):
        if f.rigid_body:
            continue
        lam = f.omega_rad_s ** 2
        for key in keys:
            limit = (16.0 * f.sensitivity[key] - c.sensitivity[key]) / 15.0
            weight = abs(parameter_value(model, key, 400.0)) / lam
            assert abs(limit - t.sensitivity[key]) <= \
                1e-6 * abs(t.sensitivity[key]) + 1e-7 / max(weight, 1e-300), (key, f.index)
    # the geared pencil's eigenvalues are noisier (FD scatter over steps 2e-3 .. 2e-2 is
    # ~3e-7 relative, around the analytic value): 1e-6 on the normalised scale
    for key in ("g1.ratio", "r1.k_xi"):
        fd = _fd_lambda(model, key, 400.0, 7, 5e-3, 52)
        for mode, d in zip(coarse.modes, fd):
            if not mode.rigid_body:
                w = abs(get_parameter(model, key)) / mode.omega_rad_s ** 2
                assert w * abs(mode.sensitivity[key] - d) <= 1e-6, (key, mode.index)


# --- FEM = finite differences ---------------------------------------------------------------

def _fd_lambda(model, key, rpm, count, h_rel, elements):
    """Richardson-extrapolated central difference (steps h and 2h, O(h^4)) of lambda = w^2
    of the FEM modes, re-solved with with_parameters (or at rpm +- h for ROTOR.speed)."""
    def lam(delta):
        if key.endswith(".speed"):
            res = rotortrain.fem.modes(model, rpm=rpm + delta * 30.0 / math.pi, count=count,
                                       blades="flexible", elements=elements)
        else:
            p = get_parameter(model, key)
            res = rotortrain.fem.modes(with_parameters(model, {key: p + delta}), rpm=rpm,
                                       count=count, blades="flexible", elements=elements)
        return np.array([-(m.eigenvalue ** 2).real for m in res.modes])

    p = parameter_value(model, key, rpm)
    h = h_rel * abs(p)
    d1 = (lam(h) - lam(-h)) / (2 * h)
    d2 = (lam(2 * h) - lam(-2 * h)) / (4 * h)
    return (4 * d1 - d2) / 3


@pytest.mark.parametrize("name, rpm, changes", [
    ("table7_blade_hinged", 565.0, {"r1.k_xi": 2.0e4}),      # root spring, P(x), speed
    ("leadlag_validation", 565.0, {}),                          # coupled to the drive train
])
def test_fem_equals_finite_differences(name, rpm, changes):
    model = with_parameters(_model(name), changes) if changes else _model(name)
    elements, count = 26, MODELS[name]
    res = rotortrain.fem.sensitivity(model, rpm=rpm, blades="flexible", elements=elements,
                                     count=count)
    keys = [k for k in res.modes[0].sensitivity if parameter_value(model, k, rpm) != 0]
    assert any(".segment" in k for k in keys) and f"r1.speed" in keys
    for key in keys:
        fd = _fd_lambda(model, key, rpm, count, 5e-3, elements)
        p = parameter_value(model, key, rpm)
        for mode, d in zip(res.modes, fd):
            if mode.rigid_body:
                continue
            lam = mode.omega_rad_s ** 2
            # the flexible pencil's eigenvalues carry ~1e-10 relative rounding: over a 1e-2
            # span that is ~1e-8 of the normalised scale; truncation (h^4) ~1e-9
            assert abs(p) / lam * abs(mode.sensitivity[key] - d) <= 1e-7, (key, mode.index)


def test_fem_damped_flexible_hinge():
    """Hinged blades with a lag damper (FEM only; the flexible TMM is undamped): eq. 14c on
    the first-order form with the beam's dA/dp, against Richardson-extrapolated central
    differences of the complex roots s (steps 1e-2 and 2e-2 p: fem.modes' damped roots of
    the flexible first-order form scatter by ~2e-7 relative, which smaller steps amplify;
    that noise over the 2e-2 span sets the 5e-5 bound on the normalised scale)."""
    model = loads(toml_model(_GEARED.replace("lag_damper = 0.0", "lag_damper = 2.0e3"), "d"))
    kw = dict(rpm=400.0, blades="flexible", count=6, elements=26)
    res = rotortrain.fem.sensitivity(model, **kw)
    assert res.diagnostics["first_order"]
    keys = ["r1.c_xi", "r1.segment2.mass", "r1.segment1.lag_stiffness", "g1.ratio"]
    for key in keys:
        p = get_parameter(model, key)

        def roots(delta):
            return rotortrain.fem.modes(with_parameters(model, {key: p + delta}),
                                        **kw).eigenvalues
        h = 1e-2 * p
        d1 = (roots(h) - roots(-h)) / (2 * h)
        d2 = (roots(2 * h) - roots(-2 * h)) / (4 * h)
        fd = (4 * d1 - d2) / 3
        for mode, d in zip(res.modes, fd):
            if mode.rigid_body:
                continue
            assert mode.damped
            w = p / abs(mode.eigenvalue)
            assert w * abs(mode.sensitivity[key] - d) <= 5e-5, (key, mode.index)


# --- closed-form checks --------------------------------------------------------------------

def _uniform_blade(root="hingeless", segments=3, e=0.5, spring=0.0):
    body = (f'[[disk]]\nid = "hub"\ninertia = 1.0\ngrounded = true\n[[rotor]]\nid = "r1"\n'
            f'hub = "hub"\nblades = 1\nroot = "{root}"\nroot_radius = {e}\n'
            f'lag_spring = {spring}\nlag_damper = 0.0\n')
    edges = np.linspace(e, e + 4.0, segments + 1)
    for a, b in zip(edges[:-1], edges[1:]):
        body += (f"[[rotor.segment]]\nspan = [{a}, {b}]\nmass = 12.0\n"
                 f"lag_stiffness = 3.0e5\n")
    return loads(toml_model(body, "uniform"))


@pytest.mark.parametrize("solver", ["fem", "tmm"])
def test_uniform_blade_scaling_at_rest(solver):
    """Uniform blade, grounded hub, Omega = 0: w^2 = (EI / m L^4) c_k, so scaling every
    segment's EI by a scales lambda by a and every m by b scales it by 1/b (Euler):
    sum_s EI_s d lam/dEI_s = lam and sum_s m_s d lam/dm_s = -lam."""
    model = _uniform_blade()
    kw = {"elements": 48} if solver == "fem" else {"steps": 48}
    res = getattr(rotortrain, solver).sensitivity(model, rpm=0.0, blades="flexible", count=5,
                                                  **kw)
    for mode in res.modes:
        lam = mode.omega_rad_s ** 2
        n = mode.sensitivity_normalised
        stiff = sum(v for k, v in n.items() if k.endswith(".lag_stiffness"))
        mass = sum(v for k, v in n.items() if k.endswith(".mass"))
        assert stiff == pytest.approx(1.0, abs=1e-9)
        assert mass == pytest.approx(-1.0, abs=1e-9)
        assert lam > 0


_MASS_LIKE = (".inertia", ".mass")
_STIFF_LIKE = (".stiffness", ".lag_stiffness", ".k_xi")


@pytest.mark.parametrize("solver", ["fem", "tmm"])
@pytest.mark.parametrize("name", list(MODELS))
def test_scaling_identities_rotating(name, solver):
    """Exact for the discrete equations of motion at any speed: M is linear in the inertias
    and masses, K = K_EI(EI, k) + Omega^2 K_m(m). Scaling every mass-like datum (J, m) and
    every stiffness-like one (k, EI, k_xi) by b leaves lambda unchanged; scaling the
    stiffness-like ones by a with Omega^2 scales lambda by a. Hence, normalised,
    sum_mass + sum_stiff = 0 and sum_stiff + (Omega/2)(d lam/dOmega)/lam = 1."""
    rpm = 565.0
    res = (fem_flex(name, rpm, 96) if solver == "fem" else tmm_flex(name, rpm, None))
    omega = rpm * math.pi / 30.0
    checked = False
    for mode in res.modes:
        if mode.rigid_body or mode.eigenvalue == 0 or mode.sensitivity_note:
            continue
        n = mode.sensitivity_normalised
        mass = sum(v for k, v in n.items() if k.endswith(_MASS_LIKE))
        stiff = sum(v for k, v in n.items() if k.endswith(_STIFF_LIKE))
        speed = sum(v for k, v in n.items() if k.endswith(".speed"))    # every rotor
        # FEM: phi^T (K - lam M) phi of its vector, ~1e-7 at worst (measured 1.1e-7, the
        # 400-DOF tiltrotor); TMM: its Rayleigh quotient minus its root, the discretisation
        # error of the 32-step chain (measured 5e-9)
        tol = 5e-7 if solver == "fem" else 5e-8
        assert mass + stiff == pytest.approx(0.0, abs=tol), mode.index
        assert stiff + speed / 2.0 == pytest.approx(1.0, abs=tol), mode.index
        checked = True
    assert checked and omega > 0


# --- rigid blades: chain rule through eq. 31-34 --------------------------------------------

def test_rigid_blade_segment_mass_chain_rule():
    """leadlag_validation (rigid blade from its segments): d lam/dm_s by FEM (eq. 14c with
    the chain rule), by TMM (chain rule on the tangents) and by central differences of the
    FEM eigenvalues of the re-solved model (rigid_blade recomputed by eq. 31-34) agree; and
    equal sum_f (dJ_f/dm_s) d lam/dJ_f."""
    model = _model("leadlag_validation")
    keys = sensitivity_keys(model)
    seg_keys = [k for k in keys if ".segment" in k]
    assert seg_keys == [f"r1.segment{n}.mass" for n in range(1, 7)]
    fem = rotortrain.fem.sensitivity(model, rpm=565.0)
    tmm = rotortrain.tmm.sensitivity(model, rpm=565.0)
    assert list(fem.modes[0].sensitivity) == list(tmm.modes[0].sensitivity) == keys
    rotor = model.rotors[0]
    for key in seg_keys:
        fd = _rigid_fd(model, key, 565.0)
        chain = segment_mass_chain(rotor, int(key.split(".")[1][7:]) - 1)
        for mode, t, d in zip(fem.modes, tmm.modes, fd):
            if mode.rigid_body:
                continue
            lam = mode.omega_rad_s ** 2
            w = get_parameter(model, key) / lam
            a = mode.sensitivity[key]
            assert w * abs(a - d) <= 1e-8, (key, mode.index)
            assert w * abs(a - t.sensitivity[key]) <= 1e-9, (key, mode.index)
            via_j = sum(c * mode.sensitivity[f"r1.{f}"] for f, c in chain.items())
            assert a == pytest.approx(via_j, rel=1e-12, abs=1e-12 * lam)


def _rigid_fd(model, key, rpm, h_rel=1e-4):
    p = get_parameter(model, key)
    h = h_rel * p

    def lam(delta):
        res = rotortrain.fem.modes(with_parameters(model, {key: p + delta}), rpm=rpm)
        return np.array([-(m.eigenvalue ** 2).real for m in res.modes])
    d1 = (lam(h) - lam(-h)) / (2 * h)
    d2 = (lam(2 * h) - lam(-2 * h)) / (4 * h)
    return (4 * d1 - d2) / 3


def test_segment_mass_chain_closed_form():
    """eq. 31-34 for one segment [a, b] with r = x - e: dJ_xixi/dm = int r^2 etc."""
    model = _model("table7_blade_hinged")
    rotor = model.rotors[0]
    c = segment_mass_chain(rotor, 4)                 # span [1.6, 5.2], e = 0.4
    r0, r1, e = 1.2, 4.8, 0.4
    assert c["J_xixi"] == pytest.approx((r1 ** 3 - r0 ** 3) / 3)
    assert c["S_xi"] == pytest.approx((r1 ** 2 - r0 ** 2) / 2)
    assert c["J_psipsi"] == pytest.approx(((r1 + e) ** 3 - (r0 + e) ** 3) / 3)
    assert c["J_xipsi"] == pytest.approx(c["J_xixi"] + e * c["S_xi"])


def test_explicit_rigid_blade_has_no_segment_keys():
    body = '''
    [[disk]]
    id = "hub"
    inertia = 5.0
    [[disk]]
    id = "engine"
    inertia = 2.0
    [[shaft]]
    id = "mast"
    between = ["engine", "hub"]
    stiffness = 1.0e5
    [[rotor]]
    id = "r1"
    hub = "hub"
    blades = 3
    root = "hinged"
    root_radius = 0.4
    lag_spring = 1.0e5
    lag_damper = 0.0
    [rotor.rigid_blade]
    J_xixi = 100.0
    J_xipsi = 120.0
    J_psipsi = 150.0
    S_xi = 30.0
    [[rotor.segment]]
    span = [0.4, 5.6]
    mass = 10.0
    lag_stiffness = 1.0e6
    '''
    model = loads(toml_model(body))
    assert "r1.segment1.mass" in parameter_keys(model)
    assert not [k for k in sensitivity_keys(model) if ".segment" in k]
    with pytest.raises(RotortrainError, match="explicit"):
        resolve_params(model, ["r1.segment1.mass"])
    flex = sensitivity_keys(model, blades="flexible")
    assert "r1.segment1.lag_stiffness" in flex and "r1.J_xixi" not in flex


# --- keys and errors -------------------------------------------------------------------------

def test_segment_keys_get_and_set():
    model = _model("table7_blade_hingeless")
    keys = parameter_keys(model)
    assert "r1.segment1.mass" in keys and "r1.segment6.lag_stiffness" in keys
    assert get_parameter(model, "r1.segment5.lag_stiffness") == 1.0e6
    changed = with_parameters(model, {"r1.segment5.mass": 11.0, "r1.segment2.lag_stiffness": 9e6})
    assert changed.rotors[0].segments[4].mass == 11.0
    assert changed.rotors[0].segments[1].lag_stiffness == 9e6
    assert changed.rotors[0].segments[0] == model.rotors[0].segments[0]


@pytest.mark.parametrize("key, message", [
    ("r1.segment0.mass", "segment1 .. segment6|no part"),
    ("r1.segment7.mass", "has 6 segments"),
    ("r1.segmentX.mass", "no part 'segmentX'"),
    ("r1.segment1.density", "no parameter 'density'"),
    ("r9.segment1.mass", "no rotor 'r9'"),
    ("r1.segment1.mass.x", "ELEMENT.field"),
])
def test_bad_segment_keys(key, message):
    model = _model("table7_blade_hinged")
    with pytest.raises(RotortrainError, match=message):
        get_parameter(model, key)


def test_segment_key_errors_by_blade_model():
    model = _model("leadlag_validation")
    with pytest.raises(RotortrainError, match="no effect on a rigid blade"):
        resolve_params(model, ["r1.segment1.lag_stiffness"])
    with pytest.raises(RotortrainError, match="rigid-blade property"):
        resolve_params(model, ["r1.J_xixi"], blades="flexible")
    with pytest.raises(RotortrainError, match="must be > 0"):
        with_parameters(model, {"r1.segment1.mass": 0.0})
    with pytest.raises(RotortrainError, match="must be > 0"):
        with_parameters(model, {"r1.segment1.lag_stiffness": -1.0})
    rigid_only = loads(toml_model('''
    [[disk]]
    id = "hub"
    inertia = 5.0
    grounded = true
    [[rotor]]
    id = "r1"
    hub = "hub"
    blades = 2
    root = "hinged"
    root_radius = 0.4
    lag_spring = 1.0e5
    lag_damper = 0.0
    [rotor.rigid_blade]
    J_xixi = 100.0
    J_xipsi = 120.0
    J_psipsi = 150.0
    S_xi = 30.0
    '''))
    with pytest.raises(RotortrainError, match="no \\[\\[rotor.segment\\]\\]"):
        get_parameter(rigid_only, "r1.segment1.mass")
    for solver in (rotortrain.fem, rotortrain.tmm):
        with pytest.raises(RotortrainError, match="r1"):
            solver.sensitivity(rigid_only, blades="flexible")


# --- command line ----------------------------------------------------------------------------

def test_cli_flexible_sensitivity_json(capsys):
    argv = ["sensitivity", "table7_blade_hingeless", "--blades", "flexible", "--rpm", "565",
            "--params", "r1.segment2.mass,lag_stiffness", "--json"]
    outs = {}
    for solver in ("fem", "tmm"):
        assert main(argv + ["--solver", solver]) == 0
        outs[solver] = json.loads(capsys.readouterr().out)
    fem, tmm = outs["fem"], outs["tmm"]
    assert len(fem["modes"]) == len(tmm["modes"]) == 5      # 0 drive-train DOF + 5 lag modes
    keys = ["r1.segment1.lag_stiffness", "r1.segment2.lag_stiffness",
            "r1.segment3.lag_stiffness", "r1.segment4.lag_stiffness",
            "r1.segment5.lag_stiffness", "r1.segment6.lag_stiffness", "r1.segment2.mass"]
    for f, t in zip(fem["modes"], tmm["modes"]):
        assert list(f["sensitivity"]) == list(t["sensitivity"]) == keys
        for k in keys:
            if abs(f["sensitivity_normalised"][k]) >= 1e-2:
                assert t["sensitivity"][k] == pytest.approx(f["sensitivity"][k], rel=2e-5)


def test_cli_flexible_compare(capsys):
    argv = ["sensitivity", "table7_blade_hinged", "--blades", "flexible", "--rpm", "565",
            "--params", "r1.segment5.mass,r1.segment5.lag_stiffness", "--elements", "26",
            "--steps", "32", "--count", "3", "--compare"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "flexible blades" in out and "FEM vs TMM" in out and "FEM vs FD" in out
    # the largest difference on the normalised scale: FD of the same 26-element FEM (its
    # rounding only); TMM against a 26-element FEM (its h^4 error, ~1e-5)
    for name, tol in (("FD", 1e-6), ("TMM", 5e-5)):
        line = next(x for x in out.splitlines() if x.startswith(f"FEM vs {name}"))
        assert float(line.split("normalised difference ")[1].split()[0]) < tol


@pytest.mark.parametrize("extra, message", [
    (["--params", "r1.segment9.mass", "--blades", "flexible"], "has 6 segments"),
    (["--params", "r1.segment1.lag_stiffness"], "no effect on a rigid blade"),
    (["--elements", "10"], "flexible blades only"),
    (["--blades", "flexible", "--steps", "0"], "--steps must be >= 1"),
])
def test_cli_errors(capsys, extra, message):
    assert main(["sensitivity", "table7_blade_hinged"] + extra) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_tmm_flexible_sensitivity_refuses_dampers():
    """The flexible TMM solves damped models now, but its sensitivities are the Rayleigh
    quotient of a real mode: a damped model gets a clear refusal, not a KeyError."""
    from rotortrain.common import RotortrainError, replace_element

    m = rotortrain.load("table7_blade_hinged")
    r = m.rotors[0]
    m = replace_element(m, r.id, lag_spring=2.0e4, lag_damper=(500.0,) * r.blades)
    with pytest.raises(RotortrainError, match="undamped only.*--solver fem"):
        rotortrain.tmm.sensitivity(m, rpm=300.0, blades="flexible", count=3)
