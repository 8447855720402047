"""Rigid lead-lag rotor matrices on its hub (seed eq. 35-48).

Local coordinates: index 0 is the hub angle psi (rad), then the rotor's blade coordinates
(rad) in the chosen representation. Centrifugal stiffening e_r Omega0^2 S_xi adds to the
root spring k_xi (eq. 35 and 41; eq. 36 and 39 print the sign wrongly).
"""
from __future__ import annotations

import numpy as np

from rotortrain.common.blade import rigid_blade


def blade_frame_matrices(rotor, omega):
    """M, C, K over (psi, xi_1 .. xi_N) in the rotating frame (eq. 41 with eq. 40)."""
    b = rigid_blade(rotor)
    n = rotor.blades
    k_tilde = rotor.root_radius * omega ** 2 * b.S_xi + rotor.lag_spring
    M = np.zeros((n + 1, n + 1))
    C = np.zeros((n + 1, n + 1))
    K = np.zeros((n + 1, n + 1))
    M[0, 0] = n * b.J_psipsi
    for i in range(1, n + 1):
        M[i, i] = b.J_xixi
        M[0, i] = M[i, 0] = -b.J_xipsi
        K[i, i] = k_tilde
        C[i, i] = rotor.lag_damper[i - 1]
    return M, C, K


def multiblade_transform(n_blades, omega, t=0.0):
    """H, dH/dt, d2H/dt2 of eq. 43 (hub first): xi_m = xi0 + sum_k (cos k psi_m xi_kc +
    sin k psi_m xi_ks) + (-1)^m xi_{N/2}, psi_m = Omega t + 2 pi (m - 1) / N."""
    n = n_blades
    psi = omega * t + 2.0 * np.pi * np.arange(n) / n
    cols, dcols, ddcols = [np.ones(n)], [np.zeros(n)], [np.zeros(n)]
    for k in range(1, (n - 1) // 2 + 1):
        c, s = np.cos(k * psi), np.sin(k * psi)
        cols += [c, s]
        dcols += [-k * omega * s, k * omega * c]
        ddcols += [-(k * omega) ** 2 * c, -(k * omega) ** 2 * s]
    if n % 2 == 0:
        cols.append((-1.0) ** np.arange(1, n + 1))
        dcols.append(np.zeros(n))
        ddcols.append(np.zeros(n))
    out = []
    for blade_cols in (cols, dcols, ddcols):
        H = np.zeros((n + 1, n + 1))
        H[0, 0] = 1.0 if blade_cols is cols else 0.0
        H[1:, 1:] = np.array(blade_cols).T
        out.append(H)
    return out


def rotor_matrices(rotor, representation, omega):
    """Local (M, C, K) of one rotor over (psi, blade coordinates); omega in rad/s.

    collective: eq. 47 (N x the single-blade eq. 35 block); blades: eq. 41;
    mbc: eq. 46, M_b = H^T M H, C_b = H^T (C H + 2 M H'), K_b = H^T (K H + C H' + M H'').
    """
    M, C, K = blade_frame_matrices(rotor, omega)
    if representation == "blades":
        return M, C, K
    if representation == "collective":
        n = rotor.blades
        Mc, Cc, Kc = (x[:2, :2].copy() for x in (M, C, K))     # (psi, xi_1)
        Mc[0, 1] *= n
        Mc[1, 0] *= n
        Mc[1, 1] *= n
        Cc[1, 1] *= n
        Kc[1, 1] *= n
        return Mc, Cc, Kc
    H, dH, ddH = multiblade_transform(rotor.blades, omega)
    return H.T @ M @ H, H.T @ (C @ H + 2 * M @ dH), H.T @ (K @ H + C @ dH + M @ ddH)
