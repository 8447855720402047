"""One result type for both back-ends, array-first: eigenvalues, shapes, torques and
sensitivities as arrays; Mode views and the CLI JSON are built from them.

Conventions (both solvers): modes sorted by ascending damped frequency, ties by |s|;
``index`` is 1-based; rigid-body modes are listed (s = 0 exactly); ``count`` and ``fmax``
count every entry, rigid or not.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .checks import (MAX_RPM, MAX_SHAPE_ENTRIES, check_listing, check_rpm,  # noqa: F401
                     check_selection, check_work)
from .errors import RotortrainError
from .shapes import ShapeMethods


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
        def num(z):             # + 0.0: no negative zero in the JSON
            z = complex(z)
            return [z.real + 0.0, z.imag + 0.0] if self.damped else z.real + 0.0

        out = {
            "index": self.index,
            "frequency_hz": self.frequency_hz + 0.0,
            "omega_rad_s": self.omega_rad_s,
            "damping_ratio": self.damping_ratio,
            "rigid_body": self.rigid_body,
            "shape": {k: num(v) for k, v in self.shape.items()},
            "shaft_torque": {k: num(v) for k, v in self.shaft_torque.items()},
            "eigenvalue": [float(self.eigenvalue.real) + 0.0,
                           float(self.eigenvalue.imag) + 0.0],
        }
        if self.sensitivity is not None:
            out["sensitivity"] = {k: num(v) for k, v in self.sensitivity.items()}
            out["sensitivity_normalised"] = {k: num(v)
                                             for k, v in self.sensitivity_normalised.items()}
            if self.sensitivity_note:
                out["sensitivity_note"] = self.sensitivity_note
            if self.sensitivity_damping:
                out["sensitivity_damping"] = {k: [complex(v).real + 0.0, complex(v).imag + 0.0]
                                              for k, v in self.sensitivity_damping.items()}
        return out


DAMPING_FIELDS = ("damping", "c_xi", "mesh_damping")   # the damper parameters (disk / shaft,
#                                                          rotor c_xi, elastic gear mesh)
_DAMPING_FIELDS = DAMPING_FIELDS

# |Re s| / |s| at or below this, on a model without dampers, is eigen-solver round-off and is
# set to exactly 0 (``conservative_s``). Without dampers the equations are conservative:
# M q'' + G q' + K q = 0 with G skew (the 'mbc' Coriolis terms at speed) or 0, whose stable
# roots lie on the imaginary axis exactly. The first-order solve of the gyroscopic 'mbc'
# form (QZ / the TMM's pair search) leaves |Re s| / |s| up to 6.5e-14 on the bundled models
# (xv15_config2_table7 'mbc' at 565 rpm, rigid-blade FEM: Re s = -2.1e-11 at 326 rad/s); no
# physical damping ratio is this small. Above it (a divergence root s real, or a flutter
# pair) Re s is kept as computed. Same figure as rotortrain.report.ZETA_RESOLUTION.
ROUND_OFF_ZETA = 1e-9


def conservative_s(s):
    """Eigenvalues of a model without dampers: Re s set to exactly 0 where
    |Re s| <= ROUND_OFF_ZETA |s| (round-off of a conservative system); the rest kept. No
    negative zeros. A new complex array [m]."""
    s = np.asarray(s, complex).reshape(-1) + 0.0
    noise = np.abs(s.real) <= ROUND_OFF_ZETA * np.abs(s)
    return np.where(noise, 1j * s.imag, s) + 0.0


class ModalResult(ShapeMethods):
    """Modes of one model from one solver at one rotor speed (rpm), stored as arrays.

    Arrays (m modes, n reported coordinates, h shafts, p sensitivity parameters), in the
    order of the listing (ascending damped frequency, ties by |s|):
      s             complex [m]: eigenvalues, 1/s, Im s >= 0;
      shapes        [m, n] (float when no mode is damped, else complex): angle (rad) or lag
                    deflection (m) per unit modal coordinate, L-infinity normalised (eq. 13);
      coordinates   tuple [n] of labels (disk ids, then blade coordinates);
      shaft_torques [m, h] (same dtype): (k + s c)(theta_second - theta_first), N m;
      shafts        tuple [h] of shaft ids;
      rigid_body    bool [m]; damped bool [m] (the mode's shape is complex: damped or
                    gyroscopic);
      sensitivity_parameters tuple [p] and ``ds`` complex [m, p] (ds/dp, 1/s per unit p) with
                    ``parameter_values`` [p] and ``clusters`` int [m], once a sensitivity
                    analysis has attached them (``attach_sensitivities``); ``sensitivity``
                    and ``sensitivity_normalised`` [m, p] are derived from them.
    ``result[i]``, iteration and ``modes`` give :class:`Mode` views (dicts keyed by label),
    built on first use only; ``to_dict`` (the CLI JSON) is built from the arrays.
    A list of ``Mode`` objects is still accepted (``modes=``) and converted to arrays.
    Row i is printed (CLI, JSON ``index``, ``labels``) as mode i + 1. Shapes referred to a
    disk, mass-normalised, CSV and pandas: ``rotortrain.common.shapes.ShapeMethods``.
    """

    def __init__(self, model, solver, rpm, modes=None, diagnostics=None, *, s=None,
                 shapes=None, coordinates=(), shaft_torques=None, shafts=(), rigid_body=None,
                 damped=None):
        self.model, self.solver, self.rpm = model, solver, rpm
        self.diagnostics = {} if diagnostics is None else diagnostics
        if modes is not None:
            self._from_modes(list(modes))
            return
        self.s = np.asarray(s, dtype=complex).reshape(-1)
        m = len(self.s)
        self.coordinates, self.shafts = tuple(coordinates), tuple(shafts)
        self.damped = (np.zeros(m, bool) if damped is None
                       else np.broadcast_to(np.asarray(damped, bool), (m,)).copy())
        dtype = complex if self.damped.any() else float
        self.shapes = np.asarray(shapes, dtype=complex).reshape(m, len(self.coordinates)) \
            if dtype is complex else np.real(np.asarray(shapes)).astype(float).reshape(
                m, len(self.coordinates))
        self.shaft_torques = np.asarray(shaft_torques, dtype=complex).reshape(
            m, len(self.shafts)) if dtype is complex else np.real(
                np.asarray(shaft_torques)).astype(float).reshape(m, len(self.shafts))
        self.rigid_body = (np.zeros(m, bool) if rigid_body is None
                           else np.asarray(rigid_body, bool).reshape(m).copy())
        self._clear_sensitivity()

    # -- construction -------------------------------------------------------------------
    def _clear_sensitivity(self):
        self.sensitivity_parameters = ()
        self.ds = None
        self.parameter_values = None
        self.clusters = None
        self._views = None

    def _from_modes(self, modes):
        """Arrays from Mode objects (legacy construction and the ``modes`` setter)."""
        first = modes[0] if modes else None
        self.coordinates = tuple(first.shape) if first else ()
        self.shafts = tuple(first.shaft_torque) if first else ()
        self.damped = np.array([bool(x.damped) for x in modes], bool)
        dtype = complex if self.damped.any() else float
        self.s = np.array([complex(x.eigenvalue) for x in modes], complex)
        cast = complex if dtype is complex else (lambda z: float(np.real(z)))
        self.shapes = np.array([[cast(x.shape[c]) for c in self.coordinates] for x in modes],
                               dtype).reshape(len(modes), len(self.coordinates))
        self.shaft_torques = np.array([[cast(x.shaft_torque[h]) for h in self.shafts]
                                       for x in modes], dtype).reshape(len(modes),
                                                                       len(self.shafts))
        self.rigid_body = np.array([bool(x.rigid_body) for x in modes], bool)
        self._clear_sensitivity()
        if modes and any(x.sensitivity is not None for x in modes):
            raise RotortrainError("ModalResult(modes=...): attach sensitivities to the result "
                                  "(attach_sensitivities), not to Mode objects")

    @classmethod
    def from_arrays(cls, model, solver, rpm, s, shapes, coordinates, shafts, stiffness,
                    damping, shaft_ends, rigid_body=None, damped=None, count=None, fmax=None,
                    diagnostics=None, normalised=False, no_damping=False):
        """A sorted, selected result from unsorted eigen-solutions (both back-ends).

        s [m]; shapes [m, n] over ``coordinates`` (normalised here unless ``normalised``);
        shaft torques (k + s c)(x[second] - x[first]) from ``stiffness``, ``damping`` [h]
        (N m/rad, N m s/rad) and ``shaft_ends`` int [h, 2] (column of first / second end).
        Sorting and selection as ``sort_and_select``. ``no_damping``: the model carries no
        damper (``Model.damped`` False), so Re s within round-off of 0 is set to exactly 0
        (``conservative_s``)."""
        s = np.asarray(s, complex).reshape(-1)
        keep = select_order(s, count, fmax)
        damped_all = (np.zeros(len(s), bool) if damped is None
                      else np.broadcast_to(np.asarray(damped, bool), s.shape))
        x = np.asarray(shapes)[keep]
        if not damped_all[keep].any():
            x = np.real(x).astype(float)
        if not normalised:
            x = linf_normalise_rows(x)
        sk = conservative_s(s[keep]) if no_damping else s[keep] + 0.0
        ends = np.asarray(shaft_ends, int).reshape(-1, 2)
        twist = x[:, ends[:, 1]] - x[:, ends[:, 0]]
        k, c = np.asarray(stiffness, float)[None, :], np.asarray(damping, float)[None, :]
        # real shapes (undamped: s = i w or a real divergence root, no damper acting): the
        # real part of (k + s c) twist is (k + Re(s) c) twist, in real arithmetic
        gain = k + (sk.real if np.isrealobj(x) else sk)[:, None] * c
        torque = gain * twist + 0.0
        rb = np.zeros(len(s), bool) if rigid_body is None else np.asarray(rigid_body, bool)
        return cls(model, solver, rpm, diagnostics=diagnostics, s=sk, shapes=x,
                   coordinates=coordinates, shaft_torques=torque, shafts=shafts,
                   rigid_body=rb[keep], damped=damped_all[keep])

    # -- the mode views -----------------------------------------------------------------
    @property
    def modes(self) -> list[Mode]:
        """Mode views (dicts keyed by coordinate and shaft), built on first use."""
        if self._views is None:
            self._views = [self._view(i) for i in range(len(self.s))]
        return self._views

    @modes.setter
    def modes(self, modes):
        modes = list(modes)
        position = {id(v): i for i, v in enumerate(self._views or ())}
        if self._views is not None and all(id(x) in position for x in modes):
            self.take([position[id(x)] for x in modes])       # a selection of our own views
        else:
            self._from_modes(modes)

    def _view(self, i) -> Mode:
        damped = bool(self.damped[i])
        cast = complex if damped else float
        row, trow = self.shapes[i].tolist(), self.shaft_torques[i].tolist()
        mode = Mode(eigenvalue=complex(self.s[i]),
                    shape={c: cast(v) for c, v in zip(self.coordinates, row)},
                    shaft_torque={h: cast(v) for h, v in zip(self.shafts, trow)},
                    rigid_body=bool(self.rigid_body[i]), damped=damped, index=i + 1)
        if self.ds is not None:
            values, normalised, damping = self._sensitivity_row(i)
            mode.sensitivity = dict(zip(self.sensitivity_parameters, values))
            mode.sensitivity_normalised = dict(zip(self.sensitivity_parameters, normalised))
            mode.sensitivity_damping = damping
            mode.sensitivity_note = self._sensitivity_note(i)
        return mode

    def take(self, indices):
        """Keep the modes ``indices`` (in that order), e.g. a trimmed selection."""
        idx = np.asarray(indices, int).reshape(-1)
        self.s, self.shapes = self.s[idx], self.shapes[idx]
        self.shaft_torques, self.rigid_body = self.shaft_torques[idx], self.rigid_body[idx]
        self.damped = self.damped[idx]
        if self.ds is not None:
            self.ds, self.clusters = self.ds[idx], self.clusters[idx]
        self._views = None
        return self

    def truncate(self, keep):
        """Keep the first ``keep`` modes."""
        return self.take(np.arange(min(int(keep), len(self.s))))

    # -- arrays and summaries -----------------------------------------------------------
    @property
    def frequencies_hz(self) -> np.ndarray:
        """Damped frequencies Im(s)/2pi, Hz [m]."""
        return self.s.imag / (2.0 * math.pi)

    @property
    def eigenvalues(self) -> np.ndarray:
        return self.s.copy()

    @property
    def omega_rad_s(self) -> np.ndarray:
        return np.abs(self.s)

    @property
    def damping_ratios(self) -> np.ndarray:
        mag = np.abs(self.s)
        with np.errstate(invalid="ignore", divide="ignore"):
            z = np.where(mag == 0.0, 0.0, -self.s.real / np.where(mag == 0.0, 1.0, mag))
        return z + 0.0

    def __len__(self):
        return len(self.s)

    def __iter__(self):
        return iter(self.modes)

    def __getitem__(self, i):
        """The Mode view of row i: ``result[i]`` is printed as mode i + 1 (``labels[i]``)."""
        return self.modes[i]

    # -- sensitivities ------------------------------------------------------------------
    def attach_sensitivities(self, ds, parameters, parameter_values, clusters=None):
        """Store ds/dp (complex [m, p], 1/s per unit p) for ``parameters`` [p] with their
        values (dict or [p]) and each mode's cluster size (1: simple root)."""
        parameters = tuple(parameters)
        ds = np.asarray(ds, complex).reshape(len(self.s), len(parameters))
        if isinstance(parameter_values, dict):
            parameter_values = [parameter_values[k] for k in parameters]
        self.sensitivity_parameters = parameters
        self.ds = ds.copy()
        self.parameter_values = np.asarray(parameter_values, float)
        self.clusters = (np.ones(len(self.s), int) if clusters is None
                         else np.asarray(clusters, int).reshape(len(self.s)).copy())
        self._views = None

    @property
    def sensitivity(self) -> np.ndarray | None:
        """[m, p]: d lambda/dp (real modes, lambda = w^2, rad^2/s^2 per unit p) or ds/dp
        (complex-shape modes, 1/s per unit p), as in ``_sensitivity_row``."""
        if self.ds is None:
            return None
        return np.array([self._sensitivity_row(i)[0] for i in range(len(self.s))],
                        dtype=complex if self.damped.any() else float).reshape(self.ds.shape)

    @property
    def sensitivity_normalised(self) -> np.ndarray | None:
        """[m, p]: (p/lambda) d lambda/dp or (p/s) ds/dp."""
        if self.ds is None:
            return None
        return np.array([self._sensitivity_row(i)[1] for i in range(len(self.s))],
                        dtype=complex if self.damped.any() else float).reshape(self.ds.shape)

    def _sensitivity_row(self, i):
        """(values, normalised, damping dict or None) of mode i. The shared convention: real
        modes report d lambda/dp (lambda = -s^2 = w^2) and (p/lambda) d lambda/dp, with a
        damper's complex ds/dp kept apart; complex-shape modes ds/dp and (p/s) ds/dp."""
        s, damped = complex(self.s[i]), bool(self.damped[i])
        values, normalised, damping = [], [], {}
        for key, d, p in zip(self.sensitivity_parameters, self.ds[i].tolist(),
                             self.parameter_values.tolist()):
            d = complex(d)
            if not damped and key.split(".")[-1] in _DAMPING_FIELDS:
                damping[key] = d
            if damped:
                values.append(d)
                normalised.append(0j if s == 0 else p * d / s)
            else:
                lam = -(s ** 2).real
                dlam = float((-2.0 * s * d).real)
                values.append(dlam)
                normalised.append(0.0 if lam == 0 else p * dlam / lam)
        return values, normalised, damping or None

    def _sensitivity_note(self, i):
        s = complex(self.s[i])
        if s == 0 and not self.rigid_body[i]:
            # a zero-stiffness mechanism (a free hinge at rest): d lambda/dp = -2 s ds/dp is
            # 0 by construction at s = 0, right for the masses and stiffnesses that keep the
            # mechanism but not for the lag spring (lambda rises as k_xi / J_xixi) or the speed
            return ("0 Hz mechanism (free lag hinge at rest): these values come "
                    "from ds/dp at s = 0 and are NOT d lambda/dp for ROTOR.k_xi, "
                    "which lifts the mode linearly (lambda ~ k_xi / J_xixi)")
        if self.clusters[i] > 1:
            return (f"repeated root (cluster of {int(self.clusters[i])} within 1e-6): "
                    "derivatives of the branches the perturbation splits, ascending")
        return None

    # -- JSON -----------------------------------------------------------------------------
    def to_dict(self) -> dict:
        out = {"model": self.model, "solver": self.solver, "rpm": float(self.rpm),
               "modes": [self._mode_dict(i) for i in range(len(self.s))],
               "diagnostics": self.diagnostics}
        if self.referred_to is not None:         # only then: the default JSON is unchanged
            out["referred_to"] = self.referred_to
        if self.normalisation != "linf":
            out["normalisation"] = self.normalisation
        return out

    def _mode_dict(self, i) -> dict:
        damped = bool(self.damped[i])
        s = complex(self.s[i])

        def nums(row):          # + 0.0: no negative zero in the JSON
            if damped:
                return [[z.real + 0.0, z.imag + 0.0] for z in np.asarray(row, complex).tolist()]
            return (np.real(row).astype(float) + 0.0).tolist()

        mag = abs(s)
        out = {
            "index": i + 1,
            "frequency_hz": s.imag / (2.0 * math.pi) + 0.0,
            "omega_rad_s": mag,
            "damping_ratio": 0.0 if mag == 0.0 else -s.real / mag + 0.0,
            "rigid_body": bool(self.rigid_body[i]),
            "shape": dict(zip(self.coordinates, nums(self.shapes[i]))),
            "shaft_torque": dict(zip(self.shafts, nums(self.shaft_torques[i]))),
            "eigenvalue": [float(s.real) + 0.0, float(s.imag) + 0.0],
        }
        if self.ds is not None:
            values, normalised, damping = self._sensitivity_row(i)
            out["sensitivity"] = dict(zip(self.sensitivity_parameters, nums(values)))
            out["sensitivity_normalised"] = dict(zip(self.sensitivity_parameters,
                                                     nums(normalised)))
            note = self._sensitivity_note(i)
            if note:
                out["sensitivity_note"] = note
            if damping:
                out["sensitivity_damping"] = {k: [v.real + 0.0, v.imag + 0.0]
                                              for k, v in damping.items()}
        return out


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


def select_order(s, count=None, fmax=None) -> np.ndarray:
    """Indices that list eigenvalues ``s`` as ``sort_and_select`` lists modes: ascending
    frequency Im(s)/2pi, ties by |s| (stable), the first ``count`` or those with f <= fmax."""
    s = np.asarray(s, complex).reshape(-1)
    freq = s.imag / (2.0 * math.pi)
    order = np.lexsort((np.abs(s), freq))
    if count is not None:
        order = order[: int(count)]
    if fmax is not None:
        order = order[freq[order] <= fmax]
    return order


def linf_normalise_rows(x: np.ndarray) -> np.ndarray:
    """``linf_normalise`` applied to every row of x [m, n] (same rules, vectorised); a row
    of zeros stays zeros (a mode with every coordinate at rest: a shaft with inertia between
    two disks at rest moves inside only)."""
    x = np.asarray(x)
    if x.size == 0:
        return x.copy() + 0.0
    mags = np.abs(x)
    big = mags.max(axis=1)
    if not np.all(big > 0):
        out = np.zeros_like(x) + 0.0
        moving = big > 0
        if np.any(moving):
            out[moving] = linf_normalise_rows(x[moving])
        return out
    rows = np.arange(x.shape[0])
    tied = mags >= ((1.0 - 1e-10) * big)[:, None]
    k = np.argmax(tied, axis=1)
    j = np.argmax(mags, axis=1)
    out = x * (mags[rows, k] / x[rows, k])[:, None] / big[:, None]
    out[rows, j] = out[rows, j] / np.abs(out[rows, j])
    over = np.abs(out) > 1.0
    out[over] = out[over] / np.abs(out[over])
    out[rows, k] = np.minimum(np.abs(out[rows, k]), 1.0)
    return out + 0.0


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
