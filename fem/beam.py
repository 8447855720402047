"""Rotating Euler-Bernoulli lag beam (seed eq. 51-52) by Hermite cubic elements.

Lag deflection V(x) of one blade, x the radius from the rotation axis, root at e_r =
root_radius, tip at the last segment's end. Per element: bending stiffness EI (Hermite
cubics), consistent mass m, centrifugal geometric stiffness int P V'^2 with
P(x) = Omega^2 int_x^R m(x') x' dx' (integrated exactly: a quadratic per segment times the
shape-function slopes, 5-point Gauss), and the spin-softening term -m Omega^2 V.
Element boundaries fall on every segment boundary.
Root: 'hingeless' = clamped (V = V' = 0); 'hinged' = V = 0 with a rotational root spring
k_xi = lag_spring on V' (0: a free hinge).
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from rotortrain.common import RotortrainError
from rotortrain.common.limits import MAX_ELEMENTS, check_size

DEFAULT_ELEMENTS = 96      # per blade, by segment length (>= 1 each): <= 1e-6 on 5 lag modes
_GAUSS = np.polynomial.legendre.leggauss(5)


def element_mesh(rotor, elements=DEFAULT_ELEMENTS):
    """(x_start, x_end, m, EI) per element: each segment split in proportion to its length."""
    if not rotor.segments:
        raise RotortrainError(f"rotor '{rotor.id}': a flexible blade needs [[rotor.segment]] "
                              "section data (a [rotor.rigid_blade] alone is not enough)")
    elements = check_size("elements", elements, MAX_ELEMENTS, "--elements")
    total = rotor.segments[-1].span[1] - rotor.segments[0].span[0]
    mesh = []
    for seg in rotor.segments:
        a, b = seg.span
        count = max(1, int(round(elements * (b - a) / total)))
        xs = np.linspace(a, b, count + 1)
        mesh += [(xs[i], xs[i + 1], seg.mass, seg.lag_stiffness) for i in range(count)]
    return mesh


def _axial_force_integral(rotor, x):
    """int_x^R m(x') x' dx' (kg m): P(x) = Omega^2 times this."""
    total = 0.0
    for seg in rotor.segments:
        lo = max(seg.span[0], x)
        if seg.span[1] > lo:
            total += seg.mass * (seg.span[1] ** 2 - lo ** 2) / 2.0
    return total


def beam_matrices(rotor, omega, elements=DEFAULT_ELEMENTS, flap=False):
    """(M, K, x_nodes) over all nodal (V, V') of one blade, root unconstrained; omega rad/s.

    flap=True drops the spin-softening term -m Omega^2 V: the same beam bending out of plane
    (so that w_lag^2 = w_flap^2 - Omega^2 exactly, mesh for mesh)."""
    mesh = element_mesh(rotor, elements)
    n = 2 * (len(mesh) + 1)
    M = np.zeros((n, n))
    K = np.zeros((n, n))
    gx, gw = _GAUSS
    for e, (a, b, m, EI) in enumerate(mesh):
        L = b - a
        k_b = EI / L ** 3 * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                                      [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
        m_c = m * L / 420 * np.array([[156, 22 * L, 54, -13 * L], [22 * L, 4 * L * L, 13 * L, -3 * L * L],
                                      [54, 13 * L, 156, -22 * L], [-13 * L, -3 * L * L, -22 * L, 4 * L * L]])
        k_g = np.zeros((4, 4))
        for xi, wi in zip(gx, gw):
            t = (xi + 1.0) / 2.0
            slope = np.array([(-6 * t + 6 * t * t) / L, 1 - 4 * t + 3 * t * t,
                              (6 * t - 6 * t * t) / L, -2 * t + 3 * t * t])
            k_g += wi * L / 2 * _axial_force_integral(rotor, a + t * L) * np.outer(slope, slope)
        dofs = slice(2 * e, 2 * e + 4)
        M[dofs, dofs] += m_c
        K[dofs, dofs] += k_b + omega ** 2 * (k_g if flap else k_g - m_c)
    x_nodes = np.array([mesh[0][0]] + [el[1] for el in mesh])
    return M, K, x_nodes


def blade_lag_frequencies(rotor, omega, elements=DEFAULT_ELEMENTS, root=None, count=None,
                          flap=False):
    """Lag natural frequencies (rad/s) of one blade on a fixed hub, ascending.

    root: 'hingeless' (clamped) or 'hinged' (pinned with the root spring); default the rotor's.
    A mode driven below zero stiffness by spin softening (divergence) is returned as 0.
    """
    M, K, _ = beam_matrices(rotor, omega, elements, flap)
    root = root or rotor.root
    if root == "hingeless":
        keep = slice(2, None)
    else:
        K[1, 1] += rotor.lag_spring
        keep = slice(1, None)
    Kk, Mk = K[keep, keep], M[keep, keep]
    lam = scipy.linalg.eigh(Kk, Mk, eigvals_only=True)
    if lam[0] > 50 * np.finfo(float).eps * lam[-1]:
        # K definite beyond rounding: the flexibility pencil keeps the low modes accurate on
        # fine meshes (the stiffness pencil loses eps lam_max / lam on them)
        try:
            lam = np.sort(1.0 / scipy.linalg.eigh(Mk, Kk, eigvals_only=True))
        except np.linalg.LinAlgError:
            pass
    else:
        # a mechanism (a free hinge at rest): |lam| below the pencil's resolution is zero
        lam = np.where(np.abs(lam) <= 100 * np.finfo(float).eps * lam[-1], 0.0, lam)
    w = np.sqrt(np.clip(lam, 0.0, None))
    return w if count is None else w[:count]


def _coupling_vector(rotor, elements):
    """int m x N dx over the free nodal DOFs (kg m per unit DOF): the inertial coupling of the
    hub rotation x psi with the deflection V (eq. 50 in distributed form)."""
    mesh = element_mesh(rotor, elements)
    vec = np.zeros(2 * (len(mesh) + 1))
    gx, gw = _GAUSS
    for e, (a, b, m, _) in enumerate(mesh):
        L = b - a
        for xi, wi in zip(gx, gw):
            t = (xi + 1.0) / 2.0
            shape = np.array([1 - 3 * t * t + 2 * t ** 3, L * (t - 2 * t * t + t ** 3),
                              3 * t * t - 2 * t ** 3, L * (-t * t + t ** 3)])
            vec[2 * e:2 * e + 4] += wi * L / 2 * m * (a + t * L) * shape
    return vec


def _station_nodes(rotor, elements):
    """Node index of the end of each segment."""
    mesh = element_mesh(rotor, elements)
    ends = {seg.span[1] for seg in rotor.segments}
    return [k + 1 for k, el in enumerate(mesh) if any(abs(el[1] - x) < 1e-12 for x in ends)]


INTERNAL = "#"     # marks the beam DOFs no shape reports; ids are [A-Za-z0-9_-]+ (schema)


def is_internal(name: str) -> bool:
    """True for an internal beam DOF name (never a disk id or a reported coordinate)."""
    return INTERNAL in name
def flexible_coordinate_count(rotor, representation, elements=DEFAULT_ELEMENTS) -> int:
    """The beam coordinates :func:`flexible_rotor_matrices` gives ``rotor`` (its names),
    counted without building a matrix: per beam the nodal (V, V') less the root's
    constraints; one beam ('collective') or one per blade."""
    nb = 2 * (len(element_mesh(rotor, elements)) + 1) - (2 if rotor.root == "hingeless" else 1)
    return (1 if representation == "collective" else rotor.blades) * nb


def flexible_rotor_matrices(rotor, representation, omega, elements=DEFAULT_ELEMENTS):
    """Local (M, C, K, names) of a flexible rotor over (hub angle, beam DOFs ...).

    Per blade, absolute in-plane motion x psi + V(x): kinetic energy 1/2 int m (x psi' + V')^2
    couples psi to V through int m x N; the blade's own mass, bending, centrifugal and
    spin-softening matrices (beam_matrices) act on V only. 'collective': one blade weighted by
    N_b; 'blades': each blade its own beam, with its own lag damper (hinged roots).
    names: the station deflections (see common.blade.flexible_station_names) and internal
    DOFs, named ROTOR.#v3 / ROTOR.#s3 (``is_internal``: a '#', which no id may contain).
    """
    Mb, Kb, _ = beam_matrices(rotor, omega, elements)
    g = _coupling_vector(rotor, elements)
    j_axis = sum(seg.mass * (seg.span[1] ** 3 - seg.span[0] ** 3) / 3 for seg in rotor.segments)
    free = list(range(2, len(g))) if rotor.root == "hingeless" else list(range(1, len(g)))
    Mb, Kb, g = Mb[np.ix_(free, free)], Kb[np.ix_(free, free)].copy(), g[free]
    if rotor.root == "hinged":
        Kb[0, 0] += rotor.lag_spring          # free[0] is the root slope V'(e_r)
    stations = {2 * k: j for j, k in enumerate(_station_nodes(rotor, elements), start=1)}
    beams = 1 if representation == "collective" else rotor.blades
    weight = rotor.blades if representation == "collective" else 1
    nb = len(free)
    n = 1 + beams * nb
    M, C, K = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    M[0, 0] = rotor.blades * j_axis
    names = []
    for i in range(beams):
        dofs = slice(1 + i * nb, 1 + (i + 1) * nb)
        M[dofs, dofs] = weight * Mb
        K[dofs, dofs] = weight * Kb
        M[0, dofs] = M[dofs, 0] = weight * g
        if rotor.root == "hinged":
            C[1 + i * nb, 1 + i * nb] = weight * rotor.lag_damper[i]
        prefix = f"{rotor.id}." if representation == "collective" else f"{rotor.id}.blade{i + 1}."
        for dof in free:
            node, kind = divmod(dof, 2)
            if kind == 0 and dof in stations:
                names.append(f"{prefix}V{stations[dof]}")
            else:
                names.append(f"{prefix}{INTERNAL}{'v' if kind == 0 else 's'}{node}")
    return M, C, K, names
