"""Results do not depend on how a model file is written (issue #13 items 4 and 6).

Every bundled model is rewritten with fixed seeds: its elements shuffled in every list, each
shaft's ``between`` reversed at random (and each toothed gear's, with its teeth), and every id
renamed to a hostile-but-valid one (the schema allows [A-Za-z0-9_-]+: a leading '_' or '-',
the internal coordinate suffixes ``xi0``, ``blade1``, ``V1``, parameter fields such as
``speed`` or ``stiffness``, and the model's own ids given to other elements). Both back-ends
must give the same eigenvalues to RTOL = 1e-13 relative (each mode against its own |s|;
rigid-body s = 0 exactly), the same shapes mapped through the renaming (up to one unit
complex factor per mode: the sign convention of a mirror pair's tied entries follows the file
order; a repeated root, within 1e-8, is compared as a subspace), the same
Campbell frequencies and crossings and the same sensitivities (a repeated root's as a set),
through ``modes``, ``sensitivity`` and ``campbell``, rigid and flexible blades, undamped and
with dampers everywhere (``damped_copy``), every representation, at rest
and in rotation. The truth is the bundled file's own result; the independent check that it
is right is tests/test_golden.py and the FEM-TMM comparisons.

Shapes are held to SHAPE_RTOL / gap, gap = the distance to the nearest other root relative to
|s| (at most 1): the FEM assembles the canonical form (fem/canonical.py), bit-identical for
every rewrite, but a mirror-symmetric model's two halves may come out in either order, and a
computed eigenvector is symmetric only to eps x cond / gap (measured worst x gap: 4e-15 on
the mbc mirror pairs of xv15_config2, gap 6e-8; rigid blades <= 1e-12; flexible blades, whose
stiff pencils have a larger cond, 2e-10 on xv15_config2_table7 'blades', held to 1e-9 on the
first 12 modes; the highest beam modes' shapes move by up to 1e-7 x 1/gap, not held here).
"""
import random

import numpy as np
import pytest

import rotortrain
from rotortrain import backends
from rotortrain.common import RotortrainError
from rotortrain.common.schema import from_dict
from rotortrain.common.serialize import model_to_dict

RTOL = 1e-13
SHAPE_RTOL = 1e-11     # / the relative gap to the nearest other root (see below)
SHAPE_RTOL_FLEXIBLE = 1e-9   # the same, flexible blades (stiff pencils)
SEEDS = (1, 2)        # flexible-blade modes: the first only (cost)
SENS_RTOL = 1e-11   # of each (p/s) ds/dp (absolute below 1) x gap; measured 1.6e-12
HOSTILE = ["_", "_d1", "__", "-", "-_", "_a", "xi0", "xi1c", "blade1", "V1", "V2", "speed",
           "stiffness", "inertia", "ratio", "damping", "k_xi", "J_xixi", "hub", "root",
           "segment1", "v3", "s2", "_E1", "-H1"]


def variant(model, seed, gears=True):
    """(rewritten model, {old id: new id}): shuffled, reversed, renamed (see the docstring);
    gears=False reverses no gear (its ``ratio`` parameter would become 1/ratio)."""
    rng = random.Random(seed)
    d = model_to_dict(model)
    kinds = ("disk", "shaft", "gear", "rotor")
    ids = [x["id"] for k in kinds for x in d.get(k, [])]
    pool = HOSTILE + ids + [f"_{i}" for i in range(len(ids))]
    pool = list(dict.fromkeys(pool))
    rng.shuffle(pool)
    new = dict(zip(ids, pool))
    for k in kinds:
        for x in d.get(k, []):
            x["id"] = new[x["id"]]
            if "between" in x:
                x["between"] = [new[b] for b in x["between"]]
                if rng.random() < 0.5 and (k == "shaft" or ("teeth" in x and gears)):
                    x["between"] = x["between"][::-1]
                    if k == "gear":
                        x["teeth"] = x["teeth"][::-1]
            if "hub" in x:
                x["hub"] = new[x["hub"]]
        rng.shuffle(d.get(k, []))
    if "symmetry" in d:
        d["symmetry"]["pairs"] = [[new[a], new[b]] for a, b in d["symmetry"]["pairs"]]
    return from_dict(d), new


def rename_key(key, new):
    """A coordinate name or parameter key (ID or ID.suffix) through the renaming."""
    head, dot, tail = key.partition(".")
    return new[head] + dot + tail


def cases():
    out = []
    for name in rotortrain.bundled_models():
        model = rotortrain.load(name)
        reps = ("collective", "mbc", "blades") if model.rotors else (None,)
        flexible = model.rotors and all(r.segments for r in model.rotors)
        for rep in reps:
            for rpm in ((0.0, 565.0) if model.rotors else (0.0,)):
                out.append((name, rep, rpm, "rigid"))
                if flexible and rep != "mbc":
                    out.append((name, rep, rpm, "flexible"))
    return out


def _options(solver, blades):
    if blades != "flexible":
        return {}
    return {"elements": 8} if solver == "fem" else {"steps": 64}


def compare_results(a, b, new, label, shape_rtol=SHAPE_RTOL, shape_modes=None):
    """b (from the rewritten model) against a (from the file as bundled)."""
    assert len(a.s) == len(b.s), label
    scale = np.maximum(np.abs(a.s), 1e-300)
    err = np.abs(b.s - a.s) / scale
    err[a.s == 0] = np.abs(b.s[a.s == 0])
    assert err.max(initial=0.0) <= RTOL, (label, err.max(), int(err.argmax()))
    assert np.array_equal(a.rigid_body, b.rigid_body), label
    col = {c: i for i, c in enumerate(b.coordinates)}
    assert sorted(col) == sorted(rename_key(c, new) for c in a.coordinates), label
    B = b.shapes[:, [col[rename_key(c, new)] for c in a.coordinates]]
    A = a.shapes
    done = np.zeros(len(a.s), bool)
    for i in range(len(a.s) if shape_modes is None else min(shape_modes, len(a.s))):
        if done[i]:
            continue
        near = np.flatnonzero(np.abs(a.s - a.s[i]) <= 1e-8 * max(abs(a.s[i]), 1e-300))
        done[near] = True
        # the bundled shapes must lie in the span of the rewritten ones (one unit factor
        # for a simple root, any basis of a repeated one)
        Q = np.linalg.qr(B[near].T)[0]
        for k in near:
            rest = A[k] - Q @ (Q.conj().T @ A[k])
            worst = np.abs(rest).max() / np.abs(A[k]).max()
            others = np.delete(a.s, near)
            gap = 1.0
            if others.size and a.s[k] != 0:
                gap = min(1.0, np.min(np.abs(others - a.s[k])) / abs(a.s[k]))
            assert worst <= shape_rtol / gap, (label, "shape", k, worst, gap)


@pytest.mark.parametrize("case", cases(), ids=lambda c: "-".join(map(str, c)))
@pytest.mark.parametrize("solver", ["fem", "tmm"])
def test_modes_do_not_depend_on_the_file(case, solver):
    name, rep, rpm, blades = case
    model = rotortrain.load(name)
    solve = backends.get(solver)
    opts = _options(solver, blades)
    try:
        base = solve.modes(model, rpm=rpm, rotor=rep, blades=blades, **opts)
    except RotortrainError:                    # refused (e.g. 'mbc' of a one-blade rotor)
        for seed in SEEDS:
            with pytest.raises(RotortrainError):
                solve.modes(variant(model, seed)[0], rpm=rpm, rotor=rep, blades=blades, **opts)
        return
    for seed in (SEEDS[:1] if blades == "flexible" else SEEDS):   # (cost: one rewrite)
        other, new = variant(model, seed)
        got = solve.modes(other, rpm=rpm, rotor=rep, blades=blades, **opts)
        compare_results(base, got, new, (name, rep, rpm, blades, solver, seed),
                        *((SHAPE_RTOL_FLEXIBLE, 12) if blades == "flexible" else (SHAPE_RTOL,)))


@pytest.mark.parametrize("solver", ["fem", "tmm"])
def test_campbell_does_not_depend_on_the_file(solver):
    from rotortrain.campbell import campbell

    model = rotortrain.load("xv15_config2")
    grid = np.linspace(400.0, 600.0, 5)
    base = campbell(model, grid, solver=solver, count=8)
    for seed in SEEDS:
        got = campbell(variant(model, seed)[0], grid, solver=solver, count=8)
        a, b = base.sweep.frequencies_hz, got.sweep.frequencies_hz
        assert a.shape == b.shape
        assert np.max(np.abs(b - a) / np.maximum(a, 1e-300)) <= RTOL
        ca = [(c.mode, c.harmonic) for c in base.crossings]
        assert ca == [(c.mode, c.harmonic) for c in got.crossings]
        assert np.allclose([c.rpm for c in base.crossings], [c.rpm for c in got.crossings],
                           rtol=RTOL, atol=0.0)


def _dimensionless(result):
    """[m, p]: (p/s) ds/dp, every entry O(1) at most in an undamped model, so rounding is an
    absolute 1e-16; a parameter at p = 0 (a damper not fitted): ds/dp over the largest
    |ds/dp| of all such parameters and modes."""
    ds, p = result.ds, np.asarray(result.parameter_values, float)
    s = np.where(result.s == 0, 1.0, result.s)[:, None]
    out = ds * p[None, :] / s
    zero = p == 0
    if zero.any():
        out[:, zero] = ds[:, zero] / max(np.abs(ds[:, zero]).max(), 1e-300)
    return out


def _gaps(s):
    """Per root, the distance to the nearest root outside its 1e-6 cluster, relative to
    |s| (at most 1; 1 for s = 0)."""
    out = np.ones(len(s))
    for k in range(len(s)):
        others = s[np.abs(s - s[k]) > 1e-6 * abs(s[k])]
        if others.size and s[k] != 0:
            out[k] = min(1.0, np.min(np.abs(others - s[k])) / abs(s[k]))
    return out


def _groups(s):
    """Index lists of the roots within 1e-6 of each other (the back-ends' sensitivity
    cluster: such a cluster has no derivative per root, only the set of its derivatives)."""
    out = []
    for k in range(len(s)):
        if out and abs(s[k] - s[out[-1][0]]) <= 1e-6 * max(abs(s[k]), 1e-300):
            out[-1].append(k)
        else:
            out.append([k])
    return out


@pytest.mark.parametrize("name", rotortrain.bundled_models())
@pytest.mark.parametrize("solver", ["fem", "tmm"])
def test_sensitivity_does_not_depend_on_the_file(name, solver):
    model = rotortrain.load(name)
    solve = backends.get(solver)
    rpm = 565.0 if model.rotors else 0.0
    reps = ("collective", "mbc") if model.rotors and all(r.blades > 1 for r in model.rotors) \
        else (None,)
    # fem.sensitivity of shafts with inertia needs count (its spectrum is infinite); the
    # file-order invariance is that of the mesh, so a coarse one (20 elements) serves
    kw = ({"count": 12, "shaft_elements": 20}
          if solver == "fem" and any(s.inertia > 0 for s in model.shafts) else {})
    for rep in reps:
        base = solve.sensitivity(model, rpm=rpm, rotor=rep, **kw)
        groups = _groups(base.s)
        for seed in SEEDS:
            other, new = variant(model, seed, gears=False)
            got = solve.sensitivity(other, rpm=rpm, rotor=rep, **kw)
            assert np.allclose(got.s, base.s, rtol=RTOL, atol=0.0)
            col = {rename_key(key, {v: k for k, v in new.items()}): j
                   for j, key in enumerate(got.sensitivity_parameters)}
            assert sorted(col) == sorted(base.sensitivity_parameters)
            A, B = _dimensionless(base), _dimensionless(got)
            gap = _gaps(base.s)
            for j, key in enumerate(base.sensitivity_parameters):
                a, b = A[:, j], B[:, col[key]]
                for g in groups:
                    x = _as_set(a[g])
                    y = _as_set(b[g])
                    err = np.max(np.abs(y - x) / np.maximum(np.abs(x), 1.0)) * gap[g[0]]
                    assert err <= SENS_RTOL, f"{name} {rep} {solver} {seed} {key} {g} {err:.2e}"


def _as_set(values):
    """The values of a cluster in a fixed order (by magnitude, then phase): a repeated root's
    derivatives are a set, and their tiny real parts are rounding."""
    v = np.asarray(values, complex)
    return v[np.lexsort((np.angle(v), np.abs(v)))]


def damped_copy(model):
    """The model with dampers everywhere (disks to ground, shafts, blade roots): a damper
    of 1e-3 of each shaft's stiffness (N m s/rad), 1e-2 of each disk's inertia, and
    1e-3 of the lag spring + 1 N m s/rad on every blade."""
    d = model_to_dict(model)
    for x in d["disk"]:
        x["damping"] = 1e-2 * x["inertia"]
    for x in d["shaft"]:
        x["damping"] = 1e-3 * x["stiffness"]
    for x in d["rotor"]:
        x["lag_damper"] = 1e-3 * x["lag_spring"] + 1.0
    return from_dict(d)


DAMPED = [("wang_xia_2022", None, 0.0, "rigid"), ("xv15_config2", "collective", 565.0, "rigid"),
          ("xv15_config2", "mbc", 565.0, "rigid"), ("xv15_config1", "blades", 458.0, "rigid"),
          ("leadlag_validation", "mbc", 565.0, "rigid"),
          ("table7_blade_hinged", "collective", 565.0, "flexible"),
          ("table7_blade_hinged", "blades", 458.0, "flexible")]


@pytest.mark.parametrize("case", DAMPED, ids=lambda c: "-".join(map(str, c)))
@pytest.mark.parametrize("solver", ["fem", "tmm"])
def test_damped_modes_do_not_depend_on_the_file(case, solver):
    name, rep, rpm, blades = case
    model = damped_copy(rotortrain.load(name))
    solve = backends.get(solver)
    opts = _options(solver, blades)
    base = solve.modes(model, rpm=rpm, rotor=rep, blades=blades, **opts)
    assert base.damped.all()
    for seed in SEEDS:
        other, new = variant(model, seed)
        got = solve.modes(other, rpm=rpm, rotor=rep, blades=blades, **opts)
        compare_results(base, got, new, (name, rep, rpm, blades, "damped", solver, seed),
                        *((SHAPE_RTOL_FLEXIBLE, 12) if blades == "flexible" else (SHAPE_RTOL,)))


def test_frequency_paths_do_not_depend_on_the_file():
    """fem.frequencies (lumped trees) and fem.flexible_frequencies assemble the canonical
    form too: bit-identical; the TMM's to 1e-13."""
    grid = np.array([0.0, 565.0])
    for name in rotortrain.bundled_models():
        model = rotortrain.load(name)
        distributed = any(s.inertia > 0 for s in model.shafts)
        for solver in ("fem", "tmm"):
            solve = backends.get(solver)
            if distributed and solver == "fem":
                continue    # its mesh (800 elements a shaft) costs seconds a solve; the FEM
                #             file order of such models: test_sensitivity_does_not_depend_on_the_file
            if not model.rotors:
                kw = {"count": 12} if distributed else {}      # (an infinite spectrum)
                a = solve.frequencies(model, **kw)
                runs = [solve.frequencies(variant(model, seed)[0], **kw) for seed in SEEDS]
            elif all(r.segments for r in model.rotors):
                a = solve.flexible_frequencies(model, grid, 8)
                runs = [solve.flexible_frequencies(variant(model, seed)[0], grid, 8)
                        for seed in SEEDS]
            else:
                continue
            for b in runs:
                if solver == "fem":
                    assert np.array_equal(a, b), name
                else:
                    nz = a > 0
                    assert np.max(np.abs(b[nz] - a[nz]) / a[nz]) <= RTOL, name
