"""TMM modes: compile to arrays, one kernel call, map back to the disks and blade coordinates.

Same conventions as ``rotortrain.fem.modes`` (see ``rotortrain.common.results``): modes
sorted by damped frequency, rigid-body mode s = 0 exactly with the shape of
``rigid_body_shape``, a root of multiplicity m is m entries with independent shapes,
shapes on every disk (0 on disks at rest) and on every blade coordinate of the rotor
representation (keys ``ROTOR.xi0``, ``ROTOR.xi1c``, ... or ``ROTOR.blade1``, ...), L-infinity
normalised over all entries (seed eq. 13), shaft torques (k + s c)(theta_second - theta_first).

Rotors (seed eq. 31-47) are frequency-dependent hub elements: each blade coordinate is a
station clamped to its hub through the inertia coupling -J_xipsi, condensed at the trial s
into the hub impedance, -s^4 J_xipsi^2 / (J_xixi s^2 + c s + k~); its own pivot
J_xixi s^2 + c s + k~ is the clamped blade's Wittrick-Williams term J0. In 'mbc' the cyclic
pairs do not couple to the hub; they are gyroscopic (the symmetric count fails there when the
rotating lag frequency is below k Omega0) and are solved and certified apart (kernel
``cyclic_modes``: rotating-frame roots shifted by -+ i k Omega0, argument principle).
"""
from __future__ import annotations

import math

import numpy as np

from rotortrain.common import ModalResult, RotortrainError
from rotortrain.common.shapes import shape_options
from rotortrain.common.results import check_listing, check_rpm, check_selection

from ._compile import compile_model
from ._driver import (BIG, Rows, cyclic_rows, modal_result, n_zero_modes, plan_of, rigid_row,
                      run_undamped)
from .slow_shapes import balance_shapes
from ._diagnostics import check_certificate, conditioning, project_passive

MAX_SWEEPS = 500        # Aberth sweeps (damped)
_TWO_PI = 2.0 * math.pi
# per-root method codes of the kernel: a simple root polished by Laguerre, a cluster (m > 1)
# bisected on the count to _driver.RTOL_BISECT
_METHODS = {0: "brent", 1: "count-bisection", 2: "laguerre"}


def check_lumped(model):
    """Kept for callers of the frequency-function sweep: every model is accepted now."""
    return None


@shape_options
def modes(model, rpm=0.0, count=None, fmax=None, rotor=None, blades="rigid",
          steps=None) -> ModalResult:
    """Natural modes by branched transfer matrices (Riccati / impedance form).

    rpm: rotor speed, rev/min (every rotor; lumped models do not depend on it).
    rotor: 'collective', 'mbc' or 'blades' (None: ``choose_representation``, i.e.
    'collective' for isotropic rotors, else 'blades'; the others are refused for
    non-isotropic rotors).
    count: the first N modes; fmax: the modes with frequency <= fmax Hz; neither: all
    modes of the model (rigid-body and zero-frequency modes count like any other).
    Undamped roots come from a count-certified search (deflated Laguerre on the pole-free
    log-determinant, count bisection on a pole or a multiple root), shapes from inverse
    iteration; damped roots from continuation of the
    undamped ones with an Aberth corrector and an argument-principle check. The result's
    ``diagnostics`` record how (see ``rotortrain roots``).

    blades: 'rigid' (eq. 35-48) or 'flexible' (eq. 51: each blade a Magnus-Riccati transfer
    chain over its ``[[rotor.segment]]`` data, ``steps`` integration steps per blade, default
    ``tmm.blade.DEFAULT_STEPS``; 'collective' or 'blades' only; see
    :mod:`rotortrain.tmm.flexible`, and :mod:`rotortrain.tmm.flexible_damped` for models
    with dampers: complex roots by contour winding + Aberth, real-axis inertia count). With flexible blades and neither count nor fmax, the
    drive-train modes plus 5 lag modes per blade coordinate are returned.

    A result whose certificate fails (``diagnostics['certificate_ok']`` False: a root
    missed, a false one, a winding off) is refused with RotortrainError naming what failed
    (``solve`` returns it unchecked, for ``rotortrain roots``).

    refer_to (a disk id) and normalise ('linf' | 'mass'), keywords added by
    ``common.shapes.shape_options``: shapes referred to that disk (seed Table 4) and scaled.
    """
    result = solve(model, rpm, count, fmax, rotor, blades, steps)
    check_certificate(result.diagnostics, f"{model.name}: modes")
    return result


def solve(model, rpm=0.0, count=None, fmax=None, rotor=None, blades="rigid",
          steps=None) -> ModalResult:
    """``modes`` without the certificate check (the result may carry certificate_ok
    False; callers that show the search, like ``rotortrain roots``, flag it themselves)."""
    check_rpm(rpm)
    check_selection(count, fmax)
    if model.rotors:
        from rotortrain.common.blade import check_blade_model, choose_representation

        representation = choose_representation(model, rotor)
        if check_blade_model(model, blades, representation) == "flexible":
            from .flexible import result

            return result(model, rpm, count, fmax, representation, steps)
    elif blades not in (None, "rigid", "flexible"):
        from rotortrain.common.blade import check_blade_model

        check_blade_model(model, blades, None)
    cm = compile_model(model, rpm, rotor, distributed=True, isolated=True)
    if cm.isolated:         # shafts with inertia between disks at rest: their clamped modes
        from .isolated import with_isolated

        return with_isolated(model, cm, rpm, count, fmax,
                             lambda tree, n: _tree(model, tree, rpm, n, fmax))
    return _tree(model, cm, rpm, count, fmax)


def _tree(model, cm, rpm, count, fmax):
    """``solve`` of the compiled tree (rigid blades)."""
    if cm.distributed:
        from .distributed import gyroscopic_damped, undamped_plan

        cm, want = undamped_plan(model, cm, count, fmax)
        if len(cm.cyclic) and not gyroscopic_damped(model, cm):
            # undamped 'mbc' at speed: the tree's roots + the pairs
            from .distributed import end_torques

            out = _undamped_gyroscopic(model, cm, rpm, count if count is not None else want,
                                       fmax)
            end_torques(cm, out.s, out.shapes, out.shaft_torques)
            out.shaft_torques[out.rigid_body] = 0.0
            return out
        if cm.damped:
            from .distributed import damped_modes

            return damped_modes(model, cm, rpm, want, count, fmax)
        return _undamped(model, cm, rpm, want, _cap(fmax), count, fmax)
    if len(cm.free_blades) and cm.damped:
        raise RotortrainError("a blade without lag stiffness (lag_spring 0 at rest) in a damped "
                              "or gyroscopic analysis is not available in the TMM back-end")
    if cm.damped:
        # every root is computed and shaped (continuation from all undamped roots)
        check_listing(cm.n_dof, len(cm.names), "tmm.modes", every_root=True)
        return _damped(model, cm, rpm, count, fmax)
    want = cm.n_dof if count is None else min(int(count), cm.n_dof)
    if fmax is None:                     # refused before the search (fmax: by the kernel)
        check_listing(want, len(cm.names), "tmm.modes")
    return _undamped(model, cm, rpm, want, _cap(fmax), count, fmax)


def natural_frequencies(model, count=None, fmax=None, rpm=0.0, rotor=None) -> np.ndarray:
    """Undamped natural frequencies (rad/s, ascending, rigid-body 0 included), no shapes.

    Dampers are ignored; a gyroscopic model ('mbc' cyclic pairs at rpm > 0) is refused."""
    check_selection(count, fmax)
    check_rpm(rpm)
    cm = compile_model(model, rpm, rotor, distributed=True)
    if len(cm.cyclic):
        raise RotortrainError("natural_frequencies: the 'mbc' cyclic pairs are gyroscopic at "
                              "rpm > 0; use modes()")
    if cm.distributed:              # an infinite spectrum: sized as tmm.modes sizes it
        from .distributed import listing_size

        want = listing_size(model, cm, count, fmax)
        cm = cm._replace(n_dof=max(cm.n_dof, want))
    else:
        want = cm.n_dof if count is None else min(int(count), cm.n_dof)
    cap = _cap(fmax)
    table, stats = run_undamped(model, cm, want, cap, 0, None)[3:5]   # no rows, no shapes
    mult = table[:, 1].astype(np.int64)
    if not (stats[6] and np.array_equal(table[:, 8], table[:, 1])):
        check_certificate({"certificate_ok": False, "search_range_hz": [
            stats[7] / _TWO_PI, stats[8] / _TWO_PI]}, f"{model.name}: natural_frequencies")
    omega = np.repeat(table[:, 0], mult)
    omega = np.concatenate([np.zeros(n_zero_modes(cm)), omega])
    if count is not None:
        omega = omega[:int(count)]
    if fmax is not None:
        omega = omega[omega <= _TWO_PI * fmax]
    return omega


def _cap(fmax):
    """Search bound in rad/s for fmax in Hz (-1: no bound, all modes)."""
    if fmax is None or not math.isfinite(fmax):
        return -1.0
    return _TWO_PI * fmax * (1.0 + 1e-12)


def _undamped(model, cm, rpm, want, cap, count, fmax):
    """Real modes in one kernel call: roots, station vectors mapped to the coordinates, rows
    normalised, torques; the listing is already in order (zero-frequency rows, ascending)."""
    plan = plan_of(model, cm)
    ids = plan.shafts[0]
    x, torque, omega, table, stats, res, total = run_undamped(
        model, cm, want, cap, BIG if count is None else int(count), fmax)[:7]
    keep = x.shape[0]
    s = np.zeros(keep, complex)
    s.imag[plan.n_lead:] = omega
    if cm.distributed:
        from .distributed import end_torques

        end_torques(cm, s, x, torque, n_skip=plan.n_lead)
    rigid = np.zeros(keep, bool)
    rigid[:min(cm.n_rigid, keep)] = True
    diag = _search_diagnostics(cm, table, stats, res, plan.cond)
    diag["modes_total"] = total
    diag["rotor"] = cm.representation
    return ModalResult(model.name, "tmm", float(rpm) + 0.0, diagnostics=diag, s=s, shapes=x,
                       coordinates=cm.names, shaft_torques=torque, shafts=ids,
                       rigid_body=rigid)


def _undamped_gyroscopic(model, cm, rpm, count, fmax):
    """'mbc' at rpm > 0 without dampers: the tree's undamped roots as s = i w with complex
    shapes (as FEM's first-order form gives them), plus the cyclic pairs."""
    from . import _cyclic_kernels

    # two compiled calls, not one wrapper kernel: a kernel calling both would have LLVM
    # optimise their whole call graphs once more (issue 12 item 5, cold compile time)
    table, stats, res, vec = _skeleton(model, cm, _cyclic_kernels.cyclic_modes)
    cyc_out = _cyclic_kernels.cyclic_modes(cm.cyclic)
    roots, mult = table[:, 0], table[:, 1].astype(np.int64)
    rows = Rows(cm, cm.n_rigid + int(np.sum(mult)) + len(cyc_out[0]), complex)
    rigid_row(model, cm, rows, True)
    rows.stations(cm, 1j * np.repeat(roots, mult), vec.real.astype(complex), True)
    diag = _search_diagnostics(cm, table, stats, res)
    diag["method"] += "; gyroscopic 'mbc' cyclic pairs apart (argument principle)"
    cyc_diag = cyclic_rows(cm, cyc_out, rows)
    diag["cyclic_pairs"] = cyc_diag
    diag["certificate_ok"] = bool(diag["certificate_ok"] and cyc_diag["certificate_ok"])
    diag["modes_total"] = rows.n
    diag["rotor"] = cm.representation
    return modal_result(model, cm, rpm, rows, count, fmax, diag)


def _damped(model, cm, rpm, count, fmax):
    from . import _damped_kernels

    if not (model.damped or np.any(cm.damping.c_disk > 0)) and not cm.cyclic_damped:
        return _undamped_gyroscopic(model, cm, rpm, count, fmax)
    from . import _cyclic_kernels
    # only the kernels this path calls; separate calls, not a wrapper kernel (see above), and
    # the momentum check of the shapes of a free model (slow_shapes)
    from ._shape_kernels import eigenvectors
    also = [_damped_kernels.damped_modes, eigenvectors, _cyclic_kernels.cyclic_modes]
    if cm.n_rigid:
        from . import _balance_kernels
        also.append(_balance_kernels.rigid_defect)
    table, skel_stats, _, vec0 = _skeleton(model, cm, *also)
    s, mult, wind, radius, stats = _damped_kernels.damped_modes(
        cm.tree, cm.damping, cm.n_dof, cm.n_zero_roots, np.ascontiguousarray(table[:, 0]),
        table[:, 1].astype(np.int64), vec0, MAX_SWEEPS)
    # the shapes by the shape layer's entry, root by root (compiled with undamped_result)
    vec = np.zeros((len(cm.tree.kind), int(np.sum(mult))), complex)
    res = np.zeros(vec.shape[1])
    col = 0
    for z, m in zip(s.tolist(), mult.tolist()):
        res[col:col + m] = eigenvectors(cm.tree, cm.damping, z, m, vec, col)
        col += m
    cyc_out = _cyclic_kernels.cyclic_modes(cm.cyclic)
    s, n_moved, moved_rel, n_wrong = project_passive(cm, s)   # Re s <= 0 exactly (passive)
    balanced = balance_shapes(cm, s, mult, vec, res)     # slow roots: the rigid rotation kept out
    rows = Rows(cm, cm.n_rigid + int(np.sum(mult)) + len(cyc_out[0]), complex)
    rigid_row(model, cm, rows, True)
    rows.stations(cm, np.repeat(s, mult), vec, True)
    expected_total = 2 * cm.n_dof
    certificate = [{"s": [float(z.real), float(z.imag)], "multiplicity": int(m),
                    "winding": int(w), "radius": float(r)}
                   for z, m, w, r in zip(s, mult, wind, radius)]
    ok = (all(c["multiplicity"] == c["winding"] for c in certificate)
          and int(stats[3]) == cm.n_zero_roots and bool(stats[4])
          and int(stats[5]) == expected_total and n_wrong == 0)
    diag = {
        "method": "damped: continuation from the undamped roots (modal-damping predictor), "
                  "Ehrlich-Aberth corrector on det D(s) in Riccati (impedance) form, "
                  "argument-principle certificate",
        "dof": cm.n_dof,
        "rigid_body_modes": cm.n_rigid,
        "free_components": int(len(cm.tree.tops)),
        "function_evaluations": int(stats[2]) + int(skel_stats[0]) + int(skel_stats[5]),
        "aberth_sweeps": int(stats[0]),
        "aberth_converged": bool(stats[1]),
        "max_relative_correction": float(stats[6]),
        "roots_at_zero": {"expected": cm.n_zero_roots, "winding": int(stats[3])},
        "conjugate_pairs_ok": bool(stats[4]),
        "degree": {"expected": expected_total, "winding_total": int(stats[5])},
        "winding_certificate": certificate,
        "certificate_ok": bool(ok),
        "max_relative_residual": float(np.max(res)) if len(res) else 0.0,
        "undamped_skeleton_evaluations": int(skel_stats[0]),
        "conditioning": conditioning(cm, np.abs(s[np.abs(s) > 0])),
    }
    if balanced:    # only then, as passive_projection
        diag["balanced_shapes"] = {
            "method": "two-pass impedance sweep (the shape of a root next to s = 0 mixed "
                      "with the rigid rotation by inverse iteration)",
            "roots": [[z.real, z.imag] for z, _, _ in balanced],
            "momentum_defect_before": [b for _, b, _ in balanced],
            "momentum_defect_after": [a for _, _, a in balanced]}
    if n_moved:     # only then (the keys of a result without it stay as they were)
        diag["passive_projection"] = {"roots": n_moved, "max_re_s_over_abs_s": moved_rel,
                                      "beyond_round_off": n_wrong}
    if len(cm.cyclic):
        cyc_diag = cyclic_rows(cm, cyc_out, rows)
        diag["cyclic_pairs"] = cyc_diag
        diag["certificate_ok"] = bool(ok and cyc_diag["certificate_ok"])
    diag["modes_total"] = rows.n
    diag["rotor"] = cm.representation
    return modal_result(model, cm, rpm, rows, count, fmax, diag)


def _skeleton(model, cm, *also):
    """(table, stats, residuals, station vectors [nf, entries]) of every undamped root of
    the tree with its shapes (the gyroscopic path's tree modes, the damped path's start)."""
    out = run_undamped(model, cm, cm.n_dof, -1.0, BIG, None, *also)
    return out[3], out[4], out[5], out[8]


def _search_diagnostics(cm, table, stats, res, cond=None):
    """JSON-ready record of the undamped root search (frequencies in Hz); table[roots, 9] as
    ``_kernels.undamped_result`` returns it."""
    hz = 1.0 / _TWO_PI
    rows = [{"frequency_hz": r * hz, "multiplicity": int(m), "method": _METHODS[int(k)],
             "evaluations": int(e), "bracket_hz": [a * hz, b * hz],
             "certificate_hz": [lo * hz, hi * hz], "expected": int(cj), "found": int(m)}
            for r, m, k, e, a, b, lo, hi, cj in table.tolist()]
    n_entries = sum(r["multiplicity"] for r in rows)
    st = stats.tolist()
    n_eval = int(st[0])
    return {
        "method": "Riccati (impedance) tree sweep; deflated Laguerre on the pole-free "
                  "log-determinant, certified by the Wittrick-Williams count; count bisection "
                  "on cancelled or multiple roots; shapes by inverse iteration",
        "dof": cm.n_dof,
        "rigid_body_modes": cm.n_rigid,
        "free_components": int(len(cm.tree.tops)),
        "search_range_hz": [st[7] * hz, st[8] * hz],
        "function_evaluations": n_eval,
        "evaluations_per_root": float(n_eval / n_entries) if n_entries else 0.0,
        "brackets": int(st[1]),
        "bisection_roots": int(st[4]),
        "poles_rejected": int(st[2]),
        "cancelled_roots": int(st[3]),
        "certificate_evaluations": int(st[5]),
        "certificate_ok": bool(st[6]) and all(r["expected"] == r["found"] for r in rows),
        "roots": rows,
        "max_relative_residual": float(res.max()) if len(res) else 0.0,
        "conditioning": conditioning(cm, table[:, 0], cond),
    }
