"""A pole of the frequency function is not a root; identical branches give cancelled and
double roots with independent shapes (closed forms)."""
import math

import numpy as np

import rotortrain
from rotortrain.common import from_dict


def two_disks(J1=2.0, J2=0.5, k=1.0e4):
    return from_dict({"schema": 1, "name": "two", "disk": [
        {"id": "a", "inertia": J1}, {"id": "b", "inertia": J2}],
        "shaft": [{"id": "s", "between": ["a", "b"], "stiffness": k}]})


def test_pole_is_not_reported_as_a_root():
    """Top at disk a: F = -w^2 J1 + k Z/(k + Z), Z = -w^2 J2, has a pole at sqrt(k/J2)."""
    J1, J2, k = 2.0, 0.5, 1.0e4
    model = two_disks(J1, J2, k)
    pole, root = math.sqrt(k / J2), math.sqrt(k * (1 / J1 + 1 / J2))
    sign, _, n_below, _ = rotortrain.tmm.frequency_function(
        model, np.array([pole * (1 - 1e-6), pole * (1 + 1e-6)]))
    assert sign[0] != sign[1] and n_below[0] == n_below[1]      # sign change, no root
    np.testing.assert_allclose(rotortrain.tmm.poles(model, 1.0, 2 * root)[0], [pole], rtol=1e-10)
    res = rotortrain.tmm.modes(model)
    assert len(res) == 2 and res[0].rigid_body and res[0].omega_rad_s == 0.0
    np.testing.assert_allclose(res[1].omega_rad_s, root, rtol=1e-14)
    assert res.diagnostics["poles_rejected"] == 1
    assert res.diagnostics["roots"][0]["method"] == "laguerre"


def geared_pair(copies, J=0.3, k=2.0e4, ratio=2.5):
    """Engine -shaft- hub, hub geared to a gear disk that carries `copies` identical
    shaft + disk branches (the junction at rest in the antiphase modes)."""
    disks = [{"id": "eng", "inertia": 4.0}, {"id": "hub", "inertia": 1.0},
             {"id": "gear", "inertia": 0.2}]
    shafts = [{"id": "se", "between": ["eng", "hub"], "stiffness": 8.0e4}]
    for c in range(copies):
        disks.append({"id": f"b{c}", "inertia": J})
        shafts.append({"id": f"s{c}", "between": ["gear", f"b{c}"], "stiffness": k})
    return from_dict({"schema": 1, "name": "pair", "disk": disks, "shaft": shafts,
                      "gear": [{"id": "g", "between": ["hub", "gear"], "ratio": ratio}]})


def test_two_identical_branches_give_the_cancelled_root():
    J, k = 0.3, 2.0e4
    model = geared_pair(2, J, k)
    res, fem = rotortrain.tmm.modes(model), rotortrain.fem.modes(model)
    np.testing.assert_allclose(res.frequencies_hz, fem.frequencies_hz, rtol=1e-9)
    antiphase = math.sqrt(k / J)          # branch on a clamped junction
    # a cancelled root is a simple root of the pole-free determinant: Laguerre, certified by
    # the count to 1e-12 (README): measured 0 .. 2e-16 off the closed form
    hit = [m for m in res if abs(m.omega_rad_s / antiphase - 1) < 1e-13]
    assert len(hit) == 1
    rows = [r for r in res.diagnostics["roots"]
            if abs(2 * math.pi * r["frequency_hz"] / antiphase - 1) < 1e-13]
    assert len(rows) == 1 and rows[0]["method"] == "laguerre"
    lo, hi = rows[0]["bracket_hz"]
    assert lo <= rows[0]["frequency_hz"] <= hi and hi - lo <= 1e-12 * hi
    shape = hit[0].shape
    assert abs(shape["gear"]) < 1e-12 and abs(shape["hub"]) < 1e-12 and abs(shape["eng"]) < 1e-12
    assert abs(shape["b0"] + shape["b1"]) < 1e-12 and abs(abs(shape["b0"]) - 1) < 1e-12
    assert res.diagnostics["cancelled_roots"] >= 1


def test_three_identical_branches_give_a_double_root_with_independent_shapes():
    J, k = 0.3, 2.0e4
    model = geared_pair(3, J, k)
    res, fem = rotortrain.tmm.modes(model), rotortrain.fem.modes(model)
    np.testing.assert_allclose(res.frequencies_hz, fem.frequencies_hz, rtol=1e-9)
    antiphase = math.sqrt(k / J)
    pair = [m for m in res if abs(m.omega_rad_s / antiphase - 1) < 1e-13]   # measured 2.3e-14
    assert len(pair) == 2
    row = [r for r in res.diagnostics["roots"] if r["multiplicity"] == 2]
    assert len(row) == 1 and row[0]["expected"] == row[0]["found"] == 2
    ids = model.disk_ids
    X = np.array([[m.shape[d] for d in ids] for m in pair]).T
    assert np.linalg.matrix_rank(X, tol=1e-8) == 2                  # independent
    Y = np.array([[m.shape[d] for d in ids] for m in fem
                  if abs(m.omega_rad_s / antiphase - 1) < 1e-9]).T
    Q = np.linalg.qr(X)[0]
    assert np.linalg.norm(Y - Q @ (Q.T @ Y)) < 1e-8 * np.linalg.norm(Y)   # same eigenspace
    for m in pair:
        branch = np.array([m.shape[f"b{c}"] for c in range(3)])
        assert abs(branch.sum()) < 1e-10 and abs(m.shape["gear"]) < 1e-12


def test_damped_identical_branches_give_a_double_complex_root():
    data = {"schema": 1, "name": "dpair", "disk": [
        {"id": "eng", "inertia": 4.0, "damping": 2.0}, {"id": "hub", "inertia": 1.0},
        {"id": "gear", "inertia": 0.2}], "shaft": [
        {"id": "se", "between": ["eng", "hub"], "stiffness": 8.0e4, "damping": 5.0}],
        "gear": [{"id": "g", "between": ["hub", "gear"], "ratio": 2.5}]}
    for c in range(3):
        data["disk"].append({"id": f"b{c}", "inertia": 0.3})
        data["shaft"].append({"id": f"s{c}", "between": ["gear", f"b{c}"], "stiffness": 2.0e4,
                              "damping": 3.0})
    model = from_dict(data)
    res, fem = rotortrain.tmm.modes(model), rotortrain.fem.modes(model)
    assert len(res) == len(fem)
    np.testing.assert_allclose(res.eigenvalues, fem.eigenvalues, rtol=1e-8)
    # branch on a clamped junction: 0.3 s^2 + 3 s + 2e4 = 0
    s = (-3.0 + 1j * math.sqrt(4 * 0.3 * 2.0e4 - 9.0)) / 0.6
    assert sum(abs(m.eigenvalue - s) < 1e-10 * abs(s) for m in res) == 2
    cert = res.diagnostics["winding_certificate"]
    assert any(c["multiplicity"] == 2 and c["winding"] == 2 for c in cert)
    assert res.diagnostics["certificate_ok"]


def test_poles_from_zero_end():
    """tmm.poles from omega_lo = 0 (the bisection's geometric mean sqrt(0 b) = 0 split
    (0, b] into itself and never returned): the closed-form pole sqrt(k / J2), in a
    subprocess so that a hang fails the test instead of the suite."""
    import subprocess
    import sys

    code = ("import math, rotortrain; from rotortrain.common import from_dict; "
            "m = from_dict({'schema': 1, 'name': 'two', 'disk': [{'id': 'a', 'inertia': 2.0}, "
            "{'id': 'b', 'inertia': 0.5}], 'shaft': [{'id': 's', 'between': ['a', 'b'], "
            "'stiffness': 1.0e4}]}); w, n = rotortrain.tmm.poles(m, 0.0, 1000.0); "
            "print(repr(float(w[0])), int(n[0]), len(w))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    w, n, count = out.stdout.split()
    assert (int(n), int(count)) == (1, 1)
    assert abs(float(w) / math.sqrt(1.0e4 / 0.5) - 1.0) <= 1e-10
