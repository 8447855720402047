"""Transients: torque histories, the time grid, the exact march over a piecewise-linear input
and the one result type of both back-ends (issue 15 item 3; a public contract: extend, never
rename).

Conventions (SI; both back-ends):

- A torque history u(t) (N m) acts on a disk, or as a lag couple on a rotor's blades
  (``ROTOR.lag``, ``ROTOR.bladeK``): the same ids and conventions as the harmonic excitation
  (``common.response.loads``). Histories are PIECEWISE LINEAR in time (``History``): a step
  ``VALUE@T0`` (0 before T0, VALUE from T0 on), a ramp (0 to VALUE linearly over [T0, T0 +
  DURATION]), or samples (times, values) joined by straight lines (first-order hold; held
  constant before the first and after the last sample). Both back-ends integrate such an input
  EXACTLY between its knots; a callable of t is sampled on the output grid and joined by
  straight lines (first-order hold: exact only when the callable is itself linear between grid
  points; diagnostics say so).
- The system starts at t = 0 from rest (every angle and speed zero) or, with ``steady``
  torques, in the steady operating state under those constant torques (applied since t = -inf):
  the polynomial part Res_{s=0} H(s) e^{st} / s of every measured quantity (H its transfer
  function): constant where the model is grounded or where dampers to ground absorb the power
  (a free model then turns at a constant speed: angles grow linearly), uniform acceleration of
  a free model without such dampers (angles grow as t^2). The histories (``torque``) add to
  the steady torques (linear superposition: to cut an engine running at T, step it by -T).
- Measured: a disk's angle (rad) and, on request, its speed (rad/s, id ``DISK.speed``); a
  shaft's torque k (X2 - X1) + c (V2 - V1) and an elastic mesh's K (X2 / ratio - X1) +
  c (V2 / ratio - V1), N m, with the order of ``between`` as in ``modes``.
- Resolution: the output grid must sample the highest mode asked for (every mode, or those up
  to ``fmax`` Hz) at least MIN_POINTS_PER_PERIOD times per period; a coarser grid is refused
  naming the mode and the step that would do. (The march itself is exact at any step.)
"""
from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field

import numpy as np

from .errors import RotortrainError
from .response import loads as parse_loads, parse_grid, probes as parse_probes

MAX_TIMES = 200_000            # output points of one transient
MAX_STEP_SIZES = 200           # distinct step sizes of one march (one propagator each)
MIN_POINTS_PER_PERIOD = 4      # samples per period of the highest mode asked for
LAURENT_POINTS = 64            # trapezoidal points of the contour around s = 0


@dataclass(frozen=True)
class History:
    """A piecewise-linear torque history (N m): at the knots ``t`` (s, increasing) the values
    just before (``left``) and just after (``right``); linear between knots, constant
    ``left[0]`` before the first knot and ``right[-1]`` after the last."""

    t: tuple
    left: tuple
    right: tuple

    @classmethod
    def step(cls, value, t0=0.0):
        """0 before t0 (s), ``value`` (N m) from t0 on."""
        return cls((float(t0),), (0.0,), (float(value),))

    @classmethod
    def ramp(cls, value, t0, duration):
        """0 before t0, linear to ``value`` at t0 + duration (s), held after."""
        if not duration > 0.0:
            return cls.step(value, t0)
        return cls((float(t0), float(t0) + float(duration)), (0.0, float(value)),
                   (0.0, float(value)))

    @classmethod
    def sampled(cls, times, values):
        """Samples joined by straight lines (first-order hold)."""
        t = np.asarray(times, dtype=float).reshape(-1)
        v = np.asarray(values, dtype=float).reshape(-1)
        if t.size == 0 or t.size != v.size:
            raise RotortrainError(f"a sampled torque history needs as many times as values "
                                  f"(got {t.size} and {v.size})")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise RotortrainError("a sampled torque history must be finite")
        if np.any(np.diff(t) <= 0.0):
            raise RotortrainError("the times of a sampled torque history must increase")
        return cls(tuple(t), tuple(v), tuple(v))

    def __add__(self, other):
        knots = sorted(set(self.t) | set(other.t))
        return History(tuple(knots), tuple(self(k, -1) + other(k, -1) for k in knots),
                       tuple(self(k, +1) + other(k, +1) for k in knots))

    def __call__(self, t, side=+1) -> float:
        """The value at time t (s): just after (side +1) or just before (-1) a knot."""
        ts = self.t
        if t < ts[0] or (t == ts[0] and side < 0):
            return self.left[0]
        if t > ts[-1] or (t == ts[-1] and side > 0):
            return self.right[-1]
        k = int(np.searchsorted(ts, t, side="right")) - 1    # ts[k] <= t < ts[k+1]
        if ts[k] == t:
            return self.right[k] if side > 0 else self.left[k]
        a, b = ts[k], ts[k + 1]
        return self.right[k] + (self.left[k + 1] - self.right[k]) * (t - a) / (b - a)

    @property
    def final(self) -> float:
        """The value after the last knot (N m)."""
        return self.right[-1]


def parse_torque(text: str) -> tuple[str, History]:
    """``ID=VALUE[@T0[/DURATION]]`` (the CLI's --torque) -> (ID, History): a step of VALUE N m
    at T0 s (default 0), or a ramp to VALUE over DURATION s from T0."""
    target, sep, rest = text.partition("=")
    target = target.strip()
    usage = ("give ID=VALUE[@T0[/DURATION]] (a step of VALUE N m at T0 s, default 0, or a "
             "linear ramp to VALUE over DURATION s)")
    if not target or not sep:
        raise RotortrainError(f"--torque {text!r}: {usage}")
    value, at, when = rest.partition("@")
    t0, slash, dur = when.partition("/")
    try:
        v = float(value)
        t0 = float(t0) if at else 0.0
        d = float(dur) if slash else 0.0
    except ValueError:
        raise RotortrainError(f"--torque {text!r}: {usage}") from None
    if not all(math.isfinite(x) for x in (v, t0, d)) or t0 < 0.0 or d < 0.0:
        raise RotortrainError(f"--torque {text!r}: VALUE, T0 and DURATION must be finite, "
                              "T0 >= 0 s and DURATION >= 0 s")
    return target, History.ramp(v, t0, d) if d > 0.0 else History.step(v, t0)


def parse_steady(texts) -> dict:
    """``ID=TORQUE,ID=TORQUE`` (the CLI's --steady, repeatable) -> {ID: N m}."""
    out = {}
    for text in texts or ():
        for item in text.split(","):
            target, sep, value = item.partition("=")
            target = target.strip()
            try:
                v = float(value)
            except ValueError:
                v = None
            if not target or not sep or v is None or not math.isfinite(v):
                raise RotortrainError(f"--steady {item!r}: give ID=TORQUE (N m, a number)")
            if target in out:
                raise RotortrainError(f"--steady {target!r} is given twice")
            out[target] = v
    return out


def parse_time(text: str) -> np.ndarray:
    """``0:T:N`` -> N equally spaced times from 0 to T s (ends included)."""
    grid = parse_grid(text, name="--time", unit="s")
    return check_times(grid)


def check_times(time_s) -> np.ndarray:
    """The output grid as a float array, s: 2 ... MAX_TIMES finite values >= 0, strictly
    increasing (the march starts at 0)."""
    t = np.asarray(time_s, dtype=float).reshape(-1)
    if t.size < 2:
        raise RotortrainError("the time grid needs at least 2 points (0:T:N, N >= 2)")
    if t.size > MAX_TIMES:
        raise RotortrainError(f"{t.size} time points are above the limit of {MAX_TIMES}")
    if not np.all(np.isfinite(t)) or t[0] < 0.0:
        raise RotortrainError("times must be finite and >= 0 s")
    if np.any(np.diff(t) <= 0.0):
        raise RotortrainError("times must be strictly increasing (an empty or reversed grid)")
    return t


def _as_history(target, value, time_s, notes):
    if isinstance(value, History):
        return value
    if callable(value):
        v = np.array([float(value(t)) for t in time_s])
        if not np.all(np.isfinite(v)):
            raise RotortrainError(f"torque {target!r}: the callable returned a non-finite value")
        notes.append(f"{target}: callable sampled on the output grid, first-order hold")
        return History.sampled(time_s, v)
    if isinstance(value, (int, float, np.number)) and not isinstance(value, bool):
        if not math.isfinite(float(value)):
            raise RotortrainError(f"torque {target!r}: the value must be finite")
        return History.step(float(value), 0.0)
    if isinstance(value, tuple) and len(value) == 2:
        return History.sampled(*value)
    raise RotortrainError(f"torque {target!r}: give a number (a step at t = 0, N m), a "
                          f"History, a callable of t (s) or (times, values) (got {value!r})")


def histories(model, torque, time_s):
    """(loads, [History], notes): the loads of ``torque`` — {ID: number | History | callable |
    (times, values)} or a list of (ID, History) pairs (several on one id add), each on a
    disk of ``model`` or its blades (ROTOR.lag, ROTOR.bladeK: ``common.response.loads``);
    notes for diagnostics."""
    items = list(torque.items()) if isinstance(torque, dict) else list(torque or ())
    merged, notes = {}, []
    for target, value in items:
        h = _as_history(target, value, time_s, notes)
        merged[target] = merged[target] + h if target in merged else h
    if not merged:
        raise RotortrainError("no torque: give at least one (--torque ID=VALUE[@T0])")
    found = parse_loads(model, {k: 1.0 for k in merged})
    return found, [merged[ld.target] for ld in found], notes


def outputs(model, measure, speeds=False):
    """(probes, ids, quantities, units): the measured quantities, disk speeds (``ID.speed``,
    rad/s) appended after the angles when ``speeds``."""
    found = parse_probes(model, measure)
    ids = [p.id for p in found]
    quantities = [p.quantity for p in found]
    units = [p.unit for p in found]
    if speeds:
        for p in found:
            if p.kind == "disk":
                if f"{p.id}.speed" in ids:
                    raise RotortrainError(f"measure {p.id}.speed is given twice")
                ids.append(f"{p.id}.speed")
                quantities.append("speed")
                units.append("rad/s")
        if len(ids) == len(found):
            raise RotortrainError("speeds: measure at least one disk (its speed, rad/s)")
    return found, tuple(ids), tuple(quantities), tuple(units)


@dataclass
class Spec:
    """One transient's parsed input, shared by both back-ends: ``loads`` [l] (the torque
    histories' disks, then the steady-only ones), ``hist`` [l] (History; zero for a
    steady-only load), ``steady`` [l] (N m), ``probes``, ``ids`` / ``quantities`` / ``units``
    [m] (speeds after the angles), ``outputs`` [m] (Probe, 'angle' | 'speed' | 'torque'),
    ``time_s`` [t], ``notes``."""

    loads: tuple
    hist: list
    steady: np.ndarray
    probes: tuple
    ids: tuple
    quantities: tuple
    units: tuple
    outputs: list
    time_s: np.ndarray
    notes: list
    torque_text: dict
    steady_text: dict


def prepare(model, torque, measure, time_s, steady=None, speeds=False) -> Spec:
    """Check and parse one transient's input (RotortrainError naming what is wrong)."""
    time_s = check_times(time_s)
    found, hist, notes = histories(model, torque, time_s)
    steady = dict(steady or {})
    extra = [k for k in steady if k not in {ld.target for ld in found}]
    st_loads = parse_loads(model, {k: 1.0 for k in steady}) if steady else ()
    for ld in st_loads:
        value = steady[ld.target]
        if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) \
                or not math.isfinite(float(value)):
            raise RotortrainError(f"steady torque {ld.target!r} must be a finite number, N m "
                                  f"(got {value!r})")
    by_id = {ld.target: ld for ld in st_loads}
    loads_ = tuple(found) + tuple(by_id[k] for k in extra)
    hist = list(hist) + [History.step(0.0, 0.0) for _ in extra]
    values = np.array([float(steady.get(ld.target, 0.0)) for ld in loads_])
    probes_, ids, quantities, units = outputs(model, measure, speeds)
    outs = [(p, p.quantity) for p in probes_]
    if speeds:
        outs += [(p, "speed") for p in probes_ if p.kind == "disk"]
    return Spec(loads_, hist, values, probes_, ids, quantities, units, outs, time_s, notes,
                {ld.target: describe(h) for ld, h in zip(found, hist)},
                {k: float(v) for k, v in steady.items()})


def transfer_matrix(transfer, spec):
    """H(s) -> [len(s), m, l]: the transfer functions from each load of ``spec`` (unit
    amplitude) to each measured quantity, from a back-end's ``transfer(excite, measure, s)``
    (angles and torques; a speed's is s times its angle's)."""
    ids = [p.id for p in spec.probes]
    where = {p.id: i for i, p in enumerate(spec.probes)}
    rows = [where[p.id] for p, _ in spec.outputs]
    is_speed = np.array([what == "speed" for _, what in spec.outputs])

    def H(s):
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        cols = [transfer({ld.target: 1.0}, ids, s) for ld in spec.loads]
        out = np.stack(cols, axis=-1)[:, rows, :]
        out[:, is_speed, :] *= s[:, None, None]
        return out
    return H


def _settled(coefficients, t_end):
    """(coefficients, drifts [m]): rows whose growing part (A_-1 t + A_-2 t^2 over the grid)
    is below 1e-9 of their constant part set to exactly constant; ``drifts`` the others."""
    a3, a2, a1, a0 = (np.asarray(c) for c in coefficients)
    grow = np.max(np.abs(a1), axis=1) * t_end + np.max(np.abs(a2), axis=1) * t_end ** 2
    const = np.max(np.abs(a0), axis=1)
    small = grow <= 1e-9 * np.maximum(const, 1e-300)
    a1, a2 = a1.copy(), a2.copy()
    a1[small], a2[small] = 0.0, 0.0
    return (a3, a2, a1, a0), ~small


def finish(spec, model, solver, rpm, moved, coefficients, diagnostics) -> TimeResponse:
    """The result: ``moved`` [t, m] (the histories' response from rest) plus the steady
    state under ``spec.steady`` (the Laurent ``coefficients`` [m, l] at s = 0), with the
    final steady state (under steady + every history's final value) when no knot lies after
    the last time."""
    t = spec.time_s
    coefficients, drifts = _settled(coefficients, t[-1])
    values = np.array(moved, dtype=float)
    if np.any(spec.steady != 0.0):
        values += steady_polynomial(coefficients, spec.steady, t)
    final = None
    if all(h.t[-1] <= t[-1] for h in spec.hist):
        after = spec.steady + np.array([h.final for h in spec.hist])
        final = steady_polynomial(coefficients, after, t[-1:])[0]
        final[drifts] = np.nan           # a free model's angle (or speed) drifts: no value
    diag = dict(diagnostics)
    if spec.notes:
        diag["input_notes"] = list(spec.notes)
    return TimeResponse(model=model.name, solver=solver, rpm=float(rpm), time_s=t,
                        values=values, measured=spec.ids, quantities=spec.quantities,
                        units=spec.units, torque=spec.torque_text, steady=spec.steady_text,
                        final=final, diagnostics=diag)


def check_resolution(time_s, frequencies_hz, fmax=None):
    """Refuse a grid whose largest step samples the highest mode asked for (every mode of
    ``frequencies_hz``, or those <= fmax Hz) fewer than MIN_POINTS_PER_PERIOD times a
    period; returns that mode's frequency (Hz, 0 if none)."""
    f = np.sort(np.asarray(frequencies_hz, dtype=float))
    if fmax is not None:
        if not (math.isfinite(fmax) and fmax > 0.0):
            raise RotortrainError(f"fmax must be a positive frequency, Hz (got {fmax!r})")
        f = f[f <= fmax]
    if f.size == 0 or f[-1] <= 0.0:
        return 0.0
    step = float(np.max(np.diff(time_s)))
    need = 1.0 / (MIN_POINTS_PER_PERIOD * f[-1])
    if step > need * (1.0 + 1e-12):
        n = int(math.ceil((time_s[-1] - time_s[0]) / need)) + 1
        raise RotortrainError(
            f"time step {step:.6g} s cannot resolve mode {f.size} ({f[-1]:.6g} Hz, the highest "
            f"asked for{'' if fmax is None else f' up to fmax {fmax:g} Hz'}): it needs a step "
            f"<= {need:.6g} s ({MIN_POINTS_PER_PERIOD} points per period), e.g. --time "
            f"{time_s[0]:g}:{time_s[-1]:g}:{n}, or ask for fewer modes with --fmax")
    return float(f[-1])


def march(time_s, hist, propagator, observe, x0):
    """The states' march over the piecewise-linear inputs ``hist`` [loads], exact between the
    knots and grid points: for each interval [a, b] (0, the grid times and the knots in
    (0, T] merged)
    x <- step(x, u(a+), u(b-)) with ``step = propagator(b - a)`` (one per distinct size,
    sizes equal to 1e-10 relative share one); ``observe(x, u)`` -> outputs [m] at each grid
    time t (u = u(t+)). Returns (values [t, m] real, number of distinct step sizes)."""
    knots = {float(k) for h in hist for k in h.t if 0.0 < k <= time_s[-1]}
    points = np.union1d(time_s, np.fromiter(knots, dtype=float, count=len(knots)))
    points = np.union1d(points, [0.0])
    is_out = np.isin(points, time_s)
    cache = {}
    x = x0

    def u_at(t, side):
        return np.array([h(t, side) for h in hist])

    first = observe(x0, u_at(points[0], +1))
    out = np.empty((len(time_s), len(first)))
    j = 0
    if is_out[0]:
        out[0], j = first, 1
    for i in range(len(points) - 1):
        a, b = points[i], points[i + 1]
        key = float(f"{b - a:.10e}")
        steps = cache.get(key)
        if steps is None:
            if len(cache) >= MAX_STEP_SIZES:
                raise RotortrainError(f"more than {MAX_STEP_SIZES} distinct step sizes (the "
                                      "output grid and the histories' knots merged): sample "
                                      "the histories on the output grid")
            steps = cache[key] = propagator(b - a)
        x = steps(x, u_at(a, +1), u_at(b, -1))
        if is_out[i + 1]:
            out[j], j = observe(x, u_at(b, +1)), j + 1
    return out, len(cache)


def laurent_at_zero(transfer, radius, points=LAURENT_POINTS):
    """The Laurent coefficients (A_-3, A_-2, A_-1, A_0) at s = 0 of ``transfer(s)`` ->
    ndarray [len(s), ...], by the trapezoidal rule on the circle |s| = radius (exponentially
    accurate when the nearest other pole is well beyond radius): A_k = mean(H(s) s^-k)."""
    theta = 2.0 * np.pi * (np.arange(points) + 0.5) / points
    s = radius * np.exp(1j * theta)
    H = np.asarray(transfer(s))
    shape = (points,) + (1,) * (H.ndim - 1)
    return tuple(np.mean(H * (s ** (-k)).reshape(shape), axis=0) for k in (-3, -2, -1, 0))


def steady_coefficients(H, poles, has_zero, what):
    """(A_-3, A_-2, A_-1, A_0) [m, l] of ``H`` at s = 0: H(0) where s = 0 is no pole; else
    the contour |s| = half the smallest nonzero pole's modulus (``laurent_at_zero``), a pole
    of order 3 or more refused (``check_laurent``)."""
    if not has_zero:
        a0 = H(np.zeros(1))[0]
        z = np.zeros_like(a0)
        return z, z, z, a0
    moduli = np.abs(np.asarray(poles))
    moduli = moduli[moduli > 0.0]
    coefficients = laurent_at_zero(H, 0.5 * (float(np.min(moduli)) if moduli.size else 1.0))
    check_laurent(coefficients, what)
    return coefficients


def steady_polynomial(coefficients, values, time_s):
    """The steady state Res_{s=0} H(s) e^{st} / s under constant torques ``values`` [l]:
    from (A_-3, A_-2, A_-1, A_0) [m, l] the history [t, m] = (A_0 + A_-1 t + A_-2 t^2 / 2) u
    (a speed's H is s times its angle's, so the same formula gives its derivative)."""
    _, a2, a1, a0 = (np.real(c) @ values for c in coefficients)
    t = np.asarray(time_s, dtype=float)[:, None]
    return a0 + a1 * t + a2 * t * t / 2.0


def check_laurent(coefficients, what):
    """Refuse a pole of order 3 or more at s = 0 (neither constant speed nor uniform
    acceleration)."""
    a3, a2, a1, a0 = coefficients
    scale = max(np.max(np.abs(a2), initial=0.0), np.max(np.abs(a1), initial=0.0),
                np.max(np.abs(a0), initial=0.0), 1e-300)
    if np.max(np.abs(a3), initial=0.0) > 1e-6 * scale:
        raise RotortrainError(f"{what}: the steady state is not a constant speed nor a uniform "
                              "acceleration (a pole of order 3 at s = 0)")


@dataclass
class TimeResponse:
    """Transient histories of both back-ends.

    time_s [t] (s); values [t, m] real: the measured quantities per time (rad for an angle,
    rad/s for a speed, N m for a torque); measured / quantities / units [m]: the ids
    ('DISK.speed' for a speed), 'angle' | 'speed' | 'torque', 'rad' | 'rad/s' | 'N m';
    torque {id: description of its history}; steady {id: N m}; steady_values [t, m]: the
    steady-state part alone (None from rest); final [m]: the new steady state's values at the
    last time (after every history's last knot; None when a history has a knot after it)."""

    model: str
    solver: str
    rpm: float
    time_s: np.ndarray
    values: np.ndarray
    measured: tuple
    quantities: tuple
    units: tuple
    torque: dict = field(default_factory=dict)
    steady: dict = field(default_factory=dict)
    final: np.ndarray | None = None
    diagnostics: dict = field(default_factory=dict)

    def __post_init__(self):
        self.time_s = np.asarray(self.time_s, dtype=float)
        self.values = np.asarray(self.values, dtype=float).reshape(len(self.time_s),
                                                                   len(self.measured))

    def __getitem__(self, measured_id) -> np.ndarray:
        """The history [t] of one measured id."""
        try:
            return self.values[:, self.measured.index(measured_id)]
        except ValueError:
            raise KeyError(measured_id) from None

    def to_dict(self) -> dict:
        """The JSON of ``rotortrain transient --json``."""
        diag = dict(self.diagnostics)
        if self.final is not None:
            diag["final_steady"] = {m: (float(v) if math.isfinite(v) else None)
                                    for m, v in zip(self.measured, self.final)}
        return {"model": self.model, "solver": self.solver, "rpm": self.rpm,
                "torque": dict(self.torque), "steady": dict(self.steady),
                "time_s": [float(t) for t in self.time_s],
                "response": {m: {"quantity": q, "unit": u,
                                 "values": [float(v) for v in self.values[:, j]]}
                             for j, (m, q, u) in enumerate(zip(self.measured, self.quantities,
                                                                self.units))},
                "diagnostics": diag}

    def to_csv(self, path=None) -> str:
        """CSV text (written to ``path`` when given): time_s, then one column per measured
        id with its unit in the header."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["time_s"] + [f"{m} [{u}]" for m, u in zip(self.measured, self.units)])
        for i, t in enumerate(self.time_s):
            w.writerow([repr(float(t))] + [repr(float(v)) for v in self.values[i]])
        text = buf.getvalue()
        if path is not None:
            with open(path, "w", encoding="utf-8") as fh:
                fh.write(text)
        return text


def describe(h: History) -> str:
    """A history in words (for the JSON): 'step V N m at T0 s' / 'ramp ...' / knots."""
    if len(h.t) == 1 and h.left[0] == 0.0:
        return f"step {h.right[0]:g} N m at {h.t[0]:g} s"
    if len(h.t) == 2 and h.left == (0.0, h.right[1]) and h.right[0] == 0.0:
        return f"ramp to {h.right[1]:g} N m over {h.t[0]:g} ... {h.t[1]:g} s"
    return f"piecewise linear, {len(h.t)} knots, {h.t[0]:g} ... {h.t[-1]:g} s"
