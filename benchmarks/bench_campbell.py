"""Rigid-blade Campbell diagram with shapes and MAC tracking (issue 12: a 200-speed Campbell of
``xv15_config2`` <= 0.2 s per back-end).

What is timed is what a user calls: ``rotortrain.campbell.campbell(model, rpm, solver=...)``
over 200 speeds 0..600 rpm (every mode with shapes at every speed, MAC tracking, the n/rev
crossings found and refined by Brent), warm, per back-end; the two back-ends' critical speeds
must agree to 1e-6 rpm before a row is timed (the tests hold FEM = TMM there). The note gives
the time per speed, the number of refined crossings and the least process CPU time of 3
calls (on a loaded, shared machine the wall-clock median mostly measures the load).
"""
from __future__ import annotations

import time

import numpy as np

from _benchlib import main_for, row, timed

SECTION = "campbell"
MODEL = "xv15_config2"
TARGET = "<= 0.2 s"


def cpu_time(fn, runs):
    """The least process CPU time (s) of ``runs`` calls of ``fn`` (warm)."""
    best = float("inf")
    for _ in range(runs):
        t = time.process_time()
        fn()
        best = min(best, time.process_time() - t)
    return best


def rows(repeats: int = 7, quick: bool = False) -> list[dict]:
    import rotortrain
    from rotortrain.backends import SOLVERS
    from rotortrain.campbell import campbell

    model = rotortrain.load(MODEL)
    n = 40 if quick else 200
    rpm = np.linspace(0.0, 600.0, n)
    repeats = min(repeats, 3) if quick else repeats
    results = {s: campbell(model, rpm, solver=s) for s in SOLVERS}
    speeds = {s: np.array([c.rpm for c in r.crossings]) for s, r in results.items()}
    ref = speeds[SOLVERS[0]]
    agree = all(len(v) == len(ref) and np.allclose(v, ref, rtol=0.0, atol=1e-6)
                for v in speeds.values())
    out = []
    for s in SOLVERS:
        if not agree:
            out.append(row(SECTION, f"{MODEL}, {n} speeds", f"campbell --solver {s}",
                           note="DISAGREE: the back-ends' critical speeds differ by more "
                                "than 1e-6 rpm; not timed"))
            continue
        med, spread = timed(lambda s=s: campbell(model, rpm, solver=s), repeats, budget=2.0)
        cpu = cpu_time(lambda s=s: campbell(model, rpm, solver=s), 3)
        out.append(row(SECTION, f"{MODEL}, {n} speeds", f"campbell --solver {s}", med, spread,
                       target=TARGET if not quick else None,
                       note=f"{1e3 * med / n:.2f} ms per speed; {len(speeds[s])} crossings "
                            f"refined (Brent); CPU {1e3 * cpu:.0f} ms (process time, min of 3)"))
    return out


if __name__ == "__main__":
    main_for(rows, __doc__)
