"""Large models (issue 13 item 10): count / fmax on long chains and wide hubs in O(n) memory,
a repeated root with its full multiplicity and an orthonormal basis of shapes, and the
refusal of a listing of every mode of a huge model (both back-ends, API and CLI).

Truth: closed forms (a free-free chain of n equal disks J and shafts k has
omega_j = 2 sqrt(k/J) sin(j pi / (2 n)), shape cos(j pi (i + 1/2) / n) on disk i; a hub J_H
with B identical branches J, k has k/J with multiplicity B - 1 and k (1/J + B/J_H)), the
other back-end, and the dense FEM path. The 50 000-disk and 2 000-branch figures are in the
bench (benchmarks/bench_large.py), not here.
"""
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import rotortrain
from rotortrain.common import RotortrainError, from_dict
from rotortrain.common.results import MAX_SHAPE_ENTRIES

BACKENDS = (rotortrain.fem, rotortrain.tmm)
J, K = 2.0, 3.0e6


def chain(n, inertia=None, stiffness=None, damping=0.0):
    inertia = np.full(n, J) if inertia is None else inertia
    stiffness = np.full(n - 1, K) if stiffness is None else stiffness
    disks = [{"id": f"c{i}", "inertia": float(x)} for i, x in enumerate(inertia)]
    shafts = [{"id": f"k{i}", "between": [f"c{i}", f"c{i + 1}"], "stiffness": float(k)}
              for i, k in enumerate(stiffness)]
    if damping:
        shafts[0]["damping"] = damping
    return from_dict({"schema": 1, "name": f"chain{n}", "disk": disks, "shaft": shafts})


def hub(branches, j_hub=50.0):
    disks = [{"id": "h", "inertia": j_hub}] + [{"id": f"b{i}", "inertia": J}
                                               for i in range(branches)]
    shafts = [{"id": f"s{i}", "between": ["h", f"b{i}"], "stiffness": K}
              for i in range(branches)]
    return from_dict({"schema": 1, "name": f"hub{branches}", "disk": disks, "shaft": shafts})


@pytest.mark.parametrize("backend", BACKENDS, ids=lambda b: b.__name__)
def test_5000_disk_chain_count_matches_closed_form(backend):
    n = 5000
    res = backend.modes(chain(n), count=5)
    j = np.arange(5)
    exact = 2.0 * math.sqrt(K / J) * np.sin(j * math.pi / (2 * n))
    assert res.rigid_body[0] and res.omega_rad_s[0] == 0.0
    # measured: fem 4e-15, tmm 3e-15 (README: 1e-9)
    np.testing.assert_allclose(np.abs(res.s[1:]), exact[1:], rtol=1e-12, atol=0.0)
    i = np.arange(n)
    for m in (1, 4):
        shape = np.cos(m * math.pi * (i + 0.5) / n)
        shape /= np.max(np.abs(shape))                          # L-inf, as eq. 13
        got = res.shapes[m] * np.sign(res.shapes[m][0])
        np.testing.assert_allclose(got, shape, atol=1e-9)
    if backend is rotortrain.fem:
        assert "Golub-Kahan bisection" in res.diagnostics["eigen_solver"]


@pytest.mark.parametrize("backend", BACKENDS, ids=lambda b: b.__name__)
def test_5000_disk_chain_fmax_takes_the_modes_below(backend):
    n = 5000
    w = 2.0 * math.sqrt(K / J) * np.sin(np.arange(8) * math.pi / (2 * n))
    fmax = 0.5 * (w[5] + w[6]) / (2 * math.pi)
    res = backend.modes(chain(n), fmax=fmax)
    assert len(res.s) == 6
    np.testing.assert_allclose(np.abs(res.s[1:]), w[1:6], rtol=1e-12)


def _mass_gram(shapes, inertia):
    """The kinetic-energy Gram matrix of the rows, each row scaled to unit M-norm."""
    G = (shapes * inertia) @ shapes.T
    d = 1.0 / np.sqrt(np.diag(G))
    return G * np.outer(d, d)


@pytest.mark.parametrize("backend", BACKENDS, ids=lambda b: b.__name__)
def test_hub_of_300_identical_branches(backend):
    """count 5: the rigid mode and 4 entries of k/J (multiplicity 299 in the diagnostics);
    fmax just above k/J: all 299 entries, an M-orthonormal basis of the eigenspace."""
    B, j_hub = 300, 50.0
    model = hub(B, j_hub)
    w_rep = math.sqrt(K / J)
    w_top = math.sqrt(K * (1.0 / J + B / j_hub))
    inertia = np.array([j_hub] + [J] * B)
    res = backend.modes(model, count=5)
    np.testing.assert_allclose(np.abs(res.s[1:]), w_rep, rtol=1e-12)
    mult = [r["multiplicity"] for r in res.diagnostics["roots"]]
    assert mult[0] == B - 1
    full = backend.modes(model, fmax=1.001 * w_rep / (2 * math.pi))
    assert len(full.s) == B and full.rigid_body[0]
    np.testing.assert_allclose(np.abs(full.s[1:]), w_rep, rtol=1e-12)
    X = full.shapes[1:]
    assert np.max(np.abs(X[:, 0])) < 1e-10                  # the hub is at rest
    np.testing.assert_allclose(_mass_gram(X, inertia), np.eye(B - 1), atol=1e-10)
    top = backend.modes(model, count=B + 1)                  # every mode: the closed form
    np.testing.assert_allclose(np.abs(top.s[-1]), w_top, rtol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS, ids=lambda b: b.__name__)
def test_every_mode_of_a_1000_branch_hub(backend):
    """Every mode (fem: the O(n) path above fem.large.ALL_MIN coordinates; tmm: the wide
    block's QR): 999 entries of k/J, M-orthogonal, and the closed-form top mode."""
    B, j_hub = 1000, 50.0                   # 1 001 coordinates > fem.large.ALL_MIN
    res = backend.modes(hub(B, j_hub))
    assert len(res.s) == B + 1 and res.rigid_body[0]
    np.testing.assert_allclose(np.abs(res.s[1:B]), math.sqrt(K / J), rtol=1e-12)
    np.testing.assert_allclose(np.abs(res.s[B]), math.sqrt(K * (1.0 / J + B / j_hub)),
                               rtol=1e-12)
    inertia = np.array([j_hub] + [J] * B)
    gram = _mass_gram(res.shapes, inertia)
    assert np.max(np.abs(gram - np.eye(B + 1))) < 1e-10


def test_graded_random_trees_keep_relative_accuracy():
    """The O(n) path (count certificate, tree solve) on trees over 12 decades against the
    TMM (frequencies, shapes) and the dense FEM path (frequencies); measured worst: 3.4e-14
    against the TMM on 19 trees of 200-350 coordinates, 1.5e-12 against the dense path
    (its own error: the Jacobi SVD's)."""
    from test_tmm_random_trees import random_tree
    from rotortrain.fem import lumped

    done = 0
    for seed in range(40):
        model = random_tree(np.random.default_rng(seed), n_max=500, decades=12.0)
        if lumped.compiled(model).n <= 200:
            continue
        a = rotortrain.fem.modes(model, count=10)
        assert "inertia count" in a.diagnostics["eigen_solver"]
        b = rotortrain.tmm.modes(model, count=10)
        el = ~a.rigid_body
        np.testing.assert_allclose(np.abs(a.s[el]), np.abs(b.s[el]), rtol=1e-12)
        f = np.abs(a.s)
        for m in np.flatnonzero(el):       # well separated roots: the same shape
            gap = np.min(np.abs(np.delete(f, m) - f[m])) / f[m]
            if gap > 1e-3:
                mac = (a.shapes[m] @ b.shapes[m]) ** 2 / (
                    (a.shapes[m] @ a.shapes[m]) * (b.shapes[m] @ b.shapes[m]))
                assert mac > 1.0 - 1e-9, (seed, m)
        if done == 0:
            dense = rotortrain.fem.modes(model)
            np.testing.assert_allclose(np.abs(a.s[el]), np.abs(dense.s[:10][el]), rtol=1e-11)
        done += 1
        if done == 4:
            break
    assert done == 4


def test_graded_chain_against_tmm():
    rng = np.random.default_rng(7)
    n = 3000
    model = chain(n, 10 ** rng.uniform(-3, 3, n), 10 ** rng.uniform(2, 8, n - 1))
    a, b = rotortrain.fem.modes(model, count=8), rotortrain.tmm.modes(model, count=8)
    np.testing.assert_allclose(np.abs(a.s[1:]), np.abs(b.s[1:]), rtol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS, ids=lambda b: b.__name__)
def test_every_mode_of_a_huge_model_is_refused(backend):
    assert MAX_SHAPE_ENTRIES == 25_000_000 == 5000 ** 2 == 500 * 50_000     # the README's
    n = math.isqrt(MAX_SHAPE_ENTRIES) + 1
    model = chain(n)
    with pytest.raises(RotortrainError, match="--count"):
        backend.modes(model)
    with pytest.raises(RotortrainError, match="--count"):
        backend.modes(model, fmax=1e9)
    with pytest.raises(RotortrainError, match="refused"):
        backend.modes(model, count=MAX_SHAPE_ENTRIES // n + 1)
    assert len(backend.modes(model, count=3).s) == 3
    with pytest.raises(RotortrainError, match="every mode"):   # damped: every root computed
        backend.modes(chain(n, damping=10.0), count=3)


def test_sensitivity_of_a_huge_model_is_refused_before_allocating():
    """fem: its dense matrices (n^2 > the limit); tmm: the tangent stack (8 x parameters x
    stations > the limit), so that fewer parameters pass."""
    n = math.isqrt(MAX_SHAPE_ENTRIES) + 1
    model = chain(n)
    with pytest.raises(RotortrainError, match="dense"):
        rotortrain.fem.sensitivity(model, count=2)
    with pytest.raises(RotortrainError, match="fewer parameters"):
        rotortrain.tmm.sensitivity(model, count=2)
    res = rotortrain.tmm.sensitivity(model, count=2, params=["c5.inertia"])
    assert res.ds.shape == (2, 1)


def test_cli_refuses_every_mode_with_exit_2(tmp_path, capsys):
    """In this process (the CLI's real-process exits are tests/test_validation_cli.py's)."""
    from rotortrain.cli import main

    n = math.isqrt(MAX_SHAPE_ENTRIES) + 1
    lines = ['schema = 1', 'name = "big"']
    lines += [f'[[disk]]\nid = "c{i}"\ninertia = 2.0' for i in range(n)]
    lines += [f'[[shaft]]\nid = "k{i}"\nbetween = ["c{i}", "c{i + 1}"]\nstiffness = 3e6'
              for i in range(n - 1)]
    path = tmp_path / "big.toml"
    path.write_text("\n".join(lines) + "\n")
    for solver in ("fem", "tmm"):
        assert main(["modes", str(path), "--solver", solver]) == 2
        err = capsys.readouterr().err
        assert "--count" in err and "Traceback" not in err


_PROBE = r"""
import json, sys
from rotortrain.common import from_dict
import rotortrain
n = int(sys.argv[1])
def build():
    return from_dict({"schema": 1, "name": "c", "disk": [{"id": f"c{i}", "inertia": 2.0}
                      for i in range(n)], "shaft": [{"id": f"k{i}", "between": [f"c{i}",
                      f"c{i + 1}"], "stiffness": 3e6} for i in range(n - 1)]})
backend = getattr(rotortrain, sys.argv[2])
backend.modes(build(), count=5)                     # kernels loaded (another instance)
model = build()
def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key + ":"):
            return int(line.split()[1]) / 1024.0
open("/proc/self/clear_refs", "w").write("5")
before = status("VmRSS")
backend.modes(model, count=5)
print(json.dumps({"delta_mb": status("VmHWM") - before}))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/status")
@pytest.mark.parametrize("solver", ["fem", "tmm"])
def test_count_on_a_20000_disk_chain_stays_small_in_memory(solver):
    """count 5 on 20 000 disks: the solve adds < 150 MB (dense matrices: 3.2 GB each)."""
    out = subprocess.run([sys.executable, "-c", _PROBE, "20000", solver], capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    delta = json.loads(out.stdout.strip().splitlines()[-1])["delta_mb"]
    assert delta < 150.0, delta
