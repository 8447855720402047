"""The ``transient`` verb (issue 15 item 3): torque histories on disks, from rest or from the
steady state under ``--steady`` torques; histories of angles, speeds and shaft torques."""
from __future__ import annotations

import json
import sys

from rotortrain.backends import DEFAULT, SOLVERS

VERB = "transient"


def add_parser(sub):
    """The verb's flags (imports no numpy)."""
    t = sub.add_parser(VERB, help="transient response to torque steps, ramps (from rest or a "
                                  "steady state): angle, speed and shaft-torque histories")
    t.add_argument("model", metavar="MODEL", help="path to a .toml file or a bundled name")
    t.add_argument("--torque", action="append", required=True, metavar="ID=VALUE[@T0[/DUR]]",
                   help="a torque step of VALUE N m on disk ID at T0 s (default 0), or a "
                        "linear ramp to VALUE over DUR s; repeatable (they add); with "
                        "--steady it adds to the steady torques")
    t.add_argument("--time", required=True, metavar="0:T:N",
                   help="output times: N points from 0 to T s, ends included")
    t.add_argument("--measure", required=True, metavar="ID[,ID...]",
                   help="disk ids (angle, rad), shaft or elastic-mesh ids (torque, N m)")
    t.add_argument("--steady", action="append", metavar="ID=TORQUE[,ID=TORQUE]",
                   help="start in the steady state under these constant disk torques (N m): "
                        "constant speed where dampers to ground absorb the power, uniform "
                        "acceleration of a free model; default: from rest")
    t.add_argument("--speeds", action="store_true",
                   help="add the measured disks' speeds (rad/s, ID.speed)")
    t.add_argument("--fmax", type=float, default=None,
                   help="the highest mode the time step must resolve, Hz (default: every "
                        "mode; the histories are exact at the grid points whatever the step)")
    t.add_argument("--solver", choices=SOLVERS, default=DEFAULT,
                   help=f"back-end (default: {DEFAULT})")
    t.add_argument("--rpm", type=float, default=0.0, help="rotor speed, rev/min (default 0)")
    t.add_argument("--rotor", choices=("collective", "mbc", "blades"), default=None,
                   help="rotor representation (default: collective for isotropic rotors)")
    t.add_argument("--blades", choices=("rigid", "flexible"), default="rigid",
                   help="blade model (default rigid)")
    t.add_argument("--method", choices=("mcs", "rcs"), default=None,
                   help="FEM gear constraints (FEM only; default mcs)")
    t.add_argument("--elements", type=int, default=None,
                   help="FEM elements per flexible blade (FEM, --blades flexible)")
    t.add_argument("--shaft-elements", type=int, default=None,
                   help="FEM elements per shaft with inertia (FEM only; the TMM superposes "
                        "the poles to 10 x the top frequency, the rest quasi-statically, "
                        "with an error bound in the diagnostics)")
    t.add_argument("--steps", type=int, default=None,
                   help="TMM Magnus steps per flexible blade (TMM, --blades flexible)")
    t.add_argument("--json", action="store_true", help="print the result as JSON")
    t.add_argument("--csv", metavar="FILE.csv", help="write the histories as CSV")
    t.add_argument("--plot", metavar="FILE", help="plot the histories (png, pdf, svg)")
    return t


def run(args) -> int:
    import rotortrain
    from rotortrain.common import time_response as tr

    from rotortrain.cli import _backend

    backend = _backend(args, "transient", method=args.method, elements=args.elements,
                       steps=args.steps, shaft_elements=args.shaft_elements)
    model = rotortrain.load(args.model)
    time_s = tr.parse_time(args.time)
    torque = [tr.parse_torque(text) for text in args.torque]
    steady = tr.parse_steady(args.steady)
    options = {k: v for k, v in (("method", args.method), ("elements", args.elements),
                                 ("steps", args.steps),
                                 ("shaft_elements", args.shaft_elements)) if v is not None}
    result = backend.transient(model, torque, args.measure, time_s, steady=steady or None,
                               rpm=args.rpm, rotor=args.rotor, blades=args.blades,
                               speeds=args.speeds, fmax=args.fmax, **options)
    out = sys.stderr if args.json else sys.stdout
    if args.json:
        json.dump(result.to_dict(), sys.stdout, indent=1, allow_nan=False)
        print()
    else:
        print("\n".join(summary_lines(result)))
    if args.csv:
        result.to_csv(args.csv)
        print(f"wrote {args.csv}", file=out)
    if args.plot:
        from rotortrain.transient_plot import transient_figure

        transient_figure(result, args.plot)
        print(f"wrote {args.plot}", file=out)
    return 0


def summary_lines(result) -> list[str]:
    """The text output: what was applied, then per measured quantity its value at the first
    and last time, its minimum, maximum and the final steady state."""
    import math

    t = result.time_s
    lines = [f"{result.model}: transient by {result.solver.upper()}, {len(t)} times "
             f"{t[0]:g} ... {t[-1]:g} s, rpm {result.rpm:g}"]
    for k, v in result.torque.items():
        lines.append(f"  torque {k}: {v}")
    for k, v in result.steady.items():
        lines.append(f"  steady {k}: {v:g} N m")
    lines.append(f"{'measured':>14s} {'unit':>6s} {'t = ' + format(t[0], 'g'):>14s} "
                 f"{'t = ' + format(t[-1], 'g'):>14s} {'min':>14s} {'max':>14s} "
                 f"{'final steady':>14s}")
    for j, (m, u) in enumerate(zip(result.measured, result.units)):
        v = result.values[:, j]
        fin = "" if result.final is None or not math.isfinite(result.final[j]) else \
            f"{result.final[j]:14.6g}"
        lines.append(f"{m:>14s} {u:>6s} {v[0]:14.6g} {v[-1]:14.6g} {v.min():14.6g} "
                     f"{v.max():14.6g} {fin:>14s}")
    for k, v in result.diagnostics.items():
        lines.append(f"  {k}: {v}")
    return lines
