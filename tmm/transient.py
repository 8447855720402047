"""TMM transients (issue 15 item 3): superposition of the TMM's own modes with residues from
the TMM's own transfer functions (``tmm.transfer``); no FEM matrix anywhere.

For a lumped model (rigid blades) every transfer function from a disk torque to a disk
angle, a shaft torque or a disk speed is strictly proper and rational, so

    H(s) = A_-2 / s^2 + A_-1 / s + sum_p R_p / (s - p)

over the poles p of ``tmm.modes`` (damped: every pole; each listed pole with Im > 0 and its
conjugate; repeated poles once, with the residue of the whole cluster). The residues R_p and
the Laurent coefficients A_-1, A_-2 at s = 0 (rigid-body motion) are contour integrals of
``tmm.transfer`` by the trapezoidal rule (exponentially accurate) on circles of a quarter of
the distance to the nearest other pole (half, at s = 0). The sum is checked against
``tmm.transfer`` at test points off the poles (refused above CHECK_TOL: a lost pole).
Each term is then a first-order system dz/dt = p z + u whose first-order-hold step is exact:
z <- e^{ph} z + h phi_1(ph) u(t+) + h phi_2(ph) (u(t + h -) - u(t+)), phi_1(x) =
(e^x - 1) / x, phi_2(x) = (e^x - 1 - x) / x^2; the rigid part integrates u once and twice.

Shafts with inertia have infinitely many poles: the poles up to the cut-off
f_cut = MODAL_CUTOFF x f_top (Hz; f_top = fmax when given, else the highest frequency the
grid resolves, 1 / (MIN_POINTS_PER_PERIOD h_max)) are superposed as above, and the others
by their quasi-static remainder D = A_0 - sum_kept (-R_p / p) [m, l] (A_0: the exact H(0),
or its Laurent A_0 on a free model; -R_p / p: a pole term's value at s = 0), fed through
as D u(t). What is left out is each omitted pole's free ringing: the error of a measured
quantity is at most sum_l TV(u_l) E[m, l] (TV: the total variation of history l over the
grid, its jumps and ramps; Re p <= 0), with E = sum_omitted |R_p / p|, computed as
sum |R_p / p| over the poles between f_cut and BOUND_FACTOR x f_cut (their residues, as
the kept ones) plus |D - sum_band (-R_p / p)| for the far tail beyond (its static
remainder: a true bound when the far poles' static shares have one sign, as for a
collocated angle; an estimate otherwise). The bound is in ``diagnostics["error_bound"]``.
Flexible blades: the modes ``tmm.modes`` lists, the rest bounded by the same check
(refused above CHECK_TOL).
"""
from __future__ import annotations

import numpy as np

from rotortrain.common import RotortrainError
from rotortrain.common import time_response as tr
from rotortrain.common.response import MODAL_CUTOFF

from .modes import modes
from .response import transfer

CONTOUR_POINTS = 32            # trapezoidal points per pole
CLUSTER_TOL = 1e-9             # poles within this relative distance are one (repeated)
CHECK_TOL = 1e-7               # residue sum vs tmm.transfer at the test points, relative
BOUND_FACTOR = 3.0             # shafts with inertia: poles to this x the cut-off for the bound
MAX_POLES = 4000               # poles of one TMM transient (shafts with inertia: to the bound)
CHUNK = 50_000                 # Laplace values per tmm.transfer call


def _phi(x):
    """(phi_1(x), phi_2(x)) elementwise, complex; series below |x| = 0.1."""
    x = np.asarray(x, dtype=complex)
    small = np.abs(x) < 0.1
    xs = np.where(small, 1.0, x)
    e = np.expm1(xs)
    p1 = np.where(small, 0.0, e / xs)
    p2 = np.where(small, 0.0, (e - xs) / (xs * xs))
    if np.any(small):
        t = x[small]
        s1, s2, term = np.zeros_like(t), np.zeros_like(t), np.ones_like(t)
        for k in range(12):                   # sum x^k / (k+1)!, x^k / (k+2)!
            s1 += term / _fact(k + 1)
            s2 += term / _fact(k + 2)
            term = term * t
        p1[small], p2[small] = s1, s2
    return p1, p2


def _fact(n):
    out = 1.0
    for k in range(2, n + 1):
        out *= k
    return out


def poles_of(listing):
    """(poles [K] without s = 0, has_zero): every pole of a ModalResult (conjugates added),
    repeated ones once."""
    s = np.asarray(listing.s, dtype=complex)
    zero = np.asarray(listing.rigid_body, dtype=bool) | (s == 0)
    s = s[~zero]
    every = np.concatenate([s, np.conj(s[s.imag > 0])])
    every = every[np.argsort(-np.abs(every))]
    kept = []
    for p in every:
        if not any(abs(p - q) <= CLUSTER_TOL * abs(p) for q in kept):
            kept.append(p)
    return np.array(kept, dtype=complex), bool(np.any(zero))


def _radii(poles, has_zero):
    others = np.concatenate([poles, [0.0]]) if has_zero else poles
    out = np.empty(len(poles))
    for k, p in enumerate(poles):
        d = np.abs(others - p)
        d = d[d > CLUSTER_TOL * abs(p)]
        out[k] = 0.25 * min(float(np.min(d)) if d.size else abs(p), abs(p))
    return out


def residues(H, poles, radii, points=CONTOUR_POINTS):
    """R [K, ...]: the residue of H at each pole: mean over the circle of H(s) (s - p)."""
    theta = 2.0 * np.pi * (np.arange(points) + 0.5) / points
    w = np.exp(1j * theta)
    s = (poles[:, None] + radii[:, None] * w[None, :]).reshape(-1)
    Hs = np.concatenate([H(s[i:i + CHUNK]) for i in range(0, len(s), CHUNK)])
    Hs = Hs.reshape((len(poles), points) + Hs.shape[1:])
    dz = (radii[:, None] * w[None, :]).reshape((len(poles), points) + (1,) * (Hs.ndim - 2))
    return np.mean(Hs * dz, axis=1)


def transient(model, torque, measure, time_s, steady=None, rpm=0.0, rotor=None,
              blades="rigid", speeds=False, fmax=None, steps=None) -> tr.TimeResponse:
    """Transient response by the TMM (its own modes, residues of its own transfer functions);
    arguments as ``rotortrain.fem.transient``; steps: Magnus steps per flexible blade (as
    ``tmm.modes``)."""
    spec = tr.prepare(model, torque, measure, time_s, steady, speeds)
    H = tr.transfer_matrix(lambda excite, ids, s: transfer(
        model, excite, ids, s, rpm=rpm, rotor=rotor, blades=blades, steps=steps), spec)
    distributed = any(s.inertia > 0.0 for s in model.shafts)
    cut = None
    if distributed:
        f_top = fmax if fmax is not None else 1.0 / (tr.MIN_POINTS_PER_PERIOD
                                                     * float(np.max(np.diff(spec.time_s))))
        cut = MODAL_CUTOFF * f_top
        _check_pole_count(model, rpm, rotor, blades, BOUND_FACTOR * cut)
    listing = modes(model, rpm=rpm, rotor=rotor, blades=blades, steps=steps,
                    fmax=None if cut is None else BOUND_FACTOR * cut)
    freqs = np.abs(np.asarray(listing.s).imag) / (2 * np.pi)
    top = tr.check_resolution(spec.time_s, freqs, fmax) if cut is None else \
        tr.check_resolution(spec.time_s, freqs, f_top)
    poles, has_zero = poles_of(listing)
    if len(poles) > MAX_POLES:
        raise RotortrainError(f"TMM transient: {len(poles)} poles are above the limit of "
                              f"{MAX_POLES}: use --solver fem")
    radii = _radii(poles, has_zero)
    R = residues(H, poles, radii)                              # [K, m, l]
    coefficients = tr.steady_coefficients(H, poles, has_zero, f"model {model.name!r}")
    a2, a1 = np.real(coefficients[1]), np.real(coefficients[2])
    L = len(spec.loads)
    truncation = {}
    D = np.zeros((len(spec.ids), L))
    if distributed:
        poles, R, D, truncation = _truncate(spec, poles, R, coefficients[3], cut)
        check = _check_sum(H, truncation.pop("_all_poles"), truncation.pop("_all_R"),
                           coefficients, truncation.pop("_far"), truncation.pop("_far_E"),
                           2 * np.pi * BOUND_FACTOR * cut)
    else:
        check = _check_sum(H, poles, R, coefficients)

    def propagator(h):
        e = np.exp(poles * h)
        p1, p2 = _phi(poles * h)
        g0, g1 = (h * p1)[:, None], (h * p2)[:, None]

        def step(x, ua, ub):
            z, w1, w2 = x
            du = ub - ua
            z = e[:, None] * z + g0 * ua[None, :] + g1 * du[None, :]
            w2 = w2 + h * w1 + h * h / 2.0 * ua + h * h / 6.0 * du
            w1 = w1 + h * ua + h / 2.0 * du
            return z, w1, w2
        return step

    def observe(x, u):
        z, w1, w2 = x
        return np.real(np.einsum("kml,kl->m", R, z)) + a1 @ w1 + a2 @ w2 + D @ u

    x0 = (np.zeros((len(poles), L), dtype=complex), np.zeros(L), np.zeros(L))
    moved, sizes = tr.march(spec.time_s, spec.hist, propagator, observe, x0)
    diagnostics = {"method": "modal superposition, residues of tmm.transfer by contour "
                             "integrals (first-order hold, exact)",
                   "poles": int(len(poles)), "rigid_body": has_zero, "step_sizes": sizes,
                   "highest_mode_hz": top, "residue_check": check, **truncation}
    return tr.finish(spec, model, "tmm", rpm, moved, coefficients, diagnostics)


def _check_pole_count(model, rpm, rotor, blades, f_hz):
    """Refuse, before any root is searched, a listing to f_hz (Hz) of more than MAX_POLES
    poles (each elastic mode two): the tree's Sturm / Wittrick-Williams count at f_hz (rigid
    blades; with flexible blades the listing's own length is checked after it)."""
    if blades != "rigid":
        return
    from . import _response_kernels
    from ._compile import compile_model

    cm = compile_model(model, rpm, rotor, distributed=True)
    out = np.zeros(1, np.int64)
    _response_kernels.counts(cm.ints, cm.flts, np.array([(2 * np.pi * f_hz) ** 2]), out)
    if 2 * int(out[0]) > MAX_POLES:
        raise RotortrainError(
            f"TMM transient: about {2 * int(out[0])} poles to {f_hz:g} Hz ({BOUND_FACTOR:g} x "
            f"the cut-off {MODAL_CUTOFF:g} x f_top, f_top = --fmax or 1/(4 h)) are above the "
            f"limit of {MAX_POLES}: give a smaller --fmax (Hz), or use --solver fem")


def total_variation(h, t_end):
    """The total variation (N m) of the history h over [0, t_end] from rest: the jump to its
    value at 0, every jump at a knot and every ramp between knots up to t_end."""
    knots = [0.0] + [float(k) for k in h.t if 0.0 < k <= t_end] + [float(t_end)]
    tv, prev = abs(h(0.0, +1)), h(0.0, +1)
    for a, b in zip(knots[:-1], knots[1:]):
        tv += abs(h(b, -1) - prev) + abs(h(b, +1) - h(b, -1))
        prev = h(b, +1)
    return tv


def _truncate(spec, poles, R, a0, cut):
    """Shafts with inertia: (kept poles, their R, the quasi-static remainder D [m, l] real,
    diagnostics with the error bound per measured id). Internal keys (_all_poles, _all_R,
    _far, _far_E) for ``_check_sum``."""
    f = np.abs(poles) / (2.0 * np.pi)
    kept, band = f <= cut, f > cut
    static = -R / poles[:, None, None]                         # each pole term at s = 0
    D = np.real(a0 - np.sum(static[kept], axis=0))
    far = a0 - np.sum(static, axis=0)                          # beyond BOUND_FACTOR x cut
    E = np.sum(np.abs(static[band]), axis=0) + np.abs(far)     # [m, l]
    tv = np.array([total_variation(h, spec.time_s[-1]) for h in spec.hist])
    bound = E @ tv
    diag = {"modal_cutoff_hz": float(cut), "poles_superposed": int(np.count_nonzero(kept)),
            "bound_poles_hz": float(BOUND_FACTOR * cut),
            "residual": "quasi-static remainder of the poles above the cut-off (the exact "
                        "static response less the kept poles' static part), fed through",
            "error_bound": {m: float(b) for m, b in zip(spec.ids, bound)},
            "error_bound_method": "total variation of each history x sum over the omitted "
                                  "poles of |R_p / p| (those to bound_poles_hz by their "
                                  "residues, the far tail by its static remainder)",
            "_all_poles": poles, "_all_R": R, "_far": far, "_far_E": np.abs(far)}
    return poles[kept], R[kept], D, diag


def _check_sum(H, poles, R, coefficients, far=None, far_E=None, omega_far=None):
    """The largest relative difference between the pole sum and H at test points between
    and beyond the poles; RotortrainError above CHECK_TOL. Shafts with inertia (``far``, the
    static remainder [m, l] beyond omega_far rad/s): test points below omega_far / 10, the
    far poles' dynamic part (at most far_E |s|^2 / (omega_far^2 - |s|^2)) allowed on top."""
    top = max(float(np.max(np.abs(poles), initial=0.0)), 1.0)
    if far is not None:
        top = 0.1 * omega_far / 2.9
    w = np.array([0.37, 1.3, 2.9]) * top
    im = np.sort(np.abs(poles.imag))
    im = im[im < 2.9 * top]
    mids = (im[1:] + im[:-1]) / 2.0 if im.size > 1 else np.zeros(0)
    s = np.concatenate([0.05 * top + 1j * w, 0.05 * top + 1j * mids[mids > 0]])
    Hs = H(s)
    _, a2, a1, _ = coefficients
    approx = (np.einsum("kml,sk->sml", R, 1.0 / (s[:, None] - poles[None, :]))
              + a1[None] / s[:, None, None] + a2[None] / (s[:, None, None] ** 2))
    scale = np.maximum(np.max(np.abs(Hs), axis=0, keepdims=True), 1e-300)
    excess = np.abs(approx - Hs)
    if far is not None:
        q = np.abs(s) ** 2 / (omega_far ** 2 - np.abs(s) ** 2)
        excess = np.abs(approx + far[None] - Hs)
        allowed = far_E[None] * q[:, None, None]
        if float(np.max(np.maximum(excess - allowed, 0.0) / scale)) <= CHECK_TOL:
            return float(np.max(excess / scale))        # the raw difference, far part in
    err = float(np.max(excess / scale))
    if not err <= CHECK_TOL:
        raise RotortrainError(f"TMM transient: the modal sum differs from tmm.transfer by "
                              f"{err:.1e} relative at the test points (above {CHECK_TOL:g}: a "
                              "pole lost or a defective repeated pole); use --solver fem")
    return err
