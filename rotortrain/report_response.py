"""The report's figures of issue 15 (``make reproduce``): a forced response and an order
tracking of ``xv15_config1`` by both back-ends, each with a finding computed from the data.
(The certified Campbell diagrams are ``report_figures._campbell``; one engine inoperative is
``rotortrain.oei``.)

Damping: the bundled models have no dampers, so both figures add modal damping (the
``modal_damping`` of ``backends.Backend.response``: zeta on every elastic mode of the
undamped model, by modal superposition in both back-ends); ZETA_RESPONSE for the receptance,
the lighter ZETA_ORDERS for the run-up, so that its peaks sit at the critical speeds.
"""
from __future__ import annotations

import numpy as np

import rotortrain
from rotortrain.backends import SOLVERS, get

MAIN, OVERLAY = SOLVERS
MODEL = "xv15_config1"
RPM = 565.0                                   # rev/min: the seed's operating speed
FREQUENCIES = np.linspace(0.5, 150.0, 1197)   # Hz: 0.125 Hz steps, every mode below 150 Hz
ZETA_RESPONSE = 0.02
ENGINE, INTERCONNECT = "E", "KCG1"            # the excited disk, the cross shaft measured
ORDER_EXCITE = "r1.lag:3"                     # 3/rev lag moment on rotor r1's blades
ORDER_MEASURE = ("KCG1", "KPG1")
ORDER_RPM = np.linspace(100.0, 600.0, 251)    # rev/min: 2 rpm steps
ZETA_ORDERS = 0.005


def _relative_gap(a, b) -> float:
    """Largest |a - b| / |a| over the points (complex arrays)."""
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-300)))


def forced_response(path) -> str:
    """The engine receptance (rad per N m) and the interconnect torque (N m per N m) of
    MODEL at RPM under a unit harmonic torque on the engine disk, FEM and TMM overlaid."""
    from rotortrain.response_plot import response_figure

    model = rotortrain.load(MODEL)
    res = [get(s).response(model, {ENGINE: 1.0}, [ENGINE, INTERCONNECT], FREQUENCIES,
                           rpm=RPM, modal_damping=ZETA_RESPONSE) for s in (MAIN, OVERLAY)]
    response_figure(res, path)
    gap = _relative_gap(res[0].values, res[1].values)
    torque = np.abs(res[0].values[:, 1])
    k = int(np.argmax(torque))
    modes = get(MAIN).modes(model, rpm=RPM)
    elastic = np.array([m.frequency_hz for m in modes.modes if not m.rigid_body])
    near = float(elastic[np.argmin(np.abs(elastic - FREQUENCIES[k]))])
    return (f"{MODEL} at {RPM:g} rpm, unit harmonic torque on the engine disk {ENGINE}, "
            f"modal damping {ZETA_RESPONSE:g} on every elastic mode, {len(FREQUENCIES)} "
            f"frequencies {FREQUENCIES[0]:g}-{FREQUENCIES[-1]:g} Hz: receptance of {ENGINE} "
            f"and interconnect torque {INTERCONNECT} per N m, {MAIN.upper()} lines (modal "
            f"superposition of the real modes of its matrices), {OVERLAY.upper()} dashed "
            f"(superposition of its own real modes, tmm.modes; no matrix): they agree to "
            f"{gap:.1e} relative at every "
            f"frequency; the interconnect carries at most {torque[k]:.3g} N m per N m, at "
            f"{FREQUENCIES[k]:.3f} Hz (the {MAIN.upper()} natural frequency {near:.3f} Hz)")


def order_figure(path) -> str:
    """Order tracking of MODEL over ORDER_RPM under a 3/rev lag moment on rotor r1, with the
    Campbell critical speeds of that order marked; the TMM run as dots."""
    from rotortrain.order_tracking import order_plot, order_tracking

    model = rotortrain.load(MODEL)
    res = [order_tracking(model, [ORDER_EXCITE], list(ORDER_MEASURE), ORDER_RPM, solver=s,
                          modal_damping=ZETA_ORDERS) for s in (MAIN, OVERLAY)]
    order_plot(res[0], path, overlay=res[1])
    gap = _relative_gap(res[0].values, res[1].values)
    crit = res[0].critical_speeds
    step = float(ORDER_RPM[1] - ORDER_RPM[0])
    peaks = []
    for m in ORDER_MEASURE:
        for p in res[0].peaks(m, prominence=0.3):
            c = min(crit, key=lambda c: abs(c.rpm - p))
            peaks.append((m, float(p), c, abs(c.rpm - p) / step))
    worst = max((d for *_, d in peaks), default=float("nan"))
    crit_gap = max((abs(a.rpm - b.rpm) for a, b in zip(crit, res[1].critical_speeds)),
                   default=float("nan"))
    same = len(crit) == len(res[1].critical_speeds)
    return (f"{MODEL}, 3/rev lag moment (1 N m per blade) on rotor r1 over "
            f"{ORDER_RPM[0]:g}-{ORDER_RPM[-1]:g} rpm ({len(ORDER_RPM)} speeds, each a "
            f"forced-response solve at 3 x rpm / 60 Hz, modal damping {ZETA_ORDERS:g}): "
            f"|{ORDER_MEASURE[0]}| and |{ORDER_MEASURE[1]}|, {MAIN.upper()} lines, "
            f"{OVERLAY.upper()} dots, agreeing to {gap:.1e} relative; dashed: the 3/rev "
            f"Campbell critical speeds "
            + ", ".join(f"{c.rpm:.1f} rpm (mode {c.mode})" for c in crit)
            + f" ({OVERLAY.upper()}: {'the same' if same else 'a different set'}, within "
            f"{crit_gap:.1e} rpm). Peaks (0.3 decade prominence): "
            + ", ".join(f"{m} at {p:g} rpm (mode {c.mode}, {abs(c.rpm - p):.2f} rpm away)"
                        for m, p, c, _ in peaks)
            + f": every peak within {worst:.2f} grid steps of a critical speed")
