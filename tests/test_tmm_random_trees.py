"""Property tests on random geared trees (grounded disks, identical branches, dampers).

Truth is a 50-digit reference built here from the description alone (``reference_matrices``:
minimal coordinates, one per kinematic group of gear-locked disks, seed eq. 4-7, in mpmath;
no back-end code; stored for the 230 reference trees in tests/reference/random_trees.json by
tests/reference/make_random_trees.py, a tenth to a fifth recomputed live each run), so both
back-ends are held to it mode by mode, relative to each mode's own frequency (|s| when
damped), with no allowance scaled by the largest mode: the lowest mode of a graded tree is
held as tightly as the highest. Rigid-body modes are asserted
apart (exactly s = 0, flagged ``rigid_body``, one per free tree). The large trees (up to
40 disks, too big for a quick mpmath solve) are compared TMM against FEM: count, the count
certificate, the TMM shapes in the FEM matrices, frequencies mode by mode.
"""
import mpmath
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import rotortrain
from rotortrain.common import ModelError, from_dict
from rotortrain.fem import reduced_matrices

from stored_reference import EPS, decode, lookup

CASES = 300


def random_tree(rng, n_max=40, damped=False, decades=6.0):
    """A random tree: shafts and gears, identical branches, grounded disks, dampers."""
    n = int(rng.integers(2, n_max + 1))
    disks, shafts, gears = [], [], []

    def inertia():
        return float(10 ** rng.uniform(-3, -3 + decades))

    def stiffness():
        return float(10 ** rng.uniform(2, 2 + decades))

    def disk(J):
        disks.append({"id": f"d{len(disks)}", "inertia": J})
        return disks[-1]["id"]

    def join(a, b, ratio=None, k=None):
        if ratio is not None:
            gears.append({"id": f"g{len(gears)}", "between": [a, b], "ratio": ratio})
        else:
            s = {"id": f"s{len(shafts)}", "between": [a, b], "stiffness": k}
            if damped and rng.random() < 0.5:
                s["damping"] = float(10 ** rng.uniform(-2, 2))
            shafts.append(s)

    disk(inertia())
    while len(disks) < n:
        parent = disks[int(rng.integers(len(disks)))]["id"]
        if rng.random() < 0.2 and len(disks) + 4 <= n:          # identical branches
            length, copies = int(rng.integers(1, 3)), int(rng.integers(2, 4))
            spec = [(inertia(), stiffness(), float(rng.choice([0.5, 2.0, 3.0]))
                     if rng.random() < 0.3 else None) for _ in range(length)]
            for _ in range(copies if len(disks) + length * copies <= n else 1):
                a = parent
                for J, k, ratio in spec:
                    b = disk(J)
                    join(a, b, ratio=ratio, k=k)
                    a = b
            continue
        b = disk(inertia())
        if rng.random() < 0.25:
            join(parent, b, ratio=float(10 ** rng.uniform(-1, 1)))
        else:
            join(parent, b, k=stiffness())
    if rng.random() < 0.3:
        for i in rng.choice(len(disks), size=int(rng.integers(1, 3)), replace=False):
            disks[int(i)]["grounded"] = True
    if damped:
        disks[int(rng.integers(len(disks)))]["damping"] = float(10 ** rng.uniform(-2, 1))
    data = {"schema": 1, "name": "random", "disk": disks, "shaft": shafts, "gear": gears}
    try:
        return from_dict(data)
    except ModelError as exc:       # every disk held: refused (nothing is free to move)
        if "nothing is free to move" not in str(exc):
            raise
        for d in disks:             # the same tree, free (no draw of rng changes)
            d.pop("grounded", None)
        return from_dict(data)


DPS = 50   # reference digits (a 70-digit run gives the same float64 values: 55 trees checked)
# a computed exact zero (rigid motion, Im s of a real root) is below ZERO x the largest
# eigenvalue: measured <= 3.4e-47 of it on the cases below, where the smallest true
# eigenvalue is >= 4.6e-11 of it (undamped lambda) and 7.5e-7 (damped |s|, |Im s| 1.1e-3)
ZERO = 10.0 ** (20 - DPS)


def reference_matrices(model):
    """Reduced M (diagonal, kg m^2), C (N m s/rad), K (N m/rad) in mpmath, and whether free.

    Built from the description only, seed eq. 4-7: a gear [a, b] sets angle(b) = ratio x
    angle(a), so the disks a chain of gears locks together are one coordinate q (the angle
    of the group's first disk) with angle(disk) = f q, f the product of the ratios on the
    way (the column of T); a group with any grounded disk has no coordinate. Then
    M = sum J f^2 (diagonal), a disk damper adds c f^2 to C, and a shaft [a, b] adds k v v^T
    to K (c v v^T to C) with v = f_b e_(group b) - f_a e_(group a) (its twist). An elastic
    gear mesh (issue #16) locks nothing: it adds K v v^T and C v v^T with
    v = (f_b / ratio) e_(group b) - f_a e_(group a) (potential 1/2 K (angle_b / ratio -
    angle_a)^2, K and C referred to a).
    """
    gear_adj = {d.id: [] for d in model.disks}
    for g in model.gears:
        if g.elastic:
            continue
        a, b = g.between
        gear_adj[a].append((b, mpmath.mpf(g.ratio)))
        gear_adj[b].append((a, 1 / mpmath.mpf(g.ratio)))
    group, groups = {}, []                       # disk -> (group number, f)
    for d in model.disks:
        if d.id in group:
            continue
        f = {d.id: mpmath.mpf(1)}
        todo = [d.id]
        while todo:
            x = todo.pop()
            for y, r in gear_adj[x]:
                if y not in f:
                    f[y] = f[x] * r
                    todo.append(y)
        group.update({x: (len(groups), fx) for x, fx in f.items()})
        groups.append(f)
    grounded = {gi for gi, f in enumerate(groups) if any(model.disk(x).grounded for x in f)}
    coord = {}
    for gi in range(len(groups)):
        if gi not in grounded:
            coord[gi] = len(coord)
    n = len(coord)
    M, C, K = mpmath.zeros(n, 1), mpmath.zeros(n, n), mpmath.zeros(n, n)
    for d in model.disks:
        gi, f = group[d.id]
        if gi in coord:
            M[coord[gi]] += mpmath.mpf(d.inertia) * f ** 2
            C[coord[gi], coord[gi]] += mpmath.mpf(d.damping) * f ** 2
    springs = [(s.between, s.stiffness, s.damping, 1) for s in model.shafts]
    springs += [(g.between, g.mesh_stiffness, g.mesh_damping, 1 / mpmath.mpf(g.ratio))
                for g in model.gears if g.elastic]
    for between, stiffness, damping, weight in springs:
        v = {}
        for sign, x in ((-1, between[0]), (weight, between[1])):
            gi, f = group[x]
            if gi in coord:
                v[coord[gi]] = v.get(coord[gi], 0) + sign * f
        for i, a in v.items():
            for j, b in v.items():
                K[i, j] += mpmath.mpf(stiffness) * a * b
                C[i, j] += mpmath.mpf(damping) * a * b
    return M, C, K, not grounded


def reference_omegas(model):
    """Undamped: sorted natural frequencies (rad/s) to DPS digits, rigid-body ones exactly 0.

    mpmath.eigsy of M^-1/2 K M^-1/2; the rigid-body eigenvalue of a free tree comes out
    below ZERO lambda_max and is set to 0 (asserted: exactly one per free tree, none else).
    """
    with mpmath.workdps(DPS):
        M, _, K, free = reference_matrices(model)
        n = len(M)
        if not n:
            return np.zeros(0), free
        A = mpmath.matrix(n, n)
        for i in range(n):
            for j in range(n):
                A[i, j] = K[i, j] / mpmath.sqrt(M[i] * M[j])
        lam = sorted(mpmath.eigsy(A, eigvals_only=True))
        zero = [abs(x) <= ZERO * lam[-1] for x in lam]
        assert sum(zero) == int(free) and not any(zero[int(free):])
        return np.array([0.0 if z else float(mpmath.sqrt(x)) for x, z in zip(lam, zero)]), free


def reference_eigenvalues(model):
    """Damped: the roots s (1/s) of det(s^2 M + s C + K) = 0 with Im s >= 0, to DPS digits.

    mpmath.eig of the first-order companion [[0, I], [-M^-1 K, -M^-1 C]] (eq. 10 form);
    conjugate pairs kept once, real roots (overdamped) each kept (|Im s| below ZERO max|s|);
    the rigid-body root of a free tree (|s| below ZERO max|s|) is set to exactly 0.
    """
    with mpmath.workdps(DPS):
        M, C, K, free = reference_matrices(model)
        n = len(M)
        if not n:
            return np.zeros(0, complex), free
        A = mpmath.zeros(2 * n, 2 * n)
        for i in range(n):
            A[i, n + i] = 1
            for j in range(n):
                A[n + i, j] = -K[i, j] / M[i]
                A[n + i, n + j] = -C[i, j] / M[i]
        s = mpmath.eig(A, left=False, right=False)
        tiny = ZERO * max(abs(x) for x in s)
        s = [0 if abs(x) <= tiny else x.real if abs(x.imag) <= tiny else x for x in s]
        # a free tree's rigid root is simple: the generator always puts a disk damper on it
        assert sum(x == 0 for x in s) == int(free)
        return np.array([complex(x) for x in s if mpmath.im(x) >= 0]), free


STORED = "random_trees"
SCRIPT = "tests/reference/make_random_trees.py"


def stored_omegas(model):
    """``reference_omegas(model)`` as stored in tests/reference/random_trees.json."""
    entry = lookup(STORED, "undamped", model, SCRIPT)
    return decode(entry["ref"], float), entry["free"]


def stored_eigenvalues(model):
    """``reference_eigenvalues(model)`` as stored in tests/reference/random_trees.json."""
    entry = lookup(STORED, "damped", model, SCRIPT)
    return decode(entry["ref"]), entry["free"]


def reference_trees():
    """(table, models) of the 50-digit reference tests below (their seeds and sizes)."""
    rng = np.random.default_rng(20240601)
    undamped = [random_tree(rng, n_max=12, decades=6.0) for _ in range(REFERENCE_CASES)]
    rng = np.random.default_rng(7)
    damped = [random_tree(rng, n_max=8, damped=True, decades=float(rng.choice([2.0, 4.0])))
              for _ in range(DAMPED_REFERENCE_CASES)]
    return {"undamped": undamped, "damped": damped}


SPOT = {"undamped": 10, "damped": 5}      # every 10th / 5th stored reference recomputed live


def test_the_stored_references_are_the_live_ones():
    """Every 10th undamped (20 of 200) and every 5th damped (6 of 30) reference tree: the
    50-digit reference recomputed here equals the stored one (4 eps: the same 50-digit
    values rounded to float64), the rigid-body flag too."""
    live = {"undamped": reference_omegas, "damped": reference_eigenvalues}
    stored = {"undamped": stored_omegas, "damped": stored_eigenvalues}
    for table, models in reference_trees().items():
        for model in models[::SPOT[table]]:
            ref, free = live[table](model)
            got, got_free = stored[table](model)
            assert got_free == free and got.shape == ref.shape
            assert np.all(np.abs(got - ref) <= 4 * EPS * np.abs(ref))


def assert_rigid_modes(result, free, case):
    """Exactly one rigid-body mode per free tree, reported as s = 0 exactly."""
    rigid = [m for m in result if m.rigid_body]
    assert len(rigid) == int(free), case
    assert all(m.eigenvalue == 0 and m.omega_rad_s == 0.0 for m in rigid), case
    assert sum(m.omega_rad_s == 0.0 for m in result) == int(free), case


def matched_relative_errors(got, ref):
    """|got - ref| / |ref| per eigenvalue, paired by a best assignment (ref = 0 left out)."""
    d = np.abs(got[:, None] - ref[None, :]) / np.where(ref == 0, 1.0, np.abs(ref))[None, :]
    i, j = linear_sum_assignment(np.minimum(d, 1e6))
    keep = ref[j] != 0
    assert np.all(got[i][~keep] == 0)
    return d[i, j][keep]


# measured worst relative error on the cases below: TMM 4.3e-14, FEM 3.2e-15; on 1000 more
# trees (seed 99, same generator): TMM 4.9e-14, FEM 3.1e-14
RTOL_UNDAMPED = 1e-12
REFERENCE_CASES = 200


def test_random_trees_match_a_50_digit_reference():
    """200 random trees of 2-12 disks, inertias and stiffnesses log-uniform over six decades.

    Every mode of both back-ends within 1e-12 of the 50-digit reference, relative to its own
    frequency (measured worst: TMM 4.3e-14, FEM 3.2e-15); same count; rigid modes exact.
    19 of the trees span five decades or more in both inertia and stiffness (asserted >= 10);
    their lowest elastic eigenvalue reaches 4.6e-11 of the highest.
    """
    rng = np.random.default_rng(20240601)
    spread = []
    for case in range(REFERENCE_CASES):
        model = random_tree(rng, n_max=12, decades=6.0)
        ref, free = stored_omegas(model)
        elastic = ref > 0
        for solver in (rotortrain.tmm, rotortrain.fem):
            res = solver.modes(model)
            got = np.array([m.omega_rad_s for m in res])
            assert len(got) == len(ref), (solver.__name__, case)
            assert_rigid_modes(res, free, case)
            err = np.abs(got[elastic] - ref[elastic]) / ref[elastic]
            assert np.all(err <= RTOL_UNDAMPED), (solver.__name__, case, err.max())
        J = [d.inertia for d in model.disks]
        k = [s.stiffness for s in model.shafts] or [1.0]
        spread.append(min(max(J) / min(J), max(k) / min(k)))
    # genuinely graded: trees whose inertias and stiffnesses both span five decades or more
    assert sum(x >= 1e5 for x in spread) >= 10


# measured worst relative error over these 30 trees: TMM 3.4e-16, FEM 8.6e-16 (the FEM
# refines every root on the quadratic pencil and certifies it to 1e-9, fem/pencil.py)
RTOL_DAMPED = {"rotortrain.tmm": 1e-12, "rotortrain.fem": 1e-9}
DAMPED_REFERENCE_CASES = 30


def test_random_damped_trees_match_a_50_digit_reference():
    """30 damped random trees of 2-8 disks, two or four decades of inertia and stiffness.

    Every eigenvalue within RTOL_DAMPED of the reference, relative to its own |s|; same count
    (conjugate pairs once, overdamped roots each); rigid modes exact; Im s >= 0.
    The TMM is held to 1e-12 (worst measured 3.4e-16 here, 1.3e-15 over 500 more trees),
    the FEM to the 1e-9 it certifies (issue #13; measured 8.6e-16: before its roots were
    refined on the quadratic pencil, its first-order QZ missed 1e-9 on the damped rigid
    motion of some trees, an absolute error ~ eps max|s|).
    """
    rng = np.random.default_rng(7)
    for case in range(DAMPED_REFERENCE_CASES):
        model = random_tree(rng, n_max=8, damped=True, decades=float(rng.choice([2.0, 4.0])))
        ref, free = stored_eigenvalues(model)
        for solver in (rotortrain.tmm, rotortrain.fem):
            res = solver.modes(model)
            got = np.asarray(res.eigenvalues, complex)
            assert len(got) == len(ref), (solver.__name__, case)
            assert_rigid_modes(res, free, case)
            assert np.all(got.imag >= 0), (solver.__name__, case)
            err = matched_relative_errors(got, ref)
            assert np.all(err <= RTOL_DAMPED[solver.__name__]), (solver.__name__, case, err.max())
        assert rotortrain.tmm.modes(model).diagnostics["certificate_ok"], case


# measured worst TMM vs FEM over the 300 cases: 4.9e-14 (both within 5e-14 of the reference)
RTOL_TMM_FEM = 1e-12


def test_random_trees_give_exactly_the_fem_spectrum():
    """300 trees of 2-40 disks (six decades): TMM = FEM mode by mode, no missed root.

    Same count, count certificate ok, rigid modes exact, every elastic frequency within 1e-12
    relative, and every TMM shape satisfies the FEM matrices (residual 1e-10 of the norms).
    """
    rng = np.random.default_rng(20240601)
    counts = {"bisection_roots": 0, "cancelled_roots": 0, "poles_rejected": 0}
    multiple = 0
    for case in range(CASES):
        model = random_tree(rng)
        tmm, fem = rotortrain.tmm.modes(model), rotortrain.fem.modes(model)
        assert len(tmm) == len(fem), f"case {case}: {len(tmm)} roots, FEM {len(fem)}"
        assert tmm.diagnostics["certificate_ok"], case
        free = not any(d.grounded for d in model.disks)   # a connected tree
        assert_rigid_modes(tmm, free, case)
        assert_rigid_modes(fem, free, case)
        w_t = np.array([m.omega_rad_s for m in tmm])[int(free):]
        w_f = np.array([m.omega_rad_s for m in fem])[int(free):]
        assert np.all(np.abs(w_t - w_f) <= RTOL_TMM_FEM * w_f), case
        M, _, K, E = reduced_matrices(model)[:4]
        for m in tmm:
            x = np.array([m.shape[d] for d in model.disk_ids])
            q = np.linalg.lstsq(E, x, rcond=None)[0]
            r = np.linalg.norm(K @ q - m.omega_rad_s ** 2 * (M @ q))
            assert r <= 1e-10 * (np.linalg.norm(K, 2) + m.omega_rad_s ** 2 * np.linalg.norm(M, 2)) \
                * np.linalg.norm(q), case
        for key in counts:
            counts[key] += tmm.diagnostics[key]
        multiple += sum(r["multiplicity"] > 1 for r in tmm.diagnostics["roots"])
    # the generator really exercised poles, cancellations and multiple roots
    assert counts["poles_rejected"] > 0 and counts["cancelled_roots"] > 0 and multiple > 0

def test_random_damped_trees_match_fem():
    """80 damped trees of 2-20 disks (two or four decades): TMM = FEM, no missed root.

    Same count, count certificate ok, rigid modes exact, Im s >= 0, every eigenvalue within
    the FEM's damped figure RTOL_DAMPED["rotortrain.fem"] (1e-9) relative to its |s| (measured
    worst here 2.0e-15).
    """
    rng = np.random.default_rng(7)
    for case in range(80):
        model = random_tree(rng, n_max=20, damped=True, decades=float(rng.choice([2.0, 4.0])))
        tmm, fem = rotortrain.tmm.modes(model), rotortrain.fem.modes(model)
        assert len(tmm) == len(fem), case
        assert tmm.diagnostics["certificate_ok"], case
        free = not any(d.grounded for d in model.disks)   # a connected tree
        assert_rigid_modes(tmm, free, case)
        assert_rigid_modes(fem, free, case)
        a, b = np.asarray(tmm.eigenvalues, complex), np.asarray(fem.eigenvalues, complex)
        assert np.all(a.imag >= 0), case
        assert np.all(matched_relative_errors(a, b) <= RTOL_DAMPED["rotortrain.fem"]), case


@pytest.mark.parametrize("seed", range(3))
def test_identical_branch_trees_certify_multiplicity(seed):
    """Hubs carrying 2-5 identical (geared) blades: multiplicity = copies - 1."""
    rng = np.random.default_rng(seed)
    copies = int(rng.integers(2, 6))
    disks = [{"id": "hub", "inertia": 3.0}, {"id": "eng", "inertia": 1.0}]
    shafts = [{"id": "se", "between": ["eng", "hub"], "stiffness": 5e4}]
    gears = []
    J, k, n = float(rng.uniform(0.1, 1)), float(rng.uniform(1e3, 1e4)), 2.5
    for c in range(copies):
        disks += [{"id": f"p{c}", "inertia": J}, {"id": f"t{c}", "inertia": J / 3}]
        gears.append({"id": f"g{c}", "between": ["hub", f"p{c}"], "ratio": n})
        shafts.append({"id": f"s{c}", "between": [f"p{c}", f"t{c}"], "stiffness": k})
    model = from_dict({"schema": 1, "name": "blades", "disk": disks, "shaft": shafts,
                       "gear": gears})
    tmm, fem = rotortrain.tmm.modes(model), rotortrain.fem.modes(model)
    np.testing.assert_allclose(tmm.frequencies_hz, fem.frequencies_hz, rtol=1e-9)
    mult = [r["multiplicity"] for r in tmm.diagnostics["roots"]]
    assert max(mult) == copies - 1
