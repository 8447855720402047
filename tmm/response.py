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
refused. Shafts with inertia and flexible blades (infinite spectra): the modes up to
MODAL_CUTOFF x the top frequency with zeta, the rest by the exact static residual
(``Plan.modal``; flexible blades: ``response_flexible.FlexiblePlan``), as ``fem.response``.
"""
from __future__ import annotations

import math

import numpy as np

from rotortrain.common import RotortrainError
from rotortrain.common.response import (MAX_FREQUENCIES, MODAL_CUTOFF, FrequencyResponse,
                                        check_frequencies, check_modal_damping, loads, probes)
from rotortrain.common.results import check_rpm

from ._compile import BLADE, DGROUND, DSHAFT, compile_model

RESONANCE_RTOL = 1e-9       # a grid point this close (relative) to a natural frequency
CLUSTER = 1e-6              # modal damping: frequencies this close (relative) are one cluster
SPLIT_RATIO = 0.5           # free models: rigid-body split where elastic < this x rigid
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
    the damping ratio zeta >= 0 of every elastic mode (undamped models only, see the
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
    zeta = check_modal_damping(modal_damping)
    diag = {"method": "TMM: tree recursion (impedance form) with the excitation as a load "
                      "term, solved at the root, angles back-substituted; one elimination "
                      "per frequency", "rotor": cm.representation}
    if zeta is not None:
        _check_modal(model, cm, plan.flexible)
        values, diag["modal_damping"] = plan.modal(model, rpm, rotor, s, zeta, float(f[-1]))
        diag["method"] = ("TMM: modal superposition of the TMM's real modes (tmm.modes), "
                          f"modal damping {zeta:g} on every elastic mode")
    else:
        values = plan.solve(s)
        diag.update(plan.low_frequency(s))
    resonant = None
    if (zeta is None or zeta == 0.0) and not _element_damped(model, cm, plan.flexible):
        resonant = _resonances(model, cm, rpm, rotor, f, plan.flexible, steps)
        diag["undamped"] = True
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
    if steps is not None:
        raise RotortrainError("steps: Magnus integration steps per flexible blade, for "
                              "blades='flexible' only")
    return Plan(model, compile_model(model, rpm, rotor, distributed=True), loads_, probes_)


def _check_static(model, cm):
    if cm.n_rigid:
        raise RotortrainError(f"s = 0 (0 Hz): model {model.name!r} is free (no grounded disk); "
                              "it has no steady state at 0 Hz")
    if len(cm.free_blades):
        raise RotortrainError(f"s = 0 (0 Hz): blade coordinate "
                              f"{cm.names[cm.disk_of[cm.free_blades[0]]]!r} has no lag "
                              "stiffness (lag_spring 0 at rest): no steady state at 0 Hz")


def _element_damped(model, cm, flexible=False):
    if flexible:
        from ._flex_setup import effectively_damped

        return effectively_damped(model)
    return bool(model.damped or np.any(cm.damping.c_disk > 0) or cm.cyclic_damped)


def _check_modal(model, cm, flexible):
    if _element_damped(model, cm, flexible):
        raise RotortrainError(
            "modal_damping: the model has element dampers (disk, shaft, mesh or lag), so its "
            "modes are not real: modal damping applies to undamped models only (drop the "
            "dampers or modal_damping)")
    if len(cm.cyclic):
        raise RotortrainError(
            "modal_damping: the 'mbc' cyclic pairs are gyroscopic at rpm > 0 (Coriolis "
            "terms), so the modes are not real: use rotor 'collective' or 'blades', or rpm 0")


def _resonances(model, cm, rpm, rotor, f, flexible, steps):
    """resonant [f] bool of an undamped model: the grid points within RESONANCE_RTOL of a natural frequency. Rigid blades (and
    shafts with inertia): the tree's Sturm / Wittrick-Williams count differs across the band
    f (1 -+ RESONANCE_RTOL) (``_response_kernels.counts``, at the grid points and then across
    the bands of the points next to a jump; no root is searched), the 'mbc'
    cyclic pairs at speed by their roots; flexible blades: the roots of ``tmm.modes``."""
    lo = (_TWO_PI * f * (1.0 - RESONANCE_RTOL)) ** 2
    hi = (_TWO_PI * f * (1.0 + RESONANCE_RTOL)) ** 2
    fn = np.zeros(0)
    if flexible:
        from .modes import modes

        top = float(f[-1]) * (1.0 + 2.0 * RESONANCE_RTOL)
        fn = np.abs(modes(model, rpm=rpm, fmax=top, rotor=rotor, blades="flexible",
                          steps=steps).s.imag) / _TWO_PI
        resonant = np.zeros(len(f), bool)
    else:
        from . import _response_kernels

        def count(lams):
            out = np.zeros(len(lams), np.int64)
            _response_kernels.counts(cm.ints, cm.flts, np.ascontiguousarray(lams), out)
            return out

        # only next to a jump of the count between grid points can a root be that close
        n = count((_TWO_PI * f) ** 2)
        near = np.zeros(len(f), bool)
        near[:-1] |= n[1:] != n[:-1]
        near[1:] |= n[1:] != n[:-1]
        near[[0, -1]] = True
        idx = np.flatnonzero(near)
        resonant = np.zeros(len(f), bool)
        resonant[idx] = count(hi[idx]) != count(lo[idx])
        if len(cm.cyclic):
            from ._cyclic_kernels import cyclic_modes

            fn = np.abs(cyclic_modes(cm.cyclic)[0].imag) / _TWO_PI
    for x in fn:
        resonant |= np.abs(f - x) <= RESONANCE_RTOL * x
    return resonant


class Plan:
    """The loads on the stations, the stations to read and how every probe is formed."""

    flexible = False

    def __init__(self, model, cm, loads_, probes_):
        self.cm = cm
        self.model_ref = model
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
        none = np.zeros((0, len(self.b)), complex)
        _response_kernels.forced(cm.ints, cm.flts, s, self.b, none,
                                 np.zeros((len(s), 0), complex), hubs, zh, bh, sel, x, tau, tp)
        out = self._assemble(s, x, tau, tp)
        split = self._rigid_split(s)
        self.split_points = 0
        if split is None:
            return out
        # solved again with the rigid-body motion split off where it dominates (the elastic
        # part below SPLIT_RATIO of it, ~ below f1 / sqrt(2)); above, the split would cancel
        bl, cl, alpha, phi0 = split
        ph = phi0[sel]
        elastic = np.max(np.abs(x - alpha[:, None] * ph[None, :]), axis=1)
        dominated = elastic < SPLIT_RATIO * np.abs(alpha) * np.max(np.abs(ph))
        use = dominated.copy()                  # and every point below (as fem.response)
        if np.any(dominated):
            use |= np.abs(s) <= np.max(np.abs(s[dominated]))
        t = cm.tree
        scale = np.finfo(float).eps * float(np.max(np.concatenate([t.k_par, t.k_ground]))) \
            * float(np.max(np.abs(phi0))) ** 2 / float(np.sum(t.inertia * phi0 ** 2))
        use = np.flatnonzero(use | (scale / np.abs(s) ** 2 > 1e-3))   # unsplit: no judge
        self.split_points = int(use.size)
        if not use.size:
            return out
        su = np.ascontiguousarray(s[use])
        xu, tu, pu = (np.zeros((len(use), q), complex) for _ in range(3))
        _response_kernels.forced(cm.ints, cm.flts, su, self.b, bl, np.ascontiguousarray(cl[use]),
                                 hubs, np.ascontiguousarray(zh[use]),
                                 np.ascontiguousarray(bh[use]), sel, xu, tu, pu)
        part = self._assemble(su, xu, tu, pu)
        for j, form in enumerate(self.forms):       # the rigid part: angles only (no twist)
            if form[0] == "disk" and form[1] >= 0:
                part[:, j] += alpha[use] * phi0[self.sel[form[1]]]
        out[use] = part
        return out

    def low_frequency(self, s):
        """Diagnostics of the rigid-body split: split (a free model), or on a free model not
        split (flexible blades, shafts with inertia) the estimated relative error of its
        torques at the points where it exceeds 1e-10: 10 eps k_max / (|s|^2 J), J the
        stations' rigid-body inertia (the cancellation of a twist ~ (f / f1)^2 of the
        rigid-body angles)."""
        cm, t = self.cm, self.cm.tree
        if cm.n_rigid != 1:
            return {}
        if self._rigid_split(s[:1]) is not None:
            n = getattr(self, "split_points", 0)
            return {"rigid_body_split_points": n, **({"rigid_body_split": (
                "below the first elastic mode of this free model the rigid-body motion is "
                "solved exactly (total inertia through the gear ratios) and the elastic part "
                "with the self-equilibrated load")} if n else {})}
        from rotortrain.common import rigid_body_shape

        rb = rigid_body_shape(self.model_ref)
        phi0 = np.array([rb.get(n, 0.0) for n in cm.names])[cm.disk_of]
        inertia = float(np.sum(_station_weights(cm) * phi0 ** 2))
        kmax = float(np.max(np.concatenate([t.k_par, t.k_ground, [0.0]])))
        est = 10.0 * np.finfo(float).eps * kmax / (np.abs(s) ** 2 * inertia)
        bad = est > 1e-10
        if not np.any(bad):
            return {}
        return {"low_frequency_not_split": (
            "free model far below its first elastic mode, rigid-body motion not split off "
            "here (" + ("flexible blades" if self.flexible else "shafts with inertia") +
            "): shaft torques (and, flexible blades, disk angles) lose digits; estimated "
            "relative torque error at these points"),
            "low_frequency_hz": [float(x) for x in (np.abs(s[bad]) / _TWO_PI)],
            "low_frequency_torque_error_estimate": [float(x) for x in est[bad]]}

    def _rigid_split(self, s):
        """A free model's rigid-body motion split off exactly: (bl [2, nf], cl [len(s), 2],
        alpha [len(s)], phi0 [nf]) for ``forced``, or None (grounded, s = 0, flexible blades,
        shafts with inertia: not split, see ``low_frequency_estimate``).

        phi0 the rigid-body shape on the stations (gear ratios; blade coordinates 0), M phi0
        the stations' inertias times phi0 and the rigid blades' couplings -J_xipsi phi0_hub,
        C phi0 the dampers to ground: alpha = phi0^T b / (s^2 phi0^T M phi0 + s phi0^T C
        phi0) (the total inertia referred through the ratios; the exact rigid-body
        impedance), the elastic part solved with the self-equilibrated load b - (s^2 M phi0
        + s C phi0) alpha, so that its torques carry no rigid-body cancellation; the angles
        are elastic + phi0 alpha, a shaft's or mesh's twist has no rigid part."""
        from rotortrain.common import rigid_body_shape

        cm, t = self.cm, self.cm.tree
        if (self.flexible or cm.n_rigid != 1 or np.any(t.kind >= DSHAFT) or len(s) == 0
                or np.any(s == 0)):
            return None
        rb = rigid_body_shape(self.model_ref)
        phi0 = np.array([rb.get(n, 0.0) for n in cm.names])[cm.disk_of]
        mr = t.inertia * phi0
        blade = np.flatnonzero(t.kind == BLADE)
        mr[blade] -= t.m_par[blade] * phi0[t.parent[blade]]
        cr = cm.damping.c_disk * phi0
        alpha = complex(phi0 @ self.b) / (s * s * float(phi0 @ mr) + s * float(phi0 @ cr))
        bl = np.ascontiguousarray(np.stack([mr, cr]).astype(complex))
        cl = np.ascontiguousarray(np.stack([-s * s * alpha, -s * alpha], axis=1))
        return bl, cl, alpha, phi0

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

    def modal(self, model, rpm, rotor, s, zeta, f_top):
        """[len(s), probes] by superposition of the real modes of ``tmm.modes`` with the
        damping ratio zeta on every elastic mode; (values, diagnostics). Shafts with
        inertia (an infinite spectrum): the modes up to MODAL_CUTOFF x f_top (Hz) with zeta,
        the others by their static residual flexibility (the exact static response less the
        static part of the modes kept), as ``fem.response``."""
        cut = MODAL_CUTOFF * f_top if (self.cm.distributed or self.flexible) else None
        omega, phi = self._real_modes(model, rpm, rotor, cut)        # [m], [m, stations]
        self._lam1 = float(np.min(omega[omega > 0]) ** 2) if np.any(omega > 0) else 1.0
        # clusters of equal (or within CLUSTER nearly equal) frequencies: their computed
        # shapes need not be mass-orthogonal; each cluster by its block of modal masses
        edges = np.flatnonzero(np.diff(omega) > CLUSTER * np.maximum(omega[1:], 1e-300)) + 1
        groups = np.split(np.arange(len(omega)), edges)
        values = np.zeros((len(s), len(self.forms)), complex)
        static = np.zeros(len(self.forms), complex)
        for g in groups:
            ph = phi[g]
            w = float(np.mean(omega[g]))
            gm = self._mass(ph, w * w)
            p = self._mode_probes(ph, w * w)                      # [len(g), probes]
            share = p.T @ np.linalg.solve(gm, self._force(ph, w * w))     # [probes]
            denom = s * s + (2.0 * zeta * w * s if w > 0 else 0.0) + w * w
            values += (1.0 / denom)[:, None] * share[None, :]
            if w > 0:
                static += share / (w * w)
        diag = {"zeta": zeta, "modes_superposed": int(len(omega)),
                "rigid_body_modes": int(np.count_nonzero(omega == 0)),
                "repeated_frequency_groups": int(sum(len(g) > 1 for g in groups))}
        if cut is not None:
            values += (self._static_elastic() - static)[None, :]
            diag["modal_cutoff_hz"] = cut
            diag["residual"] = ("static residual flexibility of the modes above the cut-off "
                                "(exact static response less the modes kept)")
        return values, diag

    def _real_modes(self, model, rpm, rotor, cut):
        """(omega [m] rad/s, shapes [m, stations]) of ``tmm.modes`` up to ``cut`` Hz."""
        from .modes import modes

        res = modes(model, rpm=rpm, rotor=rotor, fmax=cut)
        return np.abs(res.s.imag), np.asarray(res.shapes.real, float)[:, self.cm.disk_of]

    def _force(self, ph, lam):
        """Modal forces [k] of mode rows ph [k, stations] (N m): phi . b."""
        return ph @ self.b

    def _shafts(self, lam):
        """(station, parent, is DSHAFT, d D11 / dlam, d D12 / dlam) of every shaft with
        inertia at lam (rad^2/s^2): D = (k / sig) [[c, -1], [-1, c]] (``_wave_kernels``)."""
        from ._wave_kernels import field_real

        t = self.cm.tree
        out = []
        for i in np.flatnonzero(t.kind >= DSHAFT):
            k = t.k_par[i]
            c, c1, _c2, sg, s1, _s2 = field_real(k, t.m_par[i], lam)
            out.append((int(i), int(t.parent[i]), bool(t.kind[i] == DSHAFT),
                        k * (c1 * sg - c * s1) / sg ** 2, k * s1 / sg ** 2, k, c, sg))
        return out

    def _mass(self, ph, lam):
        """phi^T (-dD/dlam) phi [k, k] of mode rows ph [k, stations] at lam: the disks'
        inertias, the rigid blades' couplings -J_xipsi, the shafts with inertia's exact
        kinetic energy (its consistent mass J / 6 [[2, 1], [1, 2]] at lam = 0)."""
        t, real = self.cm.tree, self.cm.real
        gm = (ph[:, real] * t.inertia[real]) @ ph[:, real].T
        blade = np.flatnonzero(t.kind == BLADE)
        if blade.size:
            cpl = (ph[:, blade] * t.m_par[blade]) @ ph[:, t.parent[blade]].T
            gm -= cpl + cpl.T
        for i, p, both, d11, d12, *_ in self._shafts(lam):
            a = ph[:, p]
            b = ph[:, i] if both else np.zeros_like(a)
            gm -= d11 * (np.outer(a, a) + np.outer(b, b)) + d12 * (np.outer(a, b)
                                                                   + np.outer(b, a))
        return gm

    def _mode_probes(self, ph, lam):
        """The probes of mode rows ph [k, stations] at lam (undamped: torques k x twist; a
        shaft with inertia's at its first end, (k / sig)(X_second - c X_first))."""
        sel = self.sel if len(self.sel) else np.zeros(1, np.int64)
        x = ph[:, sel].astype(complex)
        tau, tp = np.zeros_like(x), np.zeros_like(x)
        where = {int(i): j for j, i in enumerate(sel)}
        for i, p, both, _d11, _d12, k, c, sg in self._shafts(lam):
            if i not in where:
                continue
            a = ph[:, p]
            b = ph[:, i] if both else 0.0 * a
            tau[:, where[i]] = k / sg * (a - c * b)         # first end: the station (or ground)
            tp[:, where[i]] = k / sg * (b - c * a)          # first end: the parent
        return self._assemble(np.zeros(len(ph)), x, tau, tp)

    def _static_elastic(self):
        """The probes of the exact static elastic response to the loads: D(0)^-1 b, or on a
        free model K^+ b (the load less its rigid-body part, solved with the top station on a
        spring, which then carries nothing, and the rigid rotation removed in the kinetic-
        energy inner product)."""
        from rotortrain.common import rigid_body_shape

        from . import _response_kernels

        cm = self.cm
        s0 = np.zeros(1, complex)
        if not cm.n_rigid:
            return self.solve(s0)[0]
        t = cm.tree
        rb = rigid_body_shape(self.model_ref)
        phi0 = np.array([rb.get(n, 0.0) for n in cm.names])[cm.disk_of]
        w = _station_weights(cm)
        m0 = float(np.sum(w * phi0 ** 2))
        b = self.b - w * phi0 * (phi0 @ self.b) / m0
        flts = cm.flts.copy()
        top = int(t.tops[0])
        flts[3, top] += float(np.max(np.concatenate([t.k_par, t.k_ground]))) or 1.0
        nf = len(t.kind)
        allst = np.arange(nf, dtype=np.int64)
        x = np.zeros((1, nf), complex)
        tau, tp = np.zeros_like(x), np.zeros_like(x)
        hubs, zh, bh = self.hub_terms(s0)
        _response_kernels.forced(cm.ints, flts, s0, np.ascontiguousarray(b),
                                 np.zeros((0, nf), complex), np.zeros((1, 0), complex),
                                 hubs, zh, bh,
                                 allst, x, tau, tp)
        # a shaft with inertia carries its share of the rigid-body inertial load along its
        # length (uniform, q L = -J phi0 c0): its end angles are those of the half-and-half
        # station loads above (1D nodal exactness), its field the linear one plus
        # q x (L - x) / (2 k L^2) ... : first-end torque k (X_2 - X_1) + q L / 2, and in the
        # kinetic-energy product with phi0 the extra J q L phi0 / (12 k)
        c0 = complex(phi0 @ self.b) / m0
        inner = complex(np.sum(w * phi0 * x[0]))
        for i in np.flatnonzero(t.kind >= DSHAFT):
            p0, jj = phi0[t.parent[i]], t.m_par[i]
            tau[0, i] -= 0.5 * jj * p0 * c0
            tp[0, i] -= 0.5 * jj * p0 * c0
            inner -= jj * jj * p0 * p0 * c0 / (12.0 * t.k_par[i])
        x = x[0] - phi0 * inner / m0
        sel = self.sel if len(self.sel) else np.zeros(1, np.int64)
        return self._assemble(s0, x[sel][None, :], tau[:, sel], tp[:, sel])[0]


def _station_weights(cm):
    """Kinetic-energy weights of a rigid rotation (kg m^2): the inertias, half of every
    shaft with inertia on each end (its mass along a linear static field)."""
    from ._shape_kernels import station_weights

    return station_weights(cm.tree)
