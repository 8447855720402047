"""TMM modes of models with shafts with inertia (``[[shaft]] inertia``): the listing's size
and the shaft torques (the kernels: ``_wave_kernels`` and the DSHAFT / DGROUND cases of the
tree, shape and count layers).

The spectrum of a distributed shaft is infinite: with neither count nor fmax the listing is
the drive train's modes (one per degree of freedom of the disks) plus
``_compile.DISTRIBUTED_MODES`` per shaft with inertia; a count, or the roots below fmax, is
bounded by ``MAX_ROOTS`` (``listing_size``, shared by tmm.modes, tmm.natural_frequencies,
tmm.frequencies and tmm.frequencies_grid). Undamped gyroscopic 'mbc' models at speed go
through ``tmm.modes``' gyroscopic path (the tree's roots + the cyclic pairs) with the
first-end torques of ``end_torques``. The shaft torque reported for a shaft
with inertia is the torque at the first end of ``between`` (N m, the internal torque
k L dtheta/dx of the wave solution there, positive as k (theta_2 - theta_1) for a massless
shaft); the FEM reports the same quantity.
"""
from __future__ import annotations

import numpy as np

from rotortrain.common import RotortrainError
from rotortrain.common.results import check_listing

from ._compile import BLADE, DGROUND, DSHAFT, GEAR, SHAFT
from ._diagnostics import conditioning
from ._wave_kernels import csig_complex


def undamped_plan(model, cm, count, fmax):
    """(cm with n_dof sized for the request, want) for a model with shafts with inertia; a
    damped or gyroscopic one with a blade without lag stiffness is refused."""
    if cm.damped and len(cm.free_blades):
        raise RotortrainError(
            f"{_first(model)}: field 'inertia': damped or gyroscopic models with a blade "
            "without lag stiffness, with shafts with inertia, are not available in the TMM "
            "back-end (use --solver fem)")
    want = listing_size(model, cm, count, fmax)
    if fmax is None:
        check_listing(want, len(cm.names), "tmm.modes")
    return cm._replace(n_dof=max(cm.n_dof, want)), want


def gyroscopic_damped(model, cm):
    """True when a model with 'mbc' cyclic pairs at speed also has dampers (then its modes
    are not the undamped tree's plus the pairs')."""
    return bool(model.damped or np.any(cm.damping.c_disk > 0) or cm.cyclic_damped)


def listing_size(model, cm, count, fmax):
    """Entries to compute for a model with shafts with inertia (an infinite spectrum): count
    given: count; fmax given: the nominal size ``cm.n_dof`` or, when more roots lie below
    fmax (the count at fmax, the rigid-body mode included), that number + 1; neither: the
    nominal size (one per degree of freedom of the disks + ``DISTRIBUTED_MODES`` per shaft
    with inertia). Shared by ``tmm.modes`` and ``tmm.frequencies`` / ``frequencies_grid``."""
    if count is not None:
        return _bounded(model, int(count), f"count {int(count)}")
    if fmax is None:
        return cm.n_dof
    if not np.isfinite(fmax):
        raise RotortrainError(
            f"{_first(model)}: field 'inertia': fmax = {fmax!r} with a shaft with inertia (its "
            "spectrum is infinite): give a finite fmax or count")
    from ._tree_kernels import count_real

    lam = (2.0 * np.pi * float(fmax) * (1.0 + 1e-12)) ** 2
    below = count_real(cm.tree, min(lam, 1e300), np.zeros(len(cm.tree.kind)),
                       np.zeros(len(cm.tree.tops)))[0] + cm.n_rigid
    return _bounded(model, max(cm.n_dof, int(min(below, 1e18)) + 1),
                    f"fmax {float(fmax):g} Hz ({int(min(below, 1e18))} roots below it)")


MAX_ROOTS = 100_000      # roots in one listing of a model with shafts with inertia


def _first(model):
    return next(f"shaft '{s.id}'" for s in model.shafts if s.inertia > 0)


def _bounded(model, n, what):
    """n, or RotortrainError when n > MAX_ROOTS (the spectrum of a shaft with inertia is
    infinite: a listing is bounded by the request, and the request by MAX_ROOTS)."""
    if n > MAX_ROOTS:
        raise RotortrainError(
            f"{_first(model)}: field 'inertia': {what} asks for {n} roots of a model with shafts "
            f"with inertia; the TMM lists at most {MAX_ROOTS} (give a lower count or fmax)")
    return n


NEWTON_STEPS = 60
NEWTON_TOL = 4e-15       # relative step of the Newton corrector at convergence
DUPLICATE = 1e-9         # a corrected root this close (relative) to one found: redone deflated
CONVERGED = 1e-10        # last relative Newton step of a root accepted by the certificate


def _modal(cm, x):
    """(m, c) = x^T M x and x^T C x of a real station vector (a shaft with inertia: its
    static consistent mass (J / 6) [[2, 1], [1, 2]]; its damper on the end twist)."""
    t, dp = cm.tree, cm.damping
    m = float(np.sum(t.inertia * x * x))
    c = float(np.sum((dp.c_disk + dp.c_ground) * x * x))
    for i in range(len(t.kind)):
        kd, p = t.kind[i], t.parent[i]
        xi = x[i] if kd != DGROUND else 0.0
        if kd in (SHAFT, DSHAFT, DGROUND):
            c += dp.c_par[i] * (xi - x[p]) ** 2
        if kd in (DSHAFT, DGROUND):
            m += t.m_par[i] / 3.0 * (xi * xi + xi * x[p] + x[p] * x[p])
        elif kd == BLADE:
            m -= 2.0 * t.m_par[i] * xi * x[p]
    return m, c


def _newton(cm, s, z, dz, found=(), zeros=0):
    """A root of det D(s) from s by Newton on the log-derivative, deflated by the roots
    ``found`` (and their conjugates) and by ``zeros`` roots at s = 0: d log(det D / (s^zeros
    prod (s - r))) / ds (``damped_modes`` passes them only to redo a predictor that
    converged to a root already found: two predictors of nearly repeated modes, the
    symmetric rotors of a tiltrotor; or to the rigid-body zero root of a free model, which
    the listing already has); (root, steps, last step)."""
    from ._tree_kernels import log_derivative

    step = np.inf
    poles = list(found) + [r.conjugate() for r in found if r.imag != 0.0]
    for n in range(1, NEWTON_STEPS + 1):
        ld = log_derivative(cm.tree, cm.damping, s, z, dz)[0]
        for r in poles:
            ld -= 1.0 / (s - r) if s != r else 0.0
        if zeros and s != 0:
            ld -= zeros / s
        if ld == 0 or not np.isfinite(ld):
            return s, n, step
        ds = 1.0 / ld
        s = s - ds
        step = abs(ds) / max(abs(s), 1e-300)
        if step < NEWTON_TOL:
            return s, n, step
    return s, NEWTON_STEPS, step


def damped_modes(model, cm, rpm, want, count, fmax):
    """Damped modes of a model with shafts with inertia (the spectrum is infinite: no
    global degree to check, so every root is certified on its own and the listing by one
    winding around all of them).

    1. undamped skeleton: ``want`` + 1 roots and shapes (the count-certified search);
    2. predictor: each mode's m s^2 + c s + k = 0 (``_modal``), both roots when overdamped;
       a free model with a disk damper: the real root -c / m of the rigid rotation;
    3. corrector: Newton on d log det D / ds (``_tree_kernels.log_derivative``, pole-free);
    4. certificate: winding 1 on a circle around every root (radius a quarter of the
       distance to its neighbours, at most 1e-3 |s|), and the winding around |s| = R (R
       midway between the last listed root and the next undamped one) equal to the number of
       roots found inside (conjugates and the zero roots counted);
    5. shapes by inverse iteration (``_shape_kernels.eigenvectors``), first-end torques.

    A damped shaft with inertia (Kelvin-Voigt, kappa = k + s c) has real roots accumulating
    at s = -k/c (``accumulation_point``), and its own modes are heavily damped: with such
    a shaft every root inside the circle is sought (``_region``); when R would reach
    ``CAP_MARGIN`` x min k/c, the listing is capped: only the roots with |s| < R' <
    CAP_MARGIN min k/c are certified and listed, and a count or fmax reaching beyond them
    is refused."""
    from ._cyclic_kernels import cyclic_modes
    from ._shape_kernels import eigenvectors
    from ._tree_kernels import winding
    from ._driver import Rows, cyclic_rows, modal_result, n_zero_modes, rigid_row

    nf = len(cm.tree.kind)
    z = np.zeros(nf, complex)
    dz = np.zeros(nf, complex)
    omega, vec0 = _skeleton(model, cm, want + 1)
    n_guess = len(omega) - 1 if len(omega) > want - n_zero_modes(cm) else len(omega)
    found, steps, worst = _correct(cm, _guesses(cm, omega, vec0, n_guess), z, dz)
    radius = 0.5 * (float(np.max(np.abs(found))) + float(omega[-1])) if len(found) else 1.0
    if len(omega) <= want - n_zero_modes(cm) or \
            radius <= float(np.max(np.abs(found), initial=0.0)):
        radius = 1.5 * float(np.max(np.abs(found), initial=1.0))
    point = accumulation_point(model, cm)
    capped = point is not None and radius >= CAP_MARGIN * point[0]
    if point is not None:       # damped shafts with inertia: every root inside the circle
        limit = CAP_MARGIN * point[0] if capped else radius
        found, steps, worst, radius = _region(model, cm, limit, capped, want, z, dz, steps)
    certificate, ok = [], bool(np.max(worst, initial=0.0) < CONVERGED)
    for j, c in enumerate(found):
        near = min([abs(c - o) for i, o in enumerate(found) if i != j] + [abs(c)])
        if c.imag != 0.0:
            near = min(near, 2.0 * abs(c.imag))
        rad = min(0.25 * near, 1e-3 * abs(c))
        wd = winding(cm.tree, cm.damping, c, rad, 64, z, dz)
        certificate.append({"s": [float(c.real), float(c.imag)], "multiplicity": 1,
                            "winding": int(wd), "radius": float(rad)})
        ok &= wd == 1
    inside = 2 * int(np.sum(found.imag > 0)) + int(np.sum(found.imag == 0)) + cm.n_zero_roots
    points = max(4096, 512 * inside)
    total = winding(cm.tree, cm.damping, 0j, radius, points, z, dz)
    ok &= total == inside
    total_record = {"radius": radius, "expected": inside, "winding": int(total)}
    if point is not None:   # a damped shaft with inertia: the same count with twice the points
        again = winding(cm.tree, cm.damping, 0j, radius, 2 * points, z, dz)
        ok &= again == total
        total_record.update(winding_doubled=int(again), accumulation_point=point[0],
                            shaft=point[1], capped=bool(capped))
    # 'mbc' at speed: the gyroscopic cyclic pairs apart (they do not couple to the hub), as
    # for massless shafts (_driver.cyclic_rows)
    cyc_out = cyclic_modes(cm.cyclic) if len(cm.cyclic) else None
    n_cyc = len(cyc_out[0]) if cyc_out is not None else 0
    if capped:
        _check_request(point, radius, cm.n_rigid + len(found) + n_cyc, count, fmax)
    rows = Rows(cm, cm.n_rigid + len(found) + n_cyc, complex)
    rigid_row(model, cm, rows, True)
    vec = np.zeros((nf, len(found)), complex)
    res = np.zeros(len(found))
    for j, c in enumerate(found):
        res[j] = eigenvectors(cm.tree, cm.damping, c, np.int64(1), vec, np.int64(j))
    rows.stations(cm, found, vec, True)
    cyc_diag = cyclic_rows(cm, cyc_out, rows) if cyc_out is not None else None
    if cyc_diag is not None:
        ok &= cyc_diag["certificate_ok"]
    diag = {"method": "damped, shafts with inertia: continuation from the undamped roots "
                      "(modal-damping predictor), Newton on det D(s) in pole-free Riccati "
                      "form, winding certificate per root and around all of them",
            "dof": cm.n_dof, "rigid_body_modes": cm.n_rigid,
            "free_components": int(len(cm.tree.tops)),
            "conditioning": conditioning(cm, np.abs(found)),
            "newton_steps": steps,
            "max_relative_correction": float(np.max(worst, initial=0.0)),
            "winding_certificate": certificate,
            "winding_total": total_record,
            "certificate_ok": bool(ok),
            "max_relative_residual": float(np.max(res)) if len(res) else 0.0}
    if capped:
        diag["listed"] = _listed(point, radius)
    if cyc_diag is not None:
        diag["method"] += "; gyroscopic 'mbc' cyclic pairs apart (argument principle)"
        diag["cyclic_pairs"] = cyc_diag
        diag["rotor"] = cm.representation
    # a failed certificate (e.g. two predictors converging to one root: its second shape is
    # degenerate) is refused by the caller (modes.check_certificate; `rotortrain roots` shows
    # it): its rows are not normalised with a warning first
    quiet = {} if ok else {"invalid": "ignore", "divide": "ignore"}   # (else the caller's)
    size = count if count is not None else (None if capped else want)
    with np.errstate(**quiet):
        out = modal_result(model, cm, rpm, rows, size, fmax, diag)
        end_torques(cm, out.s, out.shapes, out.shaft_torques)
    out.shaft_torques[out.rigid_body] = 0.0
    return out


def _skeleton(model, cm, n):
    """(omega rad/s [n'], station vectors [nf, n']) of the first n undamped roots (the one
    undamped entry, every root shaped), n' >= n entries (a multiple root repeated)."""
    from ._driver import BIG, run_undamped

    und = run_undamped(model, cm._replace(n_dof=max(cm.n_dof, n)), n, -1.0, BIG, None)
    table, vec0 = und[3], und[8]
    return np.repeat(table[:, 0], table[:, 1].astype(np.int64)), vec0


def _guesses(cm, omega, vec0, n):
    """Predictors (1/s) of the damped roots from the first n undamped modes (``_modal``:
    m s^2 + c s + k = 0, both roots when overdamped) and, for a free model with a disk
    damper, the real root -c / m of the rigid rotation."""
    from ._cyclic_kernels import blade_roots

    guesses = []
    for q in range(n):
        mm, cc = _modal(cm, vec0[:, q].real.copy())
        big, small = blade_roots(mm, cc, omega[q] ** 2 * mm)
        guesses += [small] if small.imag != 0 else [small, big]
    if cm.n_zero_roots == 1:
        from ._damped_kernels import _rigid_vector

        mm, cc = _modal(cm, _rigid_vector(cm.tree))
        guesses.append(complex(-cc / mm, 0.0))
    return guesses


def _correct(cm, guesses, z, dz, known=()):
    """(roots [upper half-plane], Newton steps, last relative step of each) from the
    predictors; a root within DUPLICATE of one found (or ``known``), or at the model's zero
    roots (a free model's rigid rotation, listed apart), is redone deflated by those."""
    found, steps, worst = [], 0, []
    zeros = int(cm.n_zero_roots)
    for g in guesses:
        g = complex(g.real, abs(g.imag))
        r, n, step = _newton(cm, g, z, dz)
        steps += n
        rr = r if r.imag >= 0 else r.conjugate()
        at_zero = zeros > 0 and abs(rr) <= DUPLICATE * max(abs(g), 1.0)
        if at_zero or any(abs(rr - f) <= DUPLICATE * abs(f) for f in list(known) + found):
            r, n, step = _newton(cm, g, z, dz, list(known) + found, zeros)     # deflated
            steps += n
        worst.append(step)
        if abs(r.imag) <= 1e-12 * abs(r):
            r = complex(r.real, 0.0)
        found.append(r if r.imag >= 0 else r.conjugate())
    return np.array(found, complex), steps, np.array(worst)


CAP_MARGIN = 0.95    # a capped listing: |s| below this fraction of min k/c (accumulation_point)


def accumulation_point(model, cm):
    """(min k/c in 1/s, shaft id) over the damped shafts with inertia, or None. The real
    roots of such a shaft (Kelvin-Voigt, kappa = k + s c) accumulate at s = -k/c, an
    essential singularity of its transfer (u = -s^2 J / kappa -> infinity there): no
    circle around it can be certified by a winding."""
    best = None
    for i, h, _first_end in cm.dshafts:
        c = float(cm.damping.c_par[i])
        if c > 0.0:
            v = float(cm.tree.k_par[i]) / c
            if best is None or v < best[0]:
                best = (v, model.shafts[h].id)
    return best


def _region(model, cm, limit, capped, want, z, dz, steps):
    """Every root with |s| < R of a model with a damped shaft with inertia (its own modes
    are heavily damped, and two shafts sharing a frequency mix their undamped shapes, so
    the modal predictor alone misses some): predictors from every undamped root up to
    2 ``limit`` (at least ``want`` + 1) and from the shafts' clamped roots
    (``_clamped_guesses``), Newton, the roots with |s| < ``limit`` kept (``_inside``).
    R = ``limit`` (the circle of the uncapped listing), or capped (``limit`` = CAP_MARGIN
    min k/c): R midway between the largest root kept and ``limit``. Returns (roots, steps,
    last steps, R)."""
    from ._tree_kernels import count_real

    lam = (2.0 * limit) ** 2
    below = count_real(cm.tree, lam, np.zeros(len(cm.tree.kind)),
                       np.zeros(len(cm.tree.tops)))[0] + cm.n_rigid
    n = _bounded(model, max(int(below) + 1, want + 1),
                 f"the undamped roots below {2 * limit:.6g} rad/s")
    omega, vec0 = _skeleton(model, cm, n)
    keep = omega[:n] <= 2.0 * limit
    guesses = _guesses(cm, omega, vec0, int(np.sum(keep))) + _clamped_guesses(cm, 2.0 * limit)
    found, more, worst = _correct(cm, guesses, z, dz)
    keep = _inside(found, worst, limit)
    roots = found[keep]
    radius = 0.5 * (float(np.max(np.abs(roots), initial=0.0)) + limit) if capped else limit
    return roots, steps + more, worst[keep], radius


def _listed(point, radius):
    """The diagnostics' note of a capped listing (which roots, why not the rest)."""
    return (f"the roots with |s| < {radius:.6g} 1/s only (f < {radius / (2 * np.pi):.6g} "
            f"Hz): shaft '{point[1]}' (with inertia and damping, k/c = {point[0]:.6g} 1/s) "
            "has real roots accumulating at s = -k/c, an essential singularity of its "
            "transfer that no certified circle can enclose; the roots with |s| >= "
            f"{radius:.6g} 1/s (those real roots, and the modes beyond) are not listed "
            "(--solver fem: its mesh's roots)")


def _inside(roots, worst, radius, known=()):
    """Indices of the converged roots (last relative Newton step ``worst`` < CONVERGED)
    with 1e-9 radius < |s| < radius, one of each (not within DUPLICATE of an earlier one or
    of ``known``); a predictor that fell on s = 0 is dropped (the zero roots are exact and
    counted apart), and one whose Newton wandered off too (the winding around all of them
    is what certifies that none is missed)."""
    keep, seen = [], list(known)
    for j, r in enumerate(roots):
        fresh = not any(abs(r - f) <= DUPLICATE * abs(f) for f in seen)
        if np.isfinite(r) and worst[j] < CONVERGED and 1e-9 * radius < abs(r) < radius \
                and fresh:
            keep.append(j)
            seen.append(r)
    return np.array(keep, np.int64)


def _clamped_guesses(cm, bound):
    """Predictors (1/s) from each damped shaft with inertia's own clamped-clamped roots,
    J s^2 + (n pi)^2 (k + s c) = 0 (beta = n pi), the complex ones with |s| < bound: its
    internal modes, which the modal predictor misses when two shafts share a frequency
    (its undamped shapes mix them). Their real roots all lie beyond k/c."""
    from ._cyclic_kernels import blade_roots

    out = []
    t = cm.tree
    for i, _h, _first_end in cm.dshafts:
        k, c, jj = float(t.k_par[i]), float(cm.damping.c_par[i]), float(t.m_par[i])
        n = 1
        while c > 0.0 and n * np.pi * np.sqrt(k / jj) < bound and \
                (n * np.pi * c) ** 2 < 4.0 * jj * k and n <= MAX_ROOTS:
            q = (n * np.pi) ** 2
            out.append(blade_roots(jj, q * c, q * k)[1])
            n += 1
    return out


def _check_request(point, radius, entries, count, fmax):
    """RotortrainError when count or fmax asks for roots beyond a capped listing."""
    if count is not None and int(count) > entries:
        what = f"count {int(count)} asks for more than the {entries} entries"
    elif fmax is not None and 2.0 * np.pi * float(fmax) >= radius:
        what = f"fmax {float(fmax):g} Hz reaches beyond the {entries} entries"
    else:
        return
    raise RotortrainError(
        f"shaft '{point[1]}': field 'damping': {what} the TMM lists for this model: a shaft "
        f"with inertia and damping (k/c = {point[0]:.6g} 1/s) has real roots accumulating at "
        f"s = -k/c, so only the roots with |s| < {radius:.6g} 1/s (f < "
        f"{radius / (2 * np.pi):.6g} Hz) are certified; give count <= {entries} or fmax < "
        f"{radius / (2 * np.pi):.6g} Hz, or use --solver fem")


def _field(k, c, J, s):
    """(kappa, c(u), sig(u), kappa u) at s for a shaft (``_wave_kernels``)."""
    kap = k + s * c
    ku = -s * s * J
    cu, _c1, _c2, sg, _s1, _s2 = csig_complex(complex(ku / kap))
    return kap, cu, sg, ku


def end_torques(cm, s, x, torque, n_skip=0):
    """Overwrite torque[r, h] (N m) of every shaft with inertia by the torque at the first end
    of its ``between`` for the rows r >= n_skip of x [m, names] at the roots s [m].

    Pole-free: a leaf-first pass forms rho_i = (the station's own impedance) theta_i + what
    its child links exert on it, rho_i = -(what its parent link exerts); a shaft with
    inertia from the parent p to the station i passes s^2 J sig theta_i + c rho_i to p (the
    transfer matrix [[c, sig / kappa], [-kappa u sig, c]], entire in u), and its first-end
    torque is -s^2 J sig theta_i - c rho_i (first end p) or rho_i (first end i). A shaft to a
    disk at rest: kappa theta_p / sig (that disk first) or -kappa c theta_p / sig (at a
    clamped-clamped frequency of that shaft, sig = 0, this is the limit of a mode at rest
    there)."""
    t, dp = cm.tree, cm.damping
    X = x[:, cm.disk_of].astype(complex)
    nf = len(t.kind)
    for r in range(n_skip, x.shape[0]):
        sr = complex(s[r])
        th = X[r]
        rho = (t.k_ground + sr * dp.c_ground + sr * sr * t.inertia + sr * dp.c_disk) * th
        first = {}
        for i in range(nf - 1, -1, -1):
            kd, p = t.kind[i], t.parent[i]
            if kd == GEAR:
                rho[p] += t.n_par[i] * rho[i]
            elif kd == SHAFT:
                rho[p] += (t.k_par[i] + sr * dp.c_par[i]) * (th[p] - th[i])
            elif kd == BLADE:
                rho[p] += -sr * sr * t.m_par[i] * th[i]
            elif kd == DSHAFT:
                kap, cu, sg, ku = _field(t.k_par[i], dp.c_par[i], t.m_par[i], sr)
                rho[p] += -ku * sg * th[i] + cu * rho[i]
                first[i] = (ku * sg * th[i] - cu * rho[i], rho[i])
            elif kd == DGROUND:
                kap, cu, sg, ku = _field(t.k_par[i], dp.c_par[i], t.m_par[i], sr)
                sg = sg if sg != 0 else 1e-300
                rho[p] += kap * cu / sg * th[p]
                first[i] = (-kap * cu * th[p] / sg, kap * th[p] / sg)
        for i, h, parent_first in cm.dshafts:
            value = first[i][0 if parent_first else 1]
            torque[r, h] = value if np.iscomplexobj(torque) else value.real
