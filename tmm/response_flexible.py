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

    def hub_terms(self, s):
        from .flexible_damped import _data, _kernels

        lam_max = max(float(np.max(np.abs(s))) ** 2 * LAM_MARGIN, 1.0)
        if self._data is None or self._data[0] < lam_max:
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
