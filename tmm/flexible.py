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

Shafts with inertia (kinds DSHAFT / DGROUND of ``_compile``): the count adds their
Wittrick-Williams J0, D(lam) their exact dynamic stiffness, torques at the first end
(``end_torques``); a root at a clamped-clamped frequency of such a shaft is refused.

Undamped here; a model with acting dampers (blade root lag dampers of hinged roots, disk or
shaft dampers) is dispatched by :func:`result` to :mod:`rotortrain.tmm.flexible_damped`
(complex roots). Setup, count and the condensed tree matrix: :mod:`rotortrain.tmm._flex_setup`.
"""
from __future__ import annotations

import math

import numpy as np

from rotortrain.common import RotortrainError, rigid_body_shape

from . import _flex_setup as fs
from ._compile import DGROUND, DISTRIBUTED_MODES, GEAR

RTOL = fs.RTOL
DEFAULT_LAG_MODES = fs.DEFAULT_LAG_MODES
_TWO_PI = 2.0 * math.pi


def flexible_modes(model, rpm, count, fmax, representation, steps):
    """(s [modes], shapes [modes, labels], rigid [modes], labels, diagnostics) of ``model``
    with flexible blades, unsorted (see the module docstring)."""
    from ._flex_kernels import bisect_roots

    st = fs.setup(model, rpm, representation, steps, distributed=True)
    cm = st.cm
    n_tree = int(np.count_nonzero((cm.tree.kind != GEAR) & (cm.tree.kind != DGROUND)))
    n_tree += DISTRIBUTED_MODES * len(cm.dshafts)      # (0 without shafts with inertia)
    om2 = st.omega0 ** 2
    lam_lo = -(om2 + 1e-9 * st.scale)
    if fmax is not None and math.isfinite(fmax):
        lam_hi = fs.squared(_TWO_PI * fmax) * (1.0 + 1e-12)
        arrs, packed = fs.pack_blades(model, st, lam_hi)
        want = fs.count(st, packed, lam_hi)[0]
        if count is not None:
            want = min(want, int(count))
        fs.check_mode_count(want)
    else:
        want = (n_tree + DEFAULT_LAG_MODES * sum(st.ncoord)) if count is None else int(count)
        fs.check_mode_count(want)
        lam_hi, arrs, packed = fs.upper_bound(model, st, want)
    n_lo = fs.count(st, packed, lam_lo)[0]
    if n_lo != 0:
        raise RotortrainError(f"count certificate failed: N({lam_lo:g}) = {n_lo} != 0")
    atol = 1e-15 * st.scale
    lo, hi, jump, _, _, evals = bisect_roots(want, lam_lo, lam_hi, RTOL, atol, cm.tree, st.hubs,
                                             st.wz, st.wc, *packed)
    lo, hi, jump = fs.merge_noisy_brackets(lo, hi, jump)     # a count rounded inside a cluster
    floor = 1e-8 * st.scale
    names, _, offsets = fs.labels(model, cm, representation)
    s_all, vecs_all, rigid_all, rows = [], [], [], []
    for a, b, m in zip(lo, hi, jump):
        lam = 0.5 * (a + b)
        if abs(lam) <= floor:
            lam = 0.0
        vecs, rigid = _shapes(model, st, arrs, packed, a, b, lam, int(m), names, offsets)
        if lam >= 0.0:
            s = 1j * math.sqrt(lam)
        else:                       # spin-softening divergence: a real root s > 0
            s = complex(math.sqrt(-lam), 0.0)
        s_all += [s] * len(vecs)
        vecs_all += vecs
        rigid_all += rigid
        rows.append({"frequency_hz": float(math.sqrt(max(lam, 0.0)) / _TWO_PI),
                     "multiplicity": int(m), "lam_bracket": [float(a), float(b)],
                     "divergent": bool(lam < 0.0)})
    n_top = fs.count(st, packed, lam_hi)[0]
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
                               and len(s_all) == int(np.sum(jump))),
        "dof": None,
        "rigid_body_modes": int(cm.n_rigid),
    }
    shapes = np.array(vecs_all, float).reshape(len(vecs_all), len(names))
    return np.array(s_all, complex), shapes, np.array(rigid_all, bool), names, diag


def _shapes(model, st, arrs, packed, a, b, lam, m, names, offsets):
    """m independent shapes (vectors over the labels) at the root lam bracketed by [a, b]."""
    from . import _blade_kernels as bk

    cm = st.cm
    n_names = len(names)
    nc_lo, _ = fs.blade_terms(st, packed, a)
    nc_hi, _ = fs.blade_terms(st, packed, b)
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
        nco = st.ncoord[r]
        if st.hubs[r] < 0 or lam == 0.0:
            combos = [np.eye(nco)[j] for j in range(nco)]
        else:
            combos = [np.eye(nco)[0] - np.eye(nco)[j] for j in range(1, nco)]
        for _ in range(c):
            for w in combos:
                x = np.zeros(n_names)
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
    _, zb = fs.blade_terms(st, packed, lam)
    t = cm.tree
    _refuse_shaft_pole(model, cm, a, b)
    D, T = fs.tree_matrix(t, t.k_ground - lam * t.inertia, t.k_par,
                          [(h, st.wz[r] * zb[r]) for r, h in enumerate(st.hubs) if h >= 0],
                          lam=lam)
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
        x = np.zeros(n_names)
        x[cm.disk_of[cm.real]] = ang[cm.real]
        for r in range(len(model.rotors)):
            if st.hubs[r] >= 0:
                x[offsets[r]:offsets[r + 1]] = np.tile(forced[r] * ang[st.hubs[r]],
                                                       st.ncoord[r])
        vecs.append(x)
        rigid.append(False)
    return vecs, rigid


def _refuse_shaft_pole(model, cm, a, b):
    """RotortrainError when the root bracketed by [a, b] (rad^2/s^2) holds a clamped-clamped
    mode of a shaft with inertia (its J0 jumps there: the shaft's own mode with its end disks
    at rest, where its dynamic stiffness has a pole; not shaped here)."""
    if not cm.dshafts:
        return
    from ._tree_kernels import shaft_j0

    for i, h, _first in cm.dshafts:
        if shaft_j0(cm.tree, i, a) != shaft_j0(cm.tree, i, b):
            raise RotortrainError(
                f"shaft '{model.shafts[h].id}': field 'inertia': a mode at "
                f"{math.sqrt(max(b, 0.0)) / _TWO_PI:.6g} Hz is a clamped-clamped mode of this "
                "shaft (its ends at rest), not available in the TMM with flexible blades "
                "(use --solver fem)")


def end_torques(model, cm, res):
    """Overwrite the torque of every shaft with inertia in ``res`` (undamped, shapes over the
    disks) by the torque at the first end of its ``between`` (N m, as ``tmm.distributed``):
    (k / sig) (theta_2 - c theta_1), c and sig of ``_wave_kernels`` at u = -s^2 J / k."""
    from ._wave_kernels import csig_complex

    col = {n: j for j, n in enumerate(res.coordinates)}
    for _i, h, _first in cm.dshafts:
        sh = model.shafts[h]
        a, b = col[sh.between[0]], col[sh.between[1]]
        for r in range(len(res.s)):
            if res.rigid_body[r]:
                continue
            s = complex(res.s[r])
            c, _c1, _c2, sg, _s1, _s2 = csig_complex(complex(-s * s * sh.inertia
                                                             / sh.stiffness))
            res.shaft_torques[r, h] = (sh.stiffness / sg * (res.shapes[r, b]
                                                            - c * res.shapes[r, a])).real


def result(model, rpm, count, fmax, representation, steps):
    """ModalResult of ``model`` with flexible blades (damped models: flexible_damped)."""
    if model.damped:
        if fs.effectively_damped(model):
            from .flexible_damped import result as damped_result

            return damped_result(model, rpm, count, fmax, representation, steps)
        # only lag dampers on hingeless (clamped) roots, which do not act: undamped modes
        model = fs.undamped(model)
    s, shapes, rigid, names, diag = flexible_modes(model, rpm, count, fmax, representation,
                                                   steps)
    diag["modes_total"] = len(s)
    diag["rotor"] = representation
    res = fs.build_result(model, rpm, s, shapes, rigid, names, count, fmax, diag,
                          damped=False)
    if any(sh.inertia > 0 for sh in model.shafts):
        end_torques(model, fs.setup(model, rpm, representation, steps, distributed=True).cm,
                    res)
    return res
