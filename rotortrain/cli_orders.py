"""``rotortrain orders``: order tracking over speed (``rotortrain.order_tracking``)."""
from __future__ import annotations

import json
import sys

from rotortrain.backends import DEFAULT, SOLVERS

VERB = "orders"


def add_parser(sub):
    """The verb's flags (imports no numpy)."""
    o = sub.add_parser(VERB, help="order tracking: the steady response to an excitation at "
                                  "ORDER x the member's speed, at every speed of a grid, with "
                                  "the Campbell critical speeds of that order")
    o.add_argument("model", metavar="MODEL", help="path to a .toml file or a bundled name")
    o.add_argument("--excite", action="append", required=True,
                   metavar="ID:ORDER[=AMPLITUDE]",
                   help="a disk id, ROTOR.lag or ROTOR.bladeK; ORDER multiples of that "
                        "member's own speed (a rotor's, or a disk's from the gear ratios); "
                        "amplitude N m (default 1); repeatable, one frequency for all")
    o.add_argument("--measure", required=True, metavar="ID[,ID...]",
                   help="disk ids (angle, rad), shaft or elastic mesh ids (torque, N m)")
    o.add_argument("--rpm", required=True, metavar="START:STOP:N",
                   help="speed grid, rev/min (the Campbell diagram's rpm: every rotor, or the "
                        "first disk without rotors): N points, ends included")
    o.add_argument("--solver", choices=SOLVERS, default=DEFAULT,
                   help=f"back-end (default: {DEFAULT})")
    o.add_argument("--blades", choices=("rigid", "flexible"), default="rigid")
    o.add_argument("--rotor", choices=("collective", "mbc", "blades"))
    o.add_argument("--modal-damping", type=float, default=None, metavar="ZETA",
                   help="damping ratio added to every elastic mode (modal superposition)")
    o.add_argument("--workers", type=int, default=1, metavar="N",
                   help="solve the speeds in N processes (default 1: this process)")
    o.add_argument("--no-critical", action="store_true",
                   help="skip the Campbell run (no critical speeds)")
    o.add_argument("--json", action="store_true", help="print one JSON object")
    o.add_argument("--csv", metavar="FILE", help="write rpm, Hz and re/im/abs/phase per id")
    o.add_argument("--plot", metavar="FILE.png",
                   help="|amplitude| vs rpm with the critical speeds of the order")
    return o


def run(args) -> int:
    import rotortrain
    from rotortrain.common.response import parse_grid
    from rotortrain.order_tracking import order_excitations, order_plot, order_tracking

    from rotortrain.common import RotortrainError

    grid = parse_grid(args.rpm, name="--rpm", unit="rpm")
    if args.csv:
        try:                                       # before any solve: the file can be written
            with open(args.csv, "a", encoding="utf-8"):
                pass
        except OSError as exc:
            raise RotortrainError(f"--csv {args.csv!r}: cannot write it: "
                                  f"{exc.strerror or exc}") from None
    model = rotortrain.load(args.model)
    excite = order_excitations(model, args.excite)       # errors before any solve
    result = order_tracking(model, excite, args.measure, grid, solver=args.solver,
                            rotor=args.rotor, blades=args.blades,
                            modal_damping=args.modal_damping,
                            critical_speeds=not args.no_critical, workers=args.workers)
    if args.json:
        json.dump(result.to_dict(), sys.stdout, indent=1, allow_nan=False)
        print()
    else:
        print(result.table())
    side = sys.stderr if args.json else sys.stdout
    if args.csv:
        result.to_csv(args.csv)
        print(f"wrote {args.csv}", file=side)
    if args.plot:
        order_plot(result, args.plot)
        print(f"wrote {args.plot}", file=side)
    return 0
