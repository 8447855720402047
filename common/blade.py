"""Rigid-blade inertia properties (seed eq. 31-34) and rotor coordinate names."""
from __future__ import annotations

import math

from .elements import RigidBlade, Rotor
from .errors import RotortrainError

REPRESENTATIONS = ("collective", "mbc", "blades")
BLADE_MODELS = ("rigid", "flexible")


def rigid_blade(rotor: Rotor) -> RigidBlade:
    """J_xixi, J_xipsi, J_psipsi (kg m^2) and S_xi (kg m) of one blade.

    A ``[rotor.rigid_blade]`` given in the model is used as is (an equivalent blade).
    Otherwise the segments are integrated exactly (piecewise-constant m) with r = x - e_r,
    e_r = root_radius: J_xixi = int m r^2, J_xipsi = int m r (e_r + r),
    J_psipsi = int m (e_r + r)^2, S_xi = int m r (eq. 31-34).
    """
    if rotor.rigid_blade is not None:
        return rotor.rigid_blade
    e = rotor.root_radius
    moment = [0.0, 0.0, 0.0]  # int m r^p dr, p = 0, 1, 2
    for seg in rotor.segments:
        r0, r1 = seg.span[0] - e, seg.span[1] - e
        for p in range(3):
            moment[p] += seg.mass * (r1 ** (p + 1) - r0 ** (p + 1)) / (p + 1)
    i0, i1, i2 = moment
    return RigidBlade(J_xixi=i2, J_xipsi=i2 + e * i1, J_psipsi=i2 + 2 * e * i1 + e * e * i0,
                      S_xi=i1)


def rpm_to_rad_s(rpm: float) -> float:
    """Rotor speed rev/min -> rad/s: the one conversion of a speed (rpm is the unit of the
    CLI and the public API; every solve converts it here, once)."""
    return rpm * 2.0 * math.pi / 60.0


def rad_s_to_rpm(omega: float) -> float:
    """Rotor speed rad/s -> rev/min (the inverse of ``rpm_to_rad_s``)."""
    return omega * 30.0 / math.pi


def harmonic_hz(rpm, n=1):
    """Frequency (Hz) of the n/rev excitation at ``rpm`` rev/min: n rpm / 60 (a Campbell
    diagram's n/rev line; works on arrays)."""
    return n * rpm / 60.0


def choose_representation(model, requested=None) -> str:
    """The rotor representation for an analysis; None picks the default.

    Default: 'collective' when every rotor is isotropic (same damper on every blade),
    'blades' otherwise. 'collective' and 'mbc' are refused for a non-isotropic rotor (its
    multiblade equations are periodic, not constant) and 'mbc' for a one-bladed rotor.
    """
    if requested is None or requested == "auto":
        return "collective" if all(r.isotropic for r in model.rotors) else "blades"
    if requested not in REPRESENTATIONS:
        raise RotortrainError(f"rotor representation must be one of "
                              f"{', '.join(REPRESENTATIONS)} (got {requested!r})")
    for r in model.rotors:
        if requested in ("collective", "mbc") and not r.isotropic:
            raise RotortrainError(
                f"rotor '{r.id}' is not isotropic (lag_damper = {list(r.lag_damper)}): the "
                f"'{requested}' representation needs identical blades; use 'blades'")
        if requested == "mbc" and r.blades < 2:
            raise RotortrainError(f"rotor '{r.id}' has one blade: 'mbc' needs at least 2")
    return requested


def rotor_coordinate_names(rotor: Rotor, representation: str) -> list[str]:
    """Keys of the blade coordinates in mode shapes (rad).

    collective: ROTOR.xi0; mbc: ROTOR.xi0, .xi1c, .xi1s, ..., and .xi{N/2} (the differential
    coordinate of eq. 42) when N is even; blades: ROTOR.blade1 ... ROTOR.bladeN.
    """
    n = rotor.blades
    if representation == "collective":
        return [f"{rotor.id}.xi0"]
    if representation == "blades":
        return [f"{rotor.id}.blade{i}" for i in range(1, n + 1)]
    names = [f"{rotor.id}.xi0"]
    for k in range(1, (n - 1) // 2 + 1):
        names += [f"{rotor.id}.xi{k}c", f"{rotor.id}.xi{k}s"]
    if n % 2 == 0:
        names.append(f"{rotor.id}.xi{n // 2}")
    return names


def check_blade_model(model, blades, representation) -> str:
    """'rigid' (default) or 'flexible'; flexible blades need section data and the
    'collective' or 'blades' representation (mbc of flexible blades is not built)."""
    blades = blades or "rigid"
    if blades not in BLADE_MODELS:
        raise RotortrainError(f"blades must be one of {', '.join(BLADE_MODELS)} (got {blades!r})")
    if blades == "flexible":
        for r in model.rotors:
            if not r.segments:
                raise RotortrainError(f"rotor '{r.id}': flexible blades need [[rotor.segment]] "
                                      "section data (this rotor has only [rotor.rigid_blade])")
        if representation == "mbc":
            raise RotortrainError("flexible blades are analysed in the 'collective' or 'blades' "
                                  "representation, not 'mbc'")
    return blades


def flexible_station_names(rotor, representation) -> list[str]:
    """Shape keys of a flexible rotor: lag deflection V (m) at the end of each segment
    (the last is the tip): ROTOR.V1 ... (collective) or ROTOR.blade1.V1 ... (blades)."""
    n = len(rotor.segments)
    if representation == "collective":
        return [f"{rotor.id}.V{j}" for j in range(1, n + 1)]
    return [f"{rotor.id}.blade{i}.V{j}" for i in range(1, rotor.blades + 1)
            for j in range(1, n + 1)]


def flexible_mechanisms(model, omega, representation) -> int:
    """Exact zero-stiffness lag modes of flexible blades (the hub at rest relative to them):
    a hinged root with no root spring has one per blade coordinate (1 in 'collective', N_b
    in 'blades') at rest, and at any speed when the hinge is on the axis (root_radius 0:
    centrifugal stiffening and spin softening cancel for the rigid lag rotation)."""
    count = 0
    for r in model.rotors:
        if r.root == "hinged" and r.lag_spring == 0.0 and (omega == 0.0 or r.root_radius == 0.0):
            count += 1 if representation == "collective" else r.blades
    return count
