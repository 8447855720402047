"""The certified Campbell diagram (issue 15 item 2, ``rotortrain.campbell_certify``): the mode
count at every speed against an independent count, and the close approaches labelled crossing
or veering, on constructed models whose answer is known.

Models: a hub H (50 kg m^2) carrying a 3-bladed rigid rotor whose collective lag mode rises
with speed through 4.2 ... 5.9 Hz (centrifugal stiffening), and a disk D (600 kg m^2, the
blades' order of inertia) whose mode stays at sqrt(k2 / J_D) / 2 pi. ``crossing``: H and D on
either side of a grounded disk G, two uncoupled groups, so the curves cross exactly at
f_D = 5 Hz (the closed form). ``veering``: H and D joined by a weak shaft kc (1 % of
k2 + kc), grounded at both ends: the curves repel and exchange their shapes.
Cost: about 3 s warm (61-speed sweeps of 4-5 degrees of freedom, both solvers)."""
import json
import math

import numpy as np
import pytest

from rotortrain.campbell import campbell
from rotortrain.campbell_certify import fem_count, negative_inertia, tmm_count
from rotortrain.cli import main
from rotortrain.common import RotortrainError, loads

from conftest import toml_model

ROTOR = """
[[rotor]]
id = "r1"
hub = "H"
blades = 3
root = "hingeless"
root_radius = 0.4
lag_spring = 2e5
lag_damper = {c}
[rotor.rigid_blade]
J_xixi = 200.0
J_xipsi = 150.0
J_psipsi = 200.0
S_xi = 700.0
"""
F_D = 5.0                                   # Hz: the D mode of the crossing model
JD = 600.0
K2 = JD * (2 * math.pi * F_D) ** 2


def crossing_model(c=0.0):
    return loads(toml_model(f"""
        [[disk]]
        id = "H"
        inertia = 50.0
        [[disk]]
        id = "G"
        inertia = 1.0
        grounded = true
        [[disk]]
        id = "D"
        inertia = {JD}
        [[shaft]]
        id = "k1"
        between = ["H", "G"]
        stiffness = 1e6
        [[shaft]]
        id = "k2"
        between = ["G", "D"]
        stiffness = {K2!r}
        """ + ROTOR.format(c=c), "crossing"))


def veering_model(kc=0.01 * K2):
    return loads(toml_model(f"""
        [[disk]]
        id = "G1"
        inertia = 1.0
        grounded = true
        [[disk]]
        id = "H"
        inertia = 50.0
        [[disk]]
        id = "D"
        inertia = {JD}
        [[disk]]
        id = "G2"
        inertia = 1.0
        grounded = true
        [[shaft]]
        id = "k1"
        between = ["G1", "H"]
        stiffness = 1e6
        [[shaft]]
        id = "kc"
        between = ["H", "D"]
        stiffness = {kc!r}
        [[shaft]]
        id = "k2"
        between = ["D", "G2"]
        stiffness = {K2 - kc!r}
        """ + ROTOR.format(c=0.0), "veering"))


GRID = np.linspace(0.0, 600.0, 61)


@pytest.fixture(scope="module")
def results():
    return {(name, solver): campbell(make(), GRID, solver=solver, certify=True)
            for name, make in (("crossing", crossing_model), ("veering", veering_model))
            for solver in ("fem", "tmm")}


@pytest.mark.parametrize("solver", ["fem", "tmm"])
def test_true_crossing_is_labelled_crossing(results, solver):
    """Two uncoupled groups: one approach, a crossing, where the lag branch meets the closed
    form f_D (within the grid's resolution: the approach is the grid point nearest it), the
    shapes kept (MAC ~1 / 0) and the slopes kept (D's is exactly 0)."""
    r = results["crossing", solver]
    assert len(r.approaches) == 1
    e = r.approaches[0]
    assert e["label"] == "crossing" and e["slopes"] == "kept" and e["consistent"]
    assert e["mac_kept"] > 0.99 and e["mac_swapped"] < 1e-12
    # the D branch: exactly f_D at every speed; the lag branch meets it in the window
    d = [k for k in range(2) if np.allclose(r.sweep.frequencies_hz[:, k], F_D, rtol=1e-12)]
    assert len(d) == 1
    lag = r.sweep.frequencies_hz[:, 1 - d[0]]
    cross = np.interp(F_D, lag, GRID)            # the lag branch is increasing
    assert abs(e["rpm"] - cross) <= GRID[1] - GRID[0]
    assert e["window_rpm"][0] <= cross <= e["window_rpm"][1]
    assert abs(e["frequency_hz"] - F_D) < e["gap_hz"]


@pytest.mark.parametrize("solver", ["fem", "tmm"])
def test_weak_coupling_is_labelled_veering(results, solver):
    """The same branches weakly coupled: they never meet (a gap of ~0.6 %), their shapes and
    slopes are exchanged across the approach."""
    r = results["veering", solver]
    assert len(r.approaches) == 1
    e = r.approaches[0]
    assert e["label"] == "veering" and e["slopes"] == "exchanged" and e["consistent"]
    assert e["mac_swapped"] > 0.9 and e["mac_kept"] < 0.2
    f = r.sweep.frequencies_hz
    assert np.all(f[:, 1] - f[:, 0] > 0.0)                  # no crossing of the tracked curves
    assert 1e-3 < e["relative_gap"] < 0.02


def test_solvers_agree_on_the_labels(results):
    for name in ("crossing", "veering"):
        a, b = results[name, "fem"].approaches, results[name, "tmm"].approaches
        assert [(e["label"], e["rpm"], e["modes"]) for e in a] == \
               [(e["label"], e["rpm"], e["modes"]) for e in b]


@pytest.mark.parametrize("name", ["crossing", "veering"])
def test_certificate_counts_agree(results, name):
    """counted == listed at every speed, in both back-ends; the FEM inertia count and the
    TMM Sturm count are the same numbers (two independent counts)."""
    certs = [results[name, s].certificate for s in ("fem", "tmm")]
    for cert in certs:
        assert cert["certified"] and cert["agree"]
        assert len(cert["points"]) == len(GRID)
    assert [p["counted"] for p in certs[0]["points"]] == [p["counted"] for p in
                                                          certs[1]["points"]]
    # the default top: the lowest over the speeds of the highest tracked frequency
    f = results[name, "fem"].sweep.frequencies_hz
    assert certs[0]["top_hz"] == pytest.approx(np.min(np.max(f, axis=1)), rel=1e-15)


def test_counts_against_the_other_solver():
    """Independent truth for each count: the number of the other back-end's modes below a
    frequency, at several speeds and tops (bundled rotor model, rigid blades)."""
    import rotortrain
    from rotortrain import backends

    model = rotortrain.load("xv15_config2")
    for rpm in (0.0, 458.0, 565.0):
        ff = backends.get("fem").modes(model, rpm=rpm).frequencies_hz
        ft = backends.get("tmm").modes(model, rpm=rpm).frequencies_hz
        for top in (0.5 * (ff[3] + ff[4]), 0.5 * (ff[8] + ff[9]), 1.1 * ff[-1]):
            w = 2 * math.pi * top
            assert fem_count(model, rpm, w) == int(np.sum(ft < top))
            assert tmm_count(model, rpm, w) == int(np.sum(ff < top))


def test_certificate_sees_a_missing_mode():
    """Two of the three modes tracked, the top above all three: every speed counts one more than the
    diagram lists, and the certificate says so (it can fail)."""
    r = campbell(crossing_model(), GRID[::6], solver="tmm", count=2, certify=True, top_hz=25.0)
    cert = r.certificate
    assert cert["certified"] and not cert["agree"]
    assert all(p["counted"] == p["listed"] + 1 == 3 for p in cert["points"])
    assert "DISAGREE" in r.table()


def test_negative_inertia_is_sylvester():
    rng = np.random.default_rng(7)
    for n in (1, 2, 5, 30):
        a = rng.standard_normal((n, n))
        a = a + a.T
        assert negative_inertia(a) == int(np.sum(np.linalg.eigvalsh(a) < 0))


def test_not_certified_cases_say_why():
    """Damped: no speed certified (reason named); 'mbc' at speed: only 0 rpm is."""
    r = campbell(crossing_model(c=50.0), GRID[::20], solver="fem", certify=True)
    assert not r.certificate["certified"]
    assert all("damped" in p["reason"] for p in r.certificate["points"])
    assert "not certified at 4 of 4 speeds" in r.table()
    r = campbell(crossing_model(c=50.0), GRID[::20], solver="tmm", certify=True)
    assert all("argument-principle" in p["checked"] for p in r.certificate["points"])
    import rotortrain

    r = campbell(rotortrain.load("leadlag_validation"), GRID[::20], solver="fem", rotor="mbc",
                 certify=True)
    pts = r.certificate["points"]
    assert pts[0]["agree"] and all("gyroscopic" in p["reason"] for p in pts[1:])


def test_cli_certifies_by_default(capsys):
    """The CLI certifies by default (--certify is a no-op kept for compatibility);
    --no-certify gives the plain diagram, whose keys are the rest of the default's."""
    assert main(["campbell", "leadlag_validation", "--rpm", "0:600:7", "--json",
                 "--no-certify"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert "certificate" not in plain and "approaches" not in plain
    docs = []
    for extra in ([], ["--certify"]):
        assert main(["campbell", "leadlag_validation", "--rpm", "0:600:7", "--json",
                     "--solver", "tmm"] + extra) == 0
        docs.append(json.loads(capsys.readouterr().out))
    assert docs[0] == docs[1]
    doc = docs[0]
    assert doc["certificate"]["agree"] and doc["approaches"] == []
    assert "Sturm" in doc["certificate"]["method"]
    assert {k: v for k, v in doc.items() if k not in ("certificate", "approaches")}.keys() \
        == plain.keys()


@pytest.mark.parametrize("solver", ["fem", "tmm"])
def test_fast_path_is_counted_but_not_labelled(solver, capsys):
    """--fast (flexible blades, no shapes): the count is made at every speed (the back-end's
    own, flexible blades) and agrees with the sorted frequencies; the approaches are stated
    as not labelled (no MAC), not listed as none."""
    import rotortrain

    r = campbell(rotortrain.load("leadlag_validation"), np.linspace(0, 600, 7),
                 solver=solver, blades="flexible", fast=True, count=6, certify=True)
    cert = r.certificate
    assert cert["certified"] and cert["agree"] and len(cert["points"]) == 7
    assert all(p["counted"] == p["listed"] >= 5 for p in cert["points"])
    assert r.approaches is None and "not labelled" in cert["approaches"]
    assert "approaches" not in r.to_dict()
    assert "close approaches not labelled" in r.table()
    assert "no close approach" not in r.table()


def test_cli_refusals(capsys):
    assert main(["campbell", "leadlag_validation", "--rpm", "0:600:7", "--certify",
                 "--no-certify"]) == 2
    assert "--no-certify" in capsys.readouterr().err
    assert main(["campbell", "leadlag_validation", "--rpm", "0:600:7", "--fmax", "30",
                 "--no-certify"]) == 2
    assert "--plot" in capsys.readouterr().err
    with pytest.raises(RotortrainError, match="certify=True"):
        campbell(crossing_model(), GRID[:3], top_hz=5.0)
    with pytest.raises(RotortrainError, match="top frequency"):
        campbell(crossing_model(), GRID[:3], certify=True, top_hz=-1.0)


def test_a_mode_on_the_top_is_counted_below_it():
    """The D mode is exactly at F_D at every speed: with top_hz = F_D each speed is counted
    at a top moved just below it (stated per point), and still agrees."""
    r = campbell(crossing_model(), GRID[::6], solver="fem", certify=True, top_hz=F_D)
    for p in r.certificate["points"]:
        assert p["top_hz"] < F_D and p["agree"]
    assert r.certificate["top_hz"] == F_D


@pytest.mark.parametrize("solver", ["fem", "tmm"])
def test_xv15_config1_blade_pair_crosses(solver):
    """The README's example: the symmetric and asymmetric blade modes of xv15_config1 (modes
    6 and 7, 102.48 Hz at rest) cross near 475 rpm; counted = listed at all 25 speeds."""
    import rotortrain

    r = campbell(rotortrain.load("xv15_config1"), np.linspace(0, 600, 25), solver=solver,
                 certify=True)
    assert r.certificate["certified"] and r.certificate["agree"]
    assert [(e["label"], e["modes"], e["rpm"]) for e in r.approaches] == \
        [("crossing", [6, 7], 475.0)]
    e = r.approaches[0]
    assert e["mac_kept"] > 0.999 and e["mac_swapped"] < 1e-12
    assert 1e-6 < e["relative_gap"] < 3e-6
    assert "symmetric" in r.names[5] and "asymmetric" in r.names[6]


def test_default_top_skips_speeds_with_only_zero_frequencies():
    """table7_blade_hinged: one lag mode at exactly 0 Hz at rest (free hinge), nu Omega in
    rotation. The default top is taken over the speeds where a tracked mode is above 0 Hz
    (the lowest of their highest frequencies: 50 rpm's), and counted = listed at every speed;
    a sweep whose modes are all at 0 Hz is stated as not certified (no top to count below)."""
    import types

    import rotortrain
    from rotortrain.campbell_certify import certificate

    grid = np.linspace(0, 600, 13)
    r = campbell(rotortrain.load("table7_blade_hinged"), grid, solver="tmm", certify=True)
    f = r.sweep.frequencies_hz
    assert np.max(f[0]) == 0.0
    assert r.certificate["top_hz"] == float(np.min(np.max(f[1:], axis=1))) > 0.0
    assert r.certificate["certified"] and r.certificate["agree"]
    zero = types.SimpleNamespace(frequencies_hz=np.zeros((2, 1)), values=np.array([0.0, 1.0]))
    cert = certificate(rotortrain.load("table7_blade_hinged"), zero, "fem")
    assert not cert["certified"] and cert["top_hz"] is None
    assert all("0 Hz" in p["reason"] for p in cert["points"])
