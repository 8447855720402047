"""fem.modes section of the bench table: every mode with its shape and shaft torques (issue 12).

Run: .venv/bin/python benchmarks/bench_fem_modes.py [--repeats 7] [--quick]

The chains of the frequencies section (J ~ U(1, 10) kg m^2, k ~ U(1e5, 1e6) N m/rad) of 10,
200 and 1 000 disks. Rows, timed in one run (warm calls on one model object):
* ``scipy.linalg.eigh(K, M)`` with vectors on the reduced matrices of
  ``fem.reduced_matrices`` (dense, the generalised symmetric solver, no result object);
* openTorsion 0.3.2 ``Assembly.modal_analysis()`` (optional bench extra; skipped when not
  installed), which also returns the eigenvectors;
* ``fem.modes(model)``: all modes, L-infinity normalised shapes and shaft torques in a
  ModalResult, with the solver it chose (``diagnostics['eigen_solver']``).
Before any time is reported the frequencies must agree (fem.modes with eigh and with
openTorsion, elastic modes, to 1e-8 relative; openTorsion lists each frequency twice) and
fem.modes' shapes with eigh's (normwise, after the same normalisation; the largest
difference is in the note). Ratios: eigh / fem.modes (target on 200 and 1 000 disks: within
3x, i.e. >= 0.33x; stretch >= 1x) and openTorsion / fem.modes (target >= 10x on 200 and
1 000 disks). The 10-disk chain has no target (issue 12 sets them on 200 and 1 000 disks):
there fem.modes is the Jacobi SVD path (kept below 41 coordinates) plus the result object.
"""
from __future__ import annotations

import os
import sys

import numpy as np
import scipy.linalg

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _benchlib import build_case, main_for, row, timed  # noqa: E402

SECTION = "fem.modes"
AGREE = 1e-8
SIZES = (10, 200, 1000)
QUICK = (10, 200)


def _normalised(x):
    from rotortrain.common.results import linf_normalise_rows

    return linf_normalise_rows(np.asarray(x, float))


def case_rows(n, repeats, budget, ot):
    from rotortrain import fem

    name = f"chain_{n}"
    model = build_case(name)
    M, _, K = fem.reduced_matrices(model)[:3]
    result = fem.modes(model)
    solver = result.diagnostics["eigen_solver"]
    lam, V = scipy.linalg.eigh(K, M)
    ref_hz = np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)
    ours = result.frequencies_hz
    elastic = ours > 0
    rel = float(np.max(np.abs(ref_hz[elastic] / ours[elastic] - 1.0)))
    shape = float(np.max(np.abs(_normalised(V.T)[elastic] - result.shapes[elastic])))
    if not rel <= AGREE or not shape <= AGREE:
        return [row(SECTION, name, "fem.modes, all modes with shapes",
                    note=f"DISAGREE with eigh: frequencies {rel:.1e}, shapes {shape:.1e}; "
                         "not timed")]
    reps = repeats if n <= 200 else min(repeats, 3)
    t_eigh, s_eigh = timed(lambda: scipy.linalg.eigh(K, M), reps, budget)
    t_fem, s_fem = timed(lambda: fem.modes(model), reps, budget)
    out = [row(SECTION, name, "scipy.linalg.eigh(K, M) with vectors", t_eigh, s_eigh,
               note="dense reduced matrices of fem.reduced_matrices"),
           row(SECTION, name, "fem.modes, all modes with shapes (vs eigh)", t_fem, s_fem,
               t_eigh / t_fem, ">= 0.33x (within 3x; stretch >= 1x)" if n >= 200 else None,
               f"ratio = eigh / fem.modes; solver: {solver}; agrees with eigh: frequencies "
               f"{rel:.1e}, shapes {shape:.1e} (normwise)")]
    if ot is None:
        return out
    from bench_opentorsion import ot_assembly, ot_frequencies_hz

    assembly = ot_assembly(ot, n)
    theirs = ot_frequencies_hz(assembly)
    rel_ot = float(np.max(np.abs(theirs[elastic] / ours[elastic] - 1.0))) \
        if theirs.shape == ours.shape else np.inf
    if not rel_ot <= AGREE:
        return out + [row(SECTION, name, "openTorsion modal_analysis()",
                          note=f"DISAGREE: max rel diff {rel_ot:.1e}; not timed")]
    t_ot, s_ot = timed(assembly.modal_analysis, reps, budget)
    out += [row(SECTION, name, "openTorsion modal_analysis()", t_ot, s_ot,
                note=f"agrees with fem.modes: {rel_ot:.1e}"),
            row(SECTION, name, "fem.modes, all modes with shapes (vs openTorsion)", t_fem,
                s_fem, t_ot / t_fem, ">= 10x" if n >= 200 else None,
                "ratio = openTorsion modal_analysis / fem.modes (both compute the shapes)")]
    return out


def rows(repeats: int = 7, quick: bool = False) -> list[dict]:
    try:
        import opentorsion as ot
    except ImportError:
        ot = None
    budget = 0.1 if quick else 0.5
    if quick:
        repeats = min(repeats, 3)
    out = []
    for n in QUICK if quick else SIZES:
        out += case_rows(n, repeats, budget, ot)
    if ot is None:
        out[0]["note"] += "; openTorsion not installed (bench extra): its rows skipped"
    return out


if __name__ == "__main__":
    main_for(rows, __doc__)
