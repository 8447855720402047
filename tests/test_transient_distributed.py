"""TMM transients with shafts with inertia (issue 15 item 3, issue 16): the poles up to the
cut-off superposed, the others by their quasi-static remainder, and the stated error bound
(``tmm/transient.py``). Independent truth: the closed-form modal series of a uniform
clamped-free shaft with an end disk (many terms), and the FEM's meshed shafts extrapolated
from three meshes at their observed rate."""
import numpy as np
import pytest

import rotortrain
from rotortrain import fem, tmm
from rotortrain.common import loads
from rotortrain.common.time_response import History

K, JS, JD, T = 1.0e4, 0.5, 1.0, 100.0          # N m/rad, kg m^2, kg m^2, N m

CLAMPED_FREE = f"""
schema = 1
name = "clamped_free"
[[disk]]
id = "g"
inertia = 1.0
grounded = true
[[disk]]
id = "d"
inertia = {JD}
[[shaft]]
id = "s"
between = ["g", "d"]
stiffness = {K}
inertia = {JS}
"""


def clamped_free_series(t, terms=200_000):
    """(disk angle rad, root torque N m) [t] after a step T on the end disk, from rest:
    the static solution less the modal cosines, z_n tan z_n = JS / JD (phi_n = sin(z_n x / L),
    omega_n^2 = z_n^2 K / JS, modal mass JS (1/2 - sin 2z / 4z) + JD sin^2 z); the series'
    truncation is below 2 (JS / JD) / (pi^2 terms) T on the torque."""
    alpha = JS / JD
    lo = np.arange(terms) * np.pi
    a, b = lo + 1e-300, lo + np.pi / 2.0 - 1e-15
    for _ in range(60):                              # bisection of z sin z - alpha cos z
        mid = 0.5 * (a + b)
        fm = mid * np.sin(mid) - alpha * np.cos(mid)
        fa = a * np.sin(a) - alpha * np.cos(a)
        left = np.sign(fm) == np.sign(fa)
        a, b = np.where(left, mid, a), np.where(left, b, mid)
    z = 0.5 * (a + b)
    m = JS * (0.5 - np.sin(2 * z) / (4 * z)) + JD * np.sin(z) ** 2
    w2 = z * z * K / JS
    angle_share = np.sin(z) ** 2 / (m * w2)
    torque_share = K * z * np.sin(z) / (m * w2)
    assert abs(angle_share.sum() * K - 1.0) < 1e-9             # the static series
    assert abs(torque_share.sum() - 1.0) < 3.0 * alpha / (np.pi ** 2 * terms)
    c = np.cos(np.sqrt(w2)[None, :] * np.asarray(t)[:, None])
    return T * (1.0 / K - c @ angle_share), T * (1.0 - c @ torque_share)


def test_clamped_free_shaft_with_end_disk_step_within_the_stated_bound():
    """The TMM's histories differ from the closed-form series by less than the bound it
    states, and the bound is a small fraction of the response (not vacuous)."""
    model = loads(CLAMPED_FREE)
    t = np.linspace(0.0, 0.2, 201)
    r = tmm.transient(model, {"d": History.step(T, 0.0)}, ["d", "s"], t, fmax=100.0)
    angle, torque = clamped_free_series(t)
    bound = r.diagnostics["error_bound"]
    assert r.diagnostics["modal_cutoff_hz"] == 1000.0
    err_angle = np.max(np.abs(r["d"] - angle))
    err_torque = np.max(np.abs(r["s"] - torque))
    truncation = 2.0 * (JS / JD) / (np.pi ** 2 * 200_000) * T
    assert err_angle <= bound["d"] * (1 + 1e-9)          # equal at t = 0+ (rounding)
    assert err_torque <= bound["s"] + truncation
    assert bound["d"] < 1e-4 * np.max(np.abs(angle))
    assert bound["s"] < 1e-2 * T
    # the step rings every omitted mode at once: the bound is tight (within 2x) on the torque
    assert err_torque > 0.5 * bound["s"]
    print(f"angle {err_angle:.2e} <= {bound['d']:.2e}, torque {err_torque:.2e} <= "
          f"{bound['s']:.2e} N m")


def test_xv15_interconnect_within_the_bound_of_the_fem_extrapolation():
    """xv15_config1_interconnect (free, two wing shafts with inertia): the FEM with 16, 32
    and 64 elements per shaft converges at its observed rate (about h^2), and the TMM lies
    within its stated bound of the extrapolation, up to the extrapolation's own error
    (a fifth of its correction): 20x closer than the finest mesh."""
    model = rotortrain.load("xv15_config1_interconnect")
    t = np.linspace(0.0, 0.05, 201)
    args = (model, {"E": History.step(100.0, 0.0)}, ["KCG1", "PG1"], t)
    r = tmm.transient(*args, fmax=800.0)
    runs = [fem.transient(*args, fmax=800.0, shaft_elements=n) for n in (16, 32, 64)]
    for m in ("KCG1", "PG1"):
        a, b, c = (x[m] for x in runs)
        ratio = np.max(np.abs(b - a)) / np.max(np.abs(c - b))
        assert 3.5 < ratio < 4.5
        F = c + (c - b) / (ratio - 1.0)
        correction = np.max(np.abs(F - c))
        assert np.max(np.abs(r[m] - F)) <= r.diagnostics["error_bound"][m] + 0.2 * correction


def test_too_many_poles_for_the_bound_are_refused_naming_fmax():
    """A fine grid without --fmax puts f_top at 1/(4 h): the poles to 3 x 10 x f_top are
    above MAX_POLES: refused, naming --fmax (not a slow or silently truncated answer)."""
    from rotortrain.common import RotortrainError

    model = loads(CLAMPED_FREE)
    t = np.linspace(0.0, 0.01, 2001)              # h = 5 us: f_top 50 kHz, 4 200 poles
    with pytest.raises(RotortrainError, match="smaller --fmax"):
        tmm.transient(model, {"d": History.step(T, 0.0)}, ["s"], t)


def test_a_lost_pole_below_the_cut_off_is_refused(monkeypatch):
    """The check against tmm.transfer (below a tenth of the bound's top, the far poles'
    dynamic part allowed on top of 1e-7) still catches a kept pole gone missing."""
    import importlib

    from rotortrain.common import RotortrainError

    tt = importlib.import_module("rotortrain.tmm.transient")
    real = tt.poles_of
    monkeypatch.setattr(tt, "poles_of", lambda listing: (real(listing)[0][:-1],
                                                         real(listing)[1]))
    with pytest.raises(RotortrainError, match="modal sum differs from tmm.transfer"):
        tmm.transient(loads(CLAMPED_FREE), {"d": History.step(T, 0.0)}, ["s"],
                      np.linspace(0.0, 0.2, 201), fmax=100.0)


def test_cli_states_the_cut_off_and_the_bound(capsys):
    """`rotortrain transient` on a model with shafts with inertia (TMM, f_top = 1/(4 h)
    without --fmax): the JSON's diagnostics give the cut-off and the bound per measured id."""
    import json

    from rotortrain.cli import main

    rc = main(["transient", "xv15_config1_interconnect", "--solver", "tmm", "--torque",
               "E=100", "--measure", "KCG1,H1", "--time", "0:0.05:201", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    diag = out["diagnostics"]
    assert diag["modal_cutoff_hz"] == pytest.approx(10.0 * 1.0 / (4 * 0.05 / 200))
    assert set(diag["error_bound"]) == {"KCG1", "H1"}
    assert 0.0 <= diag["error_bound"]["KCG1"] < 1e-6 * max(map(abs, out["response"]["KCG1"]["values"]))
