"""One result type for both back-ends: modes with the JSON layout of the CLI.

Conventions (both solvers): modes sorted by ascending damped frequency, ties by |s|;
``index`` is 1-based; rigid-body modes are listed (s = 0 exactly); ``count`` and ``fmax``
count every entry, rigid or not.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Mode:
    """One eigen-solution.

    eigenvalue: s in 1/s with Im(s) >= 0. shape: angle per disk, L-infinity normalised
    (largest-magnitude entry = 1, seed eq. 13), rad per unit modal coordinate.
    shaft_torque: (k + s c) x (angle of 2nd disk - angle of 1st), N m per unit coordinate.
    """

    eigenvalue: complex
    shape: dict[str, float | complex]         # float when undamped, complex when damped
    shaft_torque: dict[str, float | complex]
    rigid_body: bool = False
    damped: bool = False
    index: int = 0
    # eigen-sensitivities (set by the sensitivity analyses): key ELEMENT.field -> d lambda/dp
    # (real modes, lambda = -s^2 = w^2, rad^2/s^2 per unit p) or ds/dp (damped or gyroscopic
    # modes -- those with complex shapes -- 1/s per unit p, complex)
    sensitivity: dict | None = None
    sensitivity_normalised: dict | None = None     # (p/lambda) d lambda/dp, or (p/s) ds/dp
    sensitivity_note: str | None = None
    # real modes only: ds/dp (complex) of the damping parameters, whose first-order effect on
    # lambda = w^2 is purely imaginary (they add damping, Re ds/dp < 0, not frequency)
    sensitivity_damping: dict | None = None

    @property
    def frequency_hz(self) -> float:
        """Damped frequency Im(s)/2pi, Hz."""
        return self.eigenvalue.imag / (2.0 * math.pi)

    @property
    def omega_rad_s(self) -> float:
        """|s|, rad/s (the undamped natural frequency for a lightly damped mode)."""
        return abs(self.eigenvalue)

    @property
    def damping_ratio(self) -> float:
        """-Re(s)/|s| (0 for s = 0)."""
        mag = abs(self.eigenvalue)
        return 0.0 if mag == 0.0 else -self.eigenvalue.real / mag + 0.0  # no -0.0

    def to_dict(self) -> dict:
        def num(z):
            z = complex(z)
            return [z.real, z.imag] if self.damped else z.real

        out = {
            "index": self.index,
            "frequency_hz": self.frequency_hz,
            "omega_rad_s": self.omega_rad_s,
            "damping_ratio": self.damping_ratio,
            "rigid_body": self.rigid_body,
            "shape": {k: num(v) for k, v in self.shape.items()},
            "shaft_torque": {k: num(v) for k, v in self.shaft_torque.items()},
            "eigenvalue": [float(self.eigenvalue.real), float(self.eigenvalue.imag)],
        }
        if self.sensitivity is not None:
            out["sensitivity"] = {k: num(v) for k, v in self.sensitivity.items()}
            out["sensitivity_normalised"] = {k: num(v)
                                             for k, v in self.sensitivity_normalised.items()}
            if self.sensitivity_note:
                out["sensitivity_note"] = self.sensitivity_note
            if self.sensitivity_damping:
                out["sensitivity_damping"] = {k: [complex(v).real, complex(v).imag]
                                              for k, v in self.sensitivity_damping.items()}
        return out


@dataclass
class ModalResult:
    """Modes of one model from one solver at one rotor speed (rpm)."""

    model: str
    solver: str
    rpm: float
    modes: list[Mode]
    diagnostics: dict = field(default_factory=dict)

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.array([m.frequency_hz for m in self.modes])

    @property
    def eigenvalues(self) -> np.ndarray:
        return np.array([m.eigenvalue for m in self.modes], dtype=complex)

    def __len__(self):
        return len(self.modes)

    def __iter__(self):
        return iter(self.modes)

    def __getitem__(self, i):
        return self.modes[i]

    def to_dict(self) -> dict:
        return {"model": self.model, "solver": self.solver, "rpm": float(self.rpm),
                "modes": [m.to_dict() for m in self.modes], "diagnostics": self.diagnostics}


def attach_sensitivity(mode: Mode, ds: dict, parameter_values: dict, cluster: int = 1):
    """Set a mode's sensitivity fields from ds/dp (1/s per unit p) by the shared convention:
    real modes report d lambda/dp with lambda = -s^2 = w^2 and (p/lambda) d lambda/dp;
    damped or gyroscopic modes (complex shapes) ds/dp and (p/s) ds/dp. On real modes a damper's
    d lambda/dp is purely imaginary (its real part, 0, is what ``sensitivity`` reports), so the
    complex ds/dp of damping parameters is kept in ``sensitivity_damping``. cluster > 1: the
    values are branch derivatives of a cluster of roots (with a note)."""
    values, normalised, damping = {}, {}, {}
    for key, d in ds.items():
        d, p = complex(d), parameter_values[key]
        if not mode.damped and key.split(".")[-1] in ("damping", "c_xi"):
            damping[key] = d
        if mode.damped:
            values[key] = d
            normalised[key] = 0j if mode.eigenvalue == 0 else p * d / mode.eigenvalue
        else:
            lam = -(mode.eigenvalue ** 2).real
            dlam = float((-2.0 * mode.eigenvalue * d).real)
            values[key] = dlam
            normalised[key] = 0.0 if lam == 0 else p * dlam / lam
    mode.sensitivity, mode.sensitivity_normalised = values, normalised
    mode.sensitivity_damping = damping or None
    if mode.eigenvalue == 0 and not mode.rigid_body:
        # a zero-stiffness mechanism (a free hinge at rest): d lambda/dp = -2 s ds/dp is 0 by
        # construction at s = 0, which is right for the masses and stiffnesses that keep the
        # mechanism but not for the lag spring (lambda rises as k_xi / J_xixi) or the speed
        mode.sensitivity_note = ("0 Hz mechanism (free lag hinge at rest): these values come "
                                 "from ds/dp at s = 0 and are NOT d lambda/dp for ROTOR.k_xi, "
                                 "which lifts the mode linearly (lambda ~ k_xi / J_xixi)")
    elif cluster > 1:
        mode.sensitivity_note = (f"repeated root (cluster of {cluster} within 1e-6): "
                                 "derivatives of the branches the perturbation splits, "
                                 "ascending")


def check_rpm(rpm):
    """rpm (rev/min, every rotor of the model) must be a finite speed >= 0."""
    from .errors import RotortrainError

    if isinstance(rpm, bool) or not isinstance(rpm, (int, float)) or not math.isfinite(rpm) \
            or rpm < 0:
        raise RotortrainError(f"rpm must be a finite speed >= 0 (got {rpm!r})")


def check_selection(count, fmax):
    """Validate the count / fmax arguments shared by both back-ends (fmax may be inf)."""
    from .errors import RotortrainError

    if count is not None and fmax is not None:
        raise RotortrainError("give count or fmax, not both")
    if count is not None and (isinstance(count, bool) or not isinstance(count, (int, float))
                              or not math.isfinite(count) or int(count) != count or count < 1):
        raise RotortrainError(f"count must be a whole number >= 1 (got {count!r})")
    if fmax is not None and (isinstance(fmax, bool) or not isinstance(fmax, (int, float))
                             or math.isnan(fmax) or not fmax > 0):
        raise RotortrainError(f"fmax must be a positive frequency in Hz (got {fmax!r}): "
                              "the range 0..fmax has no room")


def sort_and_select(modes: list[Mode], count=None, fmax=None) -> list[Mode]:
    """Sort by (frequency, |s|), keep the first ``count`` or those with f <= fmax, index them."""
    modes = sorted(modes, key=lambda m: (m.frequency_hz, m.omega_rad_s))
    if count is not None:
        modes = modes[: int(count)]
    if fmax is not None:
        modes = [m for m in modes if m.frequency_hz <= fmax]
    for i, m in enumerate(modes, start=1):
        m.index = i
    return modes


def linf_normalise(vec: np.ndarray) -> np.ndarray:
    """Scale so that the entry of largest magnitude is exactly 1 in magnitude (seed eq. 13).

    Ties (within 1e-10 relative, e.g. the two sides of a mirror-symmetric drive train) go to
    the first such entry, whose phase is removed (it becomes real positive), so the sign of a
    shape does not depend on rounding. Nothing else is altered: the shape is one complex
    scale of ``vec`` (setting the tied entries to magnitude 1 moved the shape by up to 1e-10
    and its residual to 3e-11, where the eigen-solver's was 1e-16).
    """
    mags = np.abs(vec)
    big = mags.max()
    tied = mags >= (1.0 - 1e-10) * big
    k = int(np.flatnonzero(tied)[0])
    j = int(np.argmax(mags))
    out = vec * (mags[k] / vec[k]) / big
    out[j] = out[j] / abs(out[j])          # |largest| = 1 exactly (a rounding-level change)
    over = np.abs(out) > 1.0               # complex rounding of a tie: 1 + 2e-16
    out[over] = out[over] / np.abs(out[over])
    out[k] = min(abs(out[k]), 1.0)
    return out + 0.0  # no negative zeros in the output
