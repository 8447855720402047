"""FEM first-order accuracy and naming (issue #13 items 4 and 6), against the TMM.

* The gyroscopic mbc representation (a first-order solve, eq. 10 with the Coriolis terms of
  eq. 48) is refined on its quadratic pencil (fem/refine.py): every eigenvalue of the bundled
  rotor models at 458 and 565 rpm equals the independent TMM's to MCS_RTOL (twist
  coordinates) and RCS_RTOL (null-space coordinates), relative to its own |s|, and the
  undamped roots have |Re s| <= 1e-13 |s| (the unrefined QZ left 2.4e-10 and Re s ~ 1e-10).
* An exactly repeated root's sensitivities (the two rotors' cyclic pair of xv15_config1) are
  the TMM's set.
* fem.refine leaves a pencil of more than MAX_DOF coordinates as it came (its cost).
* Ids that begin with '_' are ordinary ids in the FEM (they used to be taken for internal
  beam DOFs: KeyError, or a gear-joined disk missing from every shape).
* A gear that the canonical form reverses keeps the file's meaning of GEAR.ratio in the
  sensitivities.
"""
import numpy as np
import pytest

import rotortrain
from rotortrain import fem, tmm
from rotortrain.common import from_dict
from rotortrain.common.serialize import model_to_dict
from rotortrain.fem.canonical import canonical

MCS_RTOL = 4e-13       # measured 2.2e-13 (xv15_config1_table7, 458 rpm)
RCS_RTOL = 5e-14       # measured 1.3e-14
MBC_MODELS = ["leadlag_validation", "xv15_config1", "xv15_config1_table7", "xv15_config2",
              "xv15_config2_table7"]


@pytest.mark.parametrize("name", MBC_MODELS)
@pytest.mark.parametrize("rpm", [458.0, 565.0])
def test_mbc_first_order_equals_tmm(name, rpm):
    model = rotortrain.load(name)
    t = tmm.modes(model, rpm=rpm, rotor="mbc")
    for method, rtol in (("mcs", MCS_RTOL), ("rcs", RCS_RTOL)):
        f = fem.modes(model, rpm=rpm, rotor="mbc", method=method)
        assert f.diagnostics["first_order"]
        assert len(f.s) == len(t.s)
        scale = np.where(t.s == 0, 1.0, np.abs(t.s))
        err = np.abs(f.s - t.s) / scale
        assert err.max() <= rtol, (method, err.max(), int(err.argmax()))
        assert np.all(np.abs(f.s.real) <= 1e-13 * np.abs(f.s)), method
        assert f.diagnostics["max_relative_residual"] <= 1e-14, method


def test_repeated_root_sensitivity_equals_tmm():
    model = rotortrain.load("xv15_config1")
    f = fem.sensitivity(model, rpm=565.0, rotor="mbc")
    t = tmm.sensitivity(model, rpm=565.0, rotor="mbc")
    assert np.allclose(f.s, t.s, rtol=1e-12, atol=0.0)
    pair = [3, 4]                                   # r1 and r2 cyclic, 70.98 rad/s, repeated
    assert list(f.clusters[pair]) == [2, 2]
    for key in ("r1.c_xi", "r2.c_xi", "r1.k_xi", "r2.J_xixi"):
        a = _as_set(f.ds[pair, f.sensitivity_parameters.index(key)])
        b = _as_set(t.ds[pair, t.sensitivity_parameters.index(key)])
        scale = np.abs(b).max()
        assert scale > 0
        assert np.abs(a - b).max() <= 1e-9 * scale, (key, a, b)


def _underscore_model():
    return from_dict({
        "schema": 1, "name": "under", "title": "",
        "disk": [{"id": "_d1", "inertia": 2.0}, {"id": "d2", "inertia": 3.0},
                 {"id": "_a", "inertia": 0.5}, {"id": "-b", "inertia": 1.5}],
        "shaft": [{"id": "_s", "between": ["_d1", "d2"], "stiffness": 1e5},
                  {"id": "s2", "between": ["_a", "-b"], "stiffness": 4e4}],
        "gear": [{"id": "_g", "between": ["d2", "_a"], "teeth": [40, 20]}],
        "rotor": [{"id": "_r", "hub": "-b", "blades": 3, "root": "hingeless",
                   "root_radius": 0.3, "lag_spring": 2e4, "lag_damper": 0.0,
                   "rigid_blade": {"J_xixi": 2.0, "J_xipsi": 2.5, "J_psipsi": 3.5,
                                   "S_xi": 1.5}}]})


@pytest.mark.parametrize("rotor", ["collective", "mbc", "blades"])
def test_underscore_ids_are_ordinary_ids(rotor):
    model = _underscore_model()
    f = fem.modes(model, rpm=300.0, rotor=rotor)
    t = tmm.modes(model, rpm=300.0, rotor=rotor)
    assert list(f.coordinates) == list(t.coordinates)
    assert {"_d1", "_a", "-b"} <= set(f.coordinates)
    assert np.allclose(f.s, t.s, rtol=1e-12, atol=0.0)
    col = {c: i for i, c in enumerate(f.coordinates)}
    rigid = f.shapes[0].real                  # the rigid mode: _a turns twice as fast as d2
    assert f.rigid_body[0]
    assert rigid[col["_a"]] == pytest.approx(2.0 * rigid[col["d2"]], rel=1e-15)
    assert rigid[col["_d1"]] == pytest.approx(rigid[col["d2"]], rel=1e-15)
    s = fem.sensitivity(model, rpm=300.0, rotor=rotor)
    assert "_d1.inertia" in s.sensitivity_parameters
    from rotortrain.campbell import campbell

    c = campbell(model, np.linspace(0.0, 600.0, 4), solver="fem", count=4)
    assert c.sweep.frequencies_hz.shape == (4, 4)


def test_reversed_gear_keeps_the_file_ratio():
    model = rotortrain.load("wang_xia_2022")
    d = model_to_dict(model)
    for g in d["gear"]:                                   # every gear written reversed
        g["between"] = g["between"][::-1]
        if "teeth" in g:
            g["teeth"] = g["teeth"][::-1]
        else:
            g["ratio"] = 1.0 / g["ratio"]
    reversed_model = from_dict(d)
    mine = {g.id: g for g in reversed_model.gears}
    flipped = [g.id for g in canonical(reversed_model).gears
               if g.between != mine[g.id].between]
    assert flipped                                       # the canonical form turns them back
    f = fem.sensitivity(reversed_model)
    t = tmm.sensitivity(reversed_model)
    for gid in flipped:
        key = f"{gid}.ratio"
        a = f.sensitivity[:, f.sensitivity_parameters.index(key)]
        b = t.sensitivity[:, t.sensitivity_parameters.index(key)]
        assert np.abs(a - b).max() <= 1e-9 * np.abs(b).max(), key


def _as_set(values):
    """The values of a cluster in a fixed order (by magnitude, then phase): a repeated root's
    derivatives are a set, and their tiny real parts are rounding."""
    v = np.asarray(values, complex)
    return v[np.lexsort((np.angle(v), np.abs(v)))]


def test_refinement_size_limit():
    from rotortrain.fem import refine
    from rotortrain.fem.eigen import damped

    for n, refined in ((refine.MAX_DOF, True), (refine.MAX_DOF + 1, False)):
        rng = np.random.default_rng(n)
        M = np.diag(rng.uniform(1.0, 2.0, n))
        K = np.diag(rng.uniform(1e3, 1e4, n))
        C = np.diag(rng.uniform(0.0, 1.0, n))
        sol = damped(M, C, K)
        s, _ = refine.refine_pencil(M, C, K, sol.s, sol.q, sol.rigid)
        assert np.any(s != sol.s) == refined, n
