"""The ``rotortrain sensitivity`` verb (its flags are in rotortrain/cli.py): eigenvalue
sensitivities of one back-end, the FEM / TMM / finite-difference comparison, the bar charts."""
from __future__ import annotations

import sys


def run(args) -> int:
    """rotortrain sensitivity: the table (or JSON), --compare, --plot bar charts."""
    import rotortrain
    from rotortrain.cli import _backend, _dump_json
    from rotortrain import sensitivity_report

    from rotortrain.common import RotortrainError
    from rotortrain.common.parameters import resolve_params

    if args.plot_raw and not args.plot:
        raise RotortrainError("--plot-raw chooses the bar charts' quantity: add --plot FILE")
    model = rotortrain.load(args.model)
    params = None
    if args.params is not None:
        params = [p.strip() for p in args.params.split(",")]
        if not all(params):
            raise RotortrainError(f"--params {args.params!r:.80}: empty name in the list")
        try:                    # before the solve: the error names the option
            resolve_params(model, params, blades=args.blades)
        except RotortrainError as exc:
            raise RotortrainError(f"--params: {exc}") from None
    options = sensitivity_report.solver_options(model, args.blades, args.rotor, args.count,
                                                args.fmax, args.elements, args.steps)
    # --compare runs every back-end: each takes its own of --elements / --steps
    backend = _backend(args, "sensitivity", **({} if args.compare else
                                               {"elements": args.elements,
                                                "steps": args.steps,
                                                "shaft_elements": args.shaft_elements}))
    if args.shaft_elements is not None and not args.compare:
        options[backend.name] = {**options[backend.name], "shaft_elements": args.shaft_elements}
    result = backend.sensitivity(model, rpm=args.rpm, params=params, rotor=args.rotor,
                                 **options[backend.name])
    if args.json:
        _dump_json(result, args.freq_unit)
    else:
        # no dampers: the damping derivatives are 0 (d lambda/dp) and only --params shows them
        print(sensitivity_report.sensitivity_table(
            result, normalised=args.normalised,
            omit_damping=args.params is None and not model.damped,
            freq_unit=args.freq_unit or "Hz"))
    if args.compare:
        print(sensitivity_report.comparison_table(model, args.rpm, params, args.rotor,
                                                  **options["compare"]),
              file=sys.stderr if args.json else sys.stdout)
    if args.plot:
        from rotortrain.studies import element_chains

        chains = element_chains(model)
        for members in chains.values():        # a rotor's keys go with its hub's chain
            members.update(r.id for r in model.rotors if r.hub in members)
        sensitivity_report.bar_chart(result, args.plot, normalised=not args.plot_raw,
                                     chains=chains)
        print(f"wrote {args.plot}", file=sys.stderr if args.json else sys.stdout)
    return 0
