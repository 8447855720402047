"""Forced response: what is excited, what is measured, the frequency grid, and the one result
type of both back-ends (issue 15; a public contract: extend, never rename).

Conventions (SI; both back-ends):

- A harmonic excitation is a torque T(t) = Re(F e^{i w t}) (N m, F complex) on a disk, or a lag
  couple on the blades of a rotor: ``ROTOR.lag`` the same couple on every blade, in phase;
  ``ROTOR.bladeK`` (K = 1 ... blades) blade K alone. A blade's couple acts on the blade's tip
  section: it does work on that section's absolute in-plane rotation: hub angle - lag angle for
  a rigid blade (its lag angle xi is positive lagging, against the rotation: the inertia
  coupling is -J_xipsi, seed eq. 35, so a section at r moves by x psi - r xi), hub angle + the
  lag slope dV/dr at the tip for a flexible one (V positive with the rotation); the two agree
  in the limit of a stiff hinged blade (tested).
- Steady state: every disk angle theta(t) = Re(X e^{i w t}) (rad); every shaft torque
  (k + i w c)(X_second - X_first) with the order of ``between`` (N m), as in ``modes``; an
  elastic gear mesh's torque (K + i w c)(X_second / ratio - X_first), referred to between[0].
- Linear: amplitudes scale and excitations add.
- A free model (no grounded disk) has no steady state at 0 Hz (its
  stiffness is singular there, with or without dampers): a grid with 0 Hz is refused.
"""
from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass, field

import numpy as np

from .errors import RotortrainError

MAX_FREQUENCIES = 100_000      # points of one frequency grid (each is one solve)
MAX_MEASURED = 1000            # measured quantities of one response
MAX_LOADS = 1000               # excitations of one response
MAX_MODAL_DAMPING = 1.0        # modal damping ratio zeta: 0 <= zeta <= this
# modal damping with flexible blades or shafts with inertia (infinitely many modes): the
# modes up to MODAL_CUTOFF x the grid's top frequency are superposed with zeta, the others
# enter by their static residual flexibility sum phi phi^T / w_r^2 (both back-ends)
MODAL_CUTOFF = 10.0

_BLADE = re.compile(r"^blade([1-9][0-9]*)$")


@dataclass(frozen=True)
class Load:
    """One harmonic excitation: ``target`` as given (a disk id, ``ROTOR.lag`` or
    ``ROTOR.bladeK``), ``kind`` 'disk' | 'lag' | 'blade', ``element`` the disk or rotor id,
    ``blade`` K (1-based) for 'blade', ``amplitude`` F (N m, complex: its phase is the load's)."""

    target: str
    kind: str
    element: str
    amplitude: complex
    blade: int | None = None


@dataclass(frozen=True)
class Probe:
    """One measured quantity: a disk's angle (rad), a shaft's torque or an elastic gear
    mesh's torque (N m)."""

    id: str
    kind: str           # 'disk' | 'shaft' | 'mesh'

    @property
    def quantity(self) -> str:
        return "angle" if self.kind == "disk" else "torque"

    @property
    def unit(self) -> str:
        return "rad" if self.kind == "disk" else "N m"


def _amplitude(target, value) -> complex:
    if isinstance(value, bool) or not isinstance(value, (int, float, complex, np.number)):
        raise RotortrainError(f"excitation {target!r}: the amplitude must be a number, N m "
                              f"(got {value!r})")
    value = complex(value)
    if not (math.isfinite(value.real) and math.isfinite(value.imag)):
        raise RotortrainError(f"excitation {target!r}: the amplitude must be finite (got "
                              f"{value!r})")
    return value


def parse_excite(text: str) -> tuple[str, float]:
    """``ID[=AMPLITUDE]`` (the CLI's --excite) -> (ID, amplitude N m; default 1)."""
    target, sep, amp = text.partition("=")
    target = target.strip()
    if not target:
        raise RotortrainError(f"--excite {text!r}: give ID[=AMPLITUDE] (a disk id, ROTOR.lag or "
                              "ROTOR.bladeK; amplitude in N m, default 1)")
    if not sep:
        return target, 1.0
    try:
        value = float(amp)
    except ValueError:
        raise RotortrainError(f"--excite {text!r}: the amplitude {amp!r} is not a number "
                              "(N m)") from None
    return target, value


def loads(model, excite) -> tuple[Load, ...]:
    """The excitations: ``excite`` is {ID: amplitude}, a list of IDs or (ID, amplitude)
    pairs, or one ID (amplitude 1 N m). RotortrainError for an unknown id, a shaft or gear
    (not an excitation point), a blade number out of range, or no excitation at all."""
    if isinstance(excite, str):
        excite = {excite: 1.0}
    elif not isinstance(excite, dict):
        pairs = {}
        for item in excite or ():
            target, value = (item, 1.0) if isinstance(item, str) else item
            if target in pairs:
                raise RotortrainError(f"excitation {target!r} is given twice (the loads of one "
                                      "point add: give their sum)")
            pairs[target] = value
        excite = pairs
    if not excite:
        raise RotortrainError("no excitation: give at least one (a disk id, ROTOR.lag or "
                              "ROTOR.bladeK)")
    if len(excite) > MAX_LOADS:
        raise RotortrainError(f"{len(excite)} excitations are above the limit of {MAX_LOADS}")
    disks = {d.id: d for d in model.disks}
    rotors = {r.id: r for r in model.rotors}
    other = {**{s.id: "shaft" for s in model.shafts}, **{g.id: "gear" for g in model.gears}}
    out = []
    for target, value in excite.items():
        if not isinstance(target, str):
            raise RotortrainError(f"excitation id must be a string (got {target!r})")
        amp = _amplitude(target, value)
        if target in disks:
            if disks[target].grounded:
                raise RotortrainError(f"excitation {target!r}: disk {target!r} is grounded "
                                      "(its angle is fixed; a torque on it does nothing)")
            out.append(Load(target, "disk", target, amp))
            continue
        if target in other:
            raise RotortrainError(f"excitation {target!r} is a {other[target]}: excite a disk "
                                  "(a torque on it, N m) or a rotor's blades (ROTOR.lag, "
                                  "ROTOR.bladeK)")
        rotor_id, dot, part = target.rpartition(".")
        if dot and rotor_id in rotors:
            rotor = rotors[rotor_id]
            if part == "lag":
                out.append(Load(target, "lag", rotor_id, amp))
                continue
            m = _BLADE.match(part)
            if m and 1 <= int(m.group(1)) <= rotor.blades:
                out.append(Load(target, "blade", rotor_id, amp, int(m.group(1))))
                continue
            raise RotortrainError(f"excitation {target!r}: rotor {rotor_id!r} takes "
                                  f"{rotor_id}.lag or {rotor_id}.bladeK with K = 1 ... "
                                  f"{rotor.blades}")
        raise RotortrainError(f"excitation {target!r} is not a disk of model {model.name!r} "
                              f"nor ROTOR.lag / ROTOR.bladeK of one of its rotors (disks: "
                              f"{_listed(disks)}; rotors: {_listed(rotors) or 'none'})")
    return tuple(out)


def probes(model, measure) -> tuple[Probe, ...]:
    """The measured quantities: ``measure`` is one id, ``"ID,ID"`` or a list of ids (disks:
    angle; shafts and elastic gear meshes: torque). RotortrainError for an unknown id, a rigid
    gear (it carries no torque of its own here), a repeat, or nothing to measure."""
    if isinstance(measure, str):
        measure = [m.strip() for m in measure.split(",")]
    ids = list(measure or ())
    if not ids or any(not isinstance(m, str) or not m for m in ids):
        raise RotortrainError(f"measure: give one or more disk, shaft or elastic gear ids "
                              f"(got {measure!r})")
    if len(ids) > MAX_MEASURED:
        raise RotortrainError(f"{len(ids)} measured quantities are above the limit of "
                              f"{MAX_MEASURED}")
    kinds = {**{d.id: "disk" for d in model.disks}, **{s.id: "shaft" for s in model.shafts},
             **{g.id: "mesh" for g in model.gears if g.mesh_stiffness is not None}}
    rigid = {g.id for g in model.gears if g.mesh_stiffness is None}
    out, seen = [], set()
    for m in ids:
        if m in seen:
            raise RotortrainError(f"measure {m!r} is given twice")
        seen.add(m)
        if m in rigid:
            raise RotortrainError(f"measure {m!r} is a rigid gear: measure a shaft's torque, "
                                  "a disk's angle or an elastic mesh (mesh_stiffness)")
        if m not in kinds:
            raise RotortrainError(f"measure {m!r} is not a disk, shaft or elastic gear of model "
                                  f"{model.name!r} ({_by_kind(kinds)})")
        out.append(Probe(m, kinds[m]))
    return tuple(out)


def _by_kind(kinds, most=8) -> str:
    """'disks: a, b; shafts: c; elastic gears: g' of an {id: kind} map."""
    label = {"disk": "disks", "shaft": "shafts", "mesh": "elastic gears"}
    return "; ".join(f"{label[k]}: {_listed([i for i, v in kinds.items() if v == k], most)}"
                     for k in label if k in kinds.values())


def _listed(ids, most=12) -> str:
    ids = list(ids)
    return ", ".join(ids[:most]) + (f", ... ({len(ids)} in all)" if len(ids) > most else "")


def parse_grid(text: str, name="--freq", unit="Hz") -> np.ndarray:
    """``START:STOP:N`` -> N equally spaced values, both ends included (N = 1: START, with
    START = STOP)."""
    parts = text.split(":")
    if len(parts) != 3:
        raise RotortrainError(f"{name} {text!r}: give START:STOP:N ({unit}, N points, ends "
                              "included)")
    try:
        start, stop = float(parts[0]), float(parts[1])
        n = int(parts[2])
    except ValueError:
        raise RotortrainError(f"{name} {text!r}: START and STOP must be numbers ({unit}) and N "
                              "a whole number") from None
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise RotortrainError(f"{name} {text!r}: START and STOP must be finite")
    if n < 1 or n > MAX_FREQUENCIES:
        raise RotortrainError(f"{name} {text!r}: N must be 1 ... {MAX_FREQUENCIES} (each point "
                              "is one solve)")
    if n == 1:
        if stop != start:
            raise RotortrainError(f"{name} {text!r}: one point needs START = STOP")
        return np.array([start])
    if not stop > start:
        raise RotortrainError(f"{name} {text!r}: STOP must be above START (an empty or "
                              "reversed grid)")
    return np.linspace(start, stop, n)


def check_modal_damping(zeta):
    """None (no modal damping) or zeta as a float, 0 <= zeta <= MAX_MODAL_DAMPING."""
    if zeta is None:
        return None
    if isinstance(zeta, bool) or not isinstance(zeta, (int, float, np.floating, np.integer)) \
            or not math.isfinite(float(zeta)) or not 0.0 <= float(zeta) <= MAX_MODAL_DAMPING:
        raise RotortrainError(f"modal damping (--modal-damping) must be a damping ratio "
                              f"0 ... {MAX_MODAL_DAMPING:g} (got {zeta!r})")
    return float(zeta)


def is_free(model) -> bool:
    """True when no disk is grounded: the (connected) model has a rigid-body rotation and
    its stiffness is singular at 0 Hz."""
    return not any(d.grounded for d in model.disks)


def check_frequencies(model, frequencies_hz) -> np.ndarray:
    """The grid as a float array, Hz: 1 ... MAX_FREQUENCIES finite values >= 0, strictly
    increasing; 0 Hz refused on a model with a free group."""
    f = np.asarray(frequencies_hz, dtype=float).reshape(-1)
    if f.size == 0:
        raise RotortrainError("the frequency grid is empty")
    if f.size > MAX_FREQUENCIES:
        raise RotortrainError(f"{f.size} frequencies are above the limit of {MAX_FREQUENCIES} "
                              "(each is one solve)")
    if not np.all(np.isfinite(f)) or np.any(f < 0.0):
        raise RotortrainError("frequencies must be finite and >= 0 Hz")
    if np.any(np.diff(f) <= 0.0):
        raise RotortrainError("frequencies must be strictly increasing (an empty or reversed "
                              "grid, or a repeated point)")
    if f[0] == 0.0:
        if is_free(model):
            raise RotortrainError(
                f"0 Hz: model {model.name!r} is free (no grounded disk); it has no steady state at 0 Hz (a constant torque accelerates "
                "it, or with dampers to ground turns it at a constant speed): start the grid "
                "above 0 Hz")
    return f


@dataclass
class FrequencyResponse:
    """Steady-state response of both back-ends.

    frequency_hz [f] (Hz); values [f, m] complex: the measured quantities' complex amplitudes
    (rad for an angle, N m for a torque) per point; measured / quantities / units [m]: the
    ids, 'angle' | 'torque', 'rad' | 'N m'; excitation {id: amplitude, N m};
    resonant [f] bool: an undamped model at a natural frequency (no steady state; its values
    are NaN, and diagnostics say so)."""

    model: str
    solver: str
    rpm: float
    excitation: dict
    frequency_hz: np.ndarray
    values: np.ndarray
    measured: tuple
    quantities: tuple
    units: tuple
    resonant: np.ndarray | None = None
    diagnostics: dict = field(default_factory=dict)

    def __post_init__(self):
        self.frequency_hz = np.asarray(self.frequency_hz, dtype=float)
        self.values = np.asarray(self.values, dtype=complex).reshape(
            len(self.frequency_hz), len(self.measured))
        if self.resonant is None:
            self.resonant = np.zeros(len(self.frequency_hz), dtype=bool)
        self.resonant = np.asarray(self.resonant, dtype=bool).reshape(-1)
        if np.any(self.resonant):                 # no steady state there: NaN + NaN i
            self.values = self.values.copy()
            self.values[self.resonant, :] = complex(np.nan, np.nan)

    @classmethod
    def of(cls, model, solver, rpm, loads_, probes_, frequency_hz, values, resonant=None,
           diagnostics=None):
        """The result from the parsed loads and probes (see ``loads`` / ``probes``)."""
        return cls(model=model.name, solver=solver, rpm=float(rpm),
                   excitation={ld.target: ld.amplitude for ld in loads_},
                   frequency_hz=frequency_hz, values=values,
                   measured=tuple(p.id for p in probes_),
                   quantities=tuple(p.quantity for p in probes_),
                   units=tuple(p.unit for p in probes_),
                   resonant=resonant, diagnostics=dict(diagnostics or {}))

    def __getitem__(self, measured_id) -> np.ndarray:
        """The complex amplitudes [f] of one measured id."""
        try:
            return self.values[:, self.measured.index(measured_id)]
        except ValueError:
            raise KeyError(measured_id) from None

    def to_dict(self) -> dict:
        """The JSON of ``rotortrain response --json`` (values as [re, im]; NaN -> null)."""
        def pair(z):
            return [None if not math.isfinite(z.real) else float(z.real),
                    None if not math.isfinite(z.imag) else float(z.imag)]

        def amp(z):
            z = complex(z)
            return float(z.real) if z.imag == 0.0 else [float(z.real), float(z.imag)]

        diag = dict(self.diagnostics)
        if np.any(self.resonant):
            diag["resonance_hz"] = [float(x) for x in self.frequency_hz[self.resonant]]
            diag["resonance"] = ("resonance (no damping): no steady state at "
                                 f"{int(np.sum(self.resonant))} point(s) of the grid; their "
                                 "values are null")
        return {"model": self.model, "solver": self.solver, "rpm": self.rpm,
                "excitation": {k: amp(v) for k, v in self.excitation.items()},
                "frequency_hz": [float(x) for x in self.frequency_hz],
                "response": {m: {"quantity": q, "unit": u,
                                 "values": [pair(z) for z in self.values[:, j]]}
                             for j, (m, q, u) in enumerate(zip(self.measured, self.quantities,
                                                                self.units))},
                "diagnostics": diag}

    def to_csv(self, path=None) -> str:
        """CSV text (written to ``path`` when given): frequency_hz, then per measured id its
        real and imaginary parts, magnitude and phase (degrees), units in the header."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        head = ["frequency_hz"]
        for m, u in zip(self.measured, self.units):
            head += [f"{m}.re [{u}]", f"{m}.im [{u}]", f"{m}.abs [{u}]", f"{m}.phase [deg]"]
        w.writerow(head)
        for i, f in enumerate(self.frequency_hz):
            row = [repr(float(f))]
            for z in self.values[i]:
                row += [repr(float(z.real)), repr(float(z.imag)), repr(float(abs(z))),
                        repr(float(np.degrees(np.angle(z))))]
            w.writerow(row)
        text = buf.getvalue()
        if path is not None:
            with open(path, "w", encoding="utf-8") as fh:
                fh.write(text)
        return text
