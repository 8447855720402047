"""TMM forced-response section of the bench table (issue 15): the TMM's load-term recursion
per frequency point against the FEM's direct solve (openTorsion's ``ss_response``: the
"response" section, benchmarks/bench_response.py).

Run: .venv/bin/python benchmarks/bench_tmm_response.py [--repeats 7] [--quick]

Cases: ``wang_xia_2022`` (10 disks, 3 gears, free) and the free 1 000-disk chain of
``_benchlib.chain`` at 2 000 frequencies (0.5 ... 200 Hz; --quick: 200), a torque on the first
disk, the first disk's angle and the first shaft's torque measured; ``xv15_config2_table7``
with flexible blades (200 frequencies; ROTOR.lag). Rows: ``tmm.response`` (the reference of
the ratios; the note gives its CPU seconds per frequency point from one call, process time:
the prange threads summed), ``fem.response`` (ratio = FEM time / TMM time, note: the largest
relative difference to the TMM). All times of one run.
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


def _case(name, model, excite, measure, f, blades, repeats):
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
    return out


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
                 f, "rigid", repeats)
    xv = load_bundled("xv15_config2_table7")
    out += _case("xv15_config2_table7", xv, {"r1.lag": 1.0e3}, ["H1", xv.shafts[0].id],
                 np.linspace(0.5, 60.0, 200), "flexible", repeats)
    return out


if __name__ == "__main__":
    main_for(rows, __doc__)
