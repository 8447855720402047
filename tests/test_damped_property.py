"""Damped property test (issue #13): random damped geared trees graded over 12 decades.

1 200 trees per run (fixed seeds) of 2-5 disks: inertias 1e-6 ... 1e6 kg m^2, stiffnesses
1 ... 1e12 N m/rad, gears (ratios 0.03 ... 30), grounded disks (one or two), shaft dampers
light, near-critical (within 3e-5 ... 3e-2 of the local critical value 2 sqrt(k mu)) and
overdamped (up to 1e6 x critical), disk dampers to ground. Truth is a 40-digit reference
per tree built here from the description alone: the polynomial det(s^2 M + s C + K) of the
minimal coordinates (``reference_matrices`` of test_tmm_random_trees, mpmath), every float
root that either back-end returns refined on it by Newton in mpmath, and the refined roots
checked distinct and complete (their count, a complex pair counting twice, is the degree
less the rigid-body zeros; a missing one is searched by mpmath.polyroots). Both back-ends
are held to it eigenvalue by eigenvalue, relative to each eigenvalue's own |s|, and to
each other; Re s <= 0 on every mode of both (a passive tree: no mode may read as unstable).
"""
import math
import warnings

import mpmath
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import rotortrain
from rotortrain.common import RotortrainError, from_dict
from test_tmm_random_trees import reference_matrices

TREES = 1200
SEEDS = (1301, 1302, 1303)             # TREES / len(SEEDS) trees each
RTOL = 1e-9                            # the issue's figure: every eigenvalue, relative to |s|
DPS = 40


def damped_tree(rng):
    """A random damped tree of 2-5 disks graded over 12 decades (module docstring)."""
    n = int(rng.integers(2, 6))
    J = [float(10 ** rng.uniform(-6, 6)) for _ in range(n)]
    disks = [{"id": f"d{i}", "inertia": J[i]} for i in range(n)]
    shafts, gears = [], []
    for i in range(1, n):
        p = int(rng.integers(i))
        if rng.random() < 0.25:
            gears.append({"id": f"g{len(gears)}", "between": [f"d{p}", f"d{i}"],
                          "ratio": float(10 ** rng.uniform(-1.5, 1.5))})
            continue
        k = float(10 ** rng.uniform(0, 12))
        sh = {"id": f"s{len(shafts)}", "between": [f"d{p}", f"d{i}"], "stiffness": k}
        crit = 2.0 * math.sqrt(k * J[p] * J[i] / (J[p] + J[i]))
        kind = rng.choice(["none", "light", "near", "over"], p=[0.25, 0.25, 0.25, 0.25])
        if kind == "light":
            sh["damping"] = crit * float(10 ** rng.uniform(-6, -1))
        elif kind == "near":
            sh["damping"] = crit * (1.0 + float(rng.choice([-1.0, 1.0]))
                                    * float(10 ** rng.uniform(-4.5, -1.5)))
        elif kind == "over":
            sh["damping"] = crit * float(10 ** rng.uniform(0.3, 6))
        shafts.append(sh)
    for i in range(n):
        if rng.random() < 0.2 and shafts:
            k = shafts[int(rng.integers(len(shafts)))]["stiffness"]
            disks[i]["damping"] = 2.0 * math.sqrt(k * J[i]) * float(10 ** rng.uniform(-4, 3))
    if rng.random() < 0.35:
        for i in rng.choice(n, size=int(rng.integers(1, 3)) if n > 2 else 1, replace=False):
            disks[int(i)]["grounded"] = True
    if not any("damping" in x for x in shafts + disks):
        disks[int(rng.integers(n))]["damping"] = 2.0 * math.sqrt(J[0]) * 10.0
    _keep_one_free(disks, gears)
    return from_dict({"schema": 1, "name": "damped_random", "disk": disks, "shaft": shafts,
                      "gear": gears})


def _keep_one_free(disks, gears):
    """Unground the disks of a tree whose every disk is grounded or geared to a grounded
    one (validation refuses it: nothing is free to move), without another random draw."""
    group = {d["id"]: d["id"] for d in disks}

    def root(x):
        while group[x] != x:
            x = group[x]
        return x

    for g in gears:
        group[root(g["between"][0])] = root(g["between"][1])
    held = {root(d["id"]) for d in disks if d.get("grounded")}
    if all(root(d["id"]) in held for d in disks):
        for d in disks:
            d.pop("grounded", None)


def trees():
    """(name, model) of every tree of the run, name = 'seed/index'."""
    out = []
    for seed in SEEDS:
        rng = np.random.default_rng(seed)
        out += [(f"{seed}/{i}", damped_tree(rng)) for i in range(TREES // len(SEEDS))]
    return out


def _poly_mul(a, b):
    out = [mpmath.mpf(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        if x:
            for j, y in enumerate(b):
                out[i + j] += x * y
    return out


def _poly_add(a, b, sign=1):
    n = max(len(a), len(b))
    a, b = a + [mpmath.mpf(0)] * (n - len(a)), b + [mpmath.mpf(0)] * (n - len(b))
    return [x + sign * y for x, y in zip(a, b)]


def characteristic_polynomial(M, C, K):
    """Coefficients (lowest first) of det(s^2 M + s C + K), M diagonal, by cofactor
    expansion on polynomial entries (n <= 5: at most 120 products)."""
    n = len(M)
    entry = [[[K[i, j], C[i, j], M[i] if i == j else mpmath.mpf(0)] for j in range(n)]
             for i in range(n)]
    memo = {}

    def det(row, cols):
        if row == n:
            return [mpmath.mpf(1)]
        key = (row, cols)
        if key not in memo:
            acc, sign = [mpmath.mpf(0)], 1
            for j in range(n):
                if cols >> j & 1:
                    acc = _poly_add(acc, _poly_mul(entry[row][j], det(row + 1, cols & ~(1 << j))),
                                    sign)
                    sign = -sign
            memo[key] = acc
        return memo[key]

    return det(0, (1 << n) - 1)


def _newton(coeffs, z):
    """Newton on the polynomial from z; the root or None if it does not converge."""
    dc = [i * c for i, c in enumerate(coeffs)][1:]
    for _ in range(60):
        p = mpmath.polyval(coeffs, z, asc=True)
        dp = mpmath.polyval(dc, z, asc=True)
        if dp == 0:
            return None
        step = p / dp
        z = z - step
        if abs(step) <= mpmath.mpf(10) ** (8 - DPS) * abs(z):
            return z
    return None


def reference_roots(model, guesses):
    """Every non-zero root of det(s^2 M + s C + K) with Im >= 0, to DPS digits, from float
    guesses (refined by Newton, checked distinct and complete; polyroots if incomplete)."""
    with mpmath.workdps(DPS):
        M, C, K, free = reference_matrices(model)
        n = len(M)
        coeffs = characteristic_polynomial(M, C, K)
        zeros = 0
        if free:                         # the rigid-body zeros: s^2 (undamped) or s (damped)
            zeros = 1 if any(d.damping > 0 for d in model.disks) else 2
        scale = max(abs(c) for c in coeffs)
        assert all(abs(c) <= mpmath.mpf(10) ** (10 - DPS) * scale for c in coeffs[:zeros])
        coeffs = coeffs[zeros:]
        degree = 2 * n - zeros
        roots = []
        for g in guesses:
            start = mpmath.mpf(g.real) if g.imag == 0 else mpmath.mpc(g.real, g.imag)
            z = _newton(coeffs, start)
            if z is None and g.imag == 0:       # a complex pair reported as two real roots
                z = _newton(coeffs, mpmath.mpc(g.real, 1e-6 * abs(g.real)))
            if z is None:
                continue
            if abs(mpmath.im(z)) <= mpmath.mpf(10) ** (10 - DPS) * abs(z):
                z = mpmath.re(z)
            if mpmath.im(z) < 0:
                z = mpmath.conj(z)
            if all(abs(z - r) > mpmath.mpf(10) ** (15 - DPS) * abs(z) for r in roots):
                roots.append(z)

        def count(rs):
            return sum(2 if mpmath.im(r) != 0 else 1 for r in rs)

        if count(roots) != degree:
            allr = mpmath.polyroots(coeffs, maxsteps=400, extraprec=400, asc=True)
            roots = [mpmath.re(r) if abs(mpmath.im(r)) <= mpmath.mpf(10) ** (10 - DPS) * abs(r)
                     else r for r in allr if mpmath.im(r) >= 0 or
                     abs(mpmath.im(r)) <= mpmath.mpf(10) ** (10 - DPS) * abs(r)]
        assert count(roots) == degree, (count(roots), degree)
        for i, a in enumerate(roots):                 # distinct (the generator has no
            for b in roots[:i]:                       # identical branches)
                assert abs(a - b) > mpmath.mpf(10) ** (20 - DPS) * abs(a)
        return np.array([complex(r) for r in roots]), free


def matched_errors(got, ref):
    """|got - ref| / |ref| per reference root, paired by a best assignment."""
    if len(got) != len(ref):
        return None
    d = np.abs(got[:, None] - ref[None, :]) / np.abs(ref)[None, :]
    i, j = linear_sum_assignment(np.minimum(d, 1e6))
    return d[i, j]


def _nonzero(result):
    s = np.asarray(result.s, complex)
    return s[~np.asarray(result.rigid_body)]


# trees on which the TMM kernel gave Re s > 0 (+1e-35 ... +3e-26 |s|, measured) on a mode that
# no damper moves (true Re s = 0; the FEM gives 0 or -1e-88): a wrong sign below its own
# accuracy. tmm.modes now projects such roots of a passive tree onto Re s = 0 (exactly true:
# Re s <= 0 for M > 0, C >= 0, K >= 0; tmm/_diagnostics.py::project_passive) and refuses a
# positive Re s beyond 1e-9 |s|; held below on every tree, these named ones included
TMM_POSITIVE_RE = ("1301/36", "1301/38", "1301/54", "1301/102", "1301/145", "1301/150",
                   "1301/191", "1301/197", "1302/10", "1302/84", "1303/39", "1303/75",
                   "1303/80", "1303/112", "1303/269")


def _run():
    rows = []
    for name, model in trees():
        fem = rotortrain.fem.modes(model)
        try:
            tmm = rotortrain.tmm.modes(model)
            tmm_err = None
        except (ZeroDivisionError, RotortrainError, FloatingPointError, ValueError) as e:
            tmm, tmm_err = None, f"{type(e).__name__}: {e}"
        guesses = list(_nonzero(fem)) + ([] if tmm is None else list(_nonzero(tmm)))
        ref, free = reference_roots(model, guesses)
        rows.append((name, model, fem, tmm, tmm_err, ref, free))
    return rows


_ROWS = []


def rows():
    if not _ROWS:
        _ROWS.extend(_run())
    return _ROWS


def test_the_trees_are_graded_geared_and_damped_every_way():
    """The generator exercises what the issue names: >= 10 decades, gears, grounded disks,
    overdamped and near-critical dampers (counted on the run)."""
    spread = gear = grounded = over = near = 0
    for _, model, *_ in rows():
        J = [d.inertia for d in model.disks]
        k = [s.stiffness for s in model.shafts] or [1.0]
        spread += max(max(J) / min(J), max(k) / min(k)) >= 1e10
        gear += bool(model.gears)
        grounded += any(d.grounded for d in model.disks)
        for s in model.shafts:
            a, b = (model.disk(x).inertia for x in s.between)
            crit = 2.0 * math.sqrt(s.stiffness * a * b / (a + b))
            over += s.damping > 2.0 * crit
            near += 0 < abs(s.damping / crit - 1.0) < 0.05
    assert len(rows()) >= 1000
    assert spread >= 100 and gear >= 200 and grounded >= 200 and over >= 200 and near >= 200


def test_fem_matches_the_reference_on_every_tree():
    """Every FEM eigenvalue within 1e-9 of the reference relative to its own |s|, the count
    complete, Re s <= 0, and the reported backward error / error estimate consistent."""
    worst = 0.0
    for name, model, fem, _, _, ref, free in rows():
        got = _nonzero(fem)
        assert int(np.sum(fem.rigid_body)) == int(free), name
        assert np.all(got.real <= 0.0) and np.all(got.imag >= 0.0), name
        err = matched_errors(got, ref)
        assert err is not None, (name, len(got), len(ref))
        assert np.all(err <= RTOL), (name, float(err.max()))
        worst = max(worst, float(err.max(initial=0.0)))
        d = fem.diagnostics
        if d["first_order"]:         # (a damper on a grounded disk only: undamped modes)
            # measured worst backward error 1.3e-14 over the 4 121 modes of the run
            assert d["max_error_estimate"] <= RTOL and d["max_backward_error"] <= 1e-13, name
            assert len(d["backward_errors"]) == len(fem.s)
    print(f"FEM worst relative error {worst:.2g}")


def test_tmm_matches_the_reference_on_every_tree():
    """Every TMM eigenvalue within 1e-9 of the reference relative to its own |s|, the count
    complete, on every tree."""
    failures = {}
    for name, model, _, tmm, tmm_err, ref, free in rows():
        if tmm is None:
            failures[name] = tmm_err
            continue
        err = matched_errors(_nonzero(tmm), ref)
        if err is None or not np.all(err <= RTOL):
            failures[name] = "count" if err is None else f"error {float(err.max()):.2g}"
    assert not failures, failures


def test_tmm_never_reads_unstable():
    """Re s <= 0 on every TMM mode of every tree (a passive model never looks unstable)."""
    bad = [name for name, _, _, tmm, _, _, _ in rows()
           if tmm is not None and np.any(_nonzero(tmm).real > 0)]
    assert not bad, bad


@pytest.mark.parametrize("tree", TMM_POSITIVE_RE)
def test_tmm_sign_on_undamped_modes(tree):
    """The trees where the kernel gave a (tiny) positive Re s: Re s <= 0, certified, and any
    projected root was round-off (<= 1e-9 |s|); the eigenvalues there are within 1e-9 of the
    reference (test_tmm_matches_the_reference_on_every_tree)."""
    row = next(r for r in rows() if r[0] == tree)
    assert np.all(_nonzero(row[3]).real <= 0.0), tree
    d = row[3].diagnostics
    assert d["certificate_ok"], tree
    assert d.get("passive_projection", {"beyond_round_off": 0})["beyond_round_off"] == 0


def test_fem_and_tmm_agree():
    """FEM = TMM eigenvalue by eigenvalue (2e-9: both within 1e-9 of the reference)."""
    for name, _, fem, tmm, _, _, _ in rows():
        if tmm is None:
            continue
        err = matched_errors(_nonzero(fem), _nonzero(tmm))
        assert err is not None and np.all(err <= 2 * RTOL), name


# --- the issue's examples (#13 items 1 and 3), truth by Newton on det Q(s) in mpmath -------

def det_newton_roots(model, guesses, dps=40, digits=None):
    """Every non-zero root (Im >= 0) of det(s^2 M + s C + K), to ``digits`` digits (default
    dps - 10) in ``dps``-digit arithmetic: each float guess refined by Newton on the
    determinant (d log det / ds = tr(Q^-1 Q'), mpmath LU), the refined roots asserted
    distinct and complete (count = 2n less the rigid zeros). A huge damper c costs about
    log10(c |s|) digits of the determinant near a slow root: raise dps, not the tolerance."""
    digits = dps - 10 if digits is None else digits
    with mpmath.workdps(dps):
        M, C, K, free = reference_matrices(model)
        n = len(M)

        def Q(s, d=0):
            return mpmath.matrix([[(s * s * M[i] if i == j else 0) + s * C[i, j] + K[i, j]
                                   if d == 0 else (2 * s * M[i] if i == j else 0) + C[i, j]
                                   for j in range(n)] for i in range(n)])

        roots = []
        for g in guesses:
            z = mpmath.mpf(g.real) if g.imag == 0 else mpmath.mpc(g.real, g.imag)
            for _ in range(40):
                try:
                    inv = mpmath.inverse(Q(z))
                except ZeroDivisionError:               # Q(z) exactly singular: a root
                    break
                D = Q(z, 1)
                step = 1 / sum(inv[i, j] * D[j, i] for i in range(n) for j in range(n))
                z -= step
                if abs(step) <= mpmath.mpf(10) ** (-digits) * abs(z):
                    break
            else:
                raise AssertionError(f"Newton did not converge from {g}")
            if abs(mpmath.im(z)) <= mpmath.mpf(10) ** (10 - dps) * abs(z):
                z = mpmath.re(z)
            assert all(abs(z - r) > mpmath.mpf(10) ** (20 - dps) * abs(z) for r in roots)
            roots.append(z)
        zeros = (1 if any(d.damping > 0 for d in model.disks) else 2) if free else 0
        assert sum(2 if mpmath.im(r) else 1 for r in roots) == 2 * n - zeros
        return np.array([complex(r) for r in roots])


def chain(J, k, shaft_c=None, disk_c=None):
    disks = [{"id": f"d{i}", "inertia": float(j)} for i, j in enumerate(J)]
    shafts = [{"id": f"s{i}", "between": [f"d{i}", f"d{i + 1}"], "stiffness": float(x)}
              for i, x in enumerate(k)]
    for i, c in enumerate(shaft_c or []):
        if c:
            shafts[i]["damping"] = float(c)
    for i, c in enumerate(disk_c or []):
        if c:
            disks[i]["damping"] = float(c)
    return from_dict({"schema": 1, "name": "chain", "disk": disks, "shaft": shafts, "gear": []})


def assert_fem_equals_truth(model, method="mcs"):
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # no RuntimeWarning on the way
        res = rotortrain.fem.modes(model, method=method)
    got = _nonzero(res)
    ref = det_newton_roots(model, got)
    err = matched_errors(got, ref)
    assert err is not None and np.all(err <= RTOL), err
    assert np.all(got.real <= 0.0)
    return res, got, ref


@pytest.mark.parametrize("method", ["mcs", "rcs"])
def test_issue_example_graded_chain(method):
    """3-disk chain 1e-5 / 1e5 / 1e4 kg m^2, 5e11 and 4e6 N m/rad, one shaft damper 1e4:
    mode 3 at 35 588 127.17 Hz with Re s = -5e-12 (the FEM gave 35 588 121.14 Hz, Re s
    +0.56, with a residual of 1.8e-17); Re s to 1e-6 of itself, the rest to 1e-9 of |s|."""
    res, got, ref = assert_fem_equals_truth(chain([1e-5, 1e5, 1e4], [5e11, 4e6], [0, 1e4]),
                                            method)
    top = ref[np.argmax(np.abs(ref))]
    assert abs(top.imag / (2 * math.pi) - 35588127.17) < 0.01
    assert -5.1e-12 < top.real < -4.9e-12
    mine = got[np.argmax(np.abs(got))]
    assert abs(mine.real - top.real) <= 1e-6 * abs(top.real)
    assert res.diagnostics["max_backward_error"] < 1e-15


@pytest.mark.parametrize("c", [1e16, 1e20])
def test_issue_example_huge_shaft_damper(c):
    """3-disk chain with one shaft damper of 1e16 / 1e20 N m s/rad: the oscillation at
    4.5016 Hz (the damper locks two disks), stable, plus the fast and slow real damper roots
    and nothing else (the FEM gave 4.1796 Hz with Re s = +0.022, or spurious real roots)."""
    _, got, ref = assert_fem_equals_truth(chain([1.0, 0.5, 0.5], [400.0, 400.0], [0, c]))
    assert len(got) == 3                               # pair, fast and slow real roots
    osc = got[got.imag > 0]
    assert len(osc) == 1 and abs(osc[0].imag / (2 * math.pi) - 4.5016) < 1e-4


@pytest.mark.parametrize("where", ["disk", "shaft"])
def test_wide_range_chain_damping_001(where):
    """10-disk chain with inertias 1e-9 ... 1e9 kg m^2 (1 N m/rad shafts), damping 0.01 on
    every disk or shaft (#13 item 3: the FEM refused with 'not finite' and NumPy
    RuntimeWarnings): every eigenvalue to 1e-9 of the 40-digit truth, no warning."""
    n = 10
    c = [0.01] * n
    model = chain(np.logspace(-9, 9, n), [1.0] * (n - 1),
                  shaft_c=c[:n - 1] if where == "shaft" else None,
                  disk_c=c if where == "disk" else None)
    assert_fem_equals_truth(model)


@pytest.mark.parametrize("copies", [2, 3, 4])
@pytest.mark.parametrize("c", [1.0, 50.0, 1e4])
def test_identical_damped_branches_keep_every_multiple_root(copies, c):
    """A hub carrying 2-4 identical damped geared branches: each branch root of multiplicity
    copies - 1 is listed that many times (independent shapes), light to overdamped; FEM =
    TMM to 1e-9 (a multiple root has no Newton reference: the TMM certifies its count)."""
    disks = [{"id": "hub", "inertia": 3.0, "damping": 0.5}, {"id": "eng", "inertia": 1.0}]
    shafts = [{"id": "se", "between": ["eng", "hub"], "stiffness": 5e4}]
    gears = []
    for i in range(copies):
        disks += [{"id": f"p{i}", "inertia": 0.4}, {"id": f"t{i}", "inertia": 0.1}]
        gears.append({"id": f"g{i}", "between": ["hub", f"p{i}"], "ratio": 2.5})
        shafts.append({"id": f"s{i}", "between": [f"p{i}", f"t{i}"], "stiffness": 3e3,
                       "damping": c})
    model = from_dict({"schema": 1, "name": "branches", "disk": disks, "shaft": shafts,
                       "gear": gears})
    fem, tmm = rotortrain.fem.modes(model), rotortrain.tmm.modes(model)
    err = matched_errors(_nonzero(fem), _nonzero(tmm))
    assert err is not None and np.all(err <= RTOL)
    s = _nonzero(fem)
    assert max(int(np.sum(np.abs(s - z) <= 1e-9 * abs(z))) for z in s) == copies - 1


def test_exactly_critical_damper_is_refused_naming_the_root():
    """c = 2 sqrt(k J) exactly: a defective double root s = -sqrt(k/J), whose eigenvalue
    moves by the square root of any perturbation, cannot be certified to 1e-9: refused with
    the root named; 1e-8 off critical it is two certified real roots (FEM = TMM to 1e-9)."""
    def model(c):
        return from_dict({"schema": 1, "name": "crit", "gear": [],
                          "disk": [{"id": "g", "inertia": 1.0, "grounded": True},
                                   {"id": "d", "inertia": 1.0}],
                          "shaft": [{"id": "s", "between": ["g", "d"], "stiffness": 1.0,
                                     "damping": c}]})
    with pytest.raises(RotortrainError, match=r"0 of 2 eigenvalues certified .* s = -1 "):
        rotortrain.fem.modes(model(2.0))
    near = model(2.0 * (1 + 1e-8))
    fem = _nonzero(rotortrain.fem.modes(near))
    assert len(fem) == 2 and np.all(fem.imag == 0.0)
    assert np.all(matched_errors(fem, _nonzero(rotortrain.tmm.modes(near))) <= RTOL)
