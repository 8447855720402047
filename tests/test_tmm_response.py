"""TMM forced response (issue 15 item 1): ``tmm.transfer`` / ``tmm.response`` against closed
forms (two disks grounded and free, a geared pair, a shaft with inertia), a dense reference
assembled here from the model's elements (numpy solve of s^2 M + s C + K on the disks and the
physical blade coordinates, rigid gears by a null-space basis of their constraints), the
representations of a rotor against each other, and modal damping against the dense solve with
openTorsion's C_modal = M Phi diag(2 zeta omega) Phi^T M."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import eigh, null_space

from rotortrain import tmm
from rotortrain.common import RotortrainError, loads, with_parameters
from rotortrain.common.blade import rigid_blade, rpm_to_rad_s
from rotortrain.models import load_bundled

TREE = """
schema = 1
name = "tree"
[[disk]]
id = "g"
inertia = 1.0
grounded = true
[[disk]]
id = "a"
inertia = 2.0
damping = 0.3
[[disk]]
id = "b"
inertia = 0.7
[[disk]]
id = "c"
inertia = 1.1
[[disk]]
id = "d"
inertia = 0.4
[[disk]]
id = "e"
inertia = 0.9
damping = 0.05
[[disk]]
id = "f"
inertia = 0.25
[[disk]]
id = "h"
inertia = 1.6
[[shaft]]
id = "s0"
between = ["g", "a"]
stiffness = 5.0e3
damping = 2.0
[[shaft]]
id = "s1"
between = ["a", "b"]
stiffness = 8.0e3
damping = 1.0
[[shaft]]
id = "s2"
between = ["c", "b"]
stiffness = 3.0e3
[[shaft]]
id = "s3"
between = ["d", "e"]
stiffness = 2.0e3
damping = 0.4
[[shaft]]
id = "s4"
between = ["a", "h"]
stiffness = 6.0e3
[[gear]]
id = "gr"
between = ["b", "d"]
ratio = 2.5
[[gear]]
id = "mesh"
between = ["c", "f"]
ratio = 1.7
mesh_stiffness = 4.0e3
mesh_damping = 0.6
"""


def dense(model, excite, measure, s, rpm=0.0):
    """The measured quantities [len(s), measured] by a dense solve of (s^2 M + s C + K) x = F
    on every disk and every physical blade coordinate (seed eq. 35 / 41 blocks), rigid gears
    as constraints angle_2 = ratio angle_1 (null-space basis), disks at rest by constraint."""
    names = list(model.disk_ids)
    for r in model.rotors:
        names += [f"{r.id}.blade{k}" for k in range(1, r.blades + 1)]
    col = {n: i for i, n in enumerate(names)}
    n = len(names)
    M, C, K = (np.zeros((n, n)) for _ in range(3))
    for d in model.disks:
        M[col[d.id], col[d.id]] += d.inertia
        C[col[d.id], col[d.id]] += d.damping

    def spring(v, k, c):
        K[:, :] += k * np.outer(v, v)
        C[:, :] += c * np.outer(v, v)

    vec = {}
    for sh in model.shafts:
        v = np.zeros(n)
        v[col[sh.between[1]]], v[col[sh.between[0]]] = 1.0, -1.0
        vec[sh.id] = (v, sh.stiffness, sh.damping)
        spring(v, sh.stiffness, sh.damping)
    rows = [np.eye(n)[col[d.id]] for d in model.disks if d.grounded]
    for g in model.gears:
        v = np.zeros(n)
        a, b = col[g.between[0]], col[g.between[1]]
        if g.mesh_stiffness is None:
            v[b], v[a] = 1.0, -g.ratio
            rows.append(v)
        else:
            v[b], v[a] = 1.0 / g.ratio, -1.0
            vec[g.id] = (v, g.mesh_stiffness, g.mesh_damping)
            spring(v, g.mesh_stiffness, g.mesh_damping)
    omega = rpm_to_rad_s(rpm)
    for r in model.rotors:
        bl = rigid_blade(r)
        h = col[r.hub]
        M[h, h] += r.blades * bl.J_psipsi
        for k in range(1, r.blades + 1):
            i = col[f"{r.id}.blade{k}"]
            M[i, i] += bl.J_xixi
            M[h, i] -= bl.J_xipsi
            M[i, h] -= bl.J_xipsi
            K[i, i] += r.lag_spring + r.root_radius * omega ** 2 * bl.S_xi
            C[i, i] += r.lag_damper[k - 1]
    T = null_space(np.array(rows)) if rows else np.eye(n)
    F = np.zeros(n, complex)
    rotors = {r.id: r for r in model.rotors}
    for target, amp in excite.items():
        if target in model.disk_ids:
            F[col[target]] += amp
            continue
        rid, part = target.split(".")
        r = rotors[rid]
        which = range(1, r.blades + 1) if part == "lag" else [int(part[5:])]
        for k in which:                 # the tip couple: work on hub angle - lag angle
            F[col[r.hub]] += amp        # (xi lags: the section at r moves by x psi - r xi)
            F[col[f"{rid}.blade{k}"]] -= amp
    out = np.zeros((len(s), len(measure)), complex)
    for j, z in enumerate(s):
        D = z * z * M + z * C + K
        x = T @ np.linalg.solve(T.T @ D @ T, T.T @ F)
        for q, m in enumerate(measure):
            if m in col:
                out[j, q] = x[col[m]]
            else:
                v, k, c = vec[m]
                out[j, q] = (k + z * c) * (v @ x)
    return out


def rel(a, b):
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


def three_disks(name, shafts, ja=1.5, jb=0.4):
    """TOML: a disk g at rest, disks a (ja) and b (jb), and the shafts given as (id,
    between, stiffness, damping, inertia)."""
    text = f"""schema = 1
name = "{name}"
[[disk]]
id = "g"
inertia = 1.0
grounded = true
[[disk]]
id = "a"
inertia = {ja}
[[disk]]
id = "b"
inertia = {jb}
"""
    for sid, between, k, c, j in shafts:
        text += (f'[[shaft]]\nid = "{sid}"\nbetween = {list(between)!r}\nstiffness = {k}\n'
                 f"damping = {c}\ninertia = {j}\n").replace("'", '"')
    return loads(text)


S_GRID = np.array([0.5j, 3.0 + 40.0j, 55.0j, -2.0 + 90.0j, 200.0j, 1.0 + 0.0j])


def test_two_disk_grounded_closed_form():
    # disk J on a shaft (k, c) to ground: X = F / (k + s c + s^2 J), torque (k + s c) X
    model = loads("""schema = 1
name = "one"
[[disk]]
id = "g"
inertia = 1.0
grounded = true
[[disk]]
id = "a"
inertia = 2.0
[[shaft]]
id = "s"
between = ["g", "a"]
stiffness = 800.0
damping = 1.5
""")
    v = tmm.transfer(model, {"a": 3.0}, ["a", "s"], S_GRID)
    x = 3.0 / (800.0 + 1.5 * S_GRID + 2.0 * S_GRID ** 2)
    assert rel(v[:, 0], x) < 1e-14
    assert rel(v[:, 1], (800.0 + 1.5 * S_GRID) * x) < 1e-14


def test_two_disk_free_closed_form():
    # free pair: X1 / F1 = (k + s^2 J2) / (s^2 (J1 J2 s^2 + k (J1 + J2))), X2 / F1 = k / (...)
    model = loads("""schema = 1
name = "pair"
[[disk]]
id = "g"
inertia = 1.0
[[disk]]
id = "a"
inertia = 2.0
[[shaft]]
id = "s"
between = ["g", "a"]
stiffness = 500.0
""")
    s = S_GRID[:-1]
    v = tmm.transfer(model, "g", ["g", "a", "s"], s)
    den = s ** 2 * (1.0 * 2.0 * s ** 2 + 500.0 * 3.0)
    assert rel(v[:, 0], (500.0 + 2.0 * s ** 2) / den) < 1e-13
    assert rel(v[:, 1], 500.0 / den) < 1e-13
    assert rel(v[:, 2], 500.0 * (v[:, 1] - v[:, 0])) < 1e-13
    with pytest.raises(RotortrainError, match="free"):
        tmm.transfer(model, "g", "a", [0.0, 1j])


def test_geared_pair_closed_form():
    # J1 on k to ground, J2 geared (angle n x): X1 = (F1 + n F2) / (k + s^2 (J1 + n^2 J2))
    model = loads("""schema = 1
name = "geared"
[[disk]]
id = "g"
inertia = 1.0
grounded = true
[[disk]]
id = "a"
inertia = 2.0
[[disk]]
id = "b"
inertia = 0.3
[[shaft]]
id = "s"
between = ["g", "a"]
stiffness = 900.0
[[gear]]
id = "n"
between = ["a", "b"]
ratio = 3.0
""")
    v = tmm.transfer(model, {"a": 1.0, "b": 2.0}, ["a", "b", "s"], S_GRID)
    x1 = (1.0 + 3.0 * 2.0) / (900.0 + S_GRID ** 2 * (2.0 + 9.0 * 0.3))
    assert rel(v[:, 0], x1) < 1e-14 and rel(v[:, 1], 3.0 * x1) < 1e-14
    assert rel(v[:, 2], 900.0 * x1) < 1e-14


def test_lumped_tree_against_the_dense_solve():
    """Branches, a rigid gear, an elastic mesh, disk and shaft dampers, every measurable id."""
    model = loads(TREE)
    measure = ["a", "b", "c", "d", "e", "f", "h", "s0", "s1", "s2", "s3", "s4", "mesh"]
    for excite in ({"a": 1.0}, {"e": 2.0 - 1.0j, "f": 0.5}, {"h": 1.0, "d": -3.0}):
        v = tmm.transfer(model, excite, measure, S_GRID)
        assert rel(v, dense(model, excite, measure, S_GRID)) < 1e-11


@pytest.mark.parametrize("name", ["xv15_config2", "leadlag_validation"])
def test_rotor_models_against_the_dense_solve(name):
    """Rigid blades with lag dampers at 0 / 458 / 565 rpm, every representation: the dense
    physical-blade solve; ROTOR.lag and a single blade (the non-collective coordinates never
    reach a disk)."""
    base = load_bundled(name)
    model = with_parameters(base, {f"{r.id}.c_xi": 3.0e3 for r in base.rotors})
    r = model.rotors[0]
    disks = [d.id for d in model.disks if not d.grounded]
    measure = disks + [sh.id for sh in model.shafts]
    s = 2j * np.pi * np.array([0.7, 2.5, 4.1, 9.0, 31.0]) + np.array([0, -0.3, 0, 0.2, 0])
    for rpm in (0.0, 458.0, 565.0):
        for excite in ({f"{r.id}.lag": 1.0e3}, {f"{r.id}.blade2": 2.0e3, disks[0]: 50.0}):
            truth = dense(model, excite, measure, s, rpm)
            for rotor in ("collective", "mbc", "blades"):
                v = tmm.transfer(model, excite, measure, s, rpm=rpm, rotor=rotor)
                assert rel(v, truth) < 1e-10, (rpm, excite, rotor)


def test_shaft_with_inertia_closed_form():
    """A uniform shaft (k, c, J) between a disk at rest and disk a, then a massless shaft to
    b: dynamic stiffness (kappa / sig) [[c, -1], [-1, c]], beta^2 = -s^2 J / kappa; the
    shaft's torque at the first end of ``between`` (both orders, both kinds of station)."""
    k, cs, jj, ja, jb, k2 = 4.0e3, 0.8, 0.6, 1.5, 0.4, 2.5e3
    for g_first in (True, False):
        ends = ("g", "a") if g_first else ("a", "g")
        model = three_disks("wave", [("w", ends, k, cs, jj), ("m", ("b", "a"), k2, 0.0, 0.0)],
                            ja, jb)
        s = S_GRID[:-1]
        v = tmm.transfer(model, {"b": 1.0}, ["a", "b", "w", "m"], s)
        kap = k + s * cs
        beta = np.sqrt(-s ** 2 * jj / kap + 0j)
        a11 = kap * beta * np.cos(beta) / np.sin(beta)
        b12 = kap * beta / np.sin(beta)
        # rows a, b: (a11 + s^2 ja + k2) xa - k2 xb = 0; -k2 xa + (k2 + s^2 jb) xb = 1
        det = (a11 + s ** 2 * ja + k2) * (k2 + s ** 2 * jb) - k2 ** 2
        xa, xb = k2 / det, (a11 + s ** 2 * ja + k2) / det
        assert rel(v[:, 0], xa) < 1e-12 and rel(v[:, 1], xb) < 1e-12
        # torque at the first end: (kappa / sig)(x_second - cos(beta) x_first) per unit length
        first = b12 * xa if g_first else -a11 * xa
        assert rel(v[:, 2], first) < 1e-12
        assert rel(v[:, 3], k2 * (xa - xb)) < 1e-12
    # between two free disks (kind DSHAFT): the same shaft between a and b, b on a spring
    for a_first in (True, False):
        ends = ("a", "b") if a_first else ("b", "a")
        model = three_disks("wave2", [("m", ("g", "a"), k2, 0.0, 0.0), ("w", ends, k, cs, jj)],
                            ja, jb)
        s = S_GRID[:-1]
        v = tmm.transfer(model, {"a": 0.3, "b": 1.0}, ["a", "b", "w"], s)
        kap = k + s * cs
        beta = np.sqrt(-s ** 2 * jj / kap + 0j)
        a11 = kap * beta * np.cos(beta) / np.sin(beta)
        b12 = kap * beta / np.sin(beta)
        d11, d22, d12 = a11 + k2 + s ** 2 * ja, a11 + s ** 2 * jb, -b12
        det = d11 * d22 - d12 ** 2
        xa, xb = (0.3 * d22 - d12 * 1.0) / det, (d11 * 1.0 - d12 * 0.3) / det
        assert rel(v[:, 0], xa) < 1e-12 and rel(v[:, 1], xb) < 1e-12
        first = (b12 * xb - a11 * xa) if a_first else (b12 * xa - a11 * xb)
        assert rel(v[:, 2], first) < 1e-12


def test_response_is_transfer_on_the_imaginary_axis_and_flags_resonance():
    model = loads(TREE)
    undamped = loads(TREE.replace("damping = 0.3", "").replace("damping = 2.0", "")
                     .replace("damping = 1.0", "").replace("damping = 0.4", "")
                     .replace("damping = 0.05", "").replace("mesh_damping = 0.6", ""))
    f = np.linspace(0.0, 40.0, 9)
    out = tmm.response(model, {"a": 2.0}, ["a", "s1", "mesh"], f)
    assert out.solver == "tmm" and not out.resonant.any()
    assert rel(out.values, tmm.transfer(model, {"a": 2.0}, ["a", "s1", "mesh"],
                                        2j * np.pi * f)) == 0.0
    fn = tmm.natural_frequencies(undamped)[:3] / (2 * np.pi)
    grid = np.sort(np.concatenate([[0.5, 0.9 * fn[1]], fn[:2]]))
    out = tmm.response(undamped, "a", ["a", "s4"], grid)
    assert list(out.resonant) == list(np.isin(grid, fn[:2])) and out.resonant.sum() == 2
    assert np.all(np.isnan(out.values[out.resonant]))
    assert np.all(np.isfinite(out.values[~out.resonant]))
    d = out.to_dict()
    assert "resonance (no damping)" in d["diagnostics"]["resonance"]
    j = int(np.flatnonzero(out.resonant)[0])
    assert d["response"]["a"]["values"][j] == [None, None]


def test_modal_damping_against_the_dense_modal_damping_matrix():
    """zeta on every elastic mode: = the dense solve with C = M Phi diag(2 zeta omega) Phi^T M
    (mass-normalised Phi, openTorsion's C_modal); zeta = 0 = the direct undamped solve."""
    model = load_bundled("xv15_config2")
    disks = [d.id for d in model.disks]
    measure = disks[:4] + [sh.id for sh in model.shafts[:3]]
    f = np.array([0.3, 1.7, 4.4, 12.0, 37.0])
    for rpm, rotor in ((0.0, "collective"), (565.0, "blades")):
        excite = {"r1.blade1": 1.0e3, disks[0]: 20.0}
        out = tmm.response(model, excite, measure, f, rpm=rpm, rotor=rotor, modal_damping=0.03)
        # the dense reference: the same physical coordinates as ``dense``
        names = list(model.disk_ids) + [f"{r.id}.blade{k}" for r in model.rotors
                                        for k in range(1, r.blades + 1)]
        n = len(names)
        col = {x: i for i, x in enumerate(names)}
        M, K = np.zeros((n, n)), np.zeros((n, n))
        for dk in model.disks:
            M[col[dk.id], col[dk.id]] += dk.inertia
        for sh in model.shafts:
            v = np.zeros(n)
            v[col[sh.between[1]]], v[col[sh.between[0]]] = 1.0, -1.0
            K += sh.stiffness * np.outer(v, v)
        for r in model.rotors:
            bl = rigid_blade(r)
            h = col[r.hub]
            M[h, h] += r.blades * bl.J_psipsi
            for k in range(1, r.blades + 1):
                i = col[f"{r.id}.blade{k}"]
                M[i, i] += bl.J_xixi
                M[h, i] = M[i, h] = -bl.J_xipsi
                K[i, i] += r.lag_spring + r.root_radius * rpm_to_rad_s(rpm) ** 2 * bl.S_xi
        lam, phi = eigh(K, M)
        w = np.sqrt(np.clip(lam, 0.0, None))
        w[lam < 1e-8 * lam.max()] = 0.0
        C = M @ phi @ np.diag(2 * 0.03 * w) @ phi.T @ M
        F = np.zeros(n)
        F[col[disks[0]]] += 20.0
        F[col["H1"]] += 1.0e3
        F[col["r1.blade1"]] -= 1.0e3
        truth = np.zeros((len(f), len(measure)), complex)
        for j, z in enumerate(2j * np.pi * f):
            x = np.linalg.solve(z * z * M + z * C + K, F)
            for q, m in enumerate(measure):
                if m in col:
                    truth[j, q] = x[col[m]]
                else:
                    sh = next(e for e in model.shafts if e.id == m)
                    truth[j, q] = sh.stiffness * (x[col[sh.between[1]]] - x[col[sh.between[0]]])
        assert rel(out.values, truth) < 1e-8, (rpm, rotor)
        zero = tmm.response(model, excite, measure, f, rpm=rpm, rotor=rotor, modal_damping=0.0)
        direct = tmm.response(model, excite, measure, f, rpm=rpm, rotor=rotor)
        assert rel(zero.values, direct.values) < 1e-9


def test_bad_input_is_refused():
    model = loads(TREE)
    with pytest.raises(RotortrainError, match="element dampers"):
        tmm.response(model, "a", "a", [1.0], modal_damping=0.02)
    with pytest.raises(RotortrainError, match="gyroscopic"):
        tmm.response(load_bundled("xv15_config2"), "H1", "H1", [1.0], rpm=458.0,
                     rotor="mbc", modal_damping=0.02)
    with pytest.raises(RotortrainError, match="damping ratio 0"):
        tmm.response(load_bundled("xv15_config2"), "H1", "H1", [1.0], modal_damping=-1.0)
    with pytest.raises(RotortrainError, match="finite"):
        tmm.transfer(model, "a", "a", [complex(math.inf, 0.0)])
    with pytest.raises(RotortrainError, match="is a shaft"):
        tmm.transfer(model, "s1", "a", [1j])
    with pytest.raises(RotortrainError, match="0 Hz"):
        tmm.response(load_bundled("xv15_config2"), "H1", "H1", [0.0, 1.0])


@pytest.mark.parametrize("rpm", [0.0, 565.0])
def test_flexible_blades_tend_to_the_rigid_blade(rpm):
    """A hinged flexible blade with EI x 1e8 is the rigid blade on its hinge (the rigid
    blade of its segments): the same dynamic stiffness on the hub and the same tip couple
    (flexible: work on psi + V'(R); rigid: psi - xi, xi lagging). Both representations, the
    lag load and one blade with a hub torque; measured 1.03e-8 (1.03e-6 with EI x 1e6: the
    stiff limit converges as 1/EI)."""
    import dataclasses

    base = load_bundled("leadlag_validation")
    r = base.rotors[0]
    segs = tuple(dataclasses.replace(x, lag_stiffness=x.lag_stiffness * 1e8)
                 for x in r.segments)
    model = dataclasses.replace(base, rotors=(dataclasses.replace(r, segments=segs,
                                                                  root="hinged"),))
    measure = model.disk_ids + [x.id for x in model.shafts]
    s = 2j * np.pi * np.array([0.7, 2.5, 4.1, 9.0]) + np.array([0, -0.5, 0, 0.3])
    for excite in ({"r1.lag": 1.0}, {"r1.blade2": 1.0, "hub": 0.3}):
        for rotor in ("collective", "blades"):
            flex = tmm.transfer(model, excite, measure, s, rpm=rpm, rotor=rotor,
                                blades="flexible")
            rigid = tmm.transfer(model, excite, measure, s, rpm=rpm, rotor=rotor)
            assert rel(flex, rigid) < 1e-7, (excite, rotor)


# ---------------------------------------------------------------------------------------
# FEM = TMM (issue 15 acceptance): two independent methods on the bundled models
# ---------------------------------------------------------------------------------------
F_GRID = np.array([0.37, 1.9, 4.3, 11.0, 27.0, 60.0])


def with_dampers(model):
    """Shaft dampers 2e-4 k (s), a damper of 5 N m s/rad on the first free disk, lag
    dampers 2000 N m s/rad on every blade."""
    values = {f"{sh.id}.damping": 2e-4 * sh.stiffness for sh in model.shafts}
    free = [d for d in model.disks if not d.grounded]
    values[f"{free[0].id}.damping"] = 5.0
    values.update({f"{r.id}.c_xi": 2000.0 for r in model.rotors})
    return with_parameters(model, values)


LUMPED = ["wang_xia_2022", "xv15_config1_drivetrain", "xv15_config2_drivetrain"]
ROTORS = ["leadlag_validation", "xv15_config1", "xv15_config2", "xv15_config1_table7",
          "xv15_config2_table7"]


@pytest.mark.parametrize("name", LUMPED + ROTORS)
def test_fem_equals_tmm_with_dampers(name):
    """Receptances and shaft torques, disk excitations, 0 / 458 / 565 rpm, every rotor
    representation, with dampers: 1e-9 relative (measured 9.1e-13 at worst)."""
    from rotortrain import fem

    model = with_dampers(load_bundled(name))
    free = [d.id for d in model.disks if not d.grounded]
    measure = free + [sh.id for sh in model.shafts]
    excite = {free[0]: 10.0, free[-1]: -3.0 + 1.0j}
    for rpm in ((0.0, 458.0, 565.0) if model.rotors else (0.0,)):
        for rotor in (("collective", "mbc", "blades") if model.rotors else (None,)):
            a = tmm.response(model, excite, measure, F_GRID[1:], rpm=rpm, rotor=rotor)
            b = fem.response(model, excite, measure, F_GRID[1:], rpm=rpm, rotor=rotor)
            assert rel(a.values, b.values) < 1e-9, (rpm, rotor)


@pytest.mark.parametrize("name", ["leadlag_validation", "xv15_config2_table7"])
def test_fem_equals_tmm_flexible_blades(name):
    """Flexible blades (tip couples: ROTOR.lag and one blade, and a disk torque), collective
    and blades, 0 and 565 rpm, shaft dampers: 1e-6 relative (measured 2.0e-8 at worst)."""
    from rotortrain import fem

    base = load_bundled(name)
    model = with_parameters(base, {f"{sh.id}.damping": 2e-4 * sh.stiffness
                                   for sh in base.shafts})
    r = model.rotors[0]
    measure = [d.id for d in model.disks] + [sh.id for sh in model.shafts]
    for rpm in (0.0, 565.0):
        for excite in ({f"{r.id}.lag": 1e3}, {f"{r.id}.blade2": 1e3, model.disks[0].id: 50.0}):
            for rotor in ("collective", "blades"):
                a = tmm.response(model, excite, measure, F_GRID[:4], rpm=rpm, rotor=rotor,
                                 blades="flexible")
                b = fem.response(model, excite, measure, F_GRID[:4], rpm=rpm, rotor=rotor,
                                 blades="flexible")
                assert rel(a.values, b.values) < 1e-6, (rpm, excite, rotor)


@pytest.mark.parametrize("name", ["leadlag_validation", "xv15_config2"])
def test_fem_equals_tmm_rigid_blade_tip_couples(name):
    """Rigid-blade tip couples (ROTOR.lag, one blade with a disk torque; the tip turns by
    psi - xi in both back-ends) with lag dampers, 0 / 458 / 565 rpm, every representation:
    1e-9 relative (measured 8.2e-12 at worst)."""
    from rotortrain import fem

    model = with_dampers(load_bundled(name))
    r = model.rotors[0]
    measure = [d.id for d in model.disks] + [sh.id for sh in model.shafts]
    for rpm in (0.0, 458.0, 565.0):
        for excite in ({f"{r.id}.lag": 1e3}, {f"{r.id}.blade2": 1e3, model.disks[0].id: 50.0}):
            for rotor in ("collective", "mbc", "blades"):
                a = tmm.response(model, excite, measure, F_GRID, rpm=rpm, rotor=rotor)
                b = fem.response(model, excite, measure, F_GRID, rpm=rpm, rotor=rotor)
                assert rel(a.values, b.values) < 1e-9, (rpm, excite, rotor)


def test_resonance_flags_of_every_kind():
    """Undamped natural frequencies on the grid: a shaft with inertia's (the count carries its
    J0), an 'mbc' cyclic pair's at speed (its own roots) and a flexible-blade model's; the
    points next to them (1e-6 relative away) are not flagged."""
    inter = load_bundled("xv15_config1_interconnect")
    xv = load_bundled("xv15_config2")
    flex = load_bundled("leadlag_validation")
    cases = [(inter, {}, tmm.modes(inter, count=12)),
             (xv, {"rpm": 458.0, "rotor": "mbc"}, tmm.modes(xv, rpm=458.0, rotor="mbc")),
             (flex, {"blades": "flexible"}, tmm.modes(flex, blades="flexible", count=6))]
    for model, kw, res in cases:
        fn = np.sort(np.abs(res.s.imag) / (2 * np.pi))
        fn = fn[fn > 0]
        fn = fn[np.concatenate([[True], np.diff(fn) > 1e-6 * fn[1:]])][:8]   # distinct
        grid = np.sort(np.concatenate([fn, fn * (1 + 1e-6)]))
        out = tmm.response(model, model.disks[0].id, model.disks[-1].id, grid, **kw)
        assert list(out.resonant) == [True, False] * len(fn), (model.name, kw)


def test_modal_damping_with_shafts_with_inertia():
    """Shafts with inertia (infinite spectrum): the modes up to MODAL_CUTOFF x the top
    frequency with zeta, the rest by the exact static residual (free model: the rigid-body
    inertial load carried along each shaft). zeta = 0: = the direct solve (measured 1.1e-7,
    the residual's quasi-static truncation, on torques; 1.2e-9 on angles); grounded: the
    static residual is D(0)^-1 b."""
    model = load_bundled("xv15_config1_interconnect")
    angles = [d.id for d in model.disks]
    torques = [s.id for s in model.shafts if s.inertia == 0]
    measure = angles + torques + [s.id for s in model.shafts if s.inertia > 0]
    f = np.array([0.3, 1.7, 4.4, 12.0, 37.0])
    excite = {"E": 10.0, "H2": 3.0}
    zero = tmm.response(model, excite, measure, f, modal_damping=0.0).values
    direct = tmm.response(model, excite, measure, f).values
    assert rel(zero[:, :len(angles)], direct[:, :len(angles)]) < 1e-8
    assert rel(zero, direct) < 1e-6
    # grounded: the static residual is D(0)^-1 b itself
    wave = three_disks("wave", [("w", ("g", "a"), 4.0e3, 0.0, 0.6),
                                ("m", ("b", "a"), 2.5e3, 0.0, 0.0)])
    fw = np.array([1.0, 5.0, 9.0])
    zero = tmm.response(wave, "b", ["a", "b", "w", "m"], fw, modal_damping=0.0).values
    direct = tmm.response(wave, "b", ["a", "b", "w", "m"], fw).values
    assert rel(zero, direct) < 1e-6


def test_reciprocity_and_energy_balance():
    """Maxwell-Betti: X_j / F_i = X_i / F_j on the damped tree (complex s too); steady state:
    the input power 1/2 Re(conj(i w X) F) equals the power of every damper, 1/2 w^2 c |twist|^2
    (disk dampers to ground, shaft and mesh dampers on their twists)."""
    model = loads(TREE)
    free = ["a", "b", "c", "e", "f", "h"]
    for i in free:
        for j in free:
            if i < j:
                a = tmm.transfer(model, i, j, S_GRID)[:, 0]
                b = tmm.transfer(model, j, i, S_GRID)[:, 0]
                assert rel(a, b) < 1e-12, (i, j)
    f = np.array([0.7, 5.0, 13.0, 31.0])
    w = 2 * np.pi * f
    disks = [d.id for d in model.disks if not d.grounded]
    x = tmm.response(model, {"e": 2.0, "h": 1.0j}, disks, f).values
    X = {d: x[:, k] for k, d in enumerate(disks)}
    X["g"] = 0.0 * w
    p_in = 0.5 * np.real(np.conj(1j * w * X["e"]) * 2.0 + np.conj(1j * w * X["h"]) * 1.0j)
    p_out = sum(0.5 * w ** 2 * d.damping * np.abs(X[d.id]) ** 2 for d in model.disks)
    p_out = p_out + sum(0.5 * w ** 2 * sh.damping * np.abs(X[sh.between[1]] - X[sh.between[0]])
                        ** 2 for sh in model.shafts)
    g = next(g for g in model.gears if g.mesh_stiffness)
    p_out = p_out + 0.5 * w ** 2 * g.mesh_damping * np.abs(X[g.between[1]] / g.ratio
                                                          - X[g.between[0]]) ** 2
    assert rel(p_in, p_out) < 1e-10


def test_modal_damping_with_shafts_with_inertia_against_fem():
    """zeta = 0.03: the TMM = the FEM's second-order Richardson extrapolation of 100 / 200
    shaft elements on the angles and the massless shafts' torques."""
    import warnings

    from rotortrain import fem

    model = load_bundled("xv15_config1_interconnect")
    angles = [d.id for d in model.disks]
    torques = [s.id for s in model.shafts if s.inertia == 0]
    f = np.array([0.3, 1.7, 4.4, 12.0, 37.0])
    excite = {"E": 10.0, "H2": 3.0}
    a = tmm.response(model, excite, angles + torques, f, modal_damping=0.03).values
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        b1, b2 = (fem.response(model, excite, angles + torques, f, modal_damping=0.03,
                               shaft_elements=n).values for n in (100, 200))
    rich = (4.0 * b2 - b1) / 3.0
    assert rel(a[:, :len(angles)], rich[:, :len(angles)]) < 1e-10
    assert rel(a, rich) < 1e-7


def test_low_frequency_shaft_torques_of_a_free_model_against_mpmath():
    """The README's limit (issue 15 review): on a free model far below its first elastic mode
    f1, shaft torques lose digits in both back-ends (the angles are the rigid-body motion, the
    twist ~ (f / f1)^2 smaller); measured against an mpmath solve (40 digits) of the same
    reduced matrices, their relative error (and the FEM's disk angles': its D(s) is nearly
    singular there) stays below 1e3 eps (f1 / f)^2; the TMM's disk angles keep 1e-12."""
    import importlib

    import mpmath as mp

    from rotortrain import fem
    from rotortrain.common.response import loads as response_loads, probes

    rs = importlib.import_module("rotortrain.fem.response_system")
    model = load_bundled("xv15_config2")
    measure = ["KE1", "KCG1", "KPG2", "H1"]
    f = np.array([1e-5, 1e-3, 1.0])
    f1 = fem.modes(model, count=2)[1].frequency_hz
    assert abs(f1 - 1.0351) < 1e-3
    sys_ = rs.system(model, "mcs", 0.0, None, "rigid", 96, None)
    mats = [mp.matrix(np.asarray(x, float).tolist()) for x in (sys_.M, sys_.C, sys_.K)]
    E = mp.matrix(np.asarray(sys_.E, float).tolist())
    fq = mp.matrix((sys_.E.T @ rs.load_vector(sys_, response_loads(model, {"E1": 1.0}))).real
                   .tolist())
    rows = [mp.matrix(np.asarray(x.toarray() if hasattr(x, "toarray") else x, float).tolist())
            for x in rs.probe_rows(sys_, probes(model, measure), model)]
    with mp.workdps(40):
        truth = []
        for fi in f:
            s = 2j * mp.pi * mp.mpf(fi)
            X = E * mp.lu_solve(s * s * mats[0] + s * mats[1] + mats[2], fq)
            v = rows[0] * X + s * (rows[1] * X) + s * s * (rows[2] * X)
            truth.append([complex(v[j]) for j in range(len(measure))])
    truth = np.array(truth)
    bound = 1e3 * np.finfo(float).eps * (f1 / f) ** 2
    for got in (fem.response(model, {"E1": 1.0}, measure, f).values,
                tmm.response(model, {"E1": 1.0}, measure, f).values):
        err = np.abs(got - truth) / np.abs(truth)
        assert np.all(err < bound[:, None]), err
        assert np.max(err[-1]) < 1e-12                 # at f1: full accuracy
    assert np.max(err[:, 3]) < 1e-12                   # the TMM's disk angle: full accuracy


def test_fem_equals_tmm_one_lag_damper_inoperative():
    """Issue 15 item 1 'one damper inoperative': xv15_config2 with lag dampers (3000, 3000, 0)
    on both rotors ('blades' representation), a disk torque, one blade's tip couple and a
    ROTOR.lag couple with a hub torque, at 0 / 458 / 565 rpm: FEM = TMM to 1e-9 relative
    pointwise on every disk angle and shaft torque (measured 2.7e-12)."""
    import dataclasses

    from rotortrain import fem

    base = load_bundled("xv15_config2")
    model = dataclasses.replace(base, rotors=tuple(dataclasses.replace(r, lag_damper=(
        3e3, 3e3, 0.0)) for r in base.rotors))
    measure = [d.id for d in model.disks] + [sh.id for sh in model.shafts]
    f = np.array([0.5, 1.1, 3.0, 11.0, 13.3, 52.0, 60.0])
    for rpm in (0.0, 458.0, 565.0):
        for excite in ({"E1": 1.0}, {"r1.blade3": 100.0}, {"r2.lag": 10.0, "H1": 1.0}):
            a = fem.response(model, excite, measure, f, rpm=rpm, rotor="blades").values
            b = tmm.response(model, excite, measure, f, rpm=rpm, rotor="blades").values
            assert np.max(np.abs(a - b) / np.abs(b)) < 1e-9, (rpm, excite)
