"""Transient section of the bench table (issue 15): a 10 s transient of xv15_config2 at 1 ms
steps (10 001 output times), FEM (exact discretisation, matrix exponential) vs TMM (modal
superposition with residues of tmm.transfer), not a test.

Run: .venv/bin/python benchmarks/bench_transient.py [--repeats 7] [--quick]

The case: the one-engine-inoperative study's configuration 2 (rotortrain/oei.py: hub
dampers 2Q/Omega, both engines at Q in the steady state at 565 rpm, E1 stepped to zero at
0.1 s); measured: both interconnect shafts, H1's angle and speed. Each row: median wall
time per run over the repeats (one warm-up run first: kernels compiled, caches warm);
the TMM row's ratio is TMM time / FEM time; the note gives the largest difference between
the two back-ends relative to each history's largest magnitude. --quick: 2 s.
"""
from __future__ import annotations

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _benchlib import main_for, row, timed  # noqa: E402

SECTION = "transient"


def rows(repeats=7, quick=False):
    from rotortrain import oei
    from rotortrain.backends import get
    from rotortrain.common.time_response import History

    seconds = 2.0 if quick else 10.0
    t = np.linspace(0.0, seconds, int(round(seconds * 1000)) + 1)
    model = oei.damped_model("xv15_config2")
    steady = {"E1": oei.Q, "E2": oei.Q}

    def run(solver):
        return get(solver).transient(model, {"E1": History.step(-oei.Q, oei.T0)},
                                     ["KCG1", "KCG2", "H1"], t, steady=steady, rpm=oei.RPM,
                                     speeds=True)

    a, b = run("fem"), run("tmm")
    scale = np.max(np.abs(a.values), axis=0)
    diff = float(np.max(np.abs(a.values - b.values) / scale))
    case = f"xv15_config2, {seconds:g} s at 1 ms ({len(t)} times)"
    t_fem, s_fem = timed(lambda: run("fem"), repeats=repeats, budget=0.1)
    t_tmm, s_tmm = timed(lambda: run("tmm"), repeats=repeats, budget=0.1)
    return [row(SECTION, case, "fem.transient (expm, first-order hold)", t_fem, s_fem, 1.0,
                note=f"{a.diagnostics['dof']} coordinates, {a.diagnostics['step_sizes']} "
                     "step size(s); reference"),
            row(SECTION, case, "tmm.transient (modes + contour residues)", t_tmm, s_tmm,
                t_tmm / t_fem, note=f"{b.diagnostics['poles']} poles; ratio = TMM time / FEM "
                f"time; max |FEM - TMM| / max |history| = {diff:.1e}")] + _inertia_rows(repeats)


def _inertia_rows(repeats):
    """Shafts with inertia: xv15_config1_interconnect (undamped, free), a 100 N m step on E,
    0.05 s at 0.25 ms, --fmax 800 Hz: the FEM at 64 elements per shaft vs the TMM (poles to
    8 kHz, the rest quasi-static, its bound)."""
    import rotortrain
    from rotortrain.backends import get
    from rotortrain.common.time_response import History

    model = rotortrain.load("xv15_config1_interconnect")
    t = np.linspace(0.0, 0.05, 201)
    args = (model, {"E": History.step(100.0, 0.0)}, ["KCG1", "PG1"], t)
    a = get("fem").transient(*args, fmax=800.0, shaft_elements=64)
    b = get("tmm").transient(*args, fmax=800.0)
    scale = np.max(np.abs(a.values), axis=0)
    diff = float(np.max(np.abs(a.values - b.values) / scale))
    bound = max(b.diagnostics["error_bound"][m] / s for m, s in zip(b.measured, scale))
    case = "xv15_config1_interconnect, 0.05 s at 0.25 ms, fmax 800 Hz"
    t_fem, s_fem = timed(lambda: get("fem").transient(*args, fmax=800.0, shaft_elements=64),
                         repeats=repeats, budget=0.1)
    t_tmm, s_tmm = timed(lambda: get("tmm").transient(*args, fmax=800.0), repeats=repeats,
                         budget=0.1)
    return [row(SECTION, case, "fem.transient, 64 elements per shaft", t_fem, s_fem, 1.0,
                note=f"{a.diagnostics['dof']} coordinates; reference"),
            row(SECTION, case, "tmm.transient, poles to the cut-off + quasi-static", t_tmm,
                s_tmm, t_tmm / t_fem,
                note=f"{b.diagnostics['poles']} poles to {b.diagnostics['modal_cutoff_hz']:g} "
                     f"Hz; max |FEM64 - TMM| / max |history| = {diff:.1e} (the FEM's mesh "
                     f"error); stated bound / max |history| = {bound:.1e}")]


if __name__ == "__main__":
    main_for(rows, __doc__)
