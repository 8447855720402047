"""The element description shared by both back-ends (all quantities SI).

These are plain, immutable data: no matrices and no transfer matrices live here.
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Disk:
    """Rigid torsional inertia.

    inertia: kg m^2; damping: N m s/rad to ground; grounded: angle fixed at zero.
    """

    id: str
    inertia: float
    damping: float = 0.0
    grounded: bool = False


@dataclass(frozen=True)
class Shaft:
    """Torsional shaft (and optional damper) between two disks.

    stiffness: N m/rad (GJ/L); damping: N m s/rad; inertia: kg m^2, the shaft's total polar
    inertia, uniform along it (0: massless, a spring; > 0: the distributed shaft of the
    torsional wave equation, exact field transfer in the TMM, shaft elements in the FEM).
    """

    id: str
    between: tuple[str, str]
    stiffness: float
    damping: float = 0.0
    inertia: float = 0.0


@dataclass(frozen=True)
class Gear:
    """Gear mesh: ideal rigid (seed eq. 2-3): angle of ``between[1]`` = ratio x angle of
    ``between[0]``; or elastic when ``mesh_stiffness`` is given.

    teeth: (N_first, N_second) when given as teeth, so that ratio = N_first / N_second.
    mesh_stiffness: N m/rad, referred to the first member ``between[0]`` (None: rigid);
    mesh_damping: N m s/rad, same reference. An elastic mesh is a torsional spring with
    potential 1/2 K (theta_2 / ratio - theta_1)^2 (and dissipation 1/2 C (d/dt of the same
    twist)^2); the speed ratio through it is still ``ratio``.
    """

    id: str
    between: tuple[str, str]
    ratio: float
    teeth: tuple[int, int] | None = None
    mesh_stiffness: float | None = None
    mesh_damping: float = 0.0

    @property
    def elastic(self) -> bool:
        """True for an elastic mesh (a spring, no kinematic constraint)."""
        return self.mesh_stiffness is not None


@dataclass(frozen=True)
class BladeSegment:
    """Piecewise-constant blade section between two radii from the rotation axis.

    span: (m, m); mass: kg/m; lag_stiffness: EI, N m^2.
    """

    span: tuple[float, float]
    mass: float
    lag_stiffness: float


@dataclass(frozen=True)
class RigidBlade:
    """Equivalent rigid blade given directly (per blade): kg m^2 and kg m (seed eq. 31-34)."""

    J_xixi: float
    J_xipsi: float
    J_psipsi: float
    S_xi: float


@dataclass(frozen=True)
class Rotor:
    """Rotor carried by the hub disk.

    root_radius: m (lag hinge / blade root from the axis); lag_spring: N m/rad per blade;
    lag_damper: N m s/rad, one value per blade.
    """

    id: str
    hub: str
    blades: int
    root: str
    root_radius: float
    lag_spring: float
    lag_damper: tuple[float, ...]
    segments: tuple[BladeSegment, ...] = ()
    rigid_blade: RigidBlade | None = None

    @property
    def isotropic(self) -> bool:
        """True when every blade has the same lag damper."""
        return len(set(self.lag_damper)) <= 1


@dataclass(frozen=True)
class Model:
    """A rotor-drive-train model: disks, shafts, gears and rotors (a tree)."""

    name: str
    title: str
    disks: tuple[Disk, ...]
    shafts: tuple[Shaft, ...] = ()
    gears: tuple[Gear, ...] = ()
    rotors: tuple[Rotor, ...] = ()
    provenance: str = ""
    symmetry: tuple[tuple[str, str], ...] = ()   # mirror pairs of disk or rotor ids
    source: str | None = field(default=None, compare=False)

    def disk(self, disk_id: str) -> Disk:
        """The disk with this id (KeyError if none)."""
        for d in self.disks:
            if d.id == disk_id:
                return d
        raise KeyError(disk_id)

    @property
    def disk_ids(self) -> list[str]:
        return [d.id for d in self.disks]

    @property
    def damped(self) -> bool:
        """True when any disk, shaft, gear mesh or blade root carries a damper."""
        return (any(d.damping > 0 for d in self.disks) or any(s.damping > 0 for s in self.shafts)
                or any(g.mesh_damping > 0 for g in self.gears)
                or any(c > 0 for r in self.rotors for c in r.lag_damper))
