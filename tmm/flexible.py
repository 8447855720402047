"""TMM modes of a drive train with flexible blades (seed eq. 51 coupled to hub torsion).

Each flexible rotor is a frequency-dependent hub element: at the trial lam = omega^2 one
blade adds Z(lam) (N m/rad, its condensed contribution to the hub's diagonal of K - lam M,
rigid int m x^2 inertia included; :func:`rotortrain.tmm.blade.hub_impedance`) and N_c(lam)
clamped-blade eigenvalues (hub at rest) to the Wittrick-Williams count. 'collective': the
hub gets N_b Z and the count N_c once (one collective blade); 'blades': N_b Z and N_b N_c
(every blade its own beam; the N_b - 1 blade-differential modes at each clamped-blade
frequency leave the hub at rest). The drive train is the lumped tree of ``_compile``
without its rotors; the count N(lam) = (negative tree pivots) + sum of clamped counts is
exact for the discrete problem (J0 = 0 per integration step), so every eigenvalue up to the
requested one is bracketed by bisection on N to 1e-13 relative, multiplicities included.

Shapes: a root whose bracket holds a jump of a clamped count is (partly) a hub-at-rest blade
mode (the blade's own mode, combined over the blades with zero net hub moment when the hub
is free); the others are the null vectors of the condensed drive-train dynamic stiffness
D(lam) (a dense matrix of the tree's few DOFs, gears as constraints), the blade part being
the hub angle times the blade's response to a unit hub rotation. Keys as in FEM: disk ids
and ``ROTOR.V1..Vn`` ('collective') or ``ROTOR.bladeI.VJ`` ('blades'), V in m at each
segment end, L-infinity normalised over all entries.

Undamped here; a model with dampers (blade root lag dampers, disk or shaft dampers) is
dispatched by :func:`result` to :mod:`rotortrain.tmm.flexible_damped` (complex roots).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from rotortrain.common import ModalResult, Mode, RotortrainError, rigid_body_shape
from rotortrain.common.blade import flexible_station_names, rpm_to_rad_s
from rotortrain.common.results import linf_normalise, sort_and_select

from . import _coldstart
from . import blade as tmm_blade
from ._compile import GEAR, SHAFT, _compile

RTOL = 1e-13            # bracket width on lam (omega: 5e-14 relative)
DEFAULT_LAG_MODES = 5   # count=None: the drive-train modes plus 5 lag modes per blade coordinate
_TWO_PI = 2.0 * math.pi


@dataclasses.dataclass
class _Setup:
    cm: object                 # Compiled tree of the model without rotors
    hubs: np.ndarray           # station of each rotor's hub (-1: at rest)
    wz: np.ndarray             # impedance weight (N_b)
    wc: np.ndarray             # count weight (1 collective, N_b blades)
    ncoord: list               # blade coordinates per rotor (1 or N_b)
    scale: float               # lam scale, rad^2/s^2
    omega0: float
    steps: int | None


def _setup(model, rpm, representation, steps):
    bare = dataclasses.replace(model, rotors=(), symmetry=())
    cm = _compile(bare, 0.0, None)
    if cm.damped or model.damped:
        raise RotortrainError("flexible blades in the TMM back-end are undamped only (the model "
                              "has dampers); use --solver fem for the damped modes")
    station_of = {cm.names[cm.disk_of[i]]: i for i in range(len(cm.disk_of))}
    hubs, wz, wc, ncoord = [], [], [], []
    scale = 0.0
    for r in model.rotors:
        hubs.append(station_of.get(r.hub, -1))
        wz.append(float(r.blades))
        wc.append(1 if representation == "collective" else r.blades)
        ncoord.append(1 if representation == "collective" else r.blades)
        scale = max(scale, tmm_blade._lam_scale(r))
    t = cm.tree
    if len(t.kind):
        k = np.concatenate([t.k_par[t.kind == SHAFT], t.k_ground[t.k_ground > 0]])
        if k.size:
            scale = max(scale, float(k.max() / t.inertia.min()))
    return _Setup(cm=cm, hubs=np.asarray(hubs, np.int64), wz=np.asarray(wz),
                  wc=np.asarray(wc, np.int64), ncoord=ncoord, scale=scale or 1.0,
                  omega0=rpm_to_rad_s(float(rpm)), steps=steps)


def _blades(model, st, lam_max):
    arrs = [tmm_blade.discretize(r, st.omega0, st.steps, lam_max=lam_max) for r in model.rotors]
    seg = np.zeros(len(arrs) + 1, np.int64)
    for i, a in enumerate(arrs):
        seg[i + 1] = seg[i] + a.xa.shape[0]
    cat = lambda f: np.ascontiguousarray(np.concatenate([getattr(a, f) for a in arrs]))  # noqa
    packed = (seg, cat("xa"), cat("h"), cat("m"), cat("ei"), cat("pc"), st.omega0 ** 2,
              np.array([a.root for a in arrs], np.int64), np.array([a.kroot for a in arrs]),
              int(arrs[0].order), np.array([a.rtip for a in arrs]))
    return arrs, packed


def _count(k, st, packed, lam):
    t = st.cm.tree
    nf = t.kind.shape[0]
    zsub = np.zeros(nf)
    zb = np.zeros(len(st.hubs))
    n, nb = k.flex_count(lam, t, st.hubs, st.wz, st.wc, *packed, np.zeros(nf),
                         np.zeros(max(t.tops.shape[0], 1)), zsub, zb)
    return int(n), int(nb), zb


def _kernels():
    from . import _flex_kernels
    _coldstart.notice(_flex_kernels)
    return _flex_kernels


def flexible_modes(model, rpm, count, fmax, representation, steps):
    """ModalResult of ``model`` with flexible blades (see the module docstring)."""
    k = _kernels()
    st = _setup(model, rpm, representation, steps)
    cm = st.cm
    n_tree = int(np.count_nonzero(cm.tree.kind != GEAR)) if len(cm.tree.kind) else 0
    om2 = st.omega0 ** 2
    lam_lo = -(om2 + 1e-9 * st.scale)
    if fmax is not None and math.isfinite(fmax):
        lam_hi = (_TWO_PI * fmax) ** 2 * (1.0 + 1e-12)
        arrs, packed = _blades(model, st, lam_hi)
        want = _count(k, st, packed, lam_hi)[0]
        if count is not None:
            want = min(want, int(count))
    else:
        want = (n_tree + DEFAULT_LAG_MODES * sum(st.ncoord)) if count is None else int(count)
        lam_hi = max(st.scale, 1.0)
        for _ in range(80):
            arrs, packed = _blades(model, st, lam_hi)
            if _count(k, st, packed, lam_hi)[0] >= want:
                break
            lam_hi *= 4.0
        else:
            raise RotortrainError("flexible TMM search: no upper bound found")
    n_lo = _count(k, st, packed, lam_lo)[0]
    if n_lo != 0:
        raise RotortrainError(f"count certificate failed: N({lam_lo:g}) = {n_lo} != 0")
    atol = 1e-15 * st.scale
    lo, hi, jump, _, _, evals = k.bisect_roots(want, lam_lo, lam_hi, RTOL, atol, cm.tree, st.hubs,
                                               st.wz, st.wc, *packed)
    floor = 1e-8 * st.scale
    names = list(cm.names)
    blade_names = [flexible_station_names(r, representation) for r in model.rotors]
    for bn in blade_names:
        names += bn
    found, rows = [], []
    for a, b, m in zip(lo, hi, jump):
        lam = 0.5 * (a + b)
        if abs(lam) <= floor:
            lam = 0.0
        vecs, rigid = _shapes(model, st, arrs, packed, a, b, lam, int(m), names, blade_names)
        if lam >= 0.0:
            s = 1j * math.sqrt(lam)
        else:                       # spin-softening divergence: a real root s > 0
            s = complex(math.sqrt(-lam), 0.0)
        for x, is_rigid in zip(vecs, rigid):
            found.append(_mode(model, names, s, x, is_rigid))
        rows.append({"frequency_hz": float(math.sqrt(max(lam, 0.0)) / _TWO_PI),
                     "multiplicity": int(m), "lam_bracket": [float(a), float(b)],
                     "divergent": bool(lam < 0.0)})
    n_top = _count(k, st, packed, lam_hi)[0]
    diag = {
        "method": "flexible blades as hub impedances (Magnus-Riccati blade chain, "
                  "tmm.blade.hub_impedance) on the drive-train impedance tree; count-"
                  "certified bisection (tree pivots + clamped-blade counts)",
        "blades": "flexible",
        "steps_per_blade": [int(a.xa.shape[0]) for a in arrs],
        "steps_refined": bool(any(a.refined for a in arrs)),
        "magnus_order": int(arrs[0].order) if arrs else None,
        "count_at_lower_bound": int(n_lo),
        "lam_bounds": [float(lam_lo), float(lam_hi)],
        "count_at_upper_bound": int(n_top),
        "function_evaluations": int(evals),
        "roots": rows,
        "certificate_ok": bool(n_lo == 0 and int(np.sum(jump)) >= min(want, n_top)
                               and len(found) == int(np.sum(jump))),
        "dof": None,
        "rigid_body_modes": int(cm.n_rigid),
    }
    return found, diag


def _mode(model, names, s, x, rigid):
    x = linf_normalise(np.asarray(x, dtype=float))
    shape = {n: float(x[i]) for i, n in enumerate(names)}
    torque = {sh.id: float(sh.stiffness * (shape[sh.between[1]] - shape[sh.between[0]]))
              for sh in model.shafts}
    return Mode(eigenvalue=complex(s), shape=shape, shaft_torque=torque, rigid_body=rigid,
                damped=False)


def _tree_matrix(st, lam, zb):
    """Condensed dynamic stiffness D(lam) over the tree's non-gear stations and the map T
    from those DOFs to every station angle."""
    t = st.cm.tree
    nf = t.kind.shape[0]
    free = [i for i in range(nf) if t.kind[i] != GEAR]
    col = {i: j for j, i in enumerate(free)}
    T = np.zeros((nf, len(free)))
    for i in range(nf):
        if t.kind[i] == GEAR:
            T[i] = t.n_par[i] * T[t.parent[i]]
        else:
            T[i, col[i]] = 1.0
    D = np.diag(t.k_ground - lam * t.inertia)
    for i in range(nf):
        if t.kind[i] == SHAFT:
            p, kk = t.parent[i], t.k_par[i]
            D[i, i] += kk
            D[p, p] += kk
            D[i, p] -= kk
            D[p, i] -= kk
    for r, h in enumerate(st.hubs):
        if h >= 0:
            D[h, h] += st.wz[r] * zb[r]
    return T.T @ D @ T, T


def _shapes(model, st, arrs, packed, a, b, lam, m, names, blade_names):
    """m independent shapes (vectors over ``names``) at the root lam bracketed by [a, b]."""
    from . import _blade_kernels as bk

    cm = st.cm
    nd = len(cm.names)
    offsets = np.cumsum([nd] + [len(bn) for bn in blade_names])
    k = _kernels()
    zlo = np.zeros(len(st.hubs))
    zhi = np.zeros(len(st.hubs))
    nc_lo = k.blade_terms(a, st.hubs, *packed, zlo)
    nc_hi = k.blade_terms(b, st.hubs, *packed, zhi)
    vecs, rigid = [], []
    nseg = [len(r.segments) for r in model.rotors]
    # hub-at-rest blade modes
    for r, rot in enumerate(model.rotors):
        c = int(nc_hi[r] - nc_lo[r])
        if c <= 0:
            continue
        arr = arrs[r]
        u = bk.mode_shape(max(lam, 0.0), *arr.args())
        phi = u[arr.segment_end_step, 0]
        combos = []
        nco = st.ncoord[r]
        if st.hubs[r] < 0 or lam == 0.0:
            combos = [np.eye(nco)[j] for j in range(nco)]
        else:
            combos = [np.eye(nco)[0] - np.eye(nco)[j] for j in range(1, nco)]
        for _ in range(c):
            for w in combos:
                x = np.zeros(len(names))
                x[offsets[r]:offsets[r + 1]] = np.kron(w, phi)
                vecs.append(x)
                rigid.append(False)
    rest = m - len(vecs)
    if rest < 0:
        raise RotortrainError(f"flexible TMM: multiplicity {m} at {math.sqrt(max(lam, 0)):g} "
                              f"rad/s but {len(vecs)} hub-at-rest blade modes")
    if rest == 0:
        return vecs, rigid
    if lam == 0.0 and cm.n_rigid:
        rb = rigid_body_shape(model)
        vecs.append(np.array([rb.get(n, 0.0) for n in names], dtype=float))
        rigid.append(True)
        rest -= 1
        if rest == 0:
            return vecs, rigid
    zb = np.zeros(len(st.hubs))
    k.blade_terms(lam, st.hubs, *packed, zb)
    D, T = _tree_matrix(st, lam, zb)
    if D.shape[0] == 0:
        raise RotortrainError("flexible TMM: a root with no drive-train degree of freedom")
    sc = 1.0 / np.sqrt(np.maximum(np.abs(np.diag(D)), 1e-300))
    w, v = np.linalg.eigh(sc[:, None] * D * sc[None, :])
    pick = np.argsort(np.abs(w))[:rest]
    forced = []
    for r in range(len(model.rotors)):
        if st.hubs[r] < 0:
            forced.append(np.zeros(nseg[r]))
            continue
        arr = arrs[r]
        sh = np.zeros((arr.xa.shape[0], 2))
        bk.hub_impedance(lam, *arr.args(), sh)
        forced.append(sh[arr.segment_end_step, 0])
    for j in pick:
        q = sc * v[:, j]
        ang = T @ q
        x = np.zeros(len(names))
        x[cm.disk_of] = ang
        for r in range(len(model.rotors)):
            if st.hubs[r] >= 0:
                x[offsets[r]:offsets[r + 1]] = np.tile(forced[r] * ang[st.hubs[r]],
                                                       st.ncoord[r])
        vecs.append(x)
        rigid.append(False)
    return vecs, rigid


def result(model, rpm, count, fmax, representation, steps):
    if model.damped:
        from .flexible_damped import result as damped_result

        return damped_result(model, rpm, count, fmax, representation, steps)
    found, diag = flexible_modes(model, rpm, count, fmax, representation, steps)
    selected = sort_and_select(found, count, fmax)
    diag["modes_total"] = len(found)
    diag["rotor"] = representation
    return ModalResult(model=model.name, solver="tmm", rpm=float(rpm) + 0.0, modes=selected,
                       diagnostics=diag)
