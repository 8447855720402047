"""Modes section of the bench table: the full API with shapes, TMM vs FEM (not a test).

Run: .venv/bin/python benchmarks/bench_tmm.py [--repeats 7] [--quick]

Warm ``tmm.modes`` vs warm ``fem.modes`` (frequencies, shapes, shaft torques, diagnostics)
on the bundled lumped models (all modes) and on the synthetic chains and geared trees of
10 / 100 / 1000 disks (first 10 modes; ``fem.modes`` is dense, so 10 000 is left out).
Ratio = fem.modes / tmm.modes; note: TMM kernel evaluations per root. The two must agree
(frequencies to 1e-8) before they are timed. The Numba compile times (cold and from cache)
are in ``bench_compile.py``; the frequencies-only fast paths in ``bench_frequencies.py``.
"""
from __future__ import annotations

import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _benchlib import QUICK_SIZES, build_case, cpu_per_call, main_for, row, timed  # noqa: E402
from bench_frequencies import (AGREE, CHAIN_MODES, INERTIA_NOTE, has_inertia,  # noqa: E402
                               max_rel)

SECTION = "modes"
# issue 12: tmm.modes (shapes, torques, certificate) <= 100 us, stretch 50 us, on the wall median
TARGETS = {"wang_xia_2022": "<= 0.0001 s (100 us; stretch 50 us)"}


def case_rows(name, model, count, repeats, budget):
    from rotortrain import fem, tmm

    t = time.perf_counter()
    r_tmm = tmm.modes(model, count=count)
    first_tmm = time.perf_counter() - t
    r_fem = fem.modes(model, count=count)
    first_fem = time.perf_counter() - t - first_tmm
    diff = max_rel(r_tmm.frequencies_hz, r_fem.frequencies_hz)
    if not diff <= AGREE:
        return [row(SECTION, name, "tmm.modes vs fem.modes",
                    note=f"DISAGREE: max rel diff {diff:.1e} > {AGREE:g}; not timed")]
    t_tmm, s_tmm = timed(lambda: tmm.modes(model, count=count), repeats, budget, first_tmm)
    t_fem, s_fem = timed(lambda: fem.modes(model, count=count), repeats, budget, first_fem)
    sel = "all modes" if count is None else f"first {count}"
    epr = (r_tmm.diagnostics or {}).get("evaluations_per_root")
    ev = "" if epr is None else f"; {epr:.1f} evaluations/root"
    if name in TARGETS:
        cpu = cpu_per_call(lambda: tmm.modes(model, count=count))
        ev += f"; CPU {cpu * 1e6:.1f} us by process time"
    return [row(SECTION, name, "tmm.modes", t_tmm, s_tmm, t_fem / t_tmm, TARGETS.get(name),
                note=f"{sel} with shapes{ev}; tmm = fem to {diff:.0e}; ratio = fem/tmm"),
            row(SECTION, name, "fem.modes", t_fem, s_fem, note=f"{sel} with shapes")]


def rows(repeats: int = 7, quick: bool = False) -> list[dict]:
    import rotortrain

    budget = 0.1 if quick else 0.3
    if quick:
        repeats = min(repeats, 3)
    out = []
    for name in ["wang_xia_2022"] if quick else rotortrain.bundled_models():
        model = rotortrain.load(name)
        if has_inertia(model):
            out.append(row(SECTION, name, "skipped", note=INERTIA_NOTE))
        elif not model.rotors:               # rotor models: see bench_frequencies
            out += case_rows(name, model, None, repeats, budget)
    for size in QUICK_SIZES[:1] if quick else (10, 100, 1000):
        for kind in ("chain", "tree"):
            name = f"{kind}_{size}"
            out += case_rows(name, build_case(name), CHAIN_MODES,
                             repeats if size < 1000 else min(repeats, 3), budget)
    return out


if __name__ == "__main__":
    main_for(rows, __doc__)
