"""The seed's studies (sections 4-6) as data: fan plots, damped frequencies, mode shapes,
shaft torques and the one-damper-inoperative case. Plotting is in rotortrain.figures."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import rotortrain
from rotortrain import backends
from rotortrain.common import replace_element, with_parameters
from rotortrain.sweep import check_points, sweep
from rotortrain.symmetry import classify

TOLERANCE_NEAR = 0.05     # 'nearly' symmetric: 1 - |symmetry index| below this

DAMPERS = (1.0, 1000.0, 4000.0)        # N m s/rad, seed Figs. 34 and 48
MAST_STIFFNESSES = (1e3, 1e4, 1e5, 1e6, 1e7)   # N m/rad, fan plots (seed Figs. 15-16)


FLEXIBLE_ELEMENTS = 16     # report meshes for flexible blades (about 1e-6 below 60 Hz)


def _flexible(solver, blades):
    """The sweep options for ``blades``: flexible blades on a meshed back-end (FEM) get the
    report mesh FLEXIBLE_ELEMENTS; the TMM integrates with its own default steps."""
    if blades == "rigid":
        return {}
    options = {"blades": blades}
    if "elements" in backends.get(solver).options["modes"]:
        options["elements"] = FLEXIBLE_ELEMENTS
    return options


def fan(root, rpm_values, stiffnesses=MAST_STIFFNESSES, solver=backends.DEFAULT,
        blades="rigid"):
    """Coupling frequencies of leadlag_validation vs rotor speed for a family of mast
    stiffnesses. Rigid blades: root 'hinged' has k_xi = 0 (a free lag hinge), 'hingeless' the
    model's equivalent root spring. Flexible blades: 'hinged' = pinned with a free hinge,
    'hingeless' = clamped. Returns {stiffness: SweepResult} (first 3 modes)."""
    base = rotortrain.load("leadlag_validation")
    if root == "hinged":
        base = replace_element(with_parameters(base, {"r1.k_xi": 0.0}), "r1", root="hinged")
    check_points(len(stiffnesses) * np.size(rpm_values), "a fan study (stiffnesses x speeds)")
    options = _flexible(solver, blades)
    out = {}
    for k in stiffnesses:
        model = with_parameters(base, {"mast.stiffness": k})
        out[k] = sweep(model, rpm_values, solver=solver, count=3, **options)
    return out


def damped_frequencies(model_name, rpm_values, dampers=DAMPERS, solver=backends.DEFAULT,
                       blades="rigid", count=None):
    """{c: SweepResult} with every lag damper set to c (N m s/rad). Flexible blades are made
    hinged (pinned with the model's root spring) so that the root damper acts."""
    check_points(len(dampers) * np.size(rpm_values), "a damper study (dampers x speeds)")
    base = rotortrain.load(model_name)
    options = _flexible(solver, blades)
    if blades == "flexible":
        for r in base.rotors:
            base = replace_element(base, r.id, root="hinged")
    out = {}
    for c in dampers:
        model = with_parameters(base, {f"{r.id}.c_xi": c for r in base.rotors})
        out[c] = sweep(model, rpm_values, solver=solver, count=count, **options)
    return out


def chains(model):
    """Shaft ids of chain 1 and chain 2 (seed 5.1.4 / 5.2.1): shafts whose id ends in 1 or 2,
    the single shared ones in both (configuration 1's engine and engine gearbox shafts)."""
    one = [s.id for s in model.shafts if not s.id.endswith("2")]
    two = [s.id for s in model.shafts if not s.id.endswith("1")]
    return {"chain 1": one, "chain 2": two}


@dataclass
class ModeTable:
    """Modal torque (N m per unit mode, L-inf shapes) per shaft for the listed modes."""

    model: str
    rpm: float
    modes: list            # rotortrain.common.Mode
    kinds: list            # 'symmetric' / 'asymmetric' / 'none' / None
    shafts: list[str]

    def torque(self) -> np.ndarray:
        return np.array([[abs(complex(m.shaft_torque[s])) for s in self.shafts]
                         for m in self.modes])

    def rms(self, kind=None) -> np.ndarray:
        """RMS over the listed modes (of one symmetry kind, if given) of |modal torque|."""
        rows = [i for i, k in enumerate(self.kinds) if kind is None or k == kind]
        t = self.torque()[rows]
        return np.sqrt(np.mean(t ** 2, axis=0)) if len(rows) else np.zeros(len(self.shafts))


def mode_table(model, rpm, count=8, solver=backends.DEFAULT, **options) -> ModeTable:
    """The first ``count`` elastic modes at ``rpm`` (rev/min); options go to the back-end's
    modes."""
    res = backends.get(solver).modes(model, rpm=rpm, **options)
    elastic = np.flatnonzero(~res.rigid_body)[:count]
    return ModeTable(model=model.name, rpm=rpm, modes=[res[i] for i in elastic],
                     kinds=[classify(model, dict(zip(res.coordinates, res.shapes[i])))
                            for i in elastic],
                     shafts=[s.id for s in model.shafts])


def relative_twist(model, mode) -> dict:
    """psi_second - psi_first per shaft (rad per unit mode): the seed's 'relative torsional
    deformation of each drivetrain element'."""
    return {s.id: complex(mode.shape[s.between[1]]) - complex(mode.shape[s.between[0]])
            for s in model.shafts}


def drive_train_modes(model, rpm, count=8, tolerance=TOLERANCE_NEAR, solver=backends.DEFAULT,
                      **options):
    """The first ``count`` elastic modes in which the drive train moves (modes with the hubs at
    rest, e.g. the identical-blade modes of the 'blades' representation, are left out)."""
    res = backends.get(solver).modes(model, rpm=rpm, **options)
    disks = [j for j, c in enumerate(res.coordinates) if c in set(model.disk_ids)]
    mags = np.abs(res.shapes)
    peak = mags.max(axis=1) if mags.size else np.zeros(len(res))
    moving = mags[:, disks].max(axis=1) > 1e-6 * peak if disks else np.zeros(len(res), bool)
    out = np.flatnonzero(~res.rigid_body & moving)[:count]
    names = [res.coordinates[j] for j in disks]
    return ModeTable(model=model.name, rpm=rpm, modes=[res[i] for i in out],
                     kinds=[classify(model, dict(zip(names, res.shapes[i, disks])), tolerance)
                            for i in out],
                     shafts=[s.id for s in model.shafts])


def one_damper_inoperative(model_name, rpm=565.0, c=1000.0, count=8):
    """Seed 6.1: every blade damper c, then blade 3 of rotor r1 at zero ('blades'
    representation). Returns (uniform, faulty) ModeTables of the drive-train modes."""
    base = rotortrain.load(model_name)
    uniform = with_parameters(base, {f"{r.id}.c_xi": c for r in base.rotors})
    r1 = uniform.rotors[0]
    faulty = replace_element(uniform, r1.id, lag_damper=(c,) * (r1.blades - 1) + (0.0,))
    return (drive_train_modes(uniform, rpm, count, rotor="blades"),
            drive_train_modes(faulty, rpm, count, rotor="blades"))


def interconnect_change(uniform: ModeTable, faulty: ModeTable, shafts=("KCG1", "KCG2")):
    """Per mode (matched by MAC on the disks): symmetry kind (uniform case), interconnect torque
    |T| uniform and faulty (N m per unit mode) and the largest relative change."""
    import scipy.optimize

    from rotortrain.sweep import mac

    disks = [k for k in uniform.modes[0].shape if "." not in k] if uniform.modes else []
    xu = np.array([[complex(m.shape[d]) for d in disks] for m in uniform.modes]).T
    xf = np.array([[complex(m.shape[d]) for d in disks] for m in faulty.modes]).T
    r, c = scipy.optimize.linear_sum_assignment(-mac(xu, xf))
    partner = dict(zip(r, c))
    rows = []
    for i, (mu, kind) in enumerate(zip(uniform.modes, uniform.kinds)):
        if i not in partner:
            continue
        mf = faulty.modes[partner[i]]
        tu = [abs(complex(mu.shaft_torque[s])) for s in shafts]
        tf = [abs(complex(mf.shaft_torque[s])) for s in shafts]
        change = max(abs(b - a) / a if a > 0 else 0.0 for a, b in zip(tu, tf))
        rows.append({"frequency_hz": mu.frequency_hz, "kind": kind, "uniform": tu,
                     "faulty": tf, "relative_change": change,
                     "mac": float(mac(xu[:, [i]], xf[:, [partner[i]]])[0, 0])})
    return rows


def element_chains(model) -> dict:
    """{chain name: element ids} for the per-chain charts (seed Figs. 12-13, 32-33, 46-47).

    A model with [symmetry] pairs: chain 1 holds the first member of every pair, chain 2 the
    second, and the centreline elements (and shafts between them) are in both. Otherwise the
    branches of the tree at its busiest kinematic group (the one with most shafts): one chain
    per shaft leaving it, the group's own disks and gears in every chain. A chain holds disks,
    shafts, gears and rotors.
    """
    from rotortrain.common import kinematic_groups

    if model.symmetry:
        first = {a for a, _ in model.symmetry}
        second = {b for _, b in model.symmetry}
        sides = {"chain 1": set(first), "chain 2": set(second)}
        for name, side in sides.items():
            other = second if name == "chain 1" else first
            for s in model.shafts:
                if not (set(s.between) & other):
                    side.add(s.id)
            for g in model.gears:
                if not (set(g.between) & other):
                    side.add(g.id)
            side.update(d.id for d in model.disks if d.id not in first | second)
            side.update(r.id for r in model.rotors if r.hub in side and r.id not in other)
        return sides
    groups = kinematic_groups(model)
    group_of = {d: i for i, g in enumerate(groups) for d in g.factor}
    degree = [sum(1 for s in model.shafts if any(group_of[d] == i for d in s.between))
              for i in range(len(groups))]
    hub = max(range(len(groups)), key=lambda i: degree[i])
    core = set(groups[hub].factor) | {g.id for g in model.gears
                                      if group_of[g.between[0]] == hub}
    chains = {}
    for s in model.shafts:
        if not any(group_of[d] == hub for d in s.between):
            continue
        start = next(d for d in s.between if group_of[d] != hub) \
            if any(group_of[d] != hub for d in s.between) else None
        members, todo = {s.id}, [start] if start else []
        seen = set(core)
        while todo:
            d = todo.pop()
            if d in seen:
                continue
            seen.add(d)
            members.add(d)
            for e in list(model.shafts) + list(model.gears):
                if d in e.between and e.id != s.id:
                    members.add(e.id)
                    todo += [x for x in e.between if x not in seen]
        members |= core
        members |= {r.id for r in model.rotors if r.hub in members}
        chains[f"chain {len(chains) + 1} (via {s.id})"] = members
    return chains or {"all": {d.id for d in model.disks} | {s.id for s in model.shafts}
                      | {g.id for g in model.gears} | {r.id for r in model.rotors}}
