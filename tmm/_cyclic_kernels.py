"""'mbc' cyclic pairs of the lumped TMM kernels: gyroscopic, decoupled from the hub (eq. 46).

The pair determinant (N/2)^2 (a^2 + b^2) from the mbc matrices, its roots (the clamped
blade's shifted by -+ i k Omega0), their winding certificate and the pair's partials for the
sensitivities.
"""
from __future__ import annotations

import cmath
import math

import numpy as np
from rotortrain.common.numba_cache import njit


kernel = njit(cache=True, error_model="numpy")   # x/0 gives inf/nan, guarded where it matters
inner = njit(cache=True, error_model="numpy", no_cpython_wrapper=True,
             no_cfunc_wrapper=True)   # called from kernels only: no Python wrapper


@inner
def _pair_det(row, s):
    """det of the cyclic pair's dynamic stiffness over (xi_kc, xi_ks), from the mbc matrices
    (eq. 46): (N/2)^2 (a^2 + b^2), a = J s^2 + c s + k~ - J w^2, b = w (2 J s + c), w = k W."""
    jx, c, kt, w, half = row[0], row[1], row[2], row[3], row[4]
    a = jx * s * s + c * s + kt - jx * w * w
    b = w * (2.0 * jx * s + c)
    return half * half * (a * a + b * b)


@inner
def _pair_winding(row, center, radius, points):
    """Zeros of the pair determinant inside |s - center| = radius (argument principle)."""
    total = 0.0
    z0 = _pair_det(row, center + radius)
    prev = math.atan2(z0.imag, z0.real)
    for p in range(1, points + 1):
        t = 2.0 * math.pi * p / points
        z = _pair_det(row, center + radius * complex(math.cos(t), math.sin(t)))
        ph = math.atan2(z.imag, z.real)
        total += (ph - prev + math.pi) % (2.0 * math.pi) - math.pi
        prev = ph
    return int(round(total / (2.0 * math.pi)))


@kernel   # (called from Python by tmm.distributed)
def blade_roots(jx, c, kt):
    """The two roots (1/s) of the clamped blade J s^2 + c s + k~ = 0 (no cancellation)."""
    disc = complex(c * c - 4.0 * jx * kt, 0.0)
    sq = cmath.sqrt(disc)
    if c == 0.0:
        return sq / (2.0 * jx), -sq / (2.0 * jx)
    q = -0.5 * (c + sq)              # c > 0: same sign as -c, no cancellation
    return q / jx, kt / q


@kernel
def cyclic_modes(cyc):
    """Roots, shapes and certificate of every gyroscopic cyclic pair (rows of ``cyc``).

    The pair's determinant factors as (N/2)^2 d(s + i w) d(s - i w) with d the clamped
    blade: its roots are the rotating-frame (blade) roots shifted by -+ i k W, with shapes
    (xi_kc, xi_ks) = (1, i) and (1, -i). Only those with Im s >= 0 are kept (the others are
    their conjugates). Certificate: winding of the pair determinant, evaluated from the
    mbc matrices, around every kept root and its conjugate, and on a circle holding all
    four (degree 4). Also returns the number of negative eigenvalues of the Hermitian
    D(i w) at w -> 0+, which the symmetric (Sturm) count would take for roots below 0+:
    2 for a soft in-plane rotor (rotating lag frequency below k W), where that count fails.
    Returns (s[k], row[k], shape_sin[k] (xi_ks / xi_kc), winding[k], radius[k],
    residual[k], stats) with stats[j] = [total winding, negative at 0+] per pair.
    """
    ncyc = cyc.shape[0]
    s_out = np.zeros(2 * ncyc + 4 * ncyc, np.complex128)
    r_out = np.zeros(s_out.shape[0], np.int64)
    x_out = np.zeros(s_out.shape[0], np.complex128)
    w_out = np.zeros(s_out.shape[0], np.int64)
    rad_out = np.zeros(s_out.shape[0])
    res_out = np.zeros(s_out.shape[0])
    stats = np.zeros((ncyc, 2), np.int64)
    k = 0
    for j in range(ncyc):
        row = cyc[j]
        jx, c, kt, w, half = row[0], row[1], row[2], row[3], row[4]
        r1, r2 = blade_roots(jx, c, kt)
        cand = np.zeros(4, np.complex128)
        sgn = np.zeros(4)
        cand[0], cand[1] = r1 - 1j * w, r2 - 1j * w
        cand[2], cand[3] = r1 + 1j * w, r2 + 1j * w
        sgn[0], sgn[1], sgn[2], sgn[3] = 1.0, 1.0, -1.0, -1.0
        big = 0.0
        for q in range(4):
            big = max(big, abs(cand[q]))
        stats[j, 0] = _pair_winding(row, 0j, 2.0 * big + 1e-300, np.int64(256))
        a0 = kt - jx * w * w                 # D(i 0+) = (N/2) [[a0, i w c], [-i w c, a0]]
        lo = a0 - abs(w * c)
        hi = a0 + abs(w * c)
        stats[j, 1] = (1 if lo < 0.0 else 0) + (1 if hi < 0.0 else 0)
        for q in range(4):
            z = cand[q]
            if z.imag < 0.0:
                continue
            near = 1e300
            for u in range(4):
                if u != q:
                    near = min(near, abs(z - cand[u]))
            rad = min(0.25 * near, 1e-3 * abs(z)) if near > 0.0 else 1e-3 * abs(z)
            s_out[k], r_out[k], x_out[k] = z, j, complex(0.0, sgn[q])
            w_out[k] = _pair_winding(row, z, rad, np.int64(64))
            rad_out[k] = rad
            # residual of D_pair(z) (1, x) over the magnitudes of the terms
            a = jx * z * z + c * z + kt - jx * w * w
            b = w * (2.0 * jx * z + c)
            xs = x_out[k]
            e1, e2 = a + b * xs, -b + a * xs
            scale = abs(jx) * abs(z) ** 2 + abs(c) * abs(z) + abs(kt) + abs(jx) * w * w \
                + abs(w) * (2.0 * abs(jx) * abs(z) + abs(c))
            res_out[k] = max(abs(e1), abs(e2)) / scale if scale > 0.0 else 0.0
            k += 1
    return (s_out[:k], r_out[:k], x_out[:k], w_out[:k], rad_out[:k], res_out[:k], stats)


@inner
def pair_partials(row, drow, s):
    """(dF/ds, dF/dp) of the cyclic pair determinant (N/2)^2 (a^2 + b^2), forward mode."""
    jx, c, kt, w, half = row[0], row[1], row[2], row[3], row[4]
    djx, dc, dkt, dw = drow[0], drow[1], drow[2], drow[3]
    a = jx * s * s + c * s + kt - jx * w * w
    b = w * (2.0 * jx * s + c)
    a_s = 2.0 * jx * s + c
    b_s = 2.0 * jx * w
    a_p = djx * s * s + dc * s + dkt - djx * w * w - 2.0 * jx * w * dw
    b_p = dw * (2.0 * jx * s + c) + w * (2.0 * djx * s + dc)
    h2 = half * half
    return 2.0 * h2 * (a * a_s + b * b_s), 2.0 * h2 * (a * a_p + b * b_p)
