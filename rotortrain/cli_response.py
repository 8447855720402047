"""The ``response`` verb: steady-state harmonic response (issue 15, item 1).

``rotortrain response MODEL --excite ID[=AMPLITUDE] [--excite ...] --measure ID[,ID...]
--freq START:STOP:N [--rpm RPM] [--solver fem|tmm] [--blades rigid|flexible] [--rotor ...]
[--modal-damping Z] [--compare] [--json] [--csv FILE] [--plot FILE]``, through the back-end
registry (``rotortrain.backends``). No numpy at import (the CLI's start-up is tested).
"""
from __future__ import annotations

VERB = "response"


def add_parser(sub):
    from rotortrain.backends import DEFAULT, SOLVERS

    p = sub.add_parser(VERB, help="steady-state harmonic response: receptances (rad) and shaft "
                                  "torques (N m) per unit of harmonic torque, vs frequency")
    p.add_argument("model", metavar="MODEL", help="path to a .toml file or a bundled name")
    p.add_argument("--excite", action="append", required=True, metavar="ID[=AMPLITUDE]",
                   help="harmonic torque on a disk, or a lag couple on a rotor's blades "
                        "(ROTOR.lag: every blade in phase; ROTOR.bladeK: blade K), amplitude "
                        "in N m (default 1); repeatable: the loads add")
    p.add_argument("--measure", required=True, metavar="ID[,ID...]",
                   help="disk ids (angle, rad), shaft or elastic gear ids (torque, N m)")
    p.add_argument("--freq", required=True, metavar="START:STOP:N",
                   help="frequency grid, Hz: N points, ends included")
    p.add_argument("--rpm", type=float, default=0.0, help="rotor speed, rev/min (default 0)")
    p.add_argument("--solver", choices=SOLVERS, default=DEFAULT,
                   help=f"back-end (default: {DEFAULT})")
    p.add_argument("--compare", action="store_true",
                   help="also solve with the other back-end: the largest relative difference "
                        "in the diagnostics, both curves on the plot")
    p.add_argument("--rotor", choices=("collective", "mbc", "blades"),
                   help="rotor representation (as for modes)")
    p.add_argument("--blades", choices=("rigid", "flexible"), default="rigid",
                   help="rigid lead-lag blades (eq. 35-48) or flexible beams (eq. 51-52)")
    p.add_argument("--modal-damping", type=float, default=None, metavar="ZETA",
                   help="damping ratio of every elastic mode, by modal superposition (a model "
                        "without dampers or gyroscopic terms; 0 ... 1)")
    p.add_argument("--method", choices=("mcs", "rcs"), default=None,
                   help="FEM gear constraints: minimal or redundant coordinates (FEM only)")
    p.add_argument("--elements", type=int, default=None,
                   help="FEM Hermite elements per flexible blade (default 96; FEM only)")
    p.add_argument("--shaft-elements", type=int, default=None,
                   help="FEM elements per shaft with inertia (default 800; FEM only)")
    p.add_argument("--steps", type=int, default=None,
                   help="TMM integration steps per flexible blade (TMM only)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--csv", metavar="FILE.csv", help="write the response as CSV")
    p.add_argument("--plot", metavar="FILE.png",
                   help="magnitude (log) and phase vs Hz, one curve per measured quantity")


def _options(args):
    return {"method": args.method, "elements": args.elements,
            "shaft_elements": args.shaft_elements, "steps": args.steps}


def solve(args, solver):
    """The FrequencyResponse of ``solver`` for the parsed command line."""
    import rotortrain
    from rotortrain import backends
    from rotortrain.common.response import parse_excite, parse_grid

    model = rotortrain.load(args.model)
    excite = [parse_excite(text) for text in args.excite]
    freq = parse_grid(args.freq)
    backend = backends.get(solver)
    opts = {k: v for k, v in _options(args).items()
            if v is not None and k in backend.options["response"]}
    if solver == args.solver:                  # the flags given are checked for this one
        backend.check("response", _options(args), blades=args.blades, cli=True)
    return backend.response(model, excite, args.measure, freq, rpm=args.rpm, rotor=args.rotor,
                            blades=args.blades, modal_damping=args.modal_damping, **opts)


def compare(a, b) -> dict:
    """The largest relative difference of two responses on the same grid (NaN points
    skipped): pointwise |a - b| / max(|a|, |b|), and |a - b| / the curve's peak."""
    import numpy as np

    va, vb = a.values, b.values
    ok = np.isfinite(va) & np.isfinite(vb)
    d = np.abs(va - vb)
    big = np.maximum(np.abs(va), np.abs(vb))
    with np.errstate(invalid="ignore", divide="ignore"):
        point = np.where(ok & (big > 0), d / np.where(big > 0, big, 1.0), 0.0)
        peak = np.nanmax(np.where(ok, big, np.nan), axis=0)
        rel_peak = np.where(ok, d / np.where(peak > 0, peak, 1.0)[None, :], 0.0)
    return {"solvers": [a.solver, b.solver],
            "max_relative_difference": float(np.max(point, initial=0.0)),
            "max_difference_over_peak": float(np.max(rel_peak, initial=0.0))}


def text(result) -> str:
    """A readable table: Hz, then |value| and phase (deg) per measured id, units in the
    header."""
    import numpy as np

    lines = [f"model {result.model}  solver {result.solver}  rpm {result.rpm:g}",
             "excitation: " + ", ".join(f"{k} = {_amp(v)} N m" for k, v in
                                        result.excitation.items())]
    for k, v in result.diagnostics.items():
        if k in ("solve", "modal_damping", "resonance", "compare", "modal_cutoff_hz"):
            lines.append(f"{k}: {v}")
    head = f"{'Hz':>12s}"
    for m, u in zip(result.measured, result.units):
        head += f"  {'|' + m + '| [' + u + ']':>22s}  {'phase ' + m + ' [deg]':>18s}"
    lines.append(head)
    for i, f in enumerate(result.frequency_hz):
        row = f"{f:12.6g}"
        for z in result.values[i]:
            if not np.isfinite(z):
                row += f"  {'resonance':>22s}  {'-':>18s}"
            else:
                row += f"  {abs(z):22.6e}  {np.degrees(np.angle(z)):18.3f}"
        lines.append(row)
    return "\n".join(lines)


def _amp(v) -> str:
    v = complex(v)
    return f"{v.real:g}" if v.imag == 0 else f"{v:g}"


def run(args) -> int:
    import json
    import sys

    from rotortrain.backends import SOLVERS

    result = solve(args, args.solver)
    others = []
    if args.compare:
        other = next(s for s in SOLVERS if s != args.solver)
        others.append(solve(args, other))
        result.diagnostics["compare"] = compare(result, others[0])
    if args.csv:
        result.to_csv(args.csv)
    if args.plot:
        from rotortrain.response_plot import response_figure

        response_figure([result] + others, args.plot)
    if args.json:
        json.dump(result.to_dict(), sys.stdout, indent=1, allow_nan=False)
        print()
    else:
        print(text(result))
    out = sys.stderr if args.json else sys.stdout
    for path in (args.csv, args.plot):
        if path:
            print(f"wrote {path}", file=out)
    return 0
