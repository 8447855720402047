"""Forced response of free models far below their first elastic mode (issue 15).

There the angles are the rigid-body motion ~ F / (J w^2) and a shaft's twist is (f / f1)^2
smaller: solved as one system, the torques (differences of angles) lost ~ eps (f1 / f)^2
(2e-4 relative at 1e-5 Hz on xv15_config2). Both back-ends now split the rigid-body motion
off exactly (``fem.response_system.rigid_split``, ``tmm.response.Plan._rigid_split``); held here to
1e-10 relative against 40-digit mpmath solves at 1e-5 ... 1e-1 Hz, angles and torques:

* xv15_config2 (rotors, rigid blades; no gears, so the double-precision reduced matrices of
  fem.response_system are the model exactly: their rigid-body null vector is exact): its
  D(s) solved as one system in mpmath;
* wang_xia_2022 (a free tree with three gears): an mpmath assembly of its disks, shafts and
  gear constraints written here (physical angles, the constraints theta_b = ratio theta_a
  by Lagrange multipliers in 40 digits; the rounded ratio products of any double
  reduction would put the rigid mode off the null space by eps).
"""
from __future__ import annotations

import importlib

import mpmath as mp
import numpy as np
import pytest

from rotortrain import fem, tmm
from rotortrain.common.response import loads as response_loads, probes
from rotortrain.models import load_bundled

FREQ = np.array([1e-5, 1e-4, 1e-3, 1e-2, 1e-1])      # Hz; f1 = 1.04 Hz and 3.67 Hz


def _rel(got, truth):
    return np.abs(got - truth) / np.abs(truth)


def _xv15_truth(model, excite, measure, rpm=0.0, blades="rigid", elements=96):
    rs = importlib.import_module("rotortrain.fem.response_system")
    sys_ = rs.system(model, "mcs", rpm, None, blades, elements, None)
    dense = [np.asarray(x.toarray() if hasattr(x, "toarray") else x, float)
             for x in (sys_.M, sys_.C, sys_.K, sys_.E)]
    M, C, K, E = (mp.matrix(x.tolist()) for x in dense)
    fq = mp.matrix((dense[3].T @ rs.load_vector(sys_, response_loads(model, excite))).real
                   .tolist())
    rows = [mp.matrix(np.asarray(x.toarray(), float).tolist())
            for x in rs.probe_rows(sys_, probes(model, measure), model)]
    out = []
    with mp.workdps(40):
        for fi in FREQ:
            s = 2j * mp.pi * mp.mpf(fi)
            X = E * mp.lu_solve(s * s * M + s * C + K, fq)
            v = rows[0] * X + s * (rows[1] * X) + s * s * (rows[2] * X)
            out.append([complex(v[j]) for j in range(len(measure))])
    return np.array(out)


def _geared_tree_truth(model, disk, measure):
    """Angles / torques of a lumped geared tree (rigid gears, no dampers) under 1 N m on
    ``disk``, in mpmath: [[s^2 J + K, Phi^T], [Phi, 0]] [theta; lambda] = [f; 0]."""
    ids = [d.id for d in model.disks]
    at = {d: i for i, d in enumerate(ids)}
    n, gears = len(ids), list(model.gears)
    assert all(g.mesh_stiffness is None for g in gears)
    shafts = {s.id: s for s in model.shafts}
    out = []
    with mp.workdps(40):
        for fi in FREQ:
            s = 2j * mp.pi * mp.mpf(fi)
            A = mp.zeros(n + len(gears), n + len(gears))
            for d in model.disks:
                A[at[d.id], at[d.id]] += s * s * mp.mpf(d.inertia)
            for sh in model.shafts:
                a, b, k = at[sh.between[0]], at[sh.between[1]], mp.mpf(sh.stiffness)
                A[a, a] += k
                A[b, b] += k
                A[a, b] -= k
                A[b, a] -= k
            for j, g in enumerate(gears):                 # theta_b - ratio theta_a = 0
                a, b = at[g.between[0]], at[g.between[1]]
                for col, v in ((b, mp.mpf(1)), (a, -mp.mpf(g.ratio))):
                    A[n + j, col] += v
                    A[col, n + j] += v
            rhs = mp.zeros(n + len(gears), 1)
            rhs[at[disk]] = 1
            x = mp.lu_solve(A, rhs)
            row = []
            for m in measure:
                if m in at:
                    row.append(complex(x[at[m]]))
                else:
                    sh = shafts[m]
                    row.append(complex(mp.mpf(sh.stiffness) * (x[at[sh.between[1]]]
                                                              - x[at[sh.between[0]]])))
            out.append(row)
    return np.array(out)


@pytest.mark.parametrize("backend", ["fem", "tmm"])
def test_xv15_config2_far_below_the_first_mode_against_mpmath(backend):
    model = load_bundled("xv15_config2")
    measure = ["KE1", "KCG1", "KPG2", "KEG2", "H1", "E2"]
    truth = _xv15_truth(model, {"E1": 1.0}, measure)
    solver = fem if backend == "fem" else tmm
    got = solver.response(model, {"E1": 1.0}, measure, FREQ)
    assert "rigid_body_split" in got.diagnostics
    err = _rel(got.values, truth)
    assert np.max(err) < 1e-10, err
    # a rotor's lag couple too (work on hub angle and lag angle)
    rotor = model.rotors[0].id
    truth = _xv15_truth(model, {f"{rotor}.lag": 1.0}, measure)
    err = _rel(solver.response(model, {f"{rotor}.lag": 1.0}, measure, FREQ).values, truth)
    assert np.max(err) < 1e-10, err


@pytest.mark.parametrize("backend", ["fem", "tmm"])
def test_geared_free_tree_far_below_the_first_mode_against_mpmath(backend):
    model = load_bundled("wang_xia_2022")
    measure = [s.id for s in model.shafts] + ["d1", "d7", "d10"]
    truth = _geared_tree_truth(model, "d1", measure)
    solver = fem if backend == "fem" else tmm
    got = solver.response(model, {"d1": 1.0}, measure, FREQ)
    assert got.diagnostics["rigid_body_split_points"] == len(FREQ)
    err = _rel(got.values, truth)
    assert np.max(err) < 1e-10, err
    # modal superposition with zeta = 0 is the same undamped response: the rigid-body mode
    # twists no shaft (its torques are not formed from the computed shape: 8e-3 before)
    err = _rel(solver.response(model, {"d1": 1.0}, measure, FREQ, modal_damping=0.0).values,
               truth)
    assert np.max(err) < 1e-10, err


@pytest.mark.parametrize("backend", ["fem", "tmm"])
def test_free_model_with_dampers_to_ground_against_mpmath(backend):
    """Dampers to ground (hub and engine disks) and on the shafts: the rigid-body amplitude
    uses the exact impedance s^2 r^T M r + s r^T C r; 1e-10 against mpmath (measured 1e-13)."""
    import dataclasses

    base = load_bundled("xv15_config2")
    model = dataclasses.replace(
        base, disks=tuple(dataclasses.replace(d, damping=5.0 if d.id in ("H1", "E2")
                                              else d.damping) for d in base.disks),
        shafts=tuple(dataclasses.replace(s, damping=0.3) for s in base.shafts))
    measure = ["KE1", "KCG1", "KPG2", "H1"]
    truth = _xv15_truth(model, {"E1": 1.0}, measure)
    solver = fem if backend == "fem" else tmm
    err = _rel(solver.response(model, {"E1": 1.0}, measure, FREQ).values, truth)
    assert np.max(err) < 1e-10, err


def test_flexible_blades_far_below_the_first_mode():
    """FEM with flexible blades (3 Hermite elements per blade, 458 rpm: the rigid-body shape
    is an exact null vector of K there too): 1e-10 against mpmath (measured 1.4e-14). The TMM
    does not split with flexible blades: its low points are listed in the diagnostics with
    an error estimate (never silent)."""
    model = load_bundled("xv15_config2_table7")
    measure = ["KE1", "KCG1", "KPG2", "H1"]
    truth = _xv15_truth(model, {"E1": 1.0}, measure, 458.0, "flexible", 3)
    got = fem.response(model, {"E1": 1.0}, measure, FREQ, rpm=458.0, blades="flexible",
                       elements=3)
    assert np.max(_rel(got.values, truth)) < 1e-10
    d = tmm.response(model, {"E1": 1.0}, measure, FREQ, rpm=458.0,
                     blades="flexible").diagnostics
    assert "rigid_body_split" not in d and d["low_frequency_hz"][0] == FREQ[0]
    assert all(e > 1e-10 for e in d["low_frequency_torque_error_estimate"])


@pytest.mark.parametrize("name,options", [
    ("xv15_config1_interconnect", {}),                       # shafts with inertia
    ("xv15_config2_table7", {"rpm": 458.0, "blades": "flexible"}),
])
def test_unsplit_tmm_points_carry_an_error_estimate_that_bounds_them(name, options):
    """Where the TMM does not split (shafts with inertia, flexible blades) the flagged points'
    torque error estimate bounds its distance from the FEM (which splits: exact to 1e-10
    above), angles and torques (measured on the interconnect at 1e-5 Hz: 4e-4, estimate
    4e-2)."""
    model = load_bundled(name)
    measure = [s.id for s in model.shafts][:4] + [model.disks[-1].id]
    first = {model.disks[0].id: 1.0}
    got = tmm.response(model, first, measure, FREQ, **options)
    want = fem.response(model, first, measure, FREQ, **options).values
    d = got.diagnostics
    flagged = np.isin(FREQ, d["low_frequency_hz"])
    assert flagged[0]
    err = np.max(_rel(got.values, want), axis=1)
    assert np.all(err[flagged] <= np.array(d["low_frequency_torque_error_estimate"])), err
    assert np.all(err[~flagged] < 1e-8), err
