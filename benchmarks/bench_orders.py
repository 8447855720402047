"""Order tracking over 601 speeds (issue 15's benchmark: a 601-speed order-tracking run, both
back-ends, 2 cores).

What is timed is what a user calls: ``rotortrain.order_tracking.order_tracking(xv15_config2,
["E1:3"], ["KPG1", "E1"], 601 speeds 0..600 rpm, modal_damping=0.002)`` (one forced-response
solve at each speed and its frequency, plus the Campbell run of the order for the critical
speeds), warm, per back-end, in this process (``workers=1``) and in 2 processes
(``workers=2``); the back-ends' amplitudes must agree to 1e-9 (relative to each quantity's
largest) and the two runs of a back-end bitwise before a row is timed. The ratio of a
``workers=2`` row is its speed-up over ``workers=1`` of the same back-end, measured in the same
run; the pool start-up (spawned processes importing numpy and loading the kernels) is inside
the ``workers=2`` time, as a user sees it. ``--quick``: 61 speeds, ``workers=1`` only.
"""
from __future__ import annotations

import numpy as np

from _benchlib import main_for, row, timed

SECTION = "orders"
MODEL = "xv15_config2"


def rows(repeats: int = 3, quick: bool = False) -> list[dict]:
    import rotortrain
    from rotortrain.backends import SOLVERS
    from rotortrain.order_tracking import order_tracking

    model = rotortrain.load(MODEL)
    n = 61 if quick else 601
    rpm = np.linspace(1.0, 600.0, n)          # 0 rpm: 0 Hz on a free model (refused)
    repeats = min(repeats, 2) if quick else min(repeats, 3)

    def run(solver, workers):
        return order_tracking(model, ["E1:3"], ["KPG1", "E1"], rpm, solver=solver,
                              modal_damping=0.002, workers=workers)

    pools = (1,) if quick else (1, 2)          # quick: no pool (its start-up is seconds)
    first = {(s, w): run(s, w) for s in SOLVERS for w in pools}
    ref = first[SOLVERS[-1], 1].values
    scale = np.max(np.abs(ref), axis=0)
    agree = all(np.max(np.abs(r.values - ref) / scale) < 1e-9 for r in first.values())
    same = all(np.array_equal(first[s, 1].values, first[s, w].values)
               for s in SOLVERS for w in pools)
    out = []
    for s in SOLVERS:
        serial = None
        for w in pools:
            what = f"order_tracking --solver {s} --workers {w}"
            if not (agree and same):
                out.append(row(SECTION, f"{MODEL}, {n} speeds", what,
                               note="DISAGREE: FEM vs TMM beyond 1e-9 or workers=2 not "
                                    "bitwise the serial run; not timed"))
                continue
            med, spread = timed(lambda s=s, w=w: run(s, w), repeats, budget=1.0)
            if w == 1:
                serial = med
            crit = ", ".join(f"{c.rpm:.4f}" for c in first[s, w].critical_speeds)
            out.append(row(SECTION, f"{MODEL}, {n} speeds", what, med, spread,
                           ratio=None if w == 1 else serial / med,
                           note=f"{1e3 * med / n:.2f} ms per speed (response + Campbell); "
                                f"critical speeds {crit} rpm; used "
                                f"{first[s, w].diagnostics['workers']} process(es)"))
    return out


if __name__ == "__main__":
    main_for(rows, __doc__)
