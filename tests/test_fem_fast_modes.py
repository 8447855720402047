"""fem.modes on lumped trees (fem/lumped.py): the tridiagonal and dense-eigh paths with
Rayleigh quotients, and their fall-back to the Jacobi SVD, against independent truth.

Truth: the 50-digit mpmath reference of tests/test_tmm_random_trees.py (graded trees forced
through the new paths), the Jacobi SVD of the same factor (``JACOBI_MAX`` raised so that
every size takes it), dense ``scipy.linalg.eigh(K, M)`` of ``fem.reduced_matrices`` for
shapes, torques and the residual diagnostic, and the closed form of the uniform chain.
"""
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

import rotortrain
from rotortrain.common import from_dict
from rotortrain.common.results import linf_normalise_rows
from rotortrain.common.serialize import model_to_dict
from rotortrain.fem import lumped

sys.path.insert(0, str(Path(__file__).parent))
from test_tmm_random_trees import random_tree, stored_omegas  # noqa: E402

TRIDIAGONAL = "tridiagonal divide and conquer (dstevd), Rayleigh quotients certified by dqds"
DENSE = "dense eigh (dsyevr) + Rayleigh quotients"
JACOBI = "Jacobi SVD (dgejsv)"


def chain(J, k, wall=None, name="chain"):
    disks = [{"id": f"c{i}", "inertia": float(x)} for i, x in enumerate(J)]
    shafts = [{"id": f"k{i}", "between": [f"c{i}", f"c{i + 1}"], "stiffness": float(x)}
              for i, x in enumerate(k)]
    if wall is not None:
        disks.append({"id": "wall", "inertia": 1.0, "grounded": True})
        shafts.append({"id": "kw", "between": ["wall", "c0"], "stiffness": float(wall)})
    return from_dict({"schema": 1, "name": name, "disk": disks, "shaft": shafts})


def tree(n, seed):
    rng = np.random.default_rng(seed)
    disks = [{"id": "d0", "inertia": 1.0}]
    shafts, gears = [], []
    for i in range(1, n):
        p = int(rng.integers(0, i))
        disks.append({"id": f"d{i}", "inertia": float(rng.uniform(0.5, 5))})
        if rng.random() < 0.1:
            gears.append({"id": f"g{i}", "between": [f"d{p}", f"d{i}"],
                          "ratio": float(rng.uniform(0.5, 3))})
        else:
            shafts.append({"id": f"s{i}", "between": [f"d{p}", f"d{i}"],
                           "stiffness": float(rng.uniform(1e4, 1e5))})
    return from_dict({"schema": 1, "name": "tree", "disk": disks, "shaft": shafts,
                      "gear": gears})


def jacobi_reference(model, monkeypatch):
    """fem.modes through the Jacobi SVD of the same factor (a fresh copy of the model)."""
    monkeypatch.setattr(lumped, "JACOBI_MAX", 10 ** 9)
    copy = from_dict(model_to_dict(model))
    res = rotortrain.fem.modes(copy)
    monkeypatch.undo()
    assert res.diagnostics["eigen_solver"] == JACOBI
    return res


def dense_reference(model):
    """(Hz, normalised shapes [m, disks]) by dense eigh(K, M) of the reduced matrices."""
    M, _, K, E = rotortrain.fem.reduced_matrices(model)[:4]
    lam, V = scipy.linalg.eigh(K, M)
    return np.sqrt(np.clip(lam, 0, None)) / (2 * math.pi), linf_normalise_rows((E @ V).T)


@pytest.mark.parametrize("wall", [None, 2e5])
def test_chain_takes_the_tridiagonal_path(wall, monkeypatch):
    """150-disk chain (the bench's draws): frequencies = the Jacobi SVD's to 1e-12 (measured
    5e-14), shapes = dense eigh's normwise to 1e-9 (measured 1e-11: eigh's own error
    eps |K| / gap), torques = k x twist of the shape, residual diagnostic truthful."""
    rng = np.random.default_rng(0)
    n = 150
    m = chain(rng.uniform(1, 10, n), rng.uniform(1e5, 1e6, n - 1), wall)
    res = rotortrain.fem.modes(m)
    assert res.diagnostics["eigen_solver"] == TRIDIAGONAL
    assert res.rigid_body.sum() == (0 if wall else 1) and len(res) == n
    ref = jacobi_reference(m, monkeypatch)
    el = ref.frequencies_hz > 0
    assert np.all(res.frequencies_hz[~el] == 0.0)
    np.testing.assert_allclose(res.frequencies_hz[el], ref.frequencies_hz[el], rtol=1e-12)
    f_dense, shapes = dense_reference(m)
    np.testing.assert_allclose(res.frequencies_hz[el], f_dense[el], rtol=1e-8)
    assert np.max(np.abs(res.shapes - shapes)) < 1e-9
    k = np.array([s.stiffness for s in m.shafts])
    col = {d: i for i, d in enumerate(res.coordinates)}
    ends = np.array([[col[s.between[0]], col[s.between[1]]] for s in m.shafts])
    np.testing.assert_allclose(res.shaft_torques, k * (res.shapes[:, ends[:, 1]]
                                                        - res.shapes[:, ends[:, 0]]),
                               rtol=0, atol=1e-9 * k.max())
    # residual: recomputed on the dense reduced matrices from the reported shapes
    M, _, K = rotortrain.fem.reduced_matrices(m)[:3]
    x = res.shapes[:, :n].T                                  # disk angles = q (no gears)
    w2 = (2 * math.pi * res.frequencies_hz) ** 2
    r = np.linalg.norm(K @ x - w2 * (M @ x), axis=0)
    scale = (w2 * np.max(np.diag(M)) + np.linalg.eigvalsh(K)[-1]) * np.linalg.norm(x, axis=0)
    assert np.max(r / scale) <= 30 * max(res.diagnostics["max_relative_residual"], 1e-16)
    assert res.diagnostics["max_relative_residual"] < 1e-13


def test_uniform_chain_closed_form_and_count():
    n, J, k = 500, 2.0, 3.0e5
    m = chain(np.full(n, J), np.full(n - 1, k))
    res = rotortrain.fem.modes(m, count=20)
    # count on more than fem.large.SELECT_MIN coordinates: the O(n) selected path
    assert len(res) == 20 and res.diagnostics["eigen_solver"].startswith(
        "Golub-Kahan bisection (dstebz)")
    j = np.arange(20)
    exact = 2 * math.sqrt(k / J) * np.sin(j * math.pi / (2 * n)) / (2 * math.pi)
    np.testing.assert_allclose(res.frequencies_hz[1:], exact[1:], rtol=1e-12)
    # the fundamental: cos(pi (i + 1/2) / n), ends at +-1
    assert abs(abs(res.shapes[1, 0]) - 1.0) < 1e-12 and abs(abs(res.shapes[1, -1]) - 1.0) < 1e-12


def test_graded_chain_falls_back_to_jacobi():
    """Inertias and stiffnesses over 12 decades: MRRR and divide and conquer lose the low
    modes (their Rayleigh quotients miss dqds by 1e2 relative), the certificate sends the
    chain to the Jacobi SVD, whose frequencies equal dqds' (fem.frequencies) to 1e-10."""
    rng = np.random.default_rng(11)
    n = 300
    J = rng.uniform(1, 10, n) * 10.0 ** rng.uniform(-6, 6, n)
    k = rng.uniform(1e5, 1e6, n - 1) * 10.0 ** rng.uniform(-6, 6, n - 1)
    m = chain(J, k)
    res = rotortrain.fem.modes(m)
    assert res.diagnostics["eigen_solver"] == JACOBI
    f = rotortrain.fem.frequencies(m)
    el = f > 0
    np.testing.assert_allclose(res.frequencies_hz[el], f[el], rtol=1e-10)


def test_tree_takes_dense_eigh(monkeypatch):
    """120-disk geared tree: dense eigh + Rayleigh quotients = the Jacobi SVD to 1e-12."""
    m = tree(120, seed=4)
    res = rotortrain.fem.modes(m)
    assert res.diagnostics["eigen_solver"] == DENSE
    ref = jacobi_reference(m, monkeypatch)
    el = ref.frequencies_hz > 0
    np.testing.assert_allclose(res.frequencies_hz[el], ref.frequencies_hz[el], rtol=1e-12)
    f_dense, shapes = dense_reference(m)
    assert np.max(np.abs(res.shapes - shapes)) < 1e-9
    assert res.diagnostics["max_relative_residual"] < 1e-13


def test_graded_trees_through_the_new_paths_match_mpmath(monkeypatch):
    """60 of the graded random trees (2-12 disks, six decades) with JACOBI_MAX = 1, so that
    every tree tries the tridiagonal (chains) or dense-eigh path first: every elastic mode
    within 1e-12 of the 50-digit reference, whichever path the certificate lets through
    (measured over the 200 trees of test_tmm_random_trees: 4.0e-16 on 57 by dstevd, 4.3e-16
    on 118 by dense eigh, 3.2e-15 on 25 by the Jacobi SVD (one coordinate, or refused by the
    certificates); 12 graded chains of 41-60 disks over three and six decades at the default
    JACOBI_MAX: 5.8e-16 by dstevd, 7.6e-16 by dstemr)."""
    monkeypatch.setattr(lumped, "JACOBI_MAX", 1)
    rng = np.random.default_rng(20240601)
    paths = set()
    for case in range(60):
        model = random_tree(rng, n_max=12, decades=6.0)
        ref, free = stored_omegas(model)   # the 50-digit reference, stored
        res = rotortrain.fem.modes(model)
        paths.add(res.diagnostics["eigen_solver"])
        el = ref > 0
        assert res.rigid_body.sum() == int(free)
        err = np.abs(res.omega_rad_s[el] - ref[el]) / ref[el]
        assert np.all(err <= 1e-12), (case, res.diagnostics["eigen_solver"], err.max())
    assert {TRIDIAGONAL, DENSE} <= paths
