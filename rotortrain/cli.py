"""The ``rotortrain`` command line. Bad input: message on stderr, exit code 2, no traceback."""
from __future__ import annotations

import argparse
import json
import sys

from rotortrain import __version__
from rotortrain.backends import DEFAULT, SOLVERS

EXIT_USAGE = 2

# Verbs that live in their own module (issue 15: response, orders, transient). Each module
# defines VERB (its name), add_parser(sub) (its flags; imports no numpy) and run(args) -> exit
# code; bad input raises RotortrainError (exit 2 here, one line).
VERB_MODULES: tuple[str, ...] = (
    "rotortrain.cli_response",
    "rotortrain.cli_transient",
    "rotortrain.cli_orders",
)


def _verb_modules():
    import importlib

    return {m.VERB: m for m in (importlib.import_module(name) for name in VERB_MODULES)}


def _freq_unit(parser):
    parser.add_argument("--freq-unit", choices=("Hz", "rpm", "rad/s"), default=None,
                        help="frequencies in Hz (default), rpm or rad/s; with --json adds "
                             "'frequency_unit' and each mode's 'frequency' (frequency_hz "
                             "stays Hz)")


def _parser():
    p = argparse.ArgumentParser(prog="rotortrain",
                                description="Torsional dynamics of rotor-drive-train systems "
                                            "(FEM and transfer-matrix back-ends; SI units).")
    p.add_argument("--version", action="version", version=f"rotortrain {__version__}")
    sub = p.add_subparsers(dest="verb", metavar="VERB")
    sub.required = True
    p.set_defaults(_verbs=sub.choices)      # verb -> its parser (its usage on a bad flag)

    sub.add_parser("models", help="list the bundled models")

    v = sub.add_parser("validate", help="check a model file or bundled model")
    v.add_argument("model", metavar="MODEL", help="path to a .toml file or a bundled name")
    v.add_argument("--refer-to", metavar="DISK",
                   help="speeds relative to this disk (or rotor: its hub); default the first "
                        "rotor's hub, else the first disk")

    m = sub.add_parser("modes", help="natural modes (frequencies, shapes, shaft torques)")
    m.add_argument("model", metavar="MODEL", help="path to a .toml file or a bundled name")
    m.add_argument("--solver", choices=SOLVERS, default=DEFAULT,
                   help=f"back-end (default: {DEFAULT})")
    m.add_argument("--rpm", type=float, default=0.0, help="rotor speed, rev/min (default 0)")
    sel = m.add_mutually_exclusive_group()
    sel.add_argument("--count", type=int, help="first N modes (rigid-body modes count)")
    sel.add_argument("--fmax", type=float, help="modes up to this frequency, Hz")
    m.add_argument("--method", choices=("mcs", "rcs"), default=None,
                   help="FEM gear constraints: minimal (eq. 4-7) or redundant (eq. 8-9) "
                        "coordinates (default: mcs; FEM only)")
    m.add_argument("--rotor", choices=("collective", "mbc", "blades"),
                   help="rotor representation: collective (eq. 47/50), mbc (eq. 46-48) or blades "
                        "(eq. 41); default collective for isotropic rotors, blades otherwise")
    m.add_argument("--blades", choices=("rigid", "flexible"), default="rigid",
                   help="rigid lead-lag blades (eq. 35-48) or flexible beams (eq. 51-52)")
    m.add_argument("--elements", type=int, default=None,
                   help="FEM Hermite elements per flexible blade (default 96; FEM only)")
    m.add_argument("--shaft-elements", type=int, default=None,
                   help="FEM elements per shaft with inertia (default 800; FEM only)")
    m.add_argument("--steps", type=int, default=None,
                   help="TMM integration steps per flexible blade (TMM only)")
    m.add_argument("--refer-to", metavar="DISK",
                   help="refer angles to this disk (seed Table 4): each disk's angle / its "
                        "speed relative to DISK, shaft torques x that speed")
    m.add_argument("--normalise", choices=("linf", "mass"), default="linf",
                   help="shape scaling: largest |entry| = 1 (linf, eq. 13; default) or "
                        "x^T M x = 1 (mass)")
    m.add_argument("--shapes", action="store_true",
                   help="also print every mode's whole shape and shaft-torque table (text "
                        "output; the JSON has them anyway)")
    m.add_argument("--plot", metavar="FILE.png",
                   help="draw the mode shapes (one panel row per mode)")
    m.add_argument("--csv", metavar="FILE.csv", help="write the modes, shapes and torques as CSV")
    m.add_argument("--json", action="store_true", help="print one JSON object")
    _freq_unit(m)

    rt = sub.add_parser("roots", help="TMM root search: diagnostics table, frequency-function plot")
    rt.add_argument("model", metavar="MODEL", help="path to a .toml file or a bundled name")
    rt.add_argument("--rpm", type=float, default=0.0, help="rotor speed, rev/min (default 0)")
    rt.add_argument("--rotor", choices=("collective", "mbc", "blades"),
                    help="rotor representation (as for modes)")
    rt.add_argument("--fmax", type=float, help="roots up to this frequency, Hz (default: all)")
    rt.add_argument("--plot", metavar="PNG", help="draw the frequency function to this file")
    rt.add_argument("--json", action="store_true", help="print one JSON object")
    _freq_unit(rt)

    se = sub.add_parser("sensitivity", help="eigenvalue sensitivities (seed eq. 10-14)")
    se.add_argument("model", metavar="MODEL", help="path to a .toml file or a bundled name")
    se.add_argument("--solver", choices=SOLVERS, default=DEFAULT,
                    help=f"back-end (default: {DEFAULT})")
    se.add_argument("--rpm", type=float, default=0.0, help="rotor speed, rev/min (default 0)")
    se.add_argument("--params", help="comma-separated fields (inertia,stiffness,damping,ratio,"
                                     "J_xixi,J_xipsi,J_psipsi,S_xi,k_xi,c_xi,speed,mass,"
                                     "lag_stiffness) or keys ELEMENT.field, "
                                     "ROTOR.segmentN.mass, ROTOR.segmentN.lag_stiffness; "
                                     "default all")
    se.add_argument("--rotor", choices=("collective", "mbc", "blades"),
                    help="rotor representation (as for modes)")
    se.add_argument("--blades", choices=("rigid", "flexible"), default="rigid",
                    help="rigid lead-lag blades (eq. 35-48) or flexible beams (eq. 51-52)")
    se.add_argument("--elements", type=int, default=None,
                    help="FEM Hermite elements per flexible blade (default 96; FEM only)")
    se.add_argument("--shaft-elements", type=int, default=None,
                    help="FEM elements per shaft with inertia (default 800; FEM only)")
    se.add_argument("--steps", type=int, default=None,
                    help="TMM integration steps per flexible blade (TMM only)")
    sel = se.add_mutually_exclusive_group()
    sel.add_argument("--count", type=int, help="first N modes (flexible blades default: the "
                                                "drive-train modes + 5 lag modes per blade "
                                                "coordinate)")
    sel.add_argument("--fmax", type=float, help="modes up to this frequency, Hz")
    se.add_argument("--normalised", action="store_true",
                    help="print (p/lambda) dlambda/dp instead of dlambda/dp")
    se.add_argument("--compare", action="store_true",
                    help="print FEM, TMM and central finite differences side by side")
    se.add_argument("--json", action="store_true", help="print one JSON object")
    se.add_argument("--plot", metavar="FILE.png",
                    help="bar charts of the normalised sensitivities (p/lambda) dlambda/dp, "
                         "one panel per parameter kind")
    se.add_argument("--plot-raw", action="store_true",
                    help="with --plot: dlambda/dp in each kind's SI unit instead")
    _freq_unit(se)

    c = sub.add_parser("campbell", help="Campbell diagram: tracked frequencies vs rpm, "
                                         "critical speeds at the n/rev crossings")
    c.add_argument("model", metavar="MODEL", help="path to a .toml file or a bundled name")
    c.add_argument("--rpm", required=True, metavar="START:STOP:N",
                   help="rotor speed grid, rev/min: N points, ends included")
    c.add_argument("--solver", choices=SOLVERS, default=DEFAULT,
                   help=f"back-end (default: {DEFAULT})")
    c.add_argument("--blades", choices=("rigid", "flexible"), default="rigid")
    c.add_argument("--rotor", choices=("collective", "mbc", "blades"))
    c.add_argument("--count", type=int, help="modes tracked (default: all)")
    c.add_argument("--harmonics", type=int, default=6,
                   help="n/rev lines 1..n (default 6; 0 with --orders: order lines only)")
    c.add_argument("--orders", action="append", metavar="MEMBER:O1[,O2...]",
                   help="excitation orders of a rotor or a disk (repeatable), e.g. r1:1,3 "
                        "--orders E1:2: lines f = order x member speed, the member's speed "
                        "from the gear ratios; their crossings are critical speeds too")
    c.add_argument("--operating", type=float, metavar="RPM",
                   help="operating speed, rev/min, inside the grid: a line in the plot, the "
                        "nearest critical speed and its margin in the table / JSON")
    c.add_argument("--fmax", type=float, metavar="HZ",
                   help="the plot's frequency axis up to HZ (default: 1.05 x the highest "
                        "tracked frequency) and the certificate's top frequency (with "
                        "--no-certify: needs --plot)")
    c.add_argument("--certify", action="store_true",
                   help="accepted for compatibility: the diagram is certified by default "
                        "(at every speed the modes listed below the top frequency against an "
                        "independent count: TMM Sturm / Wittrick-Williams, FEM inertia of "
                        "K - w^2 M; every close approach labelled crossing or veering; JSON "
                        "keys certificate, approaches)")
    c.add_argument("--no-certify", action="store_true",
                   help="skip the certificate and the approach labels (the plain diagram)")
    c.add_argument("--workers", type=int, default=1, metavar="N",
                   help="solve the speeds in N processes (default 1: this process)")
    c.add_argument("--shaft-elements", type=int, default=None,
                   help="FEM elements per shaft with inertia (default 800; FEM only)")
    c.add_argument("--fast", action="store_true",
                   help="flexible blades: frequencies-only fast paths (no shapes; sorted "
                        "order, near-crossings noted; --count default 10)")
    c.add_argument("--plot", metavar="FILE.png", help="draw the diagram")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    _freq_unit(c)

    cv = sub.add_parser("converge", help="flexible blades: FEM error vs elements, TMM error vs "
                                          "integration steps, both converging to one value; "
                                          "shafts with inertia: FEM error and cost vs shaft "
                                          "elements against the exact TMM")
    cv.add_argument("model", metavar="MODEL", help="path to a .toml file or a bundled name")
    cv.add_argument("--rpm", type=float, default=0.0, help="rotor speed, rev/min (default 0)")
    cv.add_argument("--count", type=int, default=5, help="modes of nonzero frequency (default 5)")
    cv.add_argument("--rotor", choices=("collective", "blades"), help="rotor representation")
    cv.add_argument("--plot", metavar="PNG", help="draw error versus elements / steps")
    cv.add_argument("--json", action="store_true", help="print one JSON object")

    cn = sub.add_parser("convert", help="convert a model: openTorsion <-> schema 1 (TOML or "
                                         "JSON)")
    cn.add_argument("model", metavar="FILE", help="the model file (or a bundled name)")
    cn.add_argument("--from", dest="origin", choices=("rotortrain", "opentorsion"),
                    default="rotortrain", help="what FILE is: a rotortrain model (default) or "
                                               "an openTorsion file (TORS JSON or assembly form)")
    cn.add_argument("--to", dest="target", choices=("toml", "json", "opentorsion"),
                    default="toml", help="schema-1 TOML (default), schema-1 JSON, or "
                                         "openTorsion's assembly form")
    cn.add_argument("--out", metavar="PATH", help="write here instead of stdout")

    r = sub.add_parser("reproduce", help="reproduce the seed's tables (published vs computed)")
    r.add_argument("--out", metavar="DIR", help="also write the tables as Markdown and CSV here")

    b = sub.add_parser("bench", help="the benchmark table (needs the source checkout's "
                                     "benchmarks/; see `make bench`)")
    b.add_argument("--quick", action="store_true",
                   help="tiny cases only, well under a minute (no compile, no memory rows)")
    b.add_argument("--repeats", type=int, default=7, help="repeats per timed case (default 7)")
    b.add_argument("--json", metavar="OUT.json", help="also write the table as JSON")
    b.add_argument("--only", metavar="SECTION[,SECTION]",
                   help="only these sections (e.g. frequencies,start-up)")
    b.add_argument("--blas-threads", type=int, default=1, metavar="N",
                   help="BLAS/LAPACK threads during the run (default 1; 0: as the environment "
                        "sets them)")
    for module in _verb_modules().values():
        module.add_parser(sub)
    return p


def _parse(argv):
    """Parse the command line; an unknown flag is reported with the usage of its verb
    (``rotortrain modes --bogus``: the `modes` usage, exit 2), one before the verb with the
    top-level usage."""
    p = _parser()
    args, extra = p.parse_known_args(argv)
    if extra:
        words = list(sys.argv[1:] if argv is None else argv)
        before_verb = words.index(args.verb) > words.index(extra[0]) \
            if args.verb in words and extra[0] in words else False
        parser = p if before_verb else args._verbs[args.verb]
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    del args._verbs
    return args


EXIT_SIGINT = 130           # 128 + SIGINT: Ctrl-C
EXIT_SIGTERM = 143          # 128 + SIGTERM


class _Terminated(BaseException):
    """Raised in the main thread by the CLI's SIGTERM handler (so that worker pools are
    stopped on the way out, like on Ctrl-C)."""


def _on_sigterm(signum, frame):
    raise _Terminated()


def main(argv=None) -> int:
    """Run one verb. Bad input: one line on stderr, exit 2. Ctrl-C (SIGINT) and SIGTERM stop
    the run (and its worker processes) with one line on stderr, exit 130 / 143."""
    args = _parse(argv)
    import signal
    import threading

    from rotortrain.common import RotortrainError

    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if main_thread else None
    try:
        return _run(args)
    except RotortrainError as exc:
        print(f"rotortrain: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:
        print("rotortrain: interrupted (SIGINT); stopped", file=sys.stderr)
        return EXIT_SIGINT
    except _Terminated:
        print("rotortrain: terminated (SIGTERM); stopped", file=sys.stderr)
        return EXIT_SIGTERM
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


def _check_rotor_flag(rotor, model):
    """--rotor selects the representation of the model's rotors: on a model without rotors
    it would be silently ignored, so it is refused (every verb with the flag)."""
    if not model.rotors:
        from rotortrain.common import RotortrainError

        raise RotortrainError(f"--rotor {rotor}: model '{model.name}' has no rotors (the flag "
                              "selects a rotor representation); drop --rotor")


def _run(args) -> int:
    import rotortrain

    if getattr(args, "plot", None) is not None:
        from rotortrain.plots import plot_target

        args.plot = str(plot_target(args.plot))    # before any analysis: the path written
    if getattr(args, "csv", None) is not None:
        from rotortrain.plots import csv_target

        args.csv = csv_target(args.csv)            # before any analysis, as --plot

    if getattr(args, "rotor", None) is not None and getattr(args, "model", None):
        _check_rotor_flag(args.rotor, rotortrain.load(args.model))
    own = _verb_modules().get(args.verb)
    if own is not None:
        return own.run(args)
    if args.verb == "models":
        from rotortrain.models import bundled_names, load_bundled

        for name in bundled_names():
            print(f"{name:28s} {load_bundled(name).title}")
        return 0
    if args.verb == "validate":
        from rotortrain.model_summary import summary

        model = rotortrain.load(args.model)
        print(summary(model, refer_to=args.refer_to))
        return 0
    if args.verb == "modes":
        backend = _backend(args, "modes", method=args.method, elements=args.elements,
                           steps=args.steps, shaft_elements=args.shaft_elements)
        model = rotortrain.load(args.model)
        result = backend.modes(model, rpm=args.rpm, count=args.count, fmax=args.fmax,
                               rotor=args.rotor, blades=args.blades, method=args.method,
                               elements=args.elements, steps=args.steps,
                               shaft_elements=args.shaft_elements,
                               refer_to=_disk_flag(model, args.refer_to),
                               normalise=args.normalise)
        return _print_modes(args, model, result)
    if args.verb == "roots":
        from rotortrain.roots import run_checked

        text, failed = run_checked(args.model, fmax=args.fmax, plot=args.plot,
                                   as_json=args.json, rpm=args.rpm, rotor=args.rotor,
                                   freq_unit=args.freq_unit)
        print(text)
        if failed:          # shown (the table says FAILED), but never a normal exit
            print("rotortrain: error: the TMM certificate failed: " + "; ".join(failed[:3]),
                  file=sys.stderr)
            return EXIT_USAGE
        return 0
    if args.verb == "sensitivity":
        from rotortrain.cli_sensitivity import run as sensitivity_verb

        return sensitivity_verb(args)
    if args.verb == "campbell":
        from rotortrain.campbell import campbell, campbell_plot
        from rotortrain.common import RotortrainError
        from rotortrain.sweep import parse_grid

        from rotortrain.common.limits import MAX_HARMONICS, check_size
        from rotortrain.sweep import plan_workers

        if args.harmonics < (0 if args.orders else 1):
            raise RotortrainError(f"--harmonics must be >= {0 if args.orders else 1} (got "
                                  f"{args.harmonics})" + ("" if args.orders else
                                                           "; 0 only with --orders"))
        if args.certify and args.no_certify:
            raise RotortrainError("give --certify or --no-certify, not both")
        certify = not args.no_certify
        if args.fmax is not None:
            from rotortrain.plots import check_fmax

            check_fmax(args.fmax)
            if not args.plot and not certify:
                raise RotortrainError("--fmax sets the plot's frequency axis and the "
                                      "certificate's top frequency: with --no-certify add "
                                      "--plot FILE")
        check_size("harmonics", args.harmonics, MAX_HARMONICS, "--harmonics", low=0)
        if args.count is not None and args.count < 1:
            raise RotortrainError(f"--count must be >= 1 (got {args.count})")
        if args.workers < 1:
            raise RotortrainError(f"--workers must be >= 1 (got {args.workers})")
        try:
            grid = parse_grid(args.rpm)
        except RotortrainError as exc:
            raise RotortrainError(f"--rpm {args.rpm!r}: {exc}") from None
        extra = {}
        if args.shaft_elements is not None:
            _backend(args, "modes", shaft_elements=args.shaft_elements)   # FEM only
            extra["shaft_elements"] = args.shaft_elements
        model = rotortrain.load(args.model)
        from rotortrain.campbell import check_operating
        from rotortrain.orders import order_lines

        orders = order_lines(model, args.orders)     # before the sweep: errors name the flag
        check_operating(args.operating, grid)
        if args.workers > 1 and not args.fast:
            used = plan_workers(args.workers, len(grid))
            if used < args.workers:
                print(f"rotortrain: note: --workers {args.workers}: {used} process"
                      f"{'es' if used > 1 else ''} (at most one per usable CPU and per grid "
                      "point)", file=sys.stderr)
        result = campbell(model, grid, solver=args.solver, harmonics=args.harmonics,
                          count=args.count, blades=args.blades, rotor=args.rotor,
                          progress=(len(grid) >= 100 or args.blades == "flexible")
                          and not args.fast, workers=args.workers, fast=args.fast,
                          orders=orders, operating=args.operating, certify=certify,
                          top_hz=args.fmax if certify else None, **extra)
        if args.json:
            json.dump(result.to_dict(freq_unit=args.freq_unit), sys.stdout, indent=1,
                      allow_nan=False)
            print()
        else:
            print(result.table(freq_unit=args.freq_unit or "Hz"))
        if args.plot:
            campbell_plot(result, args.plot, fmax=args.fmax)
            print(f"wrote {args.plot}", file=sys.stderr if args.json else sys.stdout)
        return 0
    if args.verb == "converge":
        from rotortrain.common.limits import MAX_CONVERGE_COUNT, check_size
        from rotortrain.converge import run as converge_run

        check_size("count", args.count, MAX_CONVERGE_COUNT, "--count")

        text, _ = converge_run(args.model, rpm=args.rpm, plot=args.plot, as_json=args.json,
                               count=args.count, rotor=args.rotor)
        print(text)
        if args.plot:
            print(f"wrote {args.plot}", file=sys.stderr if args.json else sys.stdout)
        return 0
    if args.verb == "convert":
        from rotortrain.convert import convert, write_text

        text = convert(args.model, origin=args.origin, target=args.target)
        if args.out is None:
            sys.stdout.write(text)
        else:
            write_text(args.out, text)
            print(f"wrote {args.out}")
        return 0
    if args.verb == "reproduce":
        from rotortrain.common import RotortrainError
        from rotortrain.reproduce import reproduce

        if args.out is not None and not args.out.strip():
            raise RotortrainError("--out needs a directory")
        print(reproduce(out=args.out))
        return 0
    if args.verb == "bench":
        from rotortrain.bench import run as bench_run

        return bench_run(quick=args.quick, repeats=args.repeats, json_out=args.json,
                         only=args.only, blas_threads=args.blas_threads)
    raise AssertionError(args.verb)


def _disk_flag(model, disk):
    """--refer-to DISK checked before the solve (the error names the flag)."""
    if disk is None:
        return None
    from rotortrain.common import RotortrainError

    if disk not in {d.id for d in model.disks}:
        names = [d.id for d in model.disks]
        raise RotortrainError(f"--refer-to {disk!r:.40}: model '{model.name}' has no such disk "
                              f"(disks: {', '.join(names[:8])}{', ...' if len(names) > 8 else ''})")
    return disk


def _print_modes(args, model, result) -> int:
    """The modes verb's output: JSON, or the table plus the shape lines; --csv, --plot."""
    out = sys.stderr if args.json else sys.stdout
    if args.json:
        _dump_json(result, args.freq_unit)
    else:
        from rotortrain import shape_report
        from rotortrain.report import modes_table
        from rotortrain.textout import diagnostics_lines

        print(modes_table(result, freq_unit=args.freq_unit or "Hz", diagnostics=False))
        print("\n".join(shape_report.summary_lines(result, model)))
        if args.shapes:
            print("\n".join(shape_report.full_table(result)))
        print("\n".join(diagnostics_lines(result.diagnostics)))
    if args.csv:
        result.to_csv(args.csv)
        print(f"wrote {args.csv}", file=out)
    if args.plot:
        from rotortrain.shape_plot import mode_shape_figure

        mode_shape_figure(model, result, args.plot)
        print(f"wrote {args.plot}", file=out)
    return 0


def _dump_json(result, freq_unit):
    """A ModalResult's JSON on stdout; with --freq-unit, the frequency in that unit added."""
    data = result.to_dict()
    if freq_unit:
        from rotortrain.common.units import with_frequency_unit

        data = with_frequency_unit(data, freq_unit)
    json.dump(data, sys.stdout, indent=1, allow_nan=False)
    print()


def _backend(args, function, **options):
    """The back-end of ``--solver``, after checking that it uses every back-end option
    given on the command line (an unused one: RotortrainError naming flag and back-end)."""
    from rotortrain import backends

    backend = backends.get(args.solver)
    backend.check(function, options, blades=args.blades, cli=True)
    return backend


if __name__ == "__main__":
    sys.exit(main())
