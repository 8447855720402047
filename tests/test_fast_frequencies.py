"""Frequencies-only fast paths: rotortrain.tmm.frequencies and rotortrain.fem.frequencies.

Truth: ``fem.modes`` (Jacobi SVD of the exact stiffness factor, high relative accuracy) on
bundled and random models, and the closed form of a uniform chain,
omega_j = 2 sqrt(k / J) sin(j pi / (2 n)) (free-free), for 10 000 disks.
"""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import rotortrain
from rotortrain import fem, tmm
from rotortrain.common import RotortrainError, from_dict
from rotortrain.fem import fast as fem_fast
from rotortrain.tmm import fast as tmm_fast

sys.path.insert(0, str(Path(__file__).parent))
from test_tmm_random_trees import random_tree  # noqa: E402

RTOL = 1e-9
# lumped models with massless shafts: a shaft with inertia has an infinite spectrum ("all
# modes" is refused) and its FEM is a mesh (tests/test_distributed_fast.py and
# test_distributed_shafts.py::test_interconnect_example hold those models)
LUMPED = [n for n in rotortrain.bundled_models() if not rotortrain.load(n).rotors
          and not any(s.inertia > 0 for s in rotortrain.load(n).shafts)]


def close(a, b, rtol=RTOL):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape, (a.shape, b.shape)
    zero = b == 0.0
    assert np.all(a[zero] == 0.0)
    np.testing.assert_allclose(a[~zero], b[~zero], rtol=rtol, atol=0.0)


def uniform_chain(n, J=2.0, k=3.0e5, name="chain"):
    disks = [{"id": f"c{i}", "inertia": J} for i in range(n)]
    shafts = [{"id": f"k{i}", "between": [f"c{i}", f"c{i + 1}"], "stiffness": k}
              for i in range(n - 1)]
    return from_dict({"schema": 1, "name": name, "disk": disks, "shaft": shafts})


def chain_exact_hz(n, J=2.0, k=3.0e5, count=20):
    j = np.arange(count)
    return 2.0 * np.sqrt(k / J) * np.sin(j * np.pi / (2 * n)) / (2 * np.pi)


def test_lumped_models_exist():
    assert "wang_xia_2022" in LUMPED and len(LUMPED) >= 3


@pytest.mark.parametrize("name", LUMPED)
@pytest.mark.parametrize("solver", [tmm, fem])
def test_bundled_all_modes(name, solver):
    m = rotortrain.load(name)
    truth = fem.modes(m).frequencies_hz
    f = solver.frequencies(m)
    assert isinstance(f, np.ndarray) and f.dtype == np.float64
    close(f, truth)
    assert np.all(np.diff(f) >= 0)
    close(solver.frequencies(m), truth)          # warm (cached arrays) gives the same


def test_tmm_certificate_on_bundled():
    for name in LUMPED:
        m = rotortrain.load(name)
        f = tmm.frequencies(m)
        ev = tmm_fast.evaluations(m)
        assert ev["uncertified_roots"] == 0
        assert ev["certified_roots"] == np.count_nonzero(np.unique(f) > 0)
        assert ev["evaluations"] <= 8 * len(f)


@pytest.mark.parametrize("seed", range(6))
def test_random_geared_trees(seed):
    rng = np.random.default_rng(1000 + seed)
    for _ in range(50):
        m = random_tree(rng, n_max=40, decades=6.0)
        truth = fem.modes(m).frequencies_hz
        close(tmm.frequencies(m), truth)
        assert tmm_fast.evaluations(m)["uncertified_roots"] == 0
        close(fem.frequencies(m), truth)
        if not len(truth):          # every disk at rest: no degree of freedom
            continue
        k = int(rng.integers(1, len(truth) + 1))
        close(tmm.frequencies(m, count=k), truth[:k])
        close(fem.frequencies(m, count=k), truth[:k])


def test_identical_branches_multiplicity():
    # three identical shaft+disk branches on one hub: a double root, cancelled pole
    disks = [{"id": "hub", "inertia": 5.0}] + [{"id": f"b{i}", "inertia": 0.3} for i in range(3)]
    shafts = [{"id": f"s{i}", "between": ["hub", f"b{i}"], "stiffness": 4.0e4} for i in range(3)]
    m = from_dict({"schema": 1, "name": "star", "disk": disks, "shaft": shafts})
    truth = fem.modes(m).frequencies_hz
    f = tmm.frequencies(m)
    close(f, truth)
    w_branch = math.sqrt(4.0e4 / 0.3) / (2 * math.pi)     # the branch clamped at the hub
    assert np.count_nonzero(np.isclose(f, w_branch, rtol=1e-12)) == 2
    close(fem.frequencies(m), truth)


def test_grounded_and_stiffness_ratio_1e12():
    disks = [{"id": "g", "inertia": 1.0, "grounded": True}, {"id": "a", "inertia": 1e-3},
             {"id": "b", "inertia": 10.0}, {"id": "c", "inertia": 1e-2}]
    shafts = [{"id": "s0", "between": ["g", "a"], "stiffness": 1e10},
              {"id": "s1", "between": ["a", "b"], "stiffness": 1e-2},
              {"id": "s2", "between": ["b", "c"], "stiffness": 1e4}]
    m = from_dict({"schema": 1, "name": "ratio", "disk": disks, "shaft": shafts})
    truth = fem.modes(m).frequencies_hz
    close(tmm.frequencies(m), truth)
    close(fem.frequencies(m), truth)
    assert fem_fast.path(m) == "dense-jacobi"     # eigh's error bound is too wide here


@pytest.mark.parametrize("solver", [tmm, fem])
def test_chain_10000_first_20(solver):
    n = 10_000
    m = uniform_chain(n)
    f = solver.frequencies(m, count=20)
    close(f, chain_exact_hz(n))
    if solver is fem:
        assert fem_fast.path(m) == "tgk"


def test_grounded_chain_tgk_matches_dense():
    rng = np.random.default_rng(3)
    n = 400
    disks = [{"id": f"c{i}", "inertia": float(J)} for i, J in enumerate(rng.uniform(1, 10, n))]
    disks.append({"id": "wall", "inertia": 1.0, "grounded": True})
    shafts = [{"id": f"k{i}", "between": [f"c{i}", f"c{i + 1}"], "stiffness": float(k)}
              for i, k in enumerate(rng.uniform(1e5, 1e6, n - 1))]
    shafts.append({"id": "kw", "between": ["wall", "c0"], "stiffness": 2e5})
    m = from_dict({"schema": 1, "name": "gchain", "disk": disks, "shaft": shafts})
    truth = fem.modes(m, count=15).frequencies_hz
    close(fem.frequencies(m, count=15), truth)
    assert fem_fast.path(m) == "tgk"
    close(tmm.frequencies(m, count=15), truth)


@pytest.mark.parametrize("grounded", [False, True])
def test_all_modes_of_a_graded_chain_by_dqds(grounded):
    """All modes of a chain (n > CHAIN_MIN) take dqds on the bidiagonal (tgk-dqds); with
    inertias and stiffnesses over 12 decades each it must keep high relative accuracy:
    the closed form of the uniform chain, the TMM, the Jacobi SVD of fem.modes and the
    index bisection (count below n/8) of the same bidiagonal are the references."""
    n = 300
    rng = np.random.default_rng(11)
    J = rng.uniform(1, 10, n) * 10.0 ** rng.uniform(-6, 6, n)
    k = rng.uniform(1e5, 1e6, n - 1) * 10.0 ** rng.uniform(-6, 6, n - 1)
    disks = [{"id": f"c{i}", "inertia": float(x)} for i, x in enumerate(J)]
    shafts = [{"id": f"k{i}", "between": [f"c{i}", f"c{i + 1}"], "stiffness": float(x)}
              for i, x in enumerate(k)]
    if grounded:
        disks.append({"id": "wall", "inertia": 1.0, "grounded": True})
        shafts.append({"id": "kw", "between": ["wall", "c0"], "stiffness": 3e3})
    m = from_dict({"schema": 1, "name": "graded", "disk": disks, "shaft": shafts})
    f = fem.frequencies(m)
    assert fem_fast.path(m) == "tgk-dqds"
    assert len(f) == n and (f[0] == 0.0) != grounded
    close(f, tmm.frequencies(m), rtol=1e-12)
    # fem.modes (Jacobi SVD of the MCS factor) is 1.8e-11 off on the grounded chain's lowest
    # mode (5e-6 Hz), where the TMM and the bisection agree with dqds to 4e-13 and 2e-15
    close(f, fem.modes(m).frequencies_hz, rtol=1e-10)
    few = fem.frequencies(m, count=n // 10)
    assert fem_fast.path(m) == "tgk"
    close(few, f[:n // 10], rtol=1e-12)
    uniform = uniform_chain(200)
    close(fem.frequencies(uniform), chain_exact_hz(200, count=200), rtol=1e-12)
    assert fem_fast.path(uniform) == "tgk-dqds"


def test_large_tree_sparse_path():
    rng = np.random.default_rng(11)
    disks = [{"id": "d0", "inertia": 1.0}]
    shafts = []
    for i in range(1, 300):
        p = int(rng.integers(0, i))
        disks.append({"id": f"d{i}", "inertia": float(rng.uniform(0.5, 5))})
        shafts.append({"id": f"s{i}", "between": [f"d{p}", f"d{i}"],
                       "stiffness": float(rng.uniform(1e4, 1e5))})
    m = from_dict({"schema": 1, "name": "bigtree", "disk": disks, "shaft": shafts})
    truth = fem.modes(m, count=10).frequencies_hz
    close(fem.frequencies(m, count=10), truth)
    assert fem_fast.path(m) == "sparse"
    close(tmm.frequencies(m, count=10), truth)


@pytest.mark.parametrize("solver", [tmm, fem])
def test_count_and_fmax_conventions(solver):
    m = rotortrain.load("wang_xia_2022")
    allf = fem.modes(m).frequencies_hz
    assert len(solver.frequencies(m)) == len(allf) == 7
    assert solver.frequencies(m)[0] == 0.0                      # rigid-body mode included
    close(solver.frequencies(m, count=3), allf[:3])
    close(solver.frequencies(m, count=100), allf)               # more than there are: all
    fmax = 0.5 * (allf[3] + allf[4])
    close(solver.frequencies(m, fmax=fmax), allf[:4])
    close(solver.frequencies(m, fmax=float(allf[4])), allf[:5])  # f <= fmax is kept
    close(solver.frequencies(m, fmax=math.inf), allf)
    close(solver.frequencies(m, fmax=1e-6), allf[:1])           # only the rigid mode
    close(solver.frequencies(m, rpm=1200.0), allf)              # lumped: rpm has no effect
    for bad in ({"count": 0}, {"count": 2.5}, {"fmax": -1.0}, {"count": 2, "fmax": 10.0},
                {"rpm": -1.0}, {"rpm": float("nan")}):
        with pytest.raises(RotortrainError):
            solver.frequencies(m, **bad)


@pytest.mark.parametrize("solver", [tmm, fem])
def test_refuses_rotors_and_dampers(solver):
    with pytest.raises(RotortrainError, match="modes"):
        solver.frequencies(rotortrain.load("xv15_config1"))
    damped = from_dict({"schema": 1, "name": "dmp",
                        "disk": [{"id": "a", "inertia": 1.0}, {"id": "b", "inertia": 2.0}],
                        "shaft": [{"id": "s", "between": ["a", "b"], "stiffness": 1e3,
                                   "damping": 1.0}]})
    with pytest.raises(RotortrainError, match="modes"):
        solver.frequencies(damped)


def test_cache_is_private_and_harmless():
    import dataclasses

    m = rotortrain.load("wang_xia_2022")
    tmm.frequencies(m)
    fem.frequencies(m)
    twin = rotortrain.load("wang_xia_2022")
    assert m == twin and hash(m) == hash(twin) and repr(m) == repr(twin)
    changed = dataclasses.replace(m, disks=tuple(dataclasses.replace(d, inertia=2 * d.inertia)
                                                 for d in m.disks))
    close(tmm.frequencies(changed), tmm.frequencies(m) / math.sqrt(2.0))
    close(fem.frequencies(changed), fem.frequencies(m) / math.sqrt(2.0))


def test_import_does_not_load_numba():
    import subprocess

    code = ("import sys, rotortrain, rotortrain.tmm, rotortrain.fem; "
            "print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_large_model_assembly_matches_reduced_matrices(monkeypatch):
    """Above fem.fast.LARGE disks the factor is assembled without reduced_matrices: the same
    spectrum (forced here on smaller models)."""
    monkeypatch.setattr(fem_fast, "LARGE", 0)
    monkeypatch.setattr(fem_fast, "DENSE_MAX", 0)
    rng = np.random.default_rng(5)
    for _ in range(10):
        m = random_tree(rng, n_max=40, decades=3.0)
        truth = fem.modes(m).frequencies_hz
        if len(truth) < 8:
            continue
        close(fem.frequencies(m, count=3), truth[:3])
        assert fem_fast.path(m) in ("sparse", "tgk")
    m = uniform_chain(300, name="c300")
    close(fem.frequencies(m, count=20), chain_exact_hz(300))
    assert fem_fast.path(m) == "tgk"
