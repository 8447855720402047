"""Forced-response section of the bench table (issue 15): the TMM's load-term recursion per
frequency point against the FEM's direct solve and openTorsion's ``ss_response``.

Run: .venv/bin/python benchmarks/bench_tmm_response.py [--repeats 7] [--quick]

Cases: ``wang_xia_2022`` (10 disks, 3 gears, free) and the free 1 000-disk chain of
``_benchlib.chain`` at 2 000 frequencies (0.5 ... 200 Hz; --quick: 200), a torque on the first
disk, the first disk's angle and the first shaft's torque measured; ``xv15_config2_table7``
with flexible blades (200 frequencies; ROTOR.lag). Rows: ``tmm.response`` (the reference of
the ratios; the note gives its CPU seconds per frequency point from one call, process time:
the prange threads summed), ``fem.response`` (ratio = FEM time / TMM time, note: the largest
relative difference to the TMM) and, on the chain, openTorsion 0.3 ``Assembly.ss_response``
(one dense inverse per frequency; timed on 20 points, --quick 5, and scaled to the grid; ratio =
openTorsion time / TMM time; issue target TMM >= 10x openTorsion). All times of one run.
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _benchlib import build_case, main_for, row, timed  # noqa: E402

SECTION = "forced response"


def _cpu_per_point(fn, n):
    t = time.process_time()
    fn()
    return (time.process_time() - t) / n


def _case(name, model, excite, measure, f, blades, repeats, ot_chain=None, quick=False):
    from rotortrain import fem, tmm

    run_t = lambda: tmm.response(model, excite, measure, f, blades=blades)  # noqa: E731
    run_f = lambda: fem.response(model, excite, measure, f, blades=blades)  # noqa: E731
    a = run_t().values
    cpu = _cpu_per_point(run_t, len(f))
    t_tmm, sp = timed(run_t, repeats=repeats)
    case = f"{name}, {len(f)} frequencies"
    out = [row(SECTION, case, f"tmm.response ({blades} blades)" if model.rotors else
               "tmm.response", t_tmm, sp, 1.0,
               note=f"reference; CPU {cpu * 1e6:.3g} us per frequency point")]
    b = run_f().values
    err = float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))
    t_fem, sp = timed(run_f, repeats=repeats)
    out.append(row(SECTION, case, "fem.response (direct)", t_fem, sp, t_fem / t_tmm,
                   note=f"max rel. difference {err:.1e} vs TMM; ratio = FEM time / TMM time"))
    if ot_chain is not None:
        out.append(_opentorsion(case, ot_chain, f, a[:, 0], t_tmm, repeats, 5 if quick else 20))
    return out


def _opentorsion(case, n, f, ours, t_tmm, repeats, points):
    try:
        import opentorsion as ot
    except ImportError:
        return row(SECTION, case, "openTorsion ss_response", note="skipped: openTorsion is "
                   "not installed (optional bench extra)")
    from bench_opentorsion import ot_assembly

    asm = ot_assembly(ot, n)
    sub = np.linspace(0, len(f) - 1, points).astype(int)
    w = 2.0 * np.pi * f[sub]
    exc = np.zeros((n, len(sub)), complex)
    exc[0, :] = 1.0
    q = asm.ss_response(exc, w, C=np.zeros((n, n)))[0]
    err = float(np.max(np.abs(q[0] - ours[sub]) / np.abs(ours[sub])))
    t_sub, sp = timed(lambda: asm.ss_response(exc, w, C=np.zeros((n, n))), repeats=repeats)
    t_ot = t_sub * len(f) / len(sub)
    return row(SECTION, case, "openTorsion ss_response (dense inverse per point)", t_ot, sp,
               t_ot / t_tmm, ">= 10x", note=f"timed on {len(sub)} points, scaled; max rel. "
               f"difference {err:.1e} vs TMM; ratio = openTorsion time / TMM time")


def rows(repeats=7, quick=False):
    from rotortrain.models import load_bundled

    n_f = 200 if quick else 2000
    f = np.linspace(0.5, 200.0, n_f)
    out = []
    wx = load_bundled("wang_xia_2022")
    out += _case("wang_xia_2022", wx, {wx.disks[0].id: 1.0},
                 [wx.disks[0].id, wx.shafts[0].id], f, "rigid", repeats)
    ch = build_case("chain_1000")
    out += _case("chain_1000", ch, {ch.disks[0].id: 1.0}, [ch.disks[0].id, ch.shafts[0].id],
                 f, "rigid", repeats, ot_chain=1000, quick=quick)
    xv = load_bundled("xv15_config2_table7")
    out += _case("xv15_config2_table7", xv, {"r1.lag": 1.0e3}, ["H1", xv.shafts[0].id],
                 np.linspace(0.5, 60.0, 200), "flexible", repeats)
    return out


if __name__ == "__main__":
    main_for(rows, __doc__)
