"""Shapes and sensitivities of slow damper roots next to s = 0 (issue 13, TMM).

A damper c that locks a shaft of a free drive train adds a slow real root s ~ -k/c. There
D(s) x_r = s^2 M x_r (x_r the rigid rotation) is far below the rounding of k and s c, and
inverse iteration returned the rigid rotation as the mode's shape, with a residual of
round-off size (the 3-disk chain below with c = 1e16: TMM (1, 1, 1), truth (1, -0.2, -0.2)),
and the Cauchy mean of the sensitivity summed the 1/(J s) term of the rigid root into a
number 25 decades too large. Truth here: the exact null vector of D(s) in 120-digit mpmath
at the root refined there by Newton, and central differences of that root; and the FEM
(independent) on a rotor model.
"""
from __future__ import annotations

from importlib import resources

import mpmath as mp
import numpy as np
import pytest
from scipy.linalg import subspace_angles

import rotortrain
from rotortrain import fem, tmm
from rotortrain.common.errors import RotortrainError
# the rotor on a 3-disk chain of the huge-damper tests (lag damper 1e12, shafts 1e6 / 4e6)
from test_tmm_large_dampers import ROTOR, chain, toml_text

J = (1.0, 2.0, 3.0)
K = (1.0e5, 2.0e5)

CHAIN = """schema = 1
name = "slow_chain"
[[disk]]
id = "a"
inertia = 1.0
damping = {ground!r}
[[disk]]
id = "b"
inertia = 2.0
[[disk]]
id = "c"
inertia = 3.0
[[shaft]]
id = "s1"
between = ["a", "b"]
stiffness = 1.0e5
damping = {c!r}
[[shaft]]
id = "s2"
between = ["b", "c"]
stiffness = 2.0e5
"""


def _chain(tmp_path, c, ground=0.0):
    path = tmp_path / f"chain_{c:g}_{ground:g}.toml"
    path.write_text(CHAIN.format(c=c, ground=ground))
    return rotortrain.load(str(path))


def _exact(s0, c, ground=0.0):
    """(root, null vector) of the chain at 120 digits: Newton on det D(s) from s0."""
    with mp.workdps(120):
        k1, k2, ca, cg = mp.mpf(K[0]), mp.mpf(K[1]), mp.mpf(c), mp.mpf(ground)
        j1, j2, j3 = (mp.mpf(v) for v in J)

        def det(s):
            kap1 = k1 + s * ca
            return mp.det(mp.matrix([[j1 * s * s + cg * s + kap1, -kap1, 0],
                                     [-kap1, j2 * s * s + kap1 + k2, -k2],
                                     [0, -k2, j3 * s * s + k2]]))

        s = mp.findroot(det, mp.mpf(s0.real), tol=mp.mpf(10) ** -100)
        kap1 = k1 + s * ca
        x2 = (j1 * s * s + cg * s + kap1) / kap1
        x3 = k2 * x2 / (j3 * s * s + k2)
        x = np.array([1.0, float(x2), float(x3)])
        return s, x / x[np.argmax(np.abs(x))]


@pytest.mark.parametrize("c", [1e8, 1e12, 1e16, 1e20, 1e25])
def test_slow_root_shape_of_a_damper_locked_free_chain(tmp_path, c):
    result = tmm.modes(_chain(tmp_path, c))
    slow = int(np.argmin(np.where(result.rigid_body, np.inf, np.abs(result.eigenvalues))))
    s = complex(result.eigenvalues[slow])
    root, truth = _exact(s, c)
    assert abs(s - complex(root)) <= 1e-13 * abs(s)
    got = result.shapes[slow].real / result.shapes[slow].real[np.argmax(np.abs(result.shapes[slow]))]
    assert np.max(np.abs(got - truth)) <= 1e-12, (got, truth)
    assert np.max(np.abs(result.shapes[slow].imag)) <= 1e-12
    if c >= 1e12:   # the inverse-iteration shape was the rigid rotation: balanced, and said
        assert result.diagnostics["balanced_shapes"]["momentum_defect_after"][0] <= 1e-12


@pytest.mark.parametrize("c", [1e12, 1e20])
def test_slow_root_sensitivity_to_a_ground_damper_equals_central_differences(tmp_path, c):
    """d s / d (a.damping) of the slow root at a.damping = 0, which moves the rigid root:
    TMM = 120-digit central differences of the exact root, to 1e-9 of the largest entry."""
    result = tmm.sensitivity(_chain(tmp_path, c), params=["a.damping", "s1.stiffness",
                                                          "s1.damping", "b.inertia"])
    slow = int(np.argmin(np.where(result.rigid_body, np.inf, np.abs(result.eigenvalues))))
    s0 = complex(result.eigenvalues[slow])
    got = result.ds[slow]
    with mp.workdps(120):
        h = mp.mpf(10) ** -40
        fd = (_exact(s0, c, ground=h)[0] - _exact(s0, c, ground=-h)[0]) / (2 * h)
    row = np.max(np.abs(got))
    assert abs(complex(got[0]) - complex(fd)) <= 1e-9 * row, (got[0], fd, row)
    # the other entries: the FEM (independent), the same root and keys
    ref = fem.sensitivity(_chain(tmp_path, c), params=["a.damping", "s1.stiffness",
                                                       "s1.damping", "b.inertia"])
    assert np.max(np.abs(ref.ds[slow] - got)) <= 1e-9 * row


def _leadlag(tmp_path, lag_damper):
    text = resources.files("rotortrain.models").joinpath("leadlag_validation.toml").read_text()
    path = tmp_path / "leadlag.toml"
    path.write_text(text.replace("lag_damper = 0.0", f"lag_damper = {lag_damper!r}"))
    return rotortrain.load(str(path))


@pytest.mark.parametrize("lag_damper", [1e12, 1e25])
@pytest.mark.parametrize("representation", ["collective", "blades"])
def test_slow_lag_damper_root_of_a_rotor_equals_the_fem(tmp_path, lag_damper, representation):
    """The rigid-blade rotor whose lag dampers lock the hinges: the slow root's shape (the
    blades creeping back while hub and engine turn the other way; with every blade apart,
    a triple root whose other two shapes leave the hub still) and its sensitivity row
    from the TMM equal the FEM's certified pencil solution (clusters as subspaces)."""
    model = _leadlag(tmp_path, lag_damper)
    t = tmm.sensitivity(model, rotor=representation)
    f = fem.sensitivity(model, rotor=representation)
    assert np.allclose(t.eigenvalues, f.eigenvalues, rtol=1e-12, atol=0)
    s = t.eigenvalues
    keys = list(t.sensitivity_parameters)
    k_xi, c_xi = model.rotors[0].lag_spring, lag_damper
    for i in np.flatnonzero(~t.rigid_body):
        group = np.flatnonzero(np.abs(s - s[i]) <= 1e-9 * abs(s[i]))
        assert np.max(subspace_angles(t.shapes[group].T, f.shapes[group].T)) <= 1e-9
        row = np.max(np.abs(f.ds[i]))
        assert np.max(np.abs(t.ds[i] - f.ds[i])) <= 1e-9 * row, (i, t.ds[i], f.ds[i])
        if representation == "blades" and abs(s[i]) < 1e-3:
            # every blade apart: a triple slow root s = -k/c (the collective one moved by
            # the hub far below rounding), each branch ds/dk = -1/c and ds/dc = k/c^2
            assert abs(s[i] + k_xi / c_xi) <= 1e-12 * abs(s[i])
            assert abs(t.ds[i][keys.index("r1.k_xi")] + 1 / c_xi) <= 1e-9 / c_xi
            assert abs(t.ds[i][keys.index("r1.c_xi")] - k_xi / c_xi ** 2) <= 1e-9 * k_xi / c_xi ** 2


def test_an_unbalanced_shape_is_refused_naming_the_root(tmp_path, monkeypatch):
    from rotortrain.tmm import _balance_kernels

    def no_sweep(tree, damp, s, x):      # as if the two-pass sweep could not do better
        x[:] = 1.0

    monkeypatch.setattr(_balance_kernels, "null_vector", no_sweep)
    with pytest.raises(RotortrainError, match=r"s = -1e-11.*does not balance.*--solver fem"):
        tmm.modes(_chain(tmp_path, 1e16))


def test_slow_lag_damper_root_far_from_the_top_equals_the_fem(tmp_path):
    """The locked hinge two shafts below the tree's top: the blade pivot's rounding makes
    the whole subtree under the top unknown, so the angles down to the hub come from the
    parents' side (the whole train turning together) and the blade's from the hub's
    balance; the FEM (certified pencil) agrees to 1e-9 on every shape."""
    path = tmp_path / "rotor_on_a_chain.toml"
    path.write_text(toml_text(chain(0.0, last="hub")) + ROTOR)
    model = rotortrain.load(str(path))
    t, f = tmm.modes(model), fem.modes(model)
    assert np.allclose(t.eigenvalues, f.eigenvalues, rtol=1e-12, atol=0)
    assert "balanced_shapes" in t.diagnostics
    for i in np.flatnonzero(~t.rigid_body):
        assert np.max(np.abs(t.shapes[i] - f.shapes[i])) <= 1e-9, (i, t.shapes[i], f.shapes[i])
