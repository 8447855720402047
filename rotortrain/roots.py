"""``rotortrain roots``: the TMM root search laid open (diagnostics table, JSON, plot).

For every root: frequency, multiplicity, how it was refined (deflated Laguerre on the
pole-free log-determinant, or count bisection where a pole sits on the zero or the root is
multiple), the
evaluations it cost, its bracket and the count certificate (roots expected by the
Sturm / Wittrick-Williams count vs found). Damped models list the complex roots with
their argument-principle winding numbers.
"""
from __future__ import annotations

import json
import math

import rotortrain
from rotortrain.common import RotortrainError
from rotortrain.report import format_zeta


def roots_report(model, fmax=None, rpm=0.0, rotor=None) -> dict:
    """JSON-ready report: the TMM diagnostics, the modes and the poles (Hz) at ``rpm``
    (rev/min, every rotor) in the rotor representation ``rotor`` (None: the default)."""
    from rotortrain.tmm.modes import solve

    result = solve(model, rpm=rpm, fmax=fmax, rotor=rotor)   # unchecked: a failure is shown
    diag = result.diagnostics
    report = {"model": model.name, "solver": "tmm", "rpm": float(rpm) + 0.0,
              "rotor": diag.get("rotor"), "fmax_hz": fmax,
              "damped": model.damped, "diagnostics": diag,
              "modes": [m.to_dict() for m in result.modes]}
    if not model.damped:
        report["zero_frequency_modes"] = zero_frequency_modes(report["modes"])
        lo, hi = diag["search_range_hz"]
        omega, size = rotortrain.tmm.poles(model, 2 * math.pi * lo, 2 * math.pi * hi,
                                           rpm=rpm, rotor=report["rotor"])
        report["poles_hz"] = [float(w / (2 * math.pi)) for w, n in zip(omega, size)
                              for _ in range(int(n))]
    return report


def zero_frequency_modes(modes) -> list:
    """The exact s = 0 entries of an undamped result, which the root search never brackets:
    the rigid-body rotation of a free drive train and every blade without lag stiffness (a
    free hinge at rest: lag_spring 0 and no centrifugal stiffening at 0 rpm). One dict per
    mode: index, kind, and the coordinate that moves (the largest |shape| entry)."""
    out = []
    for m in modes:
        if m["frequency_hz"] != 0.0:
            continue
        shape = m.get("shape") or {}
        coord = (None if m["rigid_body"] or not shape      # complex shapes: [re, im]
                 else max(shape, key=lambda k: abs(complex(*shape[k]))
                          if isinstance(shape[k], list) else abs(shape[k])))
        out.append({"index": m["index"], "coordinate": coord,
                    "kind": "rigid body" if m["rigid_body"] else "zero-stiffness blade"})
    return out


def _zero_note(zeros, rpm=0.0) -> str:
    why = {"rigid body": "rigid-body rotation of the free drive train",
           "zero-stiffness blade": "no lag stiffness at rest (free hinge: lag_spring 0, no "
                                   "centrifugal stiffening at 0 rpm)" if not rpm else
                                   "no lag stiffness (free hinge: lag_spring 0 and no "
                                   "centrifugal stiffening, e_r S_xi = 0)"}
    items = "; ".join(f"#{z['index']}{' ' + z['coordinate'] if z['coordinate'] else ''}: "
                      f"{why[z['kind']]}" for z in zeros)
    return f"0 Hz modes are exact (s = 0), listed without a root search: {items}"


def roots_table(report, freq_unit="Hz") -> str:
    """The diagnostics as a readable table; the exact 0 Hz modes are rows of their own.
    freq_unit: the frequency column and the poles in Hz (default), rpm or rad/s (the
    brackets stay Hz)."""
    from rotortrain.common.units import from_hz

    u = from_hz(1.0, freq_unit)
    fu = f"f [{freq_unit}]"
    d = report["diagnostics"]
    n_modes = len(report["modes"])
    zeros = report.get("zero_frequency_modes", [])
    n_free = sum(z["kind"] == "zero-stiffness blade" for z in zeros)
    kinds = f"{d['rigid_body_modes']} rigid-body" + (f", {n_free} zero-stiffness blade"
                                                     if n_free else "")
    speed = (f", rpm {report['rpm']:g}, rotor {report['rotor']}"
             if report.get("rotor") else "")
    head = (f"{report['model']}: TMM roots{speed}, {n_modes} modes ({kinds}), "
            f"{d['dof']} degrees of freedom, {d['free_components']} free component(s)")
    lines = [head, d["method"]]
    if report["damped"]:
        lines.append(f"{'#':>3}  {'Re s [1/s]':>13}  {'Im s [1/s]':>13}  {fu:>11}  "
                     f"{'zeta':>8}  mult  winding  radius [1/s]")
        for i, c in enumerate(d["winding_certificate"], 1):
            re, im = c["s"][0] + 0.0, c["s"][1] + 0.0       # + 0.0: no '-0' printed
            zeta = -re / math.hypot(re, im)
            lines.append(f"{i:>3}  {re:13.6g}  {im:13.6g}  {u * im / (2 * math.pi):11.6f}  "
                         f"{format_zeta(zeta, 8, 5)}  {c['multiplicity']:>4}  {c['winding']:>7}  "
                         f"{c['radius']:.3g}")
        if "newton_steps" in d:        # shafts with inertia: Newton from the undamped roots
            w = d["winding_total"]
            lines.append(f"Newton steps {d['newton_steps']} (max relative correction "
                         f"{d['max_relative_correction']:.2g}); winding around all roots "
                         f"{w['winding']} of {w['expected']} (radius {w['radius']:.6g} 1/s)")
            if "listed" in d:          # capped below a damped shaft's k/c
                lines.append(f"listed: {d['listed']}")
        else:
            lines.append(f"function evaluations {d['function_evaluations']} (undamped skeleton "
                         f"{d['undamped_skeleton_evaluations']}); Aberth sweeps "
                         f"{d['aberth_sweeps']} (converged: "
                         f"{'yes' if d['aberth_converged'] else 'NO'}); roots at s = 0: "
                         f"{d['roots_at_zero']['winding']} of {d['roots_at_zero']['expected']};"
                         f" degree {d['degree']['winding_total']} of {d['degree']['expected']}")
    else:
        lines.append(f"{'#':>3}  {fu:>14}  mult  {'method':<15}  evals  "
                     f"{'bracket [Hz]':<29}  expected  found")
        for z in zeros:
            lines.append(f"{z['index']:>3}  {0.0:14.8f}  {1:>4}  {'exact zero':<15}  {0:>5}  "
                         f"{'-':<29}  {'-':>8}  {'-':>5}")
        for i, r in enumerate(d["roots"], len(zeros) + 1):
            lo, hi = r["bracket_hz"]
            lines.append(f"{i:>3}  {u * r['frequency_hz']:14.8f}  {r['multiplicity']:>4}  "
                         f"{r['method']:<15}  {r['evaluations']:>5}  "
                         f"[{lo:12.6g}, {hi:12.6g}]  {r['expected']:>8}  {r['found']:>5}")
        lines.append(f"function evaluations {d['function_evaluations']} "
                     f"({d['evaluations_per_root']:.1f} per root) + "
                     f"{d['certificate_evaluations']} for the certificate; brackets "
                     f"{d['brackets']}; poles rejected {d['poles_rejected']}; cancelled roots "
                     f"{d['cancelled_roots']}; count-bisection roots {d['bisection_roots']}")
        poles = report.get("poles_hz", [])
        lines.append(f"poles [{freq_unit}]: " + (", ".join(f"{u * p:.6g}" for p in poles)
                                                 or "none"))
        if zeros:
            lines.append(_zero_note(zeros, report.get("rpm", 0.0)))
    lines += _cyclic_lines(d.get("cyclic_pairs"))
    lines.append(f"certificate: {'ok' if d['certificate_ok'] else 'FAILED'}; "
                 f"max relative residual {d['max_relative_residual']:.2g}")
    c = d["conditioning"]
    gap = c["min_relative_gap"]
    lines.append(f"conditioning: stiffness ratio {c['stiffness_ratio']:.3g}, inertia ratio "
                 f"{c['inertia_ratio']:.3g}, frequency ratio {c['frequency_ratio']:.3g}, "
                 f"min relative gap {'-' if gap is None else f'{gap:.3g}'}")
    return "\n".join(lines)


def _cyclic_lines(cyc) -> list:
    """The gyroscopic 'mbc' cyclic pairs at speed (searched apart from the tree: argument
    principle on each pair's determinant), one row per root."""
    if not cyc:
        return []
    lines = [f"cyclic pairs ({cyc['method']}):",
             f"{'#':>3}  {'pair':<12}  {'f [Hz]':>14}  {'Re s [1/s]':>10}  winding  "
             f"relative residual"]
    for i, r in enumerate(cyc["roots"], 1):
        re, im = r["s"]
        lines.append(f"{i:>3}  {r['pair']:<12}  {im / (2 * math.pi):14.8f}  "
                     f"{re + 0.0:10.3g}  {r['winding']:>7}  {r['relative_residual']:.2g}")
    lines.append("pairs: " + "; ".join(
        f"{p['pair']} winding {p['winding_all_roots']} of {p['expected']}"
        for p in cyc["pairs"]) + f"; certificate {'ok' if cyc['certificate_ok'] else 'FAILED'}")
    return lines


def run(name_or_path, fmax=None, plot=None, as_json=False, rpm=0.0, rotor=None,
        freq_unit=None) -> str:
    """The verb: load, search, optionally plot; returns the text to print."""
    return run_checked(name_or_path, fmax, plot, as_json, rpm, rotor, freq_unit)[0]


def run_checked(name_or_path, fmax=None, plot=None, as_json=False, rpm=0.0, rotor=None,
                freq_unit=None):
    """``run`` and what failed in the certificate ([] if it holds): the CLI prints the
    report (marked 'certificate: FAILED') and then exits 2 with those phrases.
    freq_unit ('Hz', 'rpm', 'rad/s'; None: Hz, nothing added): the table's frequencies in
    it; the JSON adds 'frequency_unit', each mode's 'frequency' and 'poles' in it
    ('frequency_hz' / 'poles_hz' stay Hz)."""
    from rotortrain.tmm._diagnostics import certificate_failures

    if plot:
        from rotortrain.plots import plot_target

        plot = plot_target(plot)        # refused before the search; the name written
    model = rotortrain.load(name_or_path)
    if fmax is not None and not (math.isfinite(fmax) and fmax > 0):
        raise RotortrainError(f"--fmax must be a positive frequency in Hz (got {fmax!r})")
    report = roots_report(model, fmax=fmax, rpm=rpm, rotor=rotor)
    if plot:
        from rotortrain.plots import plot_frequency_function

        plot = plot_frequency_function(model, report, plot)
        report["plot"] = str(plot)
    diag = report["diagnostics"]
    failed = [] if diag.get("certificate_ok", True) else certificate_failures(diag)
    if as_json:
        if freq_unit:
            from rotortrain.common.units import from_hz, with_frequency_unit

            report = with_frequency_unit(report, freq_unit)
            if "poles_hz" in report:
                report["poles"] = [from_hz(p, freq_unit) for p in report["poles_hz"]]
        return json.dumps(report, indent=1), failed
    text = roots_table(report, freq_unit or "Hz")
    return text + (f"\nplot written to {plot}" if plot else ""), failed
