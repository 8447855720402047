"""Shafts with inertia section of the bench table: accuracy versus cost of the exact TMM
field transfer and of the FEM's lumped-mass shaft elements.

Run: .venv/bin/python benchmarks/bench_distributed.py [--repeats 7] [--quick]

Case: the bundled model xv15_config1_interconnect (the seed's configuration-1 drive train with
its two wing interconnect shafts given inertia), the default listing (17 modes: the drive
train's 7 and 5 per shaft). Rows: ``tmm.modes`` (exact; its error against the closed forms is
tested to 1e-10 in tests/test_distributed_shafts.py) and ``fem.modes`` at N shaft elements;
ratio = FEM time / TMM time, both measured in this run; the note gives the FEM's largest
relative frequency error over the 17 modes against the TMM.
"""
from __future__ import annotations

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _benchlib import main_for, row, timed  # noqa: E402

SECTION = "shafts with inertia"
EXAMPLE = "xv15_config1_interconnect"        # bundled: rotortrain.load takes the name
ELEMENTS = (25, 100, 400, 800)


def rows(repeats=7, quick=False):
    import rotortrain
    from rotortrain import fem, tmm

    model = rotortrain.load(EXAMPLE)
    ref = tmm.modes(model).frequencies_hz
    t_tmm, spread = timed(lambda: tmm.modes(model), repeats=repeats)
    out = [row(SECTION, "interconnect, 17 modes", "tmm.modes (exact field transfer)", t_tmm,
               spread, 1.0, note="reference")]
    for n in (ELEMENTS[:2] + ELEMENTS[-1:] if quick else ELEMENTS):
        f = fem.modes(model, shaft_elements=n).frequencies_hz
        err = float(np.max(np.abs(f[1:] / ref[1:] - 1.0)))
        t, sp = timed(lambda n=n: fem.modes(model, shaft_elements=n), repeats=repeats)
        out.append(row(SECTION, "interconnect, 17 modes", f"fem.modes, {n} shaft elements",
                       t, sp, t / t_tmm, note=f"max rel. error {err:.2e} vs TMM; ratio = "
                       "FEM time / TMM time"))
    return out


if __name__ == "__main__":
    main_for(rows, __doc__)
