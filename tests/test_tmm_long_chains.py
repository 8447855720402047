"""Long chains: 10 000 disks against banded solves and a closed form; stiffness ratio 1e12."""
import math

import numpy as np
import pytest
from scipy.linalg import eigh_tridiagonal

import rotortrain
from rotortrain.common import from_dict

N = 10_000
MODES = 20


def chain(inertia, stiffness, grounded_base=False):
    """Disks c1..cN in a row; with grounded_base a grounded disk c0 holds c1 by stiffness[0]."""
    disks = [{"id": f"c{i + 1}", "inertia": float(J)} for i, J in enumerate(inertia)]
    if grounded_base:
        disks.insert(0, {"id": "c0", "inertia": 1.0, "grounded": True})
    first = 0 if grounded_base else 1
    shafts = [{"id": f"k{i}", "between": [f"c{i}", f"c{i + 1}"], "stiffness": float(k)}
              for i, k in zip(range(first, N + 1), stiffness)]
    return from_dict({"schema": 1, "name": "chain", "disk": disks, "shaft": shafts})


def test_uniform_fixed_free_chain_matches_closed_form():
    """omega_j = 2 sqrt(k/J) sin((2j - 1) pi / (2 (2N + 1))) for N equal disks and springs."""
    J, k = 2.0, 3.0e6
    model = chain(np.full(N, J), np.full(N, k), grounded_base=True)
    res = rotortrain.tmm.modes(model, count=MODES)
    j = np.arange(1, MODES + 1)
    exact = 2.0 * math.sqrt(k / J) * np.sin((2 * j - 1) * math.pi / (2 * (2 * N + 1)))
    # the README's 1e-9 on frequencies (measured 3.1e-14)
    np.testing.assert_allclose([m.omega_rad_s for m in res], exact, rtol=1e-9, atol=0.0)
    assert res.diagnostics["certificate_ok"]
    # the fundamental: every disk moves, the grounded disk does not
    shape = res[0].shape
    assert shape["c0"] == 0.0 and shape[f"c{N}"] == 1.0


def test_random_free_chain_matches_banded_solve():
    rng = np.random.default_rng(3)
    J = rng.uniform(1.0, 10.0, N)
    k = rng.uniform(1e5, 1e6, N - 1)
    model = chain(J, k)
    res = rotortrain.tmm.modes(model, count=MODES)
    # M^-1/2 K M^-1/2 is tridiagonal: diagonal (k_left + k_right)/J, off-diagonal -k/sqrt(J J)
    diag = (np.r_[0.0, k] + np.r_[k, 0.0]) / J
    off = -k / np.sqrt(J[:-1] * J[1:])
    # bisection to full precision (the default driver stops at eps ||T||: 1e-8 on omega_1)
    lam = eigh_tridiagonal(diag, off, eigvals_only=True, select="i",
                           select_range=(0, MODES - 1), lapack_driver="stebz", tol=1e-300)
    omega = np.sqrt(np.clip(lam, 0.0, None))
    assert res[0].rigid_body and res[0].omega_rad_s == 0.0 and abs(lam[0]) < 1e-9 * lam[1]
    # 1e-9 (README); measured 2.6e-10, mostly the reference's: bisection on M^-1/2 K M^-1/2
    # resolves lam to ~eps ||T|| absolute
    np.testing.assert_allclose([m.omega_rad_s for m in res][1:], omega[1:], rtol=1e-9, atol=0.0)


def golub_kahan_frequencies(J, k, count):
    """Lowest natural frequencies (rad/s) of a fixed-free chain to high relative accuracy.

    K = B^T diag(k) B, so omega are the singular values of the bidiagonal
    G = diag(sqrt k) B M^-1/2; bisection on its zero-diagonal Golub-Kahan tridiagonal
    (eigenvalues +-sigma) is accurate to a few ulps relative however wide k spreads.
    """
    a = np.sqrt(k) / np.sqrt(J)                  # G[i, i]
    b = -np.sqrt(k[1:]) / np.sqrt(J[:-1])        # G[i + 1, i]
    off = np.empty(2 * len(J) - 1)
    off[0::2], off[1::2] = a, b
    n = len(J)
    sig = eigh_tridiagonal(np.zeros(2 * n), off, eigvals_only=True, select="i",
                           select_range=(n, n + count - 1), lapack_driver="stebz", tol=1e-300)
    return np.sort(sig)


def test_stiffness_ratio_1e12_chain():
    rng = np.random.default_rng(11)
    J = 10 ** rng.uniform(-1, 1, N)
    k = np.where(rng.random(N) < 0.3, 1.0e2, 1.0e14)      # ratio 1e12, shuffled along
    model = chain(J, k, grounded_base=True)
    res = rotortrain.tmm.modes(model, count=MODES)
    ref = golub_kahan_frequencies(J, k, MODES)
    np.testing.assert_allclose([m.omega_rad_s for m in res], ref, rtol=1e-9, atol=0.0)  # 3.4e-14
    assert res.diagnostics["conditioning"]["stiffness_ratio"] == pytest.approx(1e12)
    assert res.diagnostics["certificate_ok"]


def test_golub_kahan_reference_is_itself_right():
    """The reference agrees with the closed form of the uniform chain."""
    J, k, n = 1.5, 4.0e3, 50
    j = np.arange(1, 6)
    exact = 2.0 * math.sqrt(k / J) * np.sin((2 * j - 1) * math.pi / (2 * (2 * n + 1)))
    np.testing.assert_allclose(golub_kahan_frequencies(np.full(n, J), np.full(n, k), 5), exact,
                               rtol=1e-13)
