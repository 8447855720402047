"""TMM eigen-sensitivities with flexible blades (seed eq. 51 on the hubs): the Rayleigh
quotient of the TMM mode, continuous along every blade, differentiated in each parameter.

For an undamped mode with lam = omega^2 (rad^2/s^2), the energies (x2) of the TMM mode shape
(disk angles theta from ``tmm.modes``; each blade's relative lag deflection V(x) and the hub
angle psi, absolute motion W = x psi + V)

    U = sum_shafts k (dtheta)^2 + sum_blades [ int EI V''^2 + P V'^2 - m Omega^2 V^2 dx
                                               + k_xi V'(e)^2 (hinged root) ]
    T = sum_disks J theta^2 + sum_blades int m W^2 dx,

P(x) = Omega^2 int_x^R m x' dx', make lam = U / T stationary, so at fixed shape

    d lam/dp = (dU/dp - lam dT/dp) / T,

with, per blade: dU/dEI_s = int_s V''^2; dU/dm_s = Omega^2 int_{x < b_s} (b_s^2 -
max(x, a_s)^2)/2 V'^2 dx - Omega^2 int_s V^2 (the axial force inboard of the segment, and
spin softening), dT/dm_s = int_s W^2; dU/dOmega = 2 Omega int (P/Omega^2) V'^2 - m V^2;
dU/dk_xi = V'(e)^2 (hinged). Drive train: dT/dJ_d = theta_d^2, dU/dk = dtheta^2 (a shaft
with inertia J: U = k int theta'^2, T = J int theta^2 over its exact wave shape between the
end angles, ``_wave_forms``; dU/dk, dT/dJ those integrals), and a gear
ratio n (angle of between[1] = n x angle of between[0]) scales the whole second side of the
gear: d lam/dn = (2/n)(U_2 - lam T_2) / T (U_2, T_2 that side's energies, its blades
included). Dampers on these real modes: ds/dc = -D / (2 T), D the dissipation form
(theta_d^2, dtheta^2, V'(e)^2 of a hinged root). 'collective' weights the one blade by N_b;
'blades' sums each blade's own shape.

The blade shape is the TMM's own: ``_flex_sens_kernels.blade_state`` rebuilds it from the
same Magnus-Riccati chain (the same steps as the search, ``tmm.blade.discretize`` with the
search's lam_max), the state inside every step carried by a sub-step Magnus transfer; the
integrals are 8-point Gauss-Legendre per step. Nothing is differenced, and no FEM matrix is
built or read. A cluster of roots within CLUSTER (1e-6 relative) gets the branch
derivatives, the generalised eigenvalues of (dU - lam dT)_ab against T_ab over its shapes,
ascending, as FEM does. Zero-frequency modes (a free hinge at rest) keep lam = 0: ds/dp = 0.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from rotortrain.common import RotortrainError, springs
from rotortrain.common.blade import (check_blade_model, choose_representation,
                                     flexible_station_names, rpm_to_rad_s)
from rotortrain.common.parameters import (extended_selection, parameter_value, resolve_params,
                                          split_segment_key)

from . import _coldstart
from . import blade as tmm_blade
from ._diagnostics import clusters

CLUSTER = 1e-6
_GX, _GW = np.polynomial.legendre.leggauss(8)
_TQ = np.ascontiguousarray(np.concatenate([(_GX + 1.0) / 2.0, [1.0]]))   # Gauss, then end
_WQ = _GW / 2.0


class _Blade:
    """Quadrature data of one blade's discretisation (shared by every mode)."""

    def __init__(self, rotor, arrays):
        a = arrays
        self.rotor, self.arr = rotor, a
        ng = _GX.size
        self.x = a.xa[:, None] + a.h[:, None] * _TQ[None, :ng]          # (ns, ng)
        self.w = a.h[:, None] * _WQ[None, :]
        self.m = np.broadcast_to(a.m[:, None], self.x.shape)
        self.ei = np.broadcast_to(a.ei[:, None], self.x.shape)
        self.p_unit = a.pc[:, None] - 0.5 * a.m[:, None] * self.x ** 2   # P / Omega^2, kg m
        ends = a.segment_end_step
        self.segment = np.searchsorted(ends, np.arange(a.xa.shape[0]))   # step -> segment
        self.hinged = a.root == 1
        self.spans = [seg.span for seg in rotor.segments]


def _blade_fields(bl, lam, psi, kernels):
    """(V, V', V'', W at the Gauss points, V'(e), station V) of the blade in the mode at
    lam per unit hub angle (psi = 1) or with the hub at rest (psi = 0, arbitrary scale)."""
    a = bl.arr
    ys, y0 = kernels.blade_state(float(lam), float(psi), a.xa, a.h, a.m, a.ei, a.pc, a.om2,
                                 a.root, a.kroot, a.order, a.rtip, _TQ)
    ng = _GX.size
    v, dv, mom = ys[:, :ng, 0], ys[:, :ng, 1], ys[:, :ng, 2]
    station = ys[a.segment_end_step, ng, 0]
    return {"V": v, "dV": dv, "ddV": mom / bl.ei, "W": v + psi * bl.x, "root_slope": y0[1],
            "station": station}


def _scaled(f, c):
    return {k: (v * c) for k, v in f.items()}


class _ModeFields:
    """One mode: disk angles and, per rotor, a list of blade fields (one per blade
    coordinate: 1 for 'collective', N_b for 'blades')."""

    def __init__(self, theta, blades):
        self.theta, self.blades = theta, blades


def _build_fields(model, row, col, lam, blades, representation, kernels, cache):
    """Fields of the mode with shape ``row`` over the labels indexed by ``col``."""
    value = lambda n: float(row[col[n]]) if n in col else 0.0  # noqa: E731
    theta = {d.id: value(d.id) for d in model.disks}
    grounded = {d.id for d in model.disks if d.grounded}
    per_rotor = []
    for r, bl in zip(model.rotors, blades):
        psi = 0.0 if r.hub in grounded else theta[r.hub]
        names = flexible_station_names(r, representation)
        ncoord = 1 if representation == "collective" else r.blades
        nseg = len(r.segments)
        if psi != 0.0:
            key = (r.id, lam, 1.0)
            if key not in cache:
                cache[key] = _blade_fields(bl, lam, 1.0, kernels)
            fields = [_scaled(cache[key], psi) for _ in range(ncoord)]
        else:
            key = (r.id, lam, 0.0)
            if key not in cache:
                cache[key] = _blade_fields(bl, lam, 0.0, kernels)
            phi = cache[key]
            ref = phi["station"]
            fields = []
            for b in range(ncoord):
                got = np.array([value(n) for n in names[b * nseg:(b + 1) * nseg]])
                amp = float(ref @ got) / float(ref @ ref) if float(ref @ ref) > 0 else 0.0
                fields.append(_scaled(phi, amp))
        per_rotor.append(fields)
    return _ModeFields(theta, per_rotor)


def _gear_sides(model):
    """Gear id -> set of disk ids on its second side (connected to between[1] without it)."""
    out = {}
    for g in model.gears:
        adj = {d.id: [] for d in model.disks}
        for el in list(model.shafts) + [x for x in model.gears if x.id != g.id]:
            adj[el.between[0]].append(el.between[1])
            adj[el.between[1]].append(el.between[0])
        side, todo = {g.between[1]}, [g.between[1]]
        while todo:
            x = todo.pop()
            for y in adj[x]:
                if y not in side:
                    side.add(y)
                    todo.append(y)
        out[g.id] = side
    return out


def _blade_forms(bl, fa, fb, omega, weight):
    """Bilinear blade terms (each x weight): T, U, dEI[s], dm_U[s], dm_T[s], dOmega_U,
    root slope product."""
    w = bl.w
    nseg = len(bl.spans)
    seg = bl.segment
    vv = w * fa["V"] * fb["V"]
    dd = w * fa["dV"] * fb["dV"]
    cc = w * fa["ddV"] * fb["ddV"]
    ww = w * fa["W"] * fb["W"]
    om2 = omega * omega
    rs = fa["root_slope"] * fb["root_slope"] if bl.hinged else 0.0
    kroot = bl.arr.kroot if bl.hinged else 0.0
    T = float(np.sum(bl.m * ww))
    U = float(np.sum(bl.ei * cc) + om2 * np.sum(bl.p_unit * dd) - om2 * np.sum(bl.m * vv)
              + kroot * rs)
    d_ei = np.zeros(nseg)
    d_mu = np.zeros(nseg)
    d_mt = np.zeros(nseg)
    row_cc = cc.sum(axis=1)
    row_vv = vv.sum(axis=1)
    row_ww = ww.sum(axis=1)
    for s, (a_s, b_s) in enumerate(bl.spans):
        mine = seg == s
        d_ei[s] = row_cc[mine].sum()
        d_mt[s] = row_ww[mine].sum()
        dp = np.where(bl.x < b_s, 0.5 * (b_s * b_s - np.maximum(bl.x, a_s) ** 2), 0.0)
        d_mu[s] = om2 * float(np.sum(dp * dd)) - om2 * row_vv[mine].sum()
    d_om = 2.0 * omega * float(np.sum(bl.p_unit * dd) - np.sum(bl.m * vv))
    return {"T": weight * T, "U": weight * U, "ei": weight * d_ei, "mu": weight * d_mu,
            "mt": weight * d_mt, "om": weight * d_om, "rs": weight * rs}


_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)
_GL_X, _GL_W = 0.5 * (_GL_X + 1.0), 0.5 * _GL_W       # on [0, 1]


def _wave_forms(shaft, lam, a, b):
    """(int theta_A theta_B, int theta_A' theta_B') over xi = x / L in [0, 1] of a shaft with
    inertia in the modes A, B at lam (rad^2/s^2), end angles a = (theta_A(0), theta_A(1)),
    b likewise: the exact wave shapes theta = (th0 sin(beta (1 - xi)) + th1 sin(beta xi)) /
    sin(beta), beta = sqrt(lam J / k) (lam < 0: sinh), by 64-point Gauss-Legendre (exact to
    rounding for beta up to ~60). The energies (x2) are k x the second and J x the first."""
    beta = np.sqrt(complex(lam * shaft.inertia / shaft.stiffness))
    x = _GL_X
    if abs(beta) < 1e-8:
        s1, s2 = 1.0 - x, x
        d1, d2 = -np.ones_like(x), np.ones_like(x)
    else:
        sb = np.sin(beta)
        s1, s2 = np.sin(beta * (1.0 - x)) / sb, np.sin(beta * x) / sb
        d1, d2 = -beta * np.cos(beta * (1.0 - x)) / sb, beta * np.cos(beta * x) / sb
    ta, tb = a[0] * s1 + a[1] * s2, b[0] * s1 + b[1] * s2
    ga, gb = a[0] * d1 + a[1] * d2, b[0] * d1 + b[1] * d2
    return float(np.sum(_GL_W * ta * tb).real), float(np.sum(_GL_W * ga * gb).real)


def _forms(model, A, B, blades, representation, omega, keys, sides, lam=0.0):
    """T(A, B) and, per key, (dU - lam-free parts): returns (T, {key: (dU, dT, dC)}). A shaft
    with inertia (at the modes' lam, rad^2/s^2): its exact wave shape between the end angles
    (``_wave_forms``), U = k int theta'^2, T = J int theta^2 (dimensionless xi)."""
    th_a, th_b = A.theta, B.theta
    T_dt = sum(d.inertia * th_a[d.id] * th_b[d.id] for d in model.disks)
    links = springs(model)         # shafts, then elastic meshes: twist w theta_b - theta_a
    twist = {s.id: ((s.weight * th_a[s.between[1]] - th_a[s.between[0]]) *
                    (s.weight * th_b[s.between[1]] - th_b[s.between[0]])) for s in links}
    wave_t = {}
    for sh in model.shafts:
        if sh.inertia > 0:
            e0, e1 = sh.between
            wave_t[sh.id], twist[sh.id] = _wave_forms(sh, lam, (th_a[e0], th_a[e1]),
                                                      (th_b[e0], th_b[e1]))
    T_dt += sum(sh.inertia * wave_t[sh.id] for sh in model.shafts if sh.inertia > 0)
    U_dt = sum(s.stiffness * twist[s.id] for s in links)
    rotor_forms = []
    for r, bl, fa_list, fb_list in zip(model.rotors, blades, A.blades, B.blades):
        weight = r.blades if representation == "collective" else 1
        total = None
        for fa, fb in zip(fa_list, fb_list):
            f = _blade_forms(bl, fa, fb, omega, weight)
            total = f if total is None else {k: total[k] + f[k] for k in f}
        rotor_forms.append(total)
    T = T_dt + sum(f["T"] for f in rotor_forms)
    out = {}
    for key in keys:
        dU = dT = dC = 0.0
        seg = split_segment_key(key)
        eid = key.split(".")[0]
        field = key.split(".")[-1]
        if seg is not None:
            ri = next(i for i, r in enumerate(model.rotors) if r.id == eid)
            f = rotor_forms[ri]
            if field == "lag_stiffness":
                dU = f["ei"][seg[1]]
            else:
                dU, dT = f["mu"][seg[1]], f["mt"][seg[1]]
        elif any(d.id == eid for d in model.disks):
            if field == "inertia":
                dT = th_a[eid] * th_b[eid]
            else:
                dC = th_a[eid] * th_b[eid]
        elif any(s.id == eid for s in model.shafts):
            if field == "stiffness":
                dU = twist[eid]
            elif field == "inertia":
                dT = wave_t[eid]
            else:
                dC = twist[eid]
        elif any(g.id == eid and g.elastic for g in model.gears):
            g = next(g for g in model.gears if g.id == eid)
            a, b = g.between
            if field == "ratio":         # d(w) / dn = -1 / n^2 in both twists
                w = 1.0 / g.ratio
                d = -(th_a[b] * (w * th_b[b] - th_b[a]) + (w * th_a[b] - th_a[a]) * th_b[b])
                dU, dC = g.mesh_stiffness * d / g.ratio ** 2, g.mesh_damping * d / g.ratio ** 2
            elif field == "mesh_stiffness":
                dU = twist[eid]
            else:
                dC = twist[eid]
        elif any(g.id == eid for g in model.gears):
            g = next(g for g in model.gears if g.id == eid)
            side = sides[eid]
            U2 = sum(s.stiffness * twist[s.id] for s in links if s.between[0] in side)
            T2 = sum(d.inertia * th_a[d.id] * th_b[d.id] for d in model.disks if d.id in side)
            T2 += sum(sh.inertia * wave_t[sh.id] for sh in model.shafts
                      if sh.inertia > 0 and sh.between[0] in side)
            for r, f in zip(model.rotors, rotor_forms):
                if r.hub in side:
                    U2 += f["U"]
                    T2 += f["T"]
            dU, dT = 2.0 * U2 / g.ratio, 2.0 * T2 / g.ratio
        else:
            ri = next(i for i, r in enumerate(model.rotors) if r.id == eid)
            f = rotor_forms[ri]
            if field == "speed":
                dU = f["om"]
            elif field == "k_xi":
                dU = f["rs"]
            elif field == "c_xi":
                dC = f["rs"]
            else:
                raise RotortrainError(f"no flexible-blade sensitivity for {key!r}")
        out[key] = (dU, dT, dC)
    return T, out


def sensitivity(model, rpm=0.0, params=None, rotor=None, count=None, fmax=None, steps=None):
    """``tmm.modes(..., blades='flexible', steps=steps)`` with every mode's eigenvalue
    sensitivities attached (keys, conventions and output as ``fem.sensitivity``)."""
    from . import _flex_sens_kernels as kernels
    _coldstart.notice(kernels, "_flex_kernels")
    from .modes import modes as tmm_modes

    representation = choose_representation(model, rotor)
    check_blade_model(model, "flexible", representation)
    if model.damped:
        raise RotortrainError(
            f"model '{model.name}' has dampers: the TMM's flexible-blade sensitivities are "
            "undamped only (the Rayleigh quotient of a real mode); use --solver fem "
            "(eq. 14c on the first-order form) for damped flexible blades")
    keys = resolve_params(model, params, "flexible")
    # one mode beyond the selection, so that a repeated root cut by it is seen whole
    ext_count, ext_fmax = extended_selection(count, fmax)
    result = tmm_modes(model, rpm=rpm, count=ext_count, fmax=ext_fmax, rotor=rotor,
                       blades="flexible", steps=steps)
    omega = rpm_to_rad_s(rpm)
    lam_max = result.diagnostics["lam_bounds"][1]
    arrays = [tmm_blade.discretize(r, omega, steps, lam_max=lam_max) for r in model.rotors]
    if [int(a.xa.shape[0]) for a in arrays] != list(result.diagnostics["steps_per_blade"]):
        raise RotortrainError("flexible TMM sensitivity: blade steps differ from the search's")
    blades = [_Blade(r, a) for r, a in zip(model.rotors, arrays)]
    sides = _gear_sides(model)
    cache = {}
    fields = []
    col = {c: i for i, c in enumerate(result.coordinates)}
    n_modes = len(result.s)
    for i in range(n_modes):
        if result.rigid_body[i]:
            fields.append(None)
            continue
        s = complex(result.s[i])
        lam = -(s * s).real
        fields.append(_build_fields(model, result.shapes[i], col, lam, blades, representation,
                                    kernels, cache))
    ds = np.zeros((n_modes, len(keys)), complex)
    repeated = [1] * n_modes
    for group in clusters(result.s, result.rigid_body, CLUSTER):
        group = [i for i in group if fields[i] is not None]
        if not group:
            continue
        s_mean = complex(np.mean(result.s[group]))
        lam = -(s_mean * s_mean).real
        n = len(group)
        Tm = np.zeros((n, n))
        P = {k: np.zeros((n, n)) for k in keys}
        D = {k: np.zeros(n) for k in keys}
        for a in range(n):
            for b in range(a, n):
                T, parts = _forms(model, fields[group[a]], fields[group[b]], blades,
                                  representation, omega, keys, sides, lam)
                Tm[a, b] = Tm[b, a] = T
                for k, (dU, dT, dC) in parts.items():
                    P[k][a, b] = P[k][b, a] = dU - lam * dT
                    if a == b:
                        D[k][a] = dC
        if n == 1 and Tm[0, 0] <= 0.0:
            raise RotortrainError("flexible TMM sensitivity: a mode with no kinetic energy")
        for q, k in enumerate(keys):
            dlam = (np.array([P[k][0, 0] / Tm[0, 0]]) if n == 1
                    else np.sort(scipy.linalg.eigh(P[k], Tm, eigvals_only=True)))
            for pos, i in enumerate(group):
                s = complex(result.s[i])
                if s == 0:
                    continue
                ds[i, q] = complex(-dlam[pos] / (2.0 * s) - D[k][pos] / (2.0 * Tm[pos, pos]))
        for i in group:
            repeated[i] = n
    values = {key: parameter_value(model, key, rpm) for key in keys}
    result.attach_sensitivities(ds, keys, values, repeated)
    if count is not None or fmax is not None:
        keep = n_modes if count is None else min(n_modes, int(count))
        if fmax is not None:
            keep = min(keep, int(np.count_nonzero(result.frequencies_hz <= fmax)))
        result.truncate(keep)
    result.diagnostics["sensitivity_method"] = (
        "TMM flexible blades: Rayleigh quotient of the TMM mode (Magnus-Riccati blade state, "
        "8-point Gauss per step), d lam/dp = (dU/dp - lam dT/dp)/T")
    return result

