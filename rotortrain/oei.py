"""One engine inoperative (issue 15 item 4): configuration 1 vs 2 of the tiltrotor drive train
(seed Figs. 35 / 17, bundled xv15_config1 / xv15_config2, rigid blades, 565 rpm, collective
rotor coordinates).

Both engines drive the rotors in a steady state; the rotors absorb the power through a
damper to ground on each hub (H1, H2), the linearised rotor aerodynamic torque. At t = T0 one
engine's torque falls to zero (a step, or a linear ramp of RAMP_S); the interconnect (cross
shaft) torque history, its peak and its new steady value are computed by the transient of
``rotortrain.common.time_response`` (the default back-end; the other gives the same to 1e-6).

Assumptions (NOT in the seed; the seed gives inertias and stiffnesses only):

- Power: ENGINE_POWER_W = 1156 kW per engine, the 1550 shp rating of the XV-15's Lycoming
  T53 (LTC1K-4K) turboshafts (public data), at the seed's 565 rpm rotor speed; each rotor
  absorbs one engine's power, so the steady torque per engine referred to the rotor shaft (the
  seed's reference for every inertia and stiffness) is Q = P / Omega = 19.5 kN m.
- Hub dampers: a rotor at fixed collective has an aerodynamic torque Q_a ~ Omega^2, so its
  slope dQ_a/dOmega = 2 Q / Omega (660 N m s/rad) is the damper on each hub.
- Configuration 1's single fuselage disk E stands for a twin-engine installation: its
  inertia and shaft stiffness are twice configuration 2's per engine (seed Table 14: 19.64
  kg m^2, 3.37e6 N m/rad; Table 11: 9.82, 1.68e6); it carries 2 Q, and one engine out halves
  it. The results scale with Q (linear model) except through the dampers.
"""
from __future__ import annotations

import numpy as np

import rotortrain
from rotortrain.backends import DEFAULT, get
from rotortrain.common.blade import rpm_to_rad_s
from rotortrain.common.edit import replace_element
from rotortrain.common.time_response import History

RPM = 565.0
ENGINE_POWER_W = 1156e3
OMEGA = rpm_to_rad_s(RPM)
Q = ENGINE_POWER_W / OMEGA                     # N m per engine, referred to the rotor shaft
HUB_DAMPER = 2.0 * Q / OMEGA                   # N m s / rad on each hub
T0 = 0.1                                       # s: the failure
RAMP_S = 0.05                                  # s: the ramp's duration
TIME = np.linspace(0.0, 8.0, 8001)             # s: 1 ms steps

# model: (engines {disk: steady torque / Q}, the failing engine, interconnect shafts)
CASES = {"xv15_config1": ({"E": 2.0}, "E", ("KCG1", "KCG2")),
         "xv15_config2": ({"E1": 1.0, "E2": 1.0}, "E1", ("KCG1", "KCG2"))}


def damped_model(name, damper=HUB_DAMPER):
    """The bundled model with a damper to ground (N m s/rad) on each rotor's hub."""
    model = rotortrain.load(name)
    for r in model.rotors:
        model = replace_element(model, r.hub, damping=float(damper))
    return model


def run(name, event, solver=DEFAULT, time_s=TIME):
    """TimeResponse of one case: event 'step' | 'ramp' (RAMP_S) at T0."""
    engines, failing, shafts = CASES[name]
    model = damped_model(name)
    steady = {k: v * Q for k, v in engines.items()}
    cut = (History.step(-Q, T0) if event == "step" else History.ramp(-Q, T0, RAMP_S))
    return get(solver).transient(model, {failing: cut}, list(shafts), time_s,
                                 steady=steady, rpm=RPM)


def table(solver=DEFAULT):
    """Rows {model, event, shaft, before, peak, peak_time, after, amplification} for every
    case (N m; after: the new steady state; peak: the extreme of the history in the
    direction of the change, i.e. the farthest overshoot of the new steady value; peak_time:
    s after the failure; amplification: (peak - before) / (after - before), the dynamic
    amplification of the torque change, 2 for an undamped one-mode step)."""
    rows = []
    for name in CASES:
        for event in ("step", "ramp"):
            res = run(name, event, solver)
            t = res.time_s
            for j, shaft in enumerate(res.measured):
                v = res.values[:, j]
                before, after = float(v[0]), float(res.final[j])
                later = t >= T0
                k = int(np.argmax((v[later] - before) * np.sign(after - before)))
                peak = float(v[later][k])
                rows.append({"model": name, "event": event, "shaft": shaft,
                             "before": before, "peak": peak,
                             "peak_time": float(t[later][k] - T0), "after": after,
                             "amplification": (peak - before) / (after - before),
                             "result": res})
    return rows


def _q(value) -> str:
    """A torque in units of Q, 3 decimals, signed, never '-0.000'."""
    x = round(value / Q, 3)
    return f"{(x if x != 0 else 0.0):+.3f} Q"


def markdown(rows) -> str:
    """The table as Markdown (torques in N m and in units of Q)."""
    lines = [f"One engine inoperative at {RPM:g} rpm: interconnect torque (N m, and / Q with "
             f"Q = {Q:.4g} N m, one engine's torque referred to the rotor shaft); hub dampers "
             f"{HUB_DAMPER:.4g} N m s/rad; the failure at t = {T0:g} s (step, or ramp over "
             f"{RAMP_S * 1e3:g} ms); sign: k (X2 - X1) with the order of `between`.", "",
             "| model | event | shaft | before | peak | peak at (s after failure) | new steady "
             "| amplification of the change |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['model']} | {r['event']} | {r['shaft']} | {r['before']:.4g} "
                     f"({_q(r['before'])}) | {r['peak']:.4g} ({_q(r['peak'])}) | "
                     f"{r['peak_time']:.3f} | {r['after']:.4g} ({_q(r['after'])}) | "
                     f"{r['amplification']:.3f} |")
    return "\n".join(lines) + "\n"


def csv_text(rows) -> str:
    out = ["model,event,shaft,before_Nm,peak_Nm,peak_after_failure_s,new_steady_Nm,"
           "amplification"]
    out += [f"{r['model']},{r['event']},{r['shaft']},{r['before']!r},{r['peak']!r},"
            f"{r['peak_time']!r},{r['after']!r},{r['amplification']!r}" for r in rows]
    return "\n".join(out) + "\n"


def figure(rows, path):
    """Interconnect torque / Q vs time, configuration 1 and 2, step and ramp."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rotortrain.plots import save_figure

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    try:
        for ax, name in zip(axes, CASES):
            for r in rows:
                if r["model"] != name or r["shaft"] != CASES[name][2][0]:
                    continue
                res = r["result"]
                ax.plot(res.time_s, res[r["shaft"]] / Q,
                        linestyle="-" if r["event"] == "step" else "--",
                        label=f"{r['shaft']}, {r['event']}")
                ax.axhline(r["after"] / Q, color="0.5", linestyle=":", linewidth=0.8)
            ax.set_title(f"{name}: {CASES[name][1]} fails at {T0:g} s", fontsize=10)
            ax.set_xlabel("time, s")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        axes[0].set_ylabel("interconnect torque / Q")
        fig.suptitle(f"One engine inoperative, {RPM:g} rpm (Q = {Q:.4g} N m; dotted: new "
                     "steady state)", fontsize=10)
        fig.tight_layout()
        return save_figure(fig, path)
    finally:
        plt.close(fig)


def finding(rows) -> str:
    """One sentence computed from the table."""
    def pick(model, event):
        return next(r for r in rows if r["model"] == model and r["event"] == event
                    and r["shaft"] == "KCG1")
    c1s, c2s, c2r = pick("xv15_config1", "step"), pick("xv15_config2", "step"), \
        pick("xv15_config2", "ramp")
    c1r = pick("xv15_config1", "ramp")
    return (f"configuration 2's interconnect KCG1 goes from {_q(c2s['before'])} to a "
            f"new steady {_q(c2s['after'])} (half the live engine's torque carried to "
            f"the dead side), peaking at {_q(c2s['peak'])} {c2s['peak_time'] * 1e3:.0f}"
            f" ms after a step (amplification {c2s['amplification']:.2f}; "
            f"{c2r['amplification']:.2f} with a {RAMP_S * 1e3:g} ms ramp); configuration 1's "
            f"cross shaft KCG1 falls from {_q(c1s['before'])} to "
            f"{_q(c1s['after'])}, overshooting to {_q(c1s['peak'])} "
            f"(amplification {c1s['amplification']:.2f}; {c1r['amplification']:.2f} with the "
            "ramp)")


def write(outdir):
    """Write oei.md, oei.csv and figures/sec_oei.png into outdir; returns the finding."""
    from pathlib import Path

    outdir = Path(outdir)
    rows = table()
    (outdir / "oei.md").write_text(markdown(rows))
    (outdir / "oei.csv").write_text(csv_text(rows))
    figure(rows, outdir / "figures" / "sec_oei.png")
    return finding(rows)
