"""Every figure of the reproduction report, in the seed's order, each with a one-line
finding computed from the data (not typed in)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

import rotortrain
from rotortrain import figures, report_response, studies
from rotortrain.backends import BACKENDS, SOLVERS
from rotortrain.campbell import campbell, campbell_plot

MAIN, OVERLAY = SOLVERS        # every figure: the first back-end, the second one as dots

RPM = np.linspace(0.0, 600.0, 61)


def _sensitivity(model_name, rpm, fields, path, title):
    from rotortrain.sensitivity_report import bar_chart

    model = rotortrain.load(model_name)
    res = BACKENDS[MAIN].sensitivity(model, rpm=rpm, params=fields)
    bar_chart(res, path, normalised=False, chains=studies.element_chains(model))  # as the seed
    elastic = [m for m in res.modes if not m.rigid_body]
    first = elastic[0].sensitivity_normalised
    top = max(first, key=lambda k: abs(first[k]))
    return f"{title}: elastic mode 1 is most sensitive to {top} ((p/λ)dλ/dp = {first[top]:.3f})"


FLEXIBLE = {"blades": "flexible", "elements": 16}   # report meshes (about 1e-6 below 60 Hz)


def _certified(res, other) -> str:
    """The certificates of both back-ends and the labelled approaches, in words."""
    def count(r):
        c = r.certificate
        pts = [p for p in c["points"] if p.get("certified", True)]
        good = sum(p["agree"] for p in pts)
        return (f"{r.sweep.solver.upper()} counted = listed below {c['top_hz']:.4g} Hz at "
                f"{good} of {len(c['points'])} speeds")
    found = res.approaches or []
    labels = "; ".join(f"modes {e['modes'][0]}/{e['modes'][1]} {e['label']} at {e['rpm']:g} "
                       f"rpm (MAC kept {e['mac_kept']:.2f}, swapped {e['mac_swapped']:.2f})"
                       for e in found) or "no close approach of the tracked modes"
    return (f"certified diagram: {count(res)} (inertia of K - w^2 M), {count(other)} "
            f"(Sturm / Wittrick-Williams count); approaches ({res.sweep.solver.upper()}, "
            f"marked): {labels}")


def _campbell(model_name, blades, path):
    """FEM Campbell diagram with the TMM's critical speeds overlaid (both solvers), both
    certified (``rotortrain.campbell_certify``: the mode count at every speed, the close
    approaches labelled crossing / veering and marked)."""
    model = rotortrain.load(model_name)
    extra = {"elements": FLEXIBLE["elements"]} if blades == "flexible" else {}
    res = campbell(model, RPM, solver=MAIN, harmonics=6, count=8, blades=blades,
                   certify=True, **extra)
    if blades == "flexible":
        # the TMM by its frequencies-only flexible path (sorted modes, no shapes): its
        # critical speeds are matched to the FEM's by harmonic and nearest speed; it is
        # counted but has no shapes to label approaches by
        other = campbell(model, RPM, solver=OVERLAY, harmonics=6, count=8, blades=blades,
                         fast=True, certify=True)
        campbell_plot(res, path, overlay=other)
        gaps = []
        for c in res.crossings:
            near = [abs(o.rpm - c.rpm) / c.rpm for o in other.crossings if o.harmonic == c.harmonic]
            gaps.append(min(near, default=float("inf")))
        same = len(res.crossings) == len(other.crossings)
        return (f"{len(res.crossings)} critical speeds (1-6/rev) in 0-600 rpm (FEM, "
                f"{FLEXIBLE['elements']} elements per blade); the TMM (frequencies-only "
                f"flexible path) finds {'as many' if same else f'{len(other.crossings)}'}, "
                f"each FEM one within {max(gaps, default=float('nan')):.1e} relative of a TMM "
                f"crossing of the same harmonic; {_certified(res, other)}")
    other = campbell(model, RPM, solver=OVERLAY, harmonics=6, count=8, blades=blades,
                     certify=True)
    campbell_plot(res, path, overlay=other)
    first = [c for c in res.crossings if c.harmonic == 1]
    crit = ", ".join(f"{c.rpm:.1f} rpm (mode {c.mode}, 1/rev)" for c in first[:3]) or "none"
    pairs = [(a, b) for a, b in zip(res.crossings, other.crossings)
             if (a.mode, a.harmonic) == (b.mode, b.harmonic)]
    agree = max((abs(a.rpm - b.rpm) for a, b in pairs), default=float("nan"))
    same = len(pairs) == len(res.crossings) == len(other.crossings)
    return (f"{len(res.crossings)} critical speeds (1-6/rev) in 0-600 rpm; 1/rev crossings: "
            f"{crit}; TMM finds {'the same' if same else 'a different set of'} crossings, "
            f"largest difference {agree:.1e} rpm; {_certified(res, other)}")


def _fan(root, path, blades="rigid"):
    # a free hinge at rest is a zero-frequency mode with no defined shape: a flexible hinged
    # sweep starts just above 0 rpm so that the tracking has shapes to follow
    grid = (np.linspace(0.0, 600.0, 31) if blades == "rigid"
            else np.linspace(25.0, 600.0, 24))
    # flexible: the 1e3 N m/rad mast veers sharply with the blade below 50 rpm, beyond what a
    # report-sized grid can track; the family starts at 1e4
    family = studies.MAST_STIFFNESSES if blades == "rigid" else studies.MAST_STIFFNESSES[1:]
    fans = studies.fan(root, grid, stiffnesses=family, blades=blades)
    other = (studies.fan(root, grid, stiffnesses=family, solver=OVERLAY, blades=blades)
             if blades == "rigid" else None)
    figures.fan_plot(fans, f"leadlag_validation, {root}, {blades} blade", path, overlay=other)
    if other is not None:
        gap = max(float(np.max(np.abs(other[k].frequencies_hz - sw.frequencies_hz)
                               / np.maximum(sw.frequencies_hz, 1e-9)))
                  for k, sw in fans.items())
    lo, hi = min(fans), max(fans)
    span = {k: np.ptp(sw.frequencies_hz[:, 1]) for k, sw in fans.items()}
    tmm = f"; TMM (dots) within {gap:.1e} relative" if other is not None else ""
    return (f"{root}, {blades} blade: over {grid[0]:g}-600 rpm coupled mode 1 moves by {span[lo]:.3f} Hz "
            f"with the softest mast ({lo:.0e}) and {span[hi]:.3f} Hz with the stiffest "
            f"({hi:.0e}){tmm}")


def _damped(model_name, path, blades="rigid"):
    grid = np.linspace(0.0, 600.0, 31 if blades == "rigid" else 13)
    results = studies.damped_frequencies(model_name, grid, blades=blades,
                                         count=8 if blades == "flexible" else None)
    other = (studies.damped_frequencies(model_name, grid, solver=OVERLAY)
             if blades == "rigid" else None)
    figures.damped_plot(results, f"{model_name} ({blades})", path, overlay=other)
    worst = {c: float(np.max(sw.damping_ratio)) for c, sw in results.items()}
    tmm = ""
    if other is not None:
        gap = max(float(np.max(np.abs(other[c].eigenvalues - sw.eigenvalues)
                               / np.maximum(np.abs(sw.eigenvalues), 1e-9)))
                  for c, sw in results.items())
        tmm = f"; TMM (dots) eigenvalues within {gap:.1e} relative"
    return ("largest modal damping ratio over 0-600 rpm: "
            + ", ".join(f"C = {c:g}: {z:.3f}" for c, z in worst.items()) + tmm)


def _shapes(model_name, rpm, path, blades="rigid"):
    model = rotortrain.load(model_name)
    options = {} if blades == "rigid" else dict(FLEXIBLE)
    table = studies.drive_train_modes(model, rpm, count=4, tolerance=1e-6, **options)
    figures.mode_shape_plot(model, table, path, studies.chains(model))
    return "modes " + ", ".join(f"{m.frequency_hz:.3f} Hz {k}" for m, k in
                                 zip(table.modes, table.kinds))


def _torques(path):
    tables = {name: studies.drive_train_modes(rotortrain.load(name), 565.0, count=6)
              for name in ("xv15_config1", "xv15_config2")}
    figures.torque_plot(tables, path)

    def mean(table, prefix):
        rms = dict(zip(table.shafts, table.rms()))
        vals = [v for k, v in rms.items() if k.startswith(prefix)]
        return sum(vals) / len(vals)

    c1, c2 = tables["xv15_config1"], tables["xv15_config2"]
    central = mean(c2, "KCG") < mean(c1, "KCG")
    planetary = mean(c2, "KPG") > mean(c1, "KPG")
    return (f"RMS modal torque over the first 6 drive-train modes at 565 rpm (N m per unit "
            f"mode, L-inf shapes): central shafts KCG {mean(c1, 'KCG'):.3g} (config 1) vs "
            f"{mean(c2, 'KCG'):.3g} (config 2), planetary shafts KPG {mean(c1, 'KPG'):.3g} vs "
            f"{mean(c2, 'KPG'):.3g}. The seed says config 2's central shafts carry less "
            f"({'reproduced' if central else 'not reproduced'}) and its planetary shafts more "
            f"({'reproduced' if planetary else 'not reproduced'}); the seed does not say how it "
            "normalised the modes, so torque levels between models depend on that choice")


def _one_damper(model_name, path):
    uniform, faulty = studies.one_damper_inoperative(model_name, count=10)
    rows = studies.interconnect_change(uniform, faulty)
    figures.one_damper_plot(rows, f"{model_name}: blade 3 of r1 damper inoperative, 565 rpm",
                            path)
    separated = [r for r in rows if r["mac"] > 0.9]
    def worst(kind):
        vals = [r["relative_change"] for r in separated if r["kind"] == kind]
        return max(vals) if vals else float("nan")
    local = [r for r in rows if r["mac"] <= 0.9]
    note = (f"; the {len(local)} near-degenerate rotor lead-lag mode(s) localise on one rotor "
            "(MAC < 0.9 with the uniform case) and change both ways") if local else ""
    return (f"interconnect torque change: asymmetric modes up to {worst('asymmetric'):.1%}, "
            f"symmetric up to {worst('symmetric'):.1%}{note}")


def all_figures(outdir):
    """[(seed reference, file name, finding)] after writing every figure into outdir."""
    outdir = Path(outdir)
    jobs = [
        ("Figs. 12-13: eigenvalue sensitivity, geared tree", "fig12_13_wang_xia_sensitivity.png",
         lambda p: _sensitivity("wang_xia_2022", 0.0, ["inertia", "stiffness"], p,
                                "wang_xia_2022")),
        ("Fig. 15: fan plot, hinged blade", "fig15_fan_hinged.png", lambda p: _fan("hinged", p)),
        ("Fig. 16: fan plot, hingeless blade", "fig16_fan_hingeless.png",
         lambda p: _fan("hingeless", p)),
        ("Fig. 15b: fan plot, flexible hinged Table 7 blade", "fig15b_fan_hinged_flexible.png",
         lambda p: _fan("hinged", p, "flexible")),
        ("Fig. 16b: fan plot, flexible hingeless Table 7 blade",
         "fig16b_fan_hingeless_flexible.png", lambda p: _fan("hingeless", p, "flexible")),
        ("Fig. 18a: Campbell, configuration 2, rigid hingeless blades",
         "fig18a_campbell_config2_rigid.png", lambda p: _campbell("xv15_config2", None, p)),
        ("Fig. 18b: Campbell, configuration 2, flexible Table 7 blades (XV-15 blade data not in "
         "the seed)", "fig18b_campbell_config2_flexible.png",
         lambda p: _campbell("xv15_config2_table7", "flexible", p)),
        ("Figs. 19-31: mode shapes, configuration 2, 565 rpm (rigid blades)",
         "fig19_31_modes_config2.png", lambda p: _shapes("xv15_config2", 565.0, p)),
        ("Figs. 21-27: mode shapes, configuration 2, 100 rpm (flexible Table 7 blades)",
         "fig21_27_modes_config2_flexible.png",
         lambda p: _shapes("xv15_config2_table7", 100.0, p, "flexible")),
        ("Figs. 32-33: eigenvalue sensitivity, configuration 2, 565 rpm",
         "fig32_33_config2_sensitivity.png",
         lambda p: _sensitivity("xv15_config2", 565.0,
                                ["inertia", "stiffness", "J_psipsi", "J_xixi", "k_xi"], p,
                                "xv15_config2")),
        ("Fig. 34: damped frequencies, configuration 2", "fig34_damped_config2.png",
         lambda p: _damped("xv15_config2", p)),
        ("Fig. 34b: damped frequencies, configuration 2, flexible hinged Table 7 blades",
         "fig34b_damped_config2_flexible.png",
         lambda p: _damped("xv15_config2_table7", p, "flexible")),
        ("Fig. 36a: Campbell, configuration 1, rigid hingeless blades",
         "fig36a_campbell_config1_rigid.png", lambda p: _campbell("xv15_config1", None, p)),
        ("Fig. 36b: Campbell, configuration 1, flexible Table 7 blades",
         "fig36b_campbell_config1_flexible.png",
         lambda p: _campbell("xv15_config1_table7", "flexible", p)),
        ("Figs. 37-45: mode shapes, configuration 1, 565 rpm (rigid blades)",
         "fig37_45_modes_config1.png", lambda p: _shapes("xv15_config1", 565.0, p)),
        ("Figs. 46-47: eigenvalue sensitivity, configuration 1, 565 rpm",
         "fig46_47_config1_sensitivity.png",
         lambda p: _sensitivity("xv15_config1", 565.0,
                                ["inertia", "stiffness", "J_psipsi", "J_xixi", "k_xi"], p,
                                "xv15_config1")),
        ("Fig. 48: damped frequencies, configuration 1", "fig48_damped_config1.png",
         lambda p: _damped("xv15_config1", p)),
        ("Fig. 48b: damped frequencies, configuration 1, flexible hinged Table 7 blades",
         "fig48b_damped_config1_flexible.png",
         lambda p: _damped("xv15_config1_table7", p, "flexible")),
        ("Section 6: RMS shaft torques, configuration 1 vs 2 (565 rpm)",
         "sec6_torques.png", _torques),
        ("Section 6.1: one damper inoperative, configuration 2", "sec6_1_damper_config2.png",
         lambda p: _one_damper("xv15_config2", p)),
        ("Section 6.1: one damper inoperative, configuration 1", "sec6_1_damper_config1.png",
         lambda p: _one_damper("xv15_config1", p)),
        ("Section 6: forced response, configuration 1, 565 rpm, FEM and TMM (issue 15)",
         "sec6_response_config1.png", report_response.forced_response),
        ("Section 6: order tracking through the critical speeds, configuration 1, FEM and "
         "TMM (issue 15)", "sec6_orders_config1.png", report_response.order_figure),
    ]
    out = []
    for ref, name, job in jobs:
        finding = job(outdir / name)
        out.append((ref, name, finding))
    return out
