"""Frequencies section of the bench table: TMM vs FEM vs dense eigh (repeatable; not a test).

Run: .venv/bin/python benchmarks/bench_frequencies.py [--repeats 7] [--quick]
(or all sections as one table: ``make bench`` / ``rotortrain bench``).

Rows, every ratio measured in this run:

* bundled lumped models (all modes) and synthetic chains and random geared trees of
  10 / 100 / 1000 / 10 000 disks (first 10 modes): warm ``tmm.frequencies`` (ratio eigh /
  tmm; note: kernel evaluations per elastic root, fem / tmm), warm ``fem.frequencies`` with
  the LAPACK / ARPACK path it chose (ratio eigh / fem), and ``scipy.linalg.eigh(K, M,
  eigvals_only=True)`` on the same reduced (minimal-coordinate) matrices, assembled
  beforehand (skipped above 2000 coordinates: dense 2 x 800 MB and minutes at 10 000);
* bundled models with rotors, which the fast paths refuse: warm ``tmm.modes`` (ratio
  fem.modes / tmm.modes; note: evaluations per root) and warm ``fem.modes``.

Before anything is timed the two back-ends must agree (frequencies to 1e-8 relative); the
largest difference is in the note. Peak memory (not in --quick): each solve once more in a
fresh interpreter (benchmarks/_memprobe.py): RSS MB = that process's peak resident set
during the solve (Linux VmHWM reset before the solve; libraries included), +RSS MB = what
the solve added to the resident set, solve MB = tracemalloc peak of the solve (Python /
NumPy allocations). Targets: tmm >= 10x eigh on wang_xia_2022 (issue 12; issue 8 asked 5x,
stretch 10x); on the 1000-disk chain (issue 8) tmm >= 100x and fem >= 10x dense eigh.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _benchlib import (QUICK_SIZES, SIZES, build_case, cpu_per_call, main_for,  # noqa: E402
                       row, timed)

SECTION = "frequencies"
CHAIN_MODES = 10
DENSE_LIMIT = 2000          # coordinates: dense eigh above this is skipped
AGREE = 1e-8
TARGETS = {("wang_xia_2022", "tmm"): ">= 10x (issue 12; issue 8: >= 5x)",
           ("chain_1000", "tmm"): ">= 100x", ("chain_1000", "fem"): ">= 10x"}


def max_rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        return float("inf")
    nz = b != 0.0
    if np.any(np.abs(a[~nz]) > 1e-9 * np.abs(b).max(initial=0.0)):
        return float("inf")
    return float(np.max(np.abs(a[nz] / b[nz] - 1.0), initial=0.0))


def memory(case, solver, count):
    """{'peak_rss_mb', 'rss_delta_mb', 'solve_mb', 'memory_method'} of one solve in a fresh
    interpreter (benchmarks/_memprobe.py); on failure only 'memory_method' says so."""
    probe = os.path.join(os.path.dirname(os.path.abspath(__file__)), "_memprobe.py")
    try:
        out = subprocess.run([sys.executable, probe, case, solver,
                              "all" if count is None else str(count)],
                             capture_output=True, text=True, check=True, timeout=600)
        d = json.loads(out.stdout.strip().splitlines()[-1])
        return {"peak_rss_mb": d["rss_mb"], "rss_delta_mb": d["rss_delta_mb"],
                "solve_mb": d["traced_mb"], "memory_method": d["method"]}
    except (subprocess.SubprocessError, ValueError, IndexError, KeyError) as exc:
        return {"memory_method": f"probe failed: {type(exc).__name__}"}


def lumped_rows(name, model, count, repeats, budget, with_memory):
    import scipy.linalg

    from rotortrain import fem, tmm
    from rotortrain.fem import fast as fem_fast
    from rotortrain.fem import reduced_matrices
    from rotortrain.tmm import fast as tmm_fast

    sel = "all modes" if count is None else f"first {count}"
    f_fem = fem.frequencies(model, count=count)
    f_tmm = tmm.frequencies(model, count=count)
    diff = max_rel(f_tmm, f_fem)
    if not diff <= AGREE:
        return [row(SECTION, name, "tmm.frequencies vs fem.frequencies",
                    note=f"DISAGREE: max rel diff {diff:.1e} > {AGREE:g}; not timed")]
    n_dof = tmm_fast.compiled(model).n_dof
    t_tmm, s_tmm = timed(lambda: tmm.frequencies(model, count=count), repeats, budget)
    ev = tmm_fast.evaluations(model)
    roots = max(1, len(f_tmm) - int(np.sum(f_tmm == 0.0)))
    t_fem, s_fem = timed(lambda: fem.frequencies(model, count=count), repeats, budget)
    path = fem_fast.path(model)
    cpu_note = ""
    if n_dof <= DENSE_LIMIT:
        M, _, K = reduced_matrices(model)[:3]
        sub = None if count is None else (0, min(count, n_dof) - 1)
        f_eig = np.sqrt(np.abs(scipy.linalg.eigh(K, M, eigvals_only=True,
                                                 subset_by_index=sub))) / (2 * np.pi)
        d_eig = float(np.max(np.abs(f_eig - f_fem)) / f_fem.max())
        reps = repeats if n_dof <= 500 else min(repeats, 3)
        t_eig, s_eig = timed(lambda: scipy.linalg.eigh(K, M, eigvals_only=True,
                                                       subset_by_index=sub), reps, budget)
        eig_note = (f"{sel} of {n_dof} coordinates, subset_by_index; "
                    f"max |f_eigh - f_fem| / f_max {d_eig:.0e}")
        if (name, "tmm") in TARGETS and n_dof <= 500:     # the CPU ratio beside the wall one
            c_tmm = cpu_per_call(lambda: tmm.frequencies(model, count=count))
            c_eig = cpu_per_call(lambda: scipy.linalg.eigh(K, M, eigvals_only=True,
                                                           subset_by_index=sub))
            cpu_note = (f"; CPU {c_tmm * 1e6:.2f} us vs eigh {c_eig * 1e6:.2f} us: "
                        f"{c_eig / c_tmm:.2f}x by process time")
    else:
        t_eig = s_eig = None
        eig_note = f"skipped: {n_dof} coordinates (dense 2 x {8 * n_dof ** 2 / 1e6:.0f} MB)"
    mem = {s: memory(name, s, count) if with_memory and (s != "eigh" or t_eig) else {}
           for s in ("tmm", "fem", "eigh")}
    return [
        row(SECTION, name, "tmm.frequencies", t_tmm, s_tmm,
            None if t_eig is None else t_eig / t_tmm, TARGETS.get((name, "tmm")),
            f"{sel}; {ev['evaluations'] / roots:.1f} evaluations/root; fem/tmm "
            f"{t_fem / t_tmm:.1f}x; tmm = fem to {diff:.0e}; ratio = eigh/tmm{cpu_note}",
            **mem["tmm"]),
        row(SECTION, name, f"fem.frequencies [{path}]", t_fem, s_fem,
            None if t_eig is None else t_eig / t_fem, TARGETS.get((name, "fem")),
            "ratio = eigh/fem", **mem["fem"]),
        row(SECTION, name, "scipy.linalg.eigh dense (reference)", t_eig, s_eig,
            note=eig_note, **mem["eigh"]),
    ]


def rotor_rows(name, model, repeats, budget, with_memory):
    from rotortrain import fem, tmm

    r_tmm, r_fem = tmm.modes(model), fem.modes(model)
    diff = max_rel(r_tmm.frequencies_hz, r_fem.frequencies_hz)
    if not diff <= AGREE:
        return [row(SECTION, name, "tmm.modes vs fem.modes",
                    note=f"DISAGREE: max rel diff {diff:.1e} > {AGREE:g}; not timed")]
    t_tmm, s_tmm = timed(lambda: tmm.modes(model), repeats, budget)
    t_fem, s_fem = timed(lambda: fem.modes(model), repeats, budget)
    epr = r_tmm.diagnostics.get("evaluations_per_root") if r_tmm.diagnostics else None
    mem = {s: memory(name, s, None) if with_memory else {} for s in ("tmm.modes", "fem.modes")}
    ev = "" if epr is None else f"{epr:.1f} evaluations/root; "
    n = len(r_tmm.frequencies_hz)
    return [
        row(SECTION, name, "tmm.modes (rotor: no fast path)", t_tmm, s_tmm, t_fem / t_tmm,
            note=f"all {n} modes with shapes; {ev}tmm = fem to {diff:.0e}; "
                 "ratio = fem.modes/tmm.modes", **mem["tmm.modes"]),
        row(SECTION, name, "fem.modes (rotor: no fast path)", t_fem, s_fem,
            note=f"all {n} modes with shapes", **mem["fem.modes"]),
    ]


INERTIA_NOTE = ("shafts with inertia: fem.frequencies refuses them and the FEM is a mesh "
                "approximation (h^2); TMM vs FEM accuracy and cost in the 'shafts with "
                "inertia' section (bench_distributed.py)")


def has_inertia(model) -> bool:
    """True when a shaft of ``model`` has inertia (the exact wave transfer in the TMM)."""
    from rotortrain.fem.distributed import has_inertia as fem_has_inertia

    return fem_has_inertia(model)


def rows(repeats: int = 7, quick: bool = False) -> list[dict]:
    import rotortrain

    budget = 0.1 if quick else 0.5
    if quick:
        repeats = min(repeats, 3)
    names = ["wang_xia_2022"] if quick else rotortrain.bundled_models()
    out = []
    for name in names:
        model = rotortrain.load(name)
        if has_inertia(model):
            out.append(row(SECTION, name, "skipped", note=INERTIA_NOTE))
        elif model.rotors:
            out += rotor_rows(name, model, repeats, budget, not quick)
        else:
            out += lumped_rows(name, model, None, repeats, budget, not quick)
    for size in QUICK_SIZES if quick else SIZES:
        for kind in ("chain", "tree"):
            name = f"{kind}_{size}"
            out += lumped_rows(name, build_case(name), CHAIN_MODES, repeats, budget, not quick)
    return out


if __name__ == "__main__":
    main_for(rows, __doc__)
