"""TMM forced response (issue 15): the tree recursion with the excitation as a load term.

``transfer(model, excite, measure, s)`` solves D(s) X = F at complex Laplace values s (1/s)
with the loads of ``common.response.loads`` and returns the measured quantities of
``common.response.probes`` [len(s), measured]; ``response`` is that at s = 2 pi i f (Hz)
with the grid's checks, the resonance flag of an undamped model and, on request, modal
damping. Never a matrix: each s is one leaf-to-top elimination with the loads carried as
torques on the attachments, solved at the root and back-substituted for the angles
(``_response_kernels.forced``, a ``prange`` over the grid).

Conventions (``rotortrain.common.response``): a disk torque acts on its station; a rigid
blade's tip couple does work on hub angle - lag angle (xi lags, eq. 35), so ``ROTOR.lag`` (the
couple F on every blade) puts N F on the hub and -N F on the collective coordinate xi0
(xi_m = xi0 + ..., eq. 42) or -F on every blade station ('blades'); ``ROTOR.bladeK`` puts F
on the hub and -F on xi0 (or on blade K). Flexible blades: ``tmm.response_flexible``. The non-collective multiblade coordinates (cyclic pairs, the differential
coordinate) do not couple to the hub (eq. 46-48): they never move a disk or a shaft, the only
measured quantities, and are left out of the solve. Shaft torques (k + s c)(X_second -
X_first); an elastic mesh's (K + s c)(X_second / ratio - X_first); a shaft with inertia's
torque at the first end of ``between``, as in ``modes``.

Modal damping (``modal_damping = zeta``): the receptance by superposition of the TMM's own
real modes (``tmm.modes``), zeta on every elastic mode, rigid-body (zero-frequency) modes
undamped; a model whose modes are not real (element dampers, 'mbc' cyclic pairs at speed) is
refused, and so are shafts with inertia and flexible blades with it (not built here yet).
"""
from __future__ import annotations

import math

import numpy as np

from rotortrain.common import RotortrainError
from rotortrain.common.response import (MAX_FREQUENCIES, FrequencyResponse, check_frequencies,
                                        loads, probes)
from rotortrain.common.results import check_rpm

from ._compile import BLADE, DGROUND, DSHAFT, compile_model

RESONANCE_RTOL = 1e-9       # a grid point this close (relative) to a natural frequency
_TWO_PI = 2.0 * math.pi


def transfer(model, excite, measure, s, rpm=0.0, rotor=None, blades="rigid", steps=None):
    """The measured quantities [len(s), measured] (rad or N m per the loads' amplitudes) of
    D(s) X = F at complex Laplace values ``s`` (1/s); ``excite`` / ``measure`` as in
    ``common.response.loads`` / ``probes``. s = 0 is refused on a model without static
    stiffness (free, or a blade without lag stiffness); at a root of det D(s) the values are
    those of the guarded pivot (huge), not a steady state."""
    check_rpm(rpm)
    loads_, probes_ = loads(model, excite), probes(model, measure)
    s = _check_s(s)
    plan = _plan(model, rpm, rotor, blades, steps, loads_, probes_)
    if np.any(s == 0):
        _check_static(model, plan.cm)
    return plan.solve(s)


def response(model, excite, measure, frequencies_hz, rpm=0.0, rotor=None, blades="rigid",
             modal_damping=None, steps=None) -> FrequencyResponse:
    """Steady-state harmonic response at ``frequencies_hz`` (Hz): the complex amplitudes of
    the measured disk angles (rad) and shaft / mesh torques (N m), as FrequencyResponse.

    rpm (rev/min), rotor (representation) and blades as in ``tmm.modes``; modal_damping:
    the damping ratio zeta >= 0 of every elastic mode (undamped lumped models only, see the
    module docstring). An undamped model at a grid point within 1e-9 relative of one of its
    natural frequencies: that point is ``resonant`` (values NaN)."""
    check_rpm(rpm)
    f = check_frequencies(model, frequencies_hz)
    loads_, probes_ = loads(model, excite), probes(model, measure)
    plan = _plan(model, rpm, rotor, blades, steps, loads_, probes_)
    cm = plan.cm
    if f[0] == 0.0:
        _check_static(model, cm)
    s = 2j * np.pi * f
    zeta = _check_zeta(modal_damping)
    diag = {"method": "TMM: tree recursion (impedance form) with the excitation as a load "
                      "term, solved at the root, angles back-substituted; one elimination "
                      "per frequency", "rotor": cm.representation}
    if zeta is not None:
        _check_modal(model, cm, plan.flexible)
        values, diag["modal_damping"] = plan.modal(model, rpm, rotor, s, zeta)
        diag["method"] = ("TMM: modal superposition of the TMM's real modes (tmm.modes), "
                          f"modal damping {zeta:g} on every elastic mode")
    else:
        values = plan.solve(s)
    resonant = None
    if (zeta is None or zeta == 0.0) and not _element_damped(model, cm, plan.flexible):
        resonant, fn = _resonances(model, rpm, rotor, f, blades, steps)
        diag["undamped"] = True
        if np.any(resonant):
            diag["resonance_natural_frequencies_hz"] = fn
    return FrequencyResponse.of(model, "tmm", rpm, loads_, probes_, f, values,
                                resonant=resonant, diagnostics=diag)


def _check_s(s):
    s = np.ascontiguousarray(np.asarray(s, dtype=complex).reshape(-1))
    if s.size == 0:
        raise RotortrainError("transfer: no Laplace value s given")
    if s.size > MAX_FREQUENCIES:
        raise RotortrainError(f"transfer: {s.size} values of s are above the limit of "
                              f"{MAX_FREQUENCIES} (each is one solve)")
    if not np.all(np.isfinite(s)):
        raise RotortrainError("transfer: the Laplace values s must be finite (1/s)")
    return s


def _plan(model, rpm, rotor, blades, steps, loads_, probes_):
    """The Plan of a rigid-blade (or rotorless) model, or the FlexiblePlan."""
    from rotortrain.common.blade import check_blade_model, choose_representation

    representation = choose_representation(model, rotor) if model.rotors else None
    if check_blade_model(model, blades, representation) == "flexible":
        from .response_flexible import FlexiblePlan

        return FlexiblePlan(model, rpm, representation, steps, loads_, probes_)
    return Plan(model, compile_model(model, rpm, rotor, distributed=True), loads_, probes_)


def _check_static(model, cm):
    if cm.n_rigid:
        raise RotortrainError(f"s = 0 (0 Hz): model {model.name!r} is free (no grounded disk); "
                              "it has no steady state at 0 Hz")
    if len(cm.free_blades):
        raise RotortrainError(f"s = 0 (0 Hz): blade coordinate "
                              f"{cm.names[cm.disk_of[cm.free_blades[0]]]!r} has no lag "
                              "stiffness (lag_spring 0 at rest): no steady state at 0 Hz")


def _check_zeta(zeta):
    if zeta is None:
        return None
    if isinstance(zeta, bool) or not isinstance(zeta, (int, float, np.floating)) \
            or not math.isfinite(zeta) or zeta < 0:
        raise RotortrainError(f"modal_damping must be a finite damping ratio >= 0 (got "
                              f"{zeta!r})")
    return float(zeta)


def _element_damped(model, cm, flexible=False):
    if flexible:
        from ._flex_setup import effectively_damped

        return effectively_damped(model)
    return bool(model.damped or np.any(cm.damping.c_disk > 0) or cm.cyclic_damped)


def _check_modal(model, cm, flexible):
    if flexible:
        raise RotortrainError(
            "modal_damping with flexible blades is not available in the TMM back-end yet "
            "(use --solver fem, or --blades rigid)")
    if _element_damped(model, cm):
        raise RotortrainError(
            "modal_damping: the model has element dampers (disk, shaft, mesh or lag), so its "
            "modes are not real: modal damping applies to undamped models only (drop the "
            "dampers or modal_damping)")
    if len(cm.cyclic):
        raise RotortrainError(
            "modal_damping: the 'mbc' cyclic pairs are gyroscopic at rpm > 0 (Coriolis "
            "terms), so the modes are not real: use rotor 'collective' or 'blades', or rpm 0")
    if cm.distributed:
        raise RotortrainError(
            "modal_damping with shafts with inertia is not available in the TMM back-end yet "
            "(use --solver fem)")


def _resonances(model, rpm, rotor, f, blades="rigid", steps=None):
    """(resonant [f] bool, natural frequencies Hz near the flagged points) of an undamped
    model: the grid points within RESONANCE_RTOL of a natural frequency (tmm.modes)."""
    from .modes import modes

    top = float(f[-1]) * (1.0 + 2.0 * RESONANCE_RTOL)
    fn = np.sort(np.abs(modes(model, rpm=rpm, fmax=top, rotor=rotor, blades=blades,
                               steps=steps).s.imag) / _TWO_PI)
    resonant = np.zeros(len(f), bool)
    near = []
    if fn.size:
        j = np.clip(np.searchsorted(fn, f), 1, fn.size) - 1
        for cand in (j, np.minimum(j + 1, fn.size - 1)):
            hit = np.abs(f - fn[cand]) <= RESONANCE_RTOL * np.maximum(fn[cand], 0.0)
            resonant |= hit
            near += [float(x) for x in fn[cand][hit]]
    return resonant, sorted(set(near))


class Plan:
    """The loads on the stations, the stations to read and how every probe is formed."""

    flexible = False

    def __init__(self, model, cm, loads_, probes_):
        self.cm = cm
        nf = len(cm.tree.kind)
        station = {cm.names[cm.disk_of[i]]: int(i) for i in cm.real}
        self.station = station
        b = np.zeros(nf, complex)
        rotors = {r.id: r for r in model.rotors}
        for ld in loads_:
            if ld.kind == "disk":
                if ld.element in station:           # a disk at rest: reacted by the ground
                    b[station[ld.element]] += ld.amplitude
                continue
            if self.flexible:                       # (the blades' loads: FlexiblePlan)
                continue
            r = rotors[ld.element]
            n = r.blades if ld.kind == "lag" else 1
            if r.hub in station:
                b[station[r.hub]] += n * ld.amplitude
            if cm.representation == "blades":
                which = range(1, r.blades + 1) if ld.kind == "lag" else (ld.blade,)
                for k in which:                 # tip rotation psi - xi: -F on xi
                    b[station[f"{r.id}.blade{k}"]] -= ld.amplitude
            else:                                   # collective coordinate xi0
                b[station[f"{r.id}.xi0"]] -= n * ld.amplitude
        self.b = b
        self.sel, self.forms = [], []
        col = {}

        def read(name):
            if name not in station:
                return -1
            i = station[name]
            if i not in col:
                col[i] = len(self.sel)
                self.sel.append(i)
            return col[i]

        shafts = {x.id: (q, x) for q, x in enumerate(model.shafts)}
        gears = {g.id: g for g in model.gears}
        dsh = {h: (i, first) for i, h, first in cm.dshafts}
        for p in probes_:
            if p.kind == "disk":
                self.forms.append(("disk", read(p.id)))
            elif p.kind == "mesh":
                g = gears[p.id]
                self.forms.append(("mesh", read(g.between[0]), read(g.between[1]),
                                   g.mesh_stiffness, g.mesh_damping, g.ratio))
            else:
                h, sh = shafts[p.id]
                if h in dsh:                        # a shaft with inertia: the kernel's ends
                    i, parent_first = dsh[h]
                    if i not in col:
                        col[i] = len(self.sel)
                        self.sel.append(i)
                    self.forms.append(("dshaft", col[i], parent_first))
                else:
                    self.forms.append(("mesh", read(sh.between[0]), read(sh.between[1]),
                                       sh.stiffness, sh.damping, 1.0))
        self.sel = np.array(self.sel, np.int64)

    def hub_terms(self, s):
        """(hub stations [r], impedances [len(s), r] N m/rad, loads [len(s), r] N m) of the
        frequency-dependent hub elements (none here: rigid blades are tree stations)."""
        return np.zeros(0, np.int64), np.zeros((len(s), 0), complex), np.zeros((len(s), 0),
                                                                               complex)

    def solve(self, s):
        """[len(s), probes] by the load-term recursion at every s."""
        from . import _coldstart, _response_kernels

        _coldstart.notice(_response_kernels.forced)
        cm = self.cm
        q = max(len(self.sel), 1)
        sel = self.sel if len(self.sel) else np.zeros(1, np.int64)
        x = np.zeros((len(s), q), complex)
        tau = np.zeros_like(x)
        tp = np.zeros_like(x)
        hubs, zh, bh = self.hub_terms(s)
        _response_kernels.forced(cm.ints, cm.flts, s, self.b, hubs, zh, bh, sel, x, tau, tp)
        return self._assemble(s, x, tau, tp)

    def _assemble(self, s, x, tau=None, tp=None):
        out = np.zeros((len(s), len(self.forms)), complex)
        zero = np.zeros(len(s), complex)
        col = lambda k: zero if k < 0 else x[:, k]       # noqa: E731 (a disk at rest: 0)
        for j, form in enumerate(self.forms):
            if form[0] == "disk":
                out[:, j] = col(form[1])
            elif form[0] == "mesh":
                _, a, b, k, c, ratio = form
                out[:, j] = (k + s * c) * (col(b) / ratio - col(a))
            else:
                _, k, parent_first = form
                out[:, j] = tp[:, k] if parent_first else tau[:, k]
        return out

    def modal(self, model, rpm, rotor, s, zeta):
        """[len(s), probes] by superposition of the real modes of ``tmm.modes`` with the
        damping ratio zeta on every elastic mode; (values, diagnostics)."""
        from .modes import modes

        cm, t = self.cm, self.cm.tree
        res = modes(model, rpm=rpm, rotor=rotor)
        omega = np.abs(res.s.imag)
        phi = np.asarray(res.shapes.real, float)[:, cm.disk_of]    # [m, stations]
        real = cm.real
        mass = (phi[:, real] ** 2) @ t.inertia[real]
        blade = np.flatnonzero(t.kind == BLADE)
        if blade.size:
            mass -= 2.0 * (phi[:, blade] * phi[:, t.parent[blade]]) @ t.m_par[blade]
        force = phi @ self.b
        # clusters of equal frequencies: their shapes need not be mass-orthogonal
        edges = np.flatnonzero(np.diff(omega) > 1e-8 * np.maximum(omega[1:], 1e-300)) + 1
        groups = np.split(np.arange(len(omega)), edges)
        x = np.zeros((len(s), max(len(self.sel), 1)), complex)
        for g in groups:
            ph = phi[g]
            w = float(np.mean(omega[g]))
            if len(g) == 1:
                coef = (force[g] / mass[g])[:, None] * ph[:, self.sel]     # [1, q]
            else:
                gm = (ph[:, real] * t.inertia[real]) @ ph[:, real].T
                if blade.size:
                    cpl = (ph[:, blade] * t.m_par[blade]) @ ph[:, t.parent[blade]].T
                    gm -= cpl + cpl.T
                coef = np.linalg.solve(gm, force[g])[:, None] * ph[:, self.sel]
            denom = s * s + (2.0 * zeta * w * s if w > 0 else 0.0) + w * w
            x += (1.0 / denom)[:, None] * np.sum(coef, axis=0)[None, :]
        diag = {"zeta": zeta, "modes": int(len(omega)),
                "rigid_body_modes": int(np.count_nonzero(omega == 0)),
                "repeated_frequency_groups": int(sum(len(g) > 1 for g in groups))}
        return self._assemble(s, x), diag
