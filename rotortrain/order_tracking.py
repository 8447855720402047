"""Order tracking over speed (issue 15 item 2): a harmonic excitation at a fixed multiple
(order) of a member's speed, solved at every speed of a grid with the back-end's forced
response, and the Campbell critical speeds of that order.

Conventions (``rotortrain.orders``): ``ORDER`` counts multiples of the excited member's OWN
speed: a rotor's (``ROTOR.lag``, ``ROTOR.bladeK``: the rotor speed) or a disk's (its speed
from the gear ratios). The grid's rpm is the speed of what the Campbell diagram's rpm is
(``orders.reference``: every rotor, or the first disk of a model without rotors), so the
excitation frequency at grid speed rpm is ``order x speed_ratio x rpm / 60`` Hz
(``OrderLine.per_rev`` x rpm / 60). At every speed the model is solved at that rpm (rotor
stiffening, the multiblade coordinates' speed terms) and that single frequency, by
``rotortrain.backends.get(solver).response``; the critical speeds are the crossings of that
order's line with the modes, from ``rotortrain.campbell.campbell`` on the same grid (refined
to 1e-9 rpm). Several excitations must share one frequency at every speed (the same
order x speed ratio): they add as complex amplitudes; excitations of different frequencies
are not one steady state and are refused (run them apart). Amplitudes: N m (complex: phase).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rotortrain import backends
from rotortrain.common import RotortrainError
from rotortrain.common.blade import harmonic_hz
from rotortrain.common.response import FrequencyResponse, check_frequencies, loads, probes
from rotortrain.orders import OrderLine, reference_label, speed_ratio

MAX_SPEEDS = 10_000        # speeds of one order-tracking grid (each is one forced-response solve)


@dataclass(frozen=True)
class OrderExcitation:
    """One order excitation: ``target`` (a disk id, ROTOR.lag or ROTOR.bladeK), ``order``
    (multiples of ``member``'s own speed, > 0), ``amplitude`` (N m, complex), ``line`` (the
    Campbell order line of that member and order)."""

    target: str
    order: float
    amplitude: complex
    line: OrderLine

    @property
    def per_rev(self) -> float:
        """Multiples of the grid's speed: the excitation is at per_rev x rpm / 60 Hz."""
        return self.line.per_rev

    def to_dict(self):
        a = complex(self.amplitude)
        return {"order": self.order, "member": self.line.member,
                "speed_ratio": self.line.speed_ratio, "per_rev": self.per_rev,
                "amplitude": a.real if a.imag == 0.0 else [a.real, a.imag]}


def parse_order_excite(text: str) -> tuple[str, float, float]:
    """``ID:ORDER[=AMPLITUDE]`` (the CLI's --excite of ``orders``) -> (ID, order, N m)."""
    head, sep, amp = text.partition("=")
    target, colon, order = head.rpartition(":")
    target = target.strip()
    if not colon or not target:
        raise RotortrainError(f"--excite {text!r}: give ID:ORDER[=AMPLITUDE] (a disk id, "
                              "ROTOR.lag or ROTOR.bladeK; ORDER multiples of that member's own "
                              "speed; amplitude N m, default 1)")
    try:
        value = float(order)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise RotortrainError(f"--excite {text!r}: the order {order.strip()!r} must be a "
                              "finite number > 0")
    amplitude = 1.0
    if sep:
        try:
            amplitude = float(amp)
        except ValueError:
            raise RotortrainError(f"--excite {text!r}: the amplitude {amp!r} is not a number "
                                  "(N m)") from None
    return target, value, amplitude


def order_excitations(model, excite) -> tuple[OrderExcitation, ...]:
    """The excitations: a list of 'ID:ORDER[=AMPLITUDE]' strings or (ID, ORDER[, AMPLITUDE])
    tuples, or {ID: ORDER} / {ID: (ORDER, AMPLITUDE)}. Ids are checked as
    ``common.response.loads`` checks them; all must have one frequency (per_rev)."""
    if isinstance(excite, str):
        excite = [excite]
    if excite and not isinstance(excite, dict) and \
            all(isinstance(e, OrderExcitation) for e in excite):
        return tuple(excite)
    if isinstance(excite, dict):
        excite = [(k, *(v if isinstance(v, (tuple, list)) else (v,)))
                  for k, v in excite.items()]
    items = []
    for item in excite or ():
        if isinstance(item, str):
            items.append(parse_order_excite(item))
        else:
            item = tuple(item)
            if len(item) not in (2, 3):
                raise RotortrainError(f"order excitation {item!r}: give (ID, ORDER) or (ID, "
                                      "ORDER, AMPLITUDE)")
            target, order = item[0], item[1]
            if isinstance(order, bool) or not isinstance(order, (int, float, np.number)) \
                    or not (math.isfinite(order) and order > 0):
                raise RotortrainError(f"order excitation {target!r}: the order must be a "
                                      f"finite number > 0 (got {order!r})")
            items.append((target, float(order), item[2] if len(item) == 3 else 1.0))
    if not items:
        raise RotortrainError("no excitation: give at least one ID:ORDER (a disk id, ROTOR.lag "
                              "or ROTOR.bladeK)")
    parsed = loads(model, [(t, a) for t, _, a in items])      # ids, amplitudes, repeats
    out = []
    for ld, (_, order, _) in zip(parsed, items):
        line = OrderLine(ld.element, order, speed_ratio(model, ld.element))
        out.append(OrderExcitation(ld.target, order, ld.amplitude, line))
    first = out[0]
    for e in out[1:]:
        if not math.isclose(e.per_rev, first.per_rev, rel_tol=1e-12):
            raise RotortrainError(
                f"excitations {first.target}:{first.order:g} ({first.per_rev:.6g}/rev) and "
                f"{e.target}:{e.order:g} ({e.per_rev:.6g}/rev) are at different frequencies: "
                "one order tracking solves one frequency per speed (run them apart; the "
                "responses of different frequencies do not add into one amplitude)")
    return tuple(out)


def check_speeds(model, rpm_values, per_rev) -> np.ndarray:
    """The grid (rev/min): 1 ... MAX_SPEEDS speeds whose excitation frequencies
    per_rev x rpm / 60 pass ``common.response.check_frequencies`` (finite, >= 0, strictly
    increasing; 0 Hz, i.e. 0 rpm, refused on a free model)."""
    rpm = np.asarray(rpm_values, dtype=float).reshape(-1)
    if rpm.size > MAX_SPEEDS:
        raise RotortrainError(f"{rpm.size} speeds are above the limit of {MAX_SPEEDS} (each "
                              "is one forced-response solve)")
    try:
        check_frequencies(model, harmonic_hz(rpm, per_rev))
    except RotortrainError as exc:
        raise RotortrainError(f"speeds (rpm; the excitation at {per_rev:g} x rpm / 60 Hz): "
                              f"{exc}") from None
    return rpm


@dataclass
class OrderTrackingResult:
    """Steady-state amplitudes over speed. rpm [n] (rev/min), frequency_hz [n] (the
    excitation's, Hz), values [n, m] complex (rad, N m), measured / quantities / units [m],
    resonant [n] (an undamped model at a natural frequency: NaN values), critical_speeds:
    ``rotortrain.campbell.Crossing`` of the excitation's order line."""

    model: str
    solver: str
    excitation: tuple
    rpm: np.ndarray
    frequency_hz: np.ndarray
    values: np.ndarray
    measured: tuple
    quantities: tuple
    units: tuple
    resonant: np.ndarray
    critical_speeds: list = field(default_factory=list)
    diagnostics: dict = field(default_factory=dict)
    reference: str = "rotor speed [rpm]"    # what rpm is the speed of (orders.reference_label)

    def __getitem__(self, measured_id) -> np.ndarray:
        try:
            return self.values[:, self.measured.index(measured_id)]
        except ValueError:
            raise KeyError(measured_id) from None

    def peaks(self, measured_id, prominence=1.0) -> np.ndarray:
        """Speeds (rpm) of the resonance peaks of ``measured_id``: the interior local maxima
        of log10 |amplitude| that stand at least ``prominence`` decades above their
        surroundings (``scipy.signal.find_peaks``; default 1: a factor 10)."""
        import scipy.signal

        with np.errstate(divide="ignore"):
            a = np.log10(np.abs(self[measured_id]))
        a = np.where(np.isnan(a), np.inf, a)          # a resonance (no damping): a peak
        a = np.where(np.isneginf(a), -400.0, a)
        a = np.where(np.isinf(a), 400.0, a)
        return self.rpm[scipy.signal.find_peaks(a, prominence=prominence)[0]]

    def to_dict(self) -> dict:
        """The JSON of ``rotortrain orders --json``: "response" as in the response JSON
        (values [re, im], null at a resonance)."""
        response = self._as_response().to_dict()["response"]
        diag = dict(self.diagnostics)
        if np.any(self.resonant):
            diag["resonance_rpm"] = [float(x) for x in self.rpm[self.resonant]]
            diag["resonance"] = ("resonance (no damping): no steady state at "
                                 f"{int(np.sum(self.resonant))} speed(s) of the grid; their "
                                 "values are null")
        return {"model": self.model, "solver": self.solver,
                "rpm": [float(x) for x in self.rpm],
                "frequency_hz": [float(x) for x in self.frequency_hz],
                "excitation": {e.target: e.to_dict() for e in self.excitation},
                "response": response,
                "critical_speeds": [c.to_dict() for c in self.critical_speeds],
                "diagnostics": diag}

    def _as_response(self) -> FrequencyResponse:
        """The amplitudes as one FrequencyResponse over the excitation frequencies (its JSON
        and CSV layout; rpm is per row here)."""
        return FrequencyResponse(model=self.model, solver=self.solver, rpm=0.0, excitation={},
                                 frequency_hz=self.frequency_hz, values=self.values,
                                 measured=self.measured, quantities=self.quantities,
                                 units=self.units, resonant=self.resonant)

    def to_csv(self, path=None) -> str:
        """CSV: rpm, then the response CSV's columns (frequency_hz, per measured id re, im,
        abs, phase in degrees)."""
        lines = self._as_response().to_csv().splitlines()
        text = "".join(f"{r},{line}\n" for r, line in
                       zip(["rpm"] + [repr(float(x)) for x in self.rpm], lines))
        if path is not None:
            with open(path, "w", encoding="utf-8") as fh:
                fh.write(text)
        return text

    def table(self) -> str:
        """Text: the excitation, the peak amplitude of each measured quantity and its speed,
        the critical speeds of the order."""
        exc = ", ".join(f"{e.target} {e.order:g}x ({e.per_rev:.4g}/rev, "
                        f"{_amp_text(e.amplitude)} N m)" for e in self.excitation)
        lines = [f"{self.model}: order tracking, solver {self.solver}, {self.rpm[0]:g}-"
                 f"{self.rpm[-1]:g} rpm ({len(self.rpm)} speeds); excitation {exc}",
                 f"{'measured':24s} {'unit':5s} {'peak |amplitude|':>17s} {'at rpm':>10s} "
                 f"{'f [Hz]':>10s}"]
        for j, (m, u) in enumerate(zip(self.measured, self.units)):
            a = np.abs(self.values[:, j])
            if np.all(np.isnan(a)):
                lines.append(f"{m:24s} {u:5s} {'(resonant)':>17s}")
                continue
            i = int(np.nanargmax(a))
            lines.append(f"{m:24s} {u:5s} {a[i]:17.6g} {self.rpm[i]:10.4f} "
                         f"{self.frequency_hz[i]:10.4f}")
        if self.critical_speeds:
            lines.append("critical speeds of this order (Campbell): " + ", ".join(
                f"{c.rpm:.4f} rpm (mode {c.mode}, {c.frequency_hz:.4f} Hz)"
                for c in self.critical_speeds))
        else:
            lines.append("no critical speed of this order in the grid")
        if np.any(self.resonant):
            lines.append(f"resonance (no damping) at {int(np.sum(self.resonant))} speed(s): "
                         "values null")
        return "\n".join(lines)


def _amp_text(a) -> str:
    a = complex(a)
    return f"{a.real:g}" if a.imag == 0.0 else f"{a:g}"


def _solve_speeds(task):
    """Values [n, m] and resonance flags [n] at the speeds of one chunk (module level: the
    process pool runs it)."""
    solver, model, amp, ids, rpm, f, rotor, blades, modal_damping, options = task
    backend = backends.get(solver)
    values = np.zeros((len(rpm), len(ids)), complex)
    resonant = np.zeros(len(rpm), bool)
    diag = {}
    for i, (r, fi) in enumerate(zip(rpm, f)):
        fr = backend.response(model, amp, ids, [float(fi)], rpm=float(r), rotor=rotor,
                              blades=blades, modal_damping=modal_damping, **options)
        values[i] = fr.values[0]
        resonant[i] = bool(fr.resonant[0])
        if i == 0:
            diag = {k: v for k, v in fr.diagnostics.items()
                    if k not in ("resonance", "resonance_hz")}
    return values, resonant, diag


def order_tracking(model, excite, measure, rpm_values, solver=backends.DEFAULT, rotor=None,
                   blades="rigid", modal_damping=None, critical_speeds=True, workers=1,
                   **options) -> OrderTrackingResult:
    """Order tracking of ``model`` over the speeds ``rpm_values`` (rev/min; see the module
    docstring). excite: order excitations (``order_excitations``); measure: disk / shaft /
    elastic mesh ids (``common.response.probes``); solver, rotor, blades, modal_damping and
    options (fem: method, elements, shaft_elements; tmm: steps) as for
    ``backends.Backend.response``; critical_speeds: also run the Campbell diagram of the
    order on the grid (at least 2 speeds) for its critical speeds. workers: solve the speeds
    (and the Campbell run) in this many processes (``rotortrain.pool.process_pool``, clamped
    to the usable CPUs and the speeds; the result is the same)."""
    backend = backends.get(solver)
    backend.check("response", options, blades)
    exc = order_excitations(model, excite)
    probes_ = probes(model, measure)
    rpm = check_speeds(model, rpm_values, exc[0].per_rev)
    f = harmonic_hz(rpm, exc[0].per_rev)
    amp = {e.target: e.amplitude for e in exc}
    ids = [p.id for p in probes_]
    from rotortrain.sweep import check_workers, plan_workers

    workers = plan_workers(check_workers(workers), len(rpm))
    if workers == 1:
        values, resonant, diag = _solve_speeds((backend.name, model, amp, ids, rpm, f, rotor,
                                                blades, modal_damping, options))
    else:
        import dataclasses

        from rotortrain.pool import process_pool

        clean = dataclasses.replace(model)          # without private caches
        parts = np.array_split(np.arange(len(rpm)), 4 * workers)
        tasks = [(backend.name, clean, amp, ids, rpm[p], f[p], rotor, blades, modal_damping,
                  options) for p in parts if len(p)]
        with process_pool(workers) as pool:
            out = list(pool.map(_solve_speeds, tasks))
            crit = _critical(model, rpm, backend, exc, rotor, blades, options, pool,
                             critical_speeds)
        values = np.concatenate([o[0] for o in out])
        resonant = np.concatenate([o[1] for o in out])
        diag = out[0][2]
    if workers == 1:
        crit = _critical(model, rpm, backend, exc, rotor, blades, options, None,
                         critical_speeds)
    if critical_speeds and len(rpm) >= 2:
        diag["critical_speeds_from"] = (f"campbell on the same grid ({backend.name}; the "
                                        "modes' frequencies Im s / 2 pi, without modal "
                                        "damping; crossings refined to 1e-9 rpm)")
    diag["workers"] = workers
    return OrderTrackingResult(model=model.name, solver=backend.name, excitation=exc,
                               rpm=rpm, frequency_hz=f, values=values,
                               measured=tuple(ids), quantities=tuple(p.quantity
                                                                     for p in probes_),
                               units=tuple(p.unit for p in probes_), resonant=resonant,
                               critical_speeds=crit, diagnostics=diag,
                               reference=reference_label(model))


def _critical(model, rpm, backend, exc, rotor, blades, options, executor, wanted):
    """The critical speeds of the excitation's order line (campbell on the same grid)."""
    if not wanted or len(rpm) < 2:
        return []
    from rotortrain.campbell import campbell

    modes_options = {k: v for k, v in options.items() if v is not None}
    return campbell(model, rpm, solver=backend.name, harmonics=0, rotor=rotor, blades=blades,
                    orders=[exc[0].line], executor=executor, **modes_options).crossings


def order_plot(result: OrderTrackingResult, path, overlay: OrderTrackingResult = None):
    """|amplitude| (log) vs rpm, one panel per unit (angles rad, torques N m), the critical
    speeds of the order as vertical dashed lines labelled with their mode; ``overlay``: the
    same run by the other back-end, drawn as dots over the lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rotortrain.plots import finish

    units = list(dict.fromkeys(result.units))
    fig, axes = plt.subplots(len(units), 1, figsize=(10, 3.2 * len(units) + 0.8),
                             sharex=True, squeeze=False)
    for ax, unit in zip(axes[:, 0], units):
        for j, (m, u) in enumerate(zip(result.measured, result.units)):
            if u == unit:
                line = ax.semilogy(result.rpm, np.abs(result.values[:, j]), lw=1.4,
                                   label=f"{m} ({result.solver})" if overlay else m)[0]
                if overlay is not None:
                    k = overlay.measured.index(m)
                    ax.semilogy(overlay.rpm[::3], np.abs(overlay.values[::3, k]), ".",
                                ms=3, color=line.get_color(), label=f"{m} ({overlay.solver})")
        for c in result.critical_speeds:
            ax.axvline(c.rpm, color="tab:red", ls="--", lw=0.8, alpha=0.7)
            ax.annotate(f"mode {c.mode}", (c.rpm, 1.0), xycoords=("data", "axes fraction"),
                        xytext=(2, -10), textcoords="offset points", fontsize=7,
                        color="tab:red", rotation=90, va="top")
        ax.set_ylabel(f"|amplitude| [{unit}]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper left")
    exc = ", ".join(f"{e.target} {e.order:g}x" for e in result.excitation)
    solvers = result.solver.upper() + (f", {overlay.solver.upper()} dots" if overlay else "")
    axes[0, 0].set_title(f"{result.model}: order tracking ({solvers}), "
                         f"excitation {exc}; dashed: Campbell critical speeds of the order",
                         fontsize=9)
    axes[-1, 0].set_xlabel(result.reference)
    return finish(fig, path)
