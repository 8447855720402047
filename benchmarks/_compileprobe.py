"""First-call times of the TMM entry points in a fresh interpreter (run by bench_compile).

    NUMBA_CACHE_DIR=DIR python benchmarks/_compileprobe.py

Prints one JSON object {"times": {entry: seconds}, "cpu": {entry: seconds}, "notices": {entry:
stderr}}: the wall and process CPU time of the first call of each entry point (CPU time is
the figure to compare on a loaded host) and what it printed on stderr (the cold-start notice of
tmm/_coldstart.py, or nothing), in
this order (each compiles, or loads from DIR, only the kernels not yet loaded by the ones
before it): 'import' (import rotortrain.tmm), 'numba' (import numba, which the first solve
would otherwise pay), 'frequencies' (tmm.frequencies on
wang_xia_2022), 'modes' (tmm.modes, same model), 'damped' (tmm.modes on a two-disk damped
model), 'rotor' (tmm.modes on leadlag_validation), 'flexible' (tmm.modes, flexible blades,
table7_blade_hinged, first 4 modes), 'sensitivity' (tmm.sensitivity on wang_xia_2022).
"""
from __future__ import annotations

import contextlib
import io
import json
import time

DAMPED = {"schema": 1, "name": "damped_pair",
          "disk": [{"id": "a", "inertia": 1.0, "damping": 0.5}, {"id": "b", "inertia": 2.0}],
          "shaft": [{"id": "s", "between": ["a", "b"], "stiffness": 1.0e4, "damping": 2.0}]}


def main():
    out = {}
    cpu = {}
    t = time.perf_counter()
    import rotortrain
    from rotortrain import tmm
    from rotortrain.common import from_dict

    out["import"] = time.perf_counter() - t
    t = time.perf_counter()
    import numba  # noqa: F401

    out["numba"] = time.perf_counter() - t
    wx = rotortrain.load("wang_xia_2022")
    calls = [("frequencies", lambda: tmm.frequencies(wx)),
             ("modes", lambda: tmm.modes(wx)),
             ("damped", lambda: tmm.modes(from_dict(DAMPED))),
             ("rotor", lambda: tmm.modes(rotortrain.load("leadlag_validation"))),
             ("flexible", lambda: tmm.modes(rotortrain.load("table7_blade_hinged"),
                                            blades="flexible", count=4)),
             ("sensitivity", lambda: tmm.sensitivity(wx))]
    notices = {}
    for name, fn in calls:
        err = io.StringIO()
        t = time.perf_counter()
        c = time.process_time()
        with contextlib.redirect_stderr(err):
            fn()
        cpu[name] = time.process_time() - c
        out[name] = time.perf_counter() - t
        notices[name] = err.getvalue().strip()
    print(json.dumps({"times": out, "cpu": cpu, "notices": notices}))


if __name__ == "__main__":
    main()
