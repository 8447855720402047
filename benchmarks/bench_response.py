"""Forced-response section of the bench table (issue 15): 2 000 frequencies on wang_xia_2022
and the 1 000-disk chain, FEM direct and the TMM (through the registry) vs openTorsion
``ss_response``.

Run: .venv/bin/python benchmarks/bench_response.py [--repeats 3] [--quick]

Each case: a unit torque on the first disk, every disk's angle measured, frequencies
0.5 ... 300 Hz (N points, ends included). openTorsion (optional extra) gets the same model
through ``rotortrain.convert.to_assembly`` and the same load (its reduced coordinates for
gears: U = T^T f, angles X = T q); before any time is reported its |X| must equal ours to
1e-8 of the curve's peak (openTorsion's gears reverse the sense of rotation, so magnitudes
are compared). ``ss_response`` inverts the dense n x n dynamic stiffness at every point (a
second per point on the 1000-disk chain): there it is timed on OT_POINTS of the points and
reported per N points (its cost per point does not depend on the frequency). Ratio =
openTorsion / ours for the same N points. Targets (issue 15): TMM >= 10x openTorsion, FEM
>= 3x, on both cases.
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _benchlib import build_case, main_for, row, timed  # noqa: E402

SECTION = "response"
AGREE = 1e-8
POINTS = 2000
OT_POINTS = 20          # openTorsion timed on this many points of a chain above 200 disks


def _grid(n):
    return np.linspace(0.5, 300.0, n)


def _ot_solve(asm, T, n, f):
    fp = np.zeros(n)
    fp[0] = 1.0
    U = np.repeat((T.T @ fp)[:, None], len(f), axis=1).astype(complex)
    q, _ = asm.ss_response(U, 2 * np.pi * f)
    return (T @ q).T


def case_rows(ot, name, points, repeats, budget):
    from rotortrain import backends, convert

    model = build_case(name)
    n = len(model.disks)
    f = _grid(points)
    excite, measure = {model.disks[0].id: 1.0}, [d.id for d in model.disks]
    fem = backends.get("fem")

    def ours(backend):
        return backend.response(model, excite, measure, f)

    ref = ours(fem)
    t_fem, s_fem = timed(lambda: ours(fem), repeats, budget)
    lu = ref.diagnostics["solve"].split("dynamic stiffness ", 1)[-1].split(" (")[0]
    out = [row(SECTION, name, f"fem.response, {points} points (direct, {lu})", t_fem, s_fem,
               note=f"{n} disks, {ref.diagnostics['dof']} coordinates; max relative "
                    f"residual {ref.diagnostics['max_relative_residual']:.1e}")]
    t_ot = None
    if ot is not None:
        asm = convert.to_assembly(model)
        T = asm.T(asm.E()) if asm.M.shape[0] != n else np.eye(n)
        sub = f if n <= 200 else f[:: max(1, points // OT_POINTS)][:OT_POINTS]
        t = time.perf_counter()
        X = _ot_solve(asm, T, n, sub)
        first = time.perf_counter() - t
        ours_sub = ref.values if n <= 200 else fem.response(model, excite, measure, sub).values
        diff = float(np.max(np.abs(np.abs(X) - np.abs(ours_sub))) / np.max(np.abs(ours_sub)))
        if not diff <= AGREE:
            out.append(row(SECTION, name, "openTorsion ss_response",
                           note=f"DISAGREE: max |X| difference {diff:.1e} of the peak > "
                                f"{AGREE:g}; not timed"))
        else:
            reps = repeats if n <= 200 else 1
            t_sub, s_ot = timed(lambda: _ot_solve(asm, T, n, sub), reps, budget, first=first)
            t_ot = t_sub * points / len(sub)
            how = (f"timed on {len(sub)} points, x {points / len(sub):g}" if len(sub) < points
                   else f"{points} points")
            out.append(row(SECTION, name, f"openTorsion ss_response ({how})", t_ot, s_ot,
                           note=f"agrees with fem.response: max | |X_ot| - |X| | = {diff:.1e} "
                                "of the peak"))
            out[0]["ratio"] = t_ot / t_fem
            out[0]["target"] = ">= 3x"
            out[0]["note"] += "; ratio = openTorsion / fem"
    else:
        out.append(row(SECTION, name, "openTorsion ss_response",
                       note="not installed (optional extra: pip install -e '.[bench]')"))
    tmm = backends.get("tmm")
    got = ours(tmm)
    diff = float(np.max(np.abs(got.values - ref.values)) / np.max(np.abs(ref.values)))
    t_tmm, s_tmm = timed(lambda: ours(tmm), repeats, budget)
    out.append(row(SECTION, name, f"tmm.response, {points} points", t_tmm, s_tmm,
                   None if t_ot is None else t_ot / t_tmm, ">= 10x" if t_ot else None,
                   note=f"max |tmm - fem| = {diff:.1e} of the peak"
                        + ("; ratio = openTorsion / tmm" if t_ot else "")))
    return out


def rows(repeats: int = 3, quick: bool = False) -> list[dict]:
    try:
        import opentorsion as ot
    except ImportError:
        ot = None
    budget = 0.2 if quick else 1.0
    repeats = min(repeats, 2 if quick else 3)
    cases = (("wang_xia_2022", 200), ("chain_100", 200)) if quick else \
        (("wang_xia_2022", POINTS), ("chain_1000", POINTS))
    out = []
    for name, points in cases:
        out += case_rows(ot, name, points, repeats, budget)
    return out


if __name__ == "__main__":
    main_for(rows, __doc__)
