"""Campbell diagrams: tracked frequencies over rotor speed with the n/rev excitation lines;
every crossing of a mode with an n/rev line is a critical speed, refined to 1e-9 rpm."""
from __future__ import annotations

import contextlib
import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

from rotortrain import backends
from rotortrain.common import RotortrainError
from rotortrain.common.blade import harmonic_hz
from rotortrain.common.limits import MAX_HARMONICS, check_size
from rotortrain.orders import OrderLine, order_lines, reference_label
from rotortrain.sweep import (SweepResult, _columns, check_workers, mac, plan_workers, process_pool,
                              sweep)


@dataclass
class Crossing:
    mode: int            # 1-based tracked mode
    name: str
    harmonic: float      # n of the n/rev line (an int); an order line: its per_rev
    rpm: float           # critical speed, rev/min
    frequency_hz: float  # = n rpm / 60
    line: OrderLine | None = None    # the --orders line crossed (None: an n/rev line)

    def to_dict(self):
        out = {"mode": self.mode, "name": self.name, "harmonic": self.harmonic,
               "rpm": self.rpm, "frequency_hz": self.frequency_hz}
        if self.line is not None:       # extra keys on order crossings only
            out.update(member=self.line.member, order=self.line.order,
                       speed_ratio=self.line.speed_ratio)
        return out


@dataclass
class CampbellResult:
    sweep: SweepResult
    harmonics: int
    crossings: list[Crossing] = field(default_factory=list)
    names: list[str] = field(default_factory=list)
    orders: list[OrderLine] = field(default_factory=list)   # the --orders lines
    operating_rpm: float | None = None                      # --operating
    reference: str = "rotor speed [rpm]"   # the rpm axis: orders.reference_label
    certificate: dict | None = None        # certify=True: rotortrain.campbell_certify
    approaches: list | None = None         # certify=True: the labelled close approaches

    def lines(self):
        """(per_rev, OrderLine or None) of every excitation line: 1..harmonics/rev, then
        the order lines; a crossing of any of them with a mode is a critical speed."""
        return ([(n, None) for n in range(1, self.harmonics + 1)]
                + [(o.per_rev, o) for o in self.orders])

    def operating(self):
        """{rpm, nearest critical speed, margin %} of the operating speed, or None."""
        if self.operating_rpm is None:
            return None
        op = self.operating_rpm
        near = min(self.crossings, key=lambda c: abs(c.rpm - op), default=None)
        return {"rpm": op, "nearest_critical_speed": near.to_dict() if near else None,
                "margin_percent": (100.0 * (near.rpm - op) / op if near and op > 0
                                   else None)}

    def to_dict(self, freq_unit=None):
        """The CLI JSON; freq_unit ('Hz', 'rpm', 'rad/s'; None: nothing added) adds
        'frequency_unit', each mode's 'frequency' list and each critical speed's
        'frequency' in it (every *_hz key stays Hz)."""
        out = self._dict()
        if freq_unit:
            from rotortrain.common.units import from_hz

            out["frequency_unit"] = freq_unit
            for m in out["modes"]:
                m["frequency"] = [from_hz(f, freq_unit) for f in m["frequency_hz"]]
            for c in out["critical_speeds"]:
                c["frequency"] = from_hz(c["frequency_hz"], freq_unit)
        return out

    def _dict(self):
        sw = self.sweep
        return {"model": sw.model, "solver": sw.solver, "rpm": sw.values.tolist(),
                "modes": [{"mode": k + 1, "name": self.names[k],
                           "frequency_hz": sw.frequencies_hz[:, k].tolist(),
                           "damping_ratio": sw.damping_ratio[:, k].tolist()}
                          for k in range(sw.eigenvalues.shape[1])],
                "harmonics": self.harmonics,
                "critical_speeds": [c.to_dict() for c in self.crossings],
                "notes": sw.notes,
                # keys added only when asked for (the plain diagram's JSON is unchanged)
                **({"orders": [o.to_dict() for o in self.orders]} if self.orders else {}),
                **({"operating": self.operating()} if self.operating_rpm is not None
                   else {}),
                **({"certificate": self.certificate} if self.certificate is not None
                   else {}),
                **({"approaches": self.approaches} if self.approaches is not None else {})}

    def table(self, freq_unit="Hz") -> str:
        """The critical speeds as a table (their frequency in ``freq_unit``: Hz, rpm or
        rad/s), the operating margin, the certificate and the approaches in words."""
        from rotortrain.common.units import from_hz

        u = from_hz(1.0, freq_unit)
        sw = self.sweep
        lines = [f"{sw.model}: Campbell diagram, solver {sw.solver}, {sw.values[0]:g}-"
                 f"{sw.values[-1]:g} rpm ({len(sw.values)} points), 1-{self.harmonics}/rev"
                 + "".join(f"; {o.label()}" for o in self.orders),
                 f"{'mode':>5}  {'name':40s} {'n/rev':>5} {'critical rpm':>14} "
                 f"{f'f [{freq_unit}]':>10}"
                 + ("  line" if self.orders else "")]
        for c in self.crossings:
            lines.append(f"{c.mode:5d}  {c.name:40s} {c.harmonic:5.4g} {c.rpm:14.6f} "
                         f"{u * c.frequency_hz:10.4f}"
                         + (f"  {c.line.member} {c.line.order:g}x" if c.line else
                            ("  n/rev" if self.orders else "")))
        if not self.crossings:
            lines.append("no crossing of an elastic mode with a 1..n/rev line in this range")
        op = self.operating()
        if op is not None:
            near = op["nearest_critical_speed"]
            lines.append(f"operating speed {op['rpm']:g} rpm: " + (
                f"nearest critical speed {near['rpm']:.6g} rpm (mode {near['mode']}, "
                f"{near['harmonic']:.4g}/rev), {abs(op['margin_percent']):.3g} % "
                f"{'above' if op['margin_percent'] > 0 else 'below'}"
                if near and op["margin_percent"] is not None else
                f"nearest critical speed {near['rpm']:.6g} rpm" if near else
                "no critical speed in the swept range"))
        if self.certificate is not None:
            from rotortrain.campbell_certify import approach_lines, certificate_lines

            lines += certificate_lines(self.certificate)
            if self.approaches is not None:       # None: the fast path (stated above)
                lines += approach_lines(self.approaches) or [
                    "no close approach of two tracked branches"]
        lines += [f"note: {n}" for n in sw.notes]
        return "\n".join(lines)


def _mode_names(model, sw, solver_modes_at_start):
    from rotortrain.symmetry import classify

    names = []
    for k in range(sw.eigenvalues.shape[1]):
        kind = classify(model, dict(zip(sw.coordinates, sw.shapes[0, k])))
        label = f"mode {k + 1} ({sw.frequencies_hz[0, k]:.3f} Hz at {sw.values[0]:g} rpm)"
        names.append(label if kind is None else f"{label}, {kind}")
    return names


def campbell(model, rpm_values, solver=backends.DEFAULT, harmonics=6, count=None, blades=None,
             rotor=None, refine=True, progress=False, workers=1, executor=None, fast=False,
             orders=None, operating=None, certify=False, top_hz=None,
             **solver_options) -> CampbellResult:
    """Sweep the rotor speed, track the modes, list and refine the n/rev crossings.

    solver: a name of ``rotortrain.backends.SOLVERS``; solver_options: the back-end's own
    options, passed to its modes (e.g. elements=24 for flexible FEM blades, steps= for the
    TMM; one it does not use is an error); rpm_values in rev/min;
    progress: print the sweep's progress on stderr; workers / executor: solve the grid
    points and refine the crossings in parallel (one pool of ``workers`` processes for both,
    or the given concurrent.futures.Executor; see ``rotortrain.sweep.sweep``). The result
    is the same with or without them.
    fast: flexible blades only, the frequencies-only paths of
    :func:`rotortrain.campbell_fast.campbell_flexible` (no shapes: modes in sorted order,
    near-crossings noted; same critical speeds; count defaults to 10).
    Bounds (``rotortrain.common.limits``): harmonics 0..MAX_HARMONICS; the grid as for
    ``sweep``; workers clamped to the usable CPUs and the grid points (``plan_workers``).
    orders: excitation orders of any member, {member: [orders]} or ['MEMBER:o1,o2', ...]
    (a rotor id or a disk id; lines f = order x member speed, the member's speed from the
    gear ratios relative to what rpm is the speed of: ``rotortrain.orders``); their crossings
    are critical speeds too (``Crossing.line`` set). operating: an operating speed, rev/min,
    inside the grid (a marked line in the plot; the nearest critical speed and its margin in
    the table and JSON).
    certify: the certified diagram (``rotortrain.campbell_certify``): at every speed the
    modes listed below ``top_hz`` (Hz; default: the lowest over the speeds of the highest
    tracked frequency) against an independent count (TMM: Sturm / Wittrick-Williams; FEM:
    the inertia of K - w^2 M), and every close approach of two tracked branches labelled
    crossing or veering (MAC and df/drpm); ``result.certificate`` / ``result.approaches``,
    the JSON keys "certificate" and "approaches" (only then; the CLI certifies by default,
    ``--no-certify`` skips it). With fast=True the count is made the same way (flexible
    blades, the back-end's own count on the fast path's discretisation) but the approaches
    cannot be labelled (no shapes for the MAC): ``result.approaches`` stays None and the
    certificate states why under "approaches"."""
    harmonics = check_size("harmonics", harmonics, MAX_HARMONICS, "--harmonics", low=0)
    lines = order_lines(model, orders)
    check_operating(operating, rpm_values)
    if top_hz is not None and not certify:
        raise RotortrainError("top_hz is the certificate's top frequency: give certify=True")
    if fast:
        if blades != "flexible":
            raise RotortrainError("fast=True (--fast) is the flexible-blade speed sweep: give "
                                  "blades='flexible' (--blades flexible)")
        if workers != 1 or executor is not None:
            raise RotortrainError("fast=True runs its own parallel kernel: give no workers / "
                                  "executor")
        from rotortrain.campbell_fast import campbell_flexible

        backends.get(solver).check("flexible", solver_options)
        result = campbell_flexible(model, rpm_values, solver=solver, harmonics=harmonics,
                                   count=10 if count is None else count, rotor=rotor,
                                   refine=refine, orders=lines, operating=operating,
                                   **solver_options)
        if certify:
            from rotortrain.campbell_certify import FAST_APPROACHES, certificate

            options = {k: v for k, v in solver_options.items() if k != "threads"}
            result.certificate = certificate(model, result.sweep, solver, top_hz, rotor=rotor,
                                             blades="flexible", **options)
            result.certificate["approaches"] = FAST_APPROACHES
        return result
    workers = check_workers(workers)
    if workers > 1 and executor is not None:
        raise RotortrainError("give workers or executor, not both")
    with contextlib.ExitStack() as stack:
        if workers > 1:
            executor = stack.enter_context(process_pool(plan_workers(workers,
                                                                     len(rpm_values))))
        sw = sweep(model, rpm_values, "rpm", solver, count=count, rotor=rotor, blades=blades,
                   progress=progress, executor=executor, **solver_options)
        result = CampbellResult(sweep=sw, harmonics=int(harmonics), orders=lines,
                                operating_rpm=operating, reference=reference_label(model))
        result.names = _mode_names(model, sw, None)
        options = dict(solver_options)
        if rotor is not None:
            options["rotor"] = rotor
        if blades not in (None, "rigid"):
            options["blades"] = blades
        rpm = sw.values
        found, tasks = [], []
        clean = dataclasses.replace(model) if executor is not None else model
        # a serial sweep of every mode solved the bracket ends as _refine would: their
        # values are taken from it (the same solves in this process, the same numbers)
        reuse = executor is None and count is None
        for k in range(sw.eigenvalues.shape[1]):
            if sw.rigid[k]:
                continue
            f = sw.frequencies_hz[:, k]
            for n, line in result.lines():
                g = f - harmonic_hz(rpm, n)
                for i in np.flatnonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0):
                    found.append((k, n, line))
                    if refine:
                        known = _known_ends(sw, i, k, n) if reuse else {}
                        tasks.append((solver, clean, options, sw.shapes[i, k][:, None],
                                      sw.coordinates, float(rpm[i]), float(rpm[i + 1]), n,
                                      known))
                    else:
                        tasks.append(rpm[i] - g[i] * (rpm[i + 1] - rpm[i]) / (g[i + 1] - g[i]))
        if not refine:
            crits = tasks
        elif executor is None:
            crits = [_refine(t) for t in tasks]
        else:
            crits = list(executor.map(_refine, tasks))
    for (k, n, line), crit in zip(found, crits):
        result.crossings.append(Crossing(mode=k + 1, name=result.names[k], harmonic=n,
                                         rpm=float(crit),
                                         frequency_hz=float(harmonic_hz(crit, n)), line=line))
    result.crossings.sort(key=lambda c: c.rpm)
    if certify:
        from rotortrain.campbell_certify import approaches, certificate

        result.certificate = certificate(model, sw, solver, top_hz, rotor=rotor, blades=blades,
                                         **solver_options)
        result.approaches = approaches(sw)
    return result


def check_operating(operating, rpm_values):
    """An operating speed (rev/min) must be a finite number inside the swept range."""
    if operating is None:
        return
    lo, hi = float(np.min(rpm_values)), float(np.max(rpm_values))
    try:
        op = float(operating)
    except (TypeError, ValueError):
        op = math.nan
    if not (math.isfinite(op) and lo <= op <= hi):
        raise RotortrainError(f"--operating {operating!r}: the operating speed must be a "
                              f"finite rpm inside the swept range {lo:g}-{hi:g} rpm")
def _known_ends(sw, i, k, n):
    """{rpm: g(rpm)} of :func:`_refine` at the bracket ends rpm_i, rpm_i+1 of tracked mode
    k, from a serial sweep that solved every mode there (its shapes are the solves' own):
    the mode of best MAC with the reference sw.shapes[i, k] and its frequency, where that
    best MAC is unique (else the end is solved again)."""
    known = {}
    reference = sw.shapes[i, k][:, None]
    for j in (i, i + 1):
        m = mac(reference, sw.shapes[j].T)[0]
        best = int(np.argmax(m))
        if np.count_nonzero(m == m[best]) == 1:
            r = float(sw.values[j])
            known[r] = sw.frequencies_hz[j, best] - harmonic_hz(r, n)
    return known


def _refine(task):
    """Brent on f_k(rpm) - n rpm / 60 in [lo, hi]; f_k is the mode of best MAC with the
    tracked shape ``reference`` at the bracket's left end (module level: executors run it).
    MAC on the result's shape array (no per-mode objects). ``known``: values of g already
    computed by the sweep (the bracket ends), not solved again."""
    solver, model, options, reference, coords, lo, hi, n, known = task
    solve = backends.get(solver).modes

    def g(r):
        if r in known:
            return known[r]
        res = solve(model, rpm=float(r), **options)
        x = _columns(res.shapes, res.coordinates, coords).T
        j = int(np.argmax(mac(reference, x)[0]))
        return res.frequencies_hz[j] - harmonic_hz(r, n)

    return scipy.optimize.brentq(g, lo, hi, xtol=1e-10, rtol=4 * np.finfo(float).eps,
                                 maxiter=200)


def campbell_plot(result: CampbellResult, path, overlay: CampbellResult | None = None,
                  fmax=None):
    """The diagram (``rotortrain.plots.campbell_plot``: plot code lives in plots.py)."""
    from rotortrain.plots import campbell_plot as draw

    return draw(result, path, overlay=overlay, fmax=fmax)
