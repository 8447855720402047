"""First-call times of the TMM entry points in a fresh interpreter (run by bench_compile).

    NUMBA_CACHE_DIR=DIR python benchmarks/_compileprobe.py [--group all|lumped|flexible]
                                                          [--events]

Prints one JSON object {entry: [cpu seconds, wall seconds]} (plus "_notices": {entry:
stderr}, what each call printed on stderr: the cold-start notice of tmm/_coldstart.py, or
nothing): the process CPU time and the wall time of the first call of each entry point, in
this order (each compiles, or loads
from DIR, only the kernels not yet loaded by the ones before it). Lumped group: 'import'
(import rotortrain.tmm), 'numba' (import numba, which the first solve would otherwise
pay), 'frequencies' (tmm.frequencies on wang_xia_2022), 'modes' (tmm.modes, same model),
'damped' (tmm.modes on a two-disk damped model), 'rotor' (tmm.modes on
leadlag_validation), 'sensitivity' (tmm.sensitivity on wang_xia_2022). Flexible group:
'blade' (the blade alone: tmm.blade.blade_lag_frequencies, mode_shape, hub_impedance on
table7_blade_hinged), 'flexible' (tmm.modes, flexible blades, table7_blade_hinged, first 4
modes, with shapes), 'flexible_frequencies' (tmm.flexible_frequencies, xv15_config2_table7 at 3
speeds), 'flexible_damped' (tmm.modes, flexible blades, leadlag_validation with hinged
roots, lag springs and dampers), 'flexible_sensitivity' (tmm.sensitivity, flexible blades,
table7_blade_hinged). CPU time is the figure to compare on a loaded machine (the compile
is single-threaded; wall time counts the other sessions' load).

--events adds "_events": {module.dispatcher: [exclusive compile seconds, of which LLVM,
number of signatures compiled]} from
Numba's event API (``numba.core.event``, kinds "numba:compile" and "numba:llvm_lock": the
process CPU time of each dispatcher's compiles minus that of the compiles nested in them),
to see which kernels cost the time.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import time
from dataclasses import replace

DAMPED = {"schema": 1, "name": "damped_pair",
          "disk": [{"id": "a", "inertia": 1.0, "damping": 0.5}, {"id": "b", "inertia": 2.0}],
          "shaft": [{"id": "s", "between": ["a", "b"], "stiffness": 1.0e4, "damping": 2.0}]}
LUMPED = ("frequencies", "modes", "damped", "rotor", "sensitivity")
FLEXIBLE = ("blade", "flexible", "flexible_frequencies", "flexible_damped",
            "flexible_sensitivity")


def _calls(rotortrain, tmm, from_dict):
    wx = rotortrain.load("wang_xia_2022")
    hinged = rotortrain.load("table7_blade_hinged")

    def blade():
        from rotortrain.common.blade import rpm_to_rad_s
        from rotortrain.tmm import blade as tb

        rotor = hinged.rotors[0]
        om = rpm_to_rad_s(458.0)
        w = tb.blade_lag_frequencies(rotor, om, count=3)
        tb.mode_shape(rotor, om, float(w[0]))
        tb.hub_impedance(rotor, om, 0.5 * float(w[0]))

    def damped_flexible():
        ll = rotortrain.load("leadlag_validation")
        model = replace(ll, rotors=tuple(replace(r, root="hinged", lag_spring=2.4e5,
                                                 lag_damper=(5.0e3,) * r.blades)
                                         for r in ll.rotors))
        tmm.modes(model, rpm=458.0, blades="flexible", count=4)

    return {"frequencies": lambda: tmm.frequencies(wx),
            "modes": lambda: tmm.modes(wx),
            "damped": lambda: tmm.modes(from_dict(DAMPED)),
            "rotor": lambda: tmm.modes(rotortrain.load("leadlag_validation")),
            "sensitivity": lambda: tmm.sensitivity(wx),
            "blade": blade,
            "flexible": lambda: tmm.modes(hinged, blades="flexible", count=4),
            "flexible_frequencies": lambda: tmm.flexible_frequencies(
                rotortrain.load("xv15_config2_table7"), [0.0, 300.0, 565.0], 4),
            "flexible_damped": damped_flexible,
            "flexible_sensitivity": lambda: tmm.sensitivity(hinged, rpm=458.0,
                                                            blades="flexible", count=3)}


def _cpu_recorder():
    """A Numba event listener recording (process CPU time, event): the compile runs on one
    thread, so CPU time is the figure that holds on a loaded machine."""
    from numba.core import event

    class CpuRecorder(event.Listener):
        def __init__(self):
            self.buffer = []

        def on_start(self, ev):
            self.buffer.append((time.process_time(), ev))

        def on_end(self, ev):
            self.buffer.append((time.process_time(), ev))

    return CpuRecorder()


def _exclusive(compiles, llvm):
    """{dispatcher name: [exclusive seconds, of which LLVM, compiles]} from recordings of the
    "numba:compile" and "numba:llvm_lock" events (nested compiles subtracted)."""
    from numba.core.event import EventStatus

    marks = sorted([(ts, 0, ev) for ts, ev in compiles] + [(ts, 1, ev) for ts, ev in llvm],
                   key=lambda x: x[0])
    out, stack, depth, t_llvm = {}, [], 0, 0.0
    for ts, kind, ev in marks:
        start = ev.status == EventStatus.START
        if kind == 1:                          # llvm lock: charged to the innermost compile
            depth += 1 if start else -1
            if start and depth == 1:
                t_llvm = ts
            elif not start and depth == 0 and stack:
                stack[-1][3] += ts - t_llvm
            continue
        if start:
            fn = ev.data["dispatcher"].py_func
            stack.append([f"{fn.__module__.rsplit('.', 1)[-1]}.{fn.__qualname__}", ts, 0.0,
                          0.0])
        else:
            name, t0, inner, own_llvm = stack.pop()
            tot = out.setdefault(name, [0.0, 0.0, 0])
            tot[0] += ts - t0 - inner
            tot[1] += own_llvm
            tot[2] += 1
            if stack:
                stack[-1][2] += ts - t0
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--group", choices=("all", "lumped", "flexible"), default="all")
    ap.add_argument("--events", action="store_true")
    args = ap.parse_args()
    out = {}
    c, t = time.process_time(), time.perf_counter()
    import rotortrain
    from rotortrain import tmm
    from rotortrain.common import from_dict

    out["import"] = [time.process_time() - c, time.perf_counter() - t]
    c, t = time.process_time(), time.perf_counter()
    import numba  # noqa: F401
    from numba.core import event

    out["numba"] = [time.process_time() - c, time.perf_counter() - t]
    calls = _calls(rotortrain, tmm, from_dict)
    names = {"all": LUMPED + FLEXIBLE, "lumped": LUMPED, "flexible": FLEXIBLE}[args.group]
    notices = {}
    with event.install_listener("numba:compile", _cpu_recorder()) as rec, \
            event.install_listener("numba:llvm_lock", _cpu_recorder()) as rec_llvm:
        for name in names:
            err = io.StringIO()
            c, t = time.process_time(), time.perf_counter()
            with contextlib.redirect_stderr(err):
                calls[name]()
            out[name] = [time.process_time() - c, time.perf_counter() - t]
            notices[name] = err.getvalue().strip()
    out["_notices"] = notices
    if args.events:
        out["_events"] = _exclusive(rec.buffer, rec_llvm.buffer)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
