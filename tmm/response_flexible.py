"""TMM forced response with flexible blades (issue 15 item 1; seed eq. 51 on the hubs).

Each flexible rotor is a frequency-dependent hub element (as in ``tmm.flexible_damped``): at
every s a group of identical blades (``flexible_damped._groups``) adds its weight x (Z_g(s) -
Z_g(0)) to its hub's impedance (the Magnus-Riccati tip-to-root elimination,
``_flex_damped_kernels.forced_shape``, Z_g(0) the scheme's defect on the rigid rotation).
A blade's tip couple C does work on the tip section's absolute rotation W'(R) = psi + V'(R)
(the elimination's state is the absolute deflection W = x psi + V): condensed onto the hub
angle it is the load C W'(R) / psi, the absolute tip slope of the blade's response to a unit
hub rotation (the same elimination's back-substitution; Maxwell-Betti: the blade's dynamic
stiffness is symmetric, so the condensed load of an interior load f is shape^T f). ROTOR.lag
puts that on every blade, ROTOR.bladeK on blade K's group once. The drive train is the
lumped tree of the model without rotors (dampers included), solved with those hub terms by
``_response_kernels.forced``; its stations and probes as in ``tmm.response.Plan``.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from . import _flex_setup as fs
from ._compile import _compile
from .response import Plan

LAM_MARGIN = 1.05       # the blade steps keep J0 = 0 up to this x max |s|^2


class FlexiblePlan(Plan):
    """Plan of a model with flexible blades: the bare drive train plus the hub terms."""

    flexible = True

    def __init__(self, model, rpm, representation, steps, loads_, probes_):
        from .flexible_damped import _groups

        und = fs.undamped(model)
        self.st = fs.setup(und, rpm, representation, steps, distributed=True,
                           what="the TMM forced response with flexible blades")
        self.und = und
        self.model = model
        self.representation = representation
        bare = dataclasses.replace(model, rotors=(), symmetry=())
        cm = _compile(bare, 0.0, None)           # the drive train WITH its dampers
        super().__init__(bare, cm, loads_, probes_)
        self.groups = _groups(model, self.st, representation)
        # tip-couple weight of every group: sum over its loaded blades of the amplitudes
        self.tip = np.zeros(len(self.groups), complex)
        for ld in loads_:
            if ld.kind == "disk":
                continue
            for g, gr in enumerate(self.groups):
                if model.rotors[gr.rotor].id != ld.element:
                    continue
                if ld.kind == "lag":
                    self.tip[g] += gr.weight * ld.amplitude
                elif representation == "collective" or (ld.blade - 1) in gr.members:
                    self.tip[g] += ld.amplitude
        self._data = None
        self._pinned = 0.0      # modal damping: the blade steps of tmm.modes' search range

    def hub_terms(self, s):
        from .flexible_damped import _data, _kernels

        lam_max = max(float(np.max(np.abs(s))) ** 2 * LAM_MARGIN, 1.0, self._pinned)
        if self._data is None or self._data[0] != lam_max and (self._data[0] < lam_max
                                                              or self._pinned):
            arrs, _ = fs.pack_blades(self.und, self.st, lam_max)
            self._data = (lam_max, _data(self.cm, self.groups, arrs, self.st.omega0))
        data = self._data[1]
        k = _kernels()
        gargs = (data[2], data[6], data[7], data[8]) + tuple(data[9:])
        live = [g for g, gr in enumerate(self.groups) if gr.hub >= 0]
        hubs = np.array([self.groups[g].hub for g in live], np.int64)
        zh = np.zeros((len(s), len(live)), complex)
        bh = np.zeros_like(zh)
        for j, sj in enumerate(s.tolist()):
            for c, g in enumerate(live):
                z, sh = k.forced_shape(sj, g, *gargs)
                zh[j, c] = self.groups[g].weight * (z - data[5][g])
                bh[j, c] = self.tip[g] * (1.0 + sh[-1, 1])
        return hubs, zh, bh

    # ---- modal damping: the blades' share of the modal masses and forces, the residual
    def _live(self):
        return [g for g, gr in enumerate(self.groups) if gr.hub >= 0]

    def _slopes(self, lam):
        """(weighted Z_g - Z_g(0) [r], absolute tip slope per unit hub angle [r]) of every
        live group at lam (rad^2/s^2; complex lam: s = i sqrt(lam), as the kernel takes it)."""
        from .flexible_damped import _kernels

        s = 1j * np.sqrt(complex(lam))
        self.hub_terms(np.array([s]))              # (the blade data, built for this |s|)
        data = self._data[1]
        k = _kernels()
        gargs = (data[2], data[6], data[7], data[8]) + tuple(data[9:])
        z = np.zeros(len(self._live()), complex)
        slope = np.zeros_like(z)
        for c, g in enumerate(self._live()):
            zz, sh = k.forced_shape(s, g, *gargs)
            z[c] = self.groups[g].weight * (zz - data[5][g])
            slope[c] = 1.0 + sh[-1, 1]
        return z, slope

    def _real_modes(self, model, rpm, rotor, cut):
        from .modes import modes

        # the blade steps of the modes' search (J0 = 0 up to fmax = cut): the forced solves
        # of the modal sum then see the same discrete blade as the modes
        self._pinned = fs.squared(2.0 * np.pi * cut) * (1.0 + 1e-12)
        self._data = None
        res = modes(self.model, rpm=rpm, rotor=rotor, fmax=cut, blades="flexible",
                    steps=self.st.steps)
        col = {n: j for j, n in enumerate(res.coordinates)}
        cm = self.cm
        phi = np.zeros((len(res.s), len(cm.tree.kind)))
        for i in cm.real:
            name = cm.names[cm.disk_of[i]]
            if name in col:
                phi[:, i] = res.shapes.real[:, col[name]]
        keep = np.max(np.abs(phi), axis=1) > 1e-9       # blade modes with the drive train
        omega, phi = np.abs(res.s.imag)[keep], phi[keep]   # at rest reach no disk: left out
        return omega, self._refine(omega, phi)

    def _refine(self, omega, phi):
        """The drive-train part of every elastic mode by two steps of inverse iteration with
        the forced solve (shift 1e-9 above the root; load: the station inertias and the
        blades' hub masses times the shape): the shapes of the condensed null vectors of
        tmm.modes carry the conditioning of that dense matrix (measured 6e-6 on a share)."""
        from . import _response_kernels

        cm = self.cm
        t = cm.tree
        nf = len(t.kind)
        allst = np.arange(nf, dtype=np.int64)
        out = phi.copy()
        for r in np.flatnonzero(omega > 0):
            lam = omega[r] ** 2
            z = self._slopes(complex(lam, 1e-30 * lam))[0].imag / (1e-30 * lam)
            s = np.array([1j * omega[r] * (1.0 + 1e-9)])
            hubs, zh, _bh = self.hub_terms(s)
            x = out[r]
            for _ in range(2):
                b = t.inertia * x
                for c, g in enumerate(self._live()):
                    b[self.groups[g].hub] -= z[c] * x[self.groups[g].hub]
                y = np.zeros((1, nf), complex)
                tau, tp = np.zeros_like(y), np.zeros_like(y)
                _response_kernels.forced(cm.ints, cm.flts, s, b.astype(complex),
                                         np.zeros((0, nf), complex),
                                         np.zeros((1, 0), complex), hubs, zh,
                                         np.zeros_like(zh), allst, y, tau, tp)
                y = y[0].real
                x = y / y[np.argmax(np.abs(y))] * out[r][np.argmax(np.abs(y))]
            out[r] = x
        return out

    def _mass(self, ph, lam):
        gm = super()._mass(ph, lam)
        h = 1e-30 * max(abs(lam), 1.0)           # complex step: Z is real on real lam
        zp = self._slopes(complex(lam, h))[0].imag / h
        for c, g in enumerate(self._live()):
            psi = ph[:, self.groups[g].hub]
            gm -= zp[c] * np.outer(psi, psi)
        return gm

    def _force(self, ph, lam):
        out = super()._force(ph, lam).astype(complex)
        slope = self._slopes(lam)[1].real
        for c, g in enumerate(self._live()):
            out += self.tip[g] * slope[c] * ph[:, self.groups[g].hub]
        return out

    def _static_elastic(self):
        """Grounded: the static solve itself; free: the elastic part of H(s) at s -> 0 by a
        fit of s^2 H(s) = A + B s^2 + C s^4 + D s^6 at s = i eps (1, 2, 3, 4), eps^2 = 1e-5
        of the lowest elastic eigenvalue (B = the static elastic response; the fit's
        truncation about (16 eps^2 / lam_1)^3 ~ 4e-12, its rounding ~ 1e-16 lam_1 / eps^2)."""
        s0 = np.zeros(1, complex)
        if not self.cm.n_rigid:
            return self.solve(s0)[0]
        eps = np.sqrt(1e-5 * self._lam1)
        k = np.arange(1.0, 5.0)
        s = 1j * eps * k
        h = self.solve(s) * (s * s)[:, None]
        x0 = eps * eps
        vander = np.vander((s * s) / x0, 4, increasing=True)      # (scaled: well posed)
        return np.linalg.solve(vander, h)[1] / x0
