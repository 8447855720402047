"""Huge dampers (issue #13 items 1 and 3): disk and shaft dampers of 1e10 ... 1e30 N m s/rad
on random lumped trees, and huge disk / lag dampers on the bundled rotor models.

A huge damper c on a disk pins it: the roots tend to those of the tree with that disk
grounded plus a fast real root s ~ -c / J (J the disk's inertia; for a shaft damper the
two disks lock, s ~ -c (1/J_a + 1/J_b), and a slow real root ~ -k / c). The first-order QZ
has an absolute error ~ eps c / J on every root, i.e. wrong slow roots (or s = 0 exactly
and NumPy RuntimeWarnings: the fuzzer's cases). Truth: Newton on det(s^2 M + s C + K) in
mpmath (``det_newton_roots`` of the property test; a damper c costs ~ log10(c |s|) digits
of the determinant, so dps grows with it) for the lumped trees; for the rotor models Newton
on the determinant of the FEM's own reduced matrices in mpmath (the TMM raises
ZeroDivisionError on such dampers until its own fix, issue #13 item 2), plus the limits
above. The FEM must give every eigenvalue to 1e-9 of |s|, Re s <= 0, no RuntimeWarning.
Cost: ~7 s CPU warm, mostly the mpmath references (60 ... 120 digits).
"""
import math
import re
import warnings

import mpmath
import numpy as np
import pytest

import rotortrain
from rotortrain.common import RotortrainError, from_dict, with_parameters
from rotortrain.common.edit import replace_element
from rotortrain.fem.modes import reduced_matrices
from rotortrain.models import load_bundled
from test_damped_property import RTOL, _nonzero, det_newton_roots, matched_errors

HUGE = (1e10, 1e15, 1e20, 1e25, 1e30)
TREES = 40


def huge_tree(rng):
    """2-5 disks (1e-3 ... 1e3 kg m^2), shafts 1 ... 1e6 N m/rad, gears, sometimes a
    grounded disk, and one or two dampers from HUGE on a disk or a shaft."""
    n = int(rng.integers(2, 6))
    J = [float(10 ** rng.uniform(-3, 3)) for _ in range(n)]
    disks = [{"id": f"d{i}", "inertia": J[i]} for i in range(n)]
    shafts, gears = [], []
    for i in range(1, n):
        p = int(rng.integers(i))
        if i > 1 and rng.random() < 0.2:
            gears.append({"id": f"g{len(gears)}", "between": [f"d{p}", f"d{i}"],
                          "ratio": float(10 ** rng.uniform(-1, 1))})
            continue
        shafts.append({"id": f"s{len(shafts)}", "between": [f"d{p}", f"d{i}"],
                       "stiffness": float(10 ** rng.uniform(0, 6))})
    places = [("disk", i) for i in range(n)] + [("shaft", j) for j in range(len(shafts))]
    for _ in range(int(rng.integers(1, 3))):
        kind, i = places[int(rng.integers(len(places)))]
        (disks if kind == "disk" else shafts)[i]["damping"] = float(rng.choice(HUGE))
    if rng.random() < 0.3:
        disks[int(rng.integers(n))]["grounded"] = True
    return from_dict({"schema": 1, "name": "huge", "disk": disks, "shaft": shafts,
                      "gear": gears})


def quiet_fem(model):
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # no RuntimeWarning on the way
        return rotortrain.fem.modes(model)


def _largest_damper(model):
    return max([d.damping for d in model.disks] + [s.damping for s in model.shafts]
               + [max(r.lag_damper) for r in model.rotors] + [1.0])


def test_huge_dampers_on_lumped_trees():
    """TREES random trees with dampers 1e10 ... 1e30: every FEM eigenvalue within 1e-9 of
    the mpmath truth relative to its own |s|, Re s <= 0, the count complete."""
    rng = np.random.default_rng(1313)
    sizes = set()
    for t in range(TREES):
        model = huge_tree(rng)
        got = _nonzero(quiet_fem(model))
        c = _largest_damper(model)
        sizes.add(c)
        ref = det_newton_roots(model, got, dps=60 + 2 * int(math.log10(c)), digits=40)
        err = matched_errors(got, ref)
        assert err is not None and np.all(err <= RTOL), (t, err)
        assert np.all(got.real <= 0.0), t
    assert sizes == set(HUGE)


@pytest.mark.parametrize("c", HUGE)
def test_disk_damper_pins_the_disk(c):
    """3-disk chain (1, 0.5, 2 kg m^2; 400, 900 N m/rad), damper c on the middle disk:
    the oscillations tend to those of the chain with that disk grounded (the end disks on
    their own shafts: sqrt(400 / 1) and sqrt(900 / 2) 1/s) and the fast real root to
    -c / 0.5 (relative corrections ~ k / (c |s|)), all certified against mpmath."""
    model = from_dict({"schema": 1, "name": "pin", "gear": [],
                       "disk": [{"id": "a", "inertia": 1.0},
                                {"id": "b", "inertia": 0.5, "damping": c},
                                {"id": "d", "inertia": 2.0}],
                       "shaft": [{"id": "s1", "between": ["a", "b"], "stiffness": 400.0},
                                 {"id": "s2", "between": ["b", "d"], "stiffness": 900.0}]})
    got = _nonzero(quiet_fem(model))
    ref = det_newton_roots(model, got, dps=60 + 2 * int(math.log10(c)), digits=40)
    assert np.all(matched_errors(got, ref) <= RTOL)
    fast = got[got.imag == 0]
    assert len(fast) == 1 and abs(fast[0] / (-c / 0.5) - 1) < 1e-6
    osc = np.sort(got[got.imag > 0].imag)
    assert np.allclose(osc, [math.sqrt(400.0), math.sqrt(450.0)], rtol=1e-6)
    assert np.all(got.real <= 0.0)


def fem_matrix_roots(model, guesses, zeros, dps):
    """Newton on det(s^2 M + s C + K) of the FEM's own reduced MCS matrices (floats taken
    exactly) in ``dps`` digits from each guess; asserted distinct and complete."""
    M, C, K, _, _ = reduced_matrices(model)
    n = M.shape[0]
    with mpmath.workdps(dps):
        Mm, Cm, Km = (mpmath.matrix(A.tolist()) for A in (M, C, K))
        roots = []
        for g in guesses:
            z = mpmath.mpf(g.real) if g.imag == 0 else mpmath.mpc(g.real, g.imag)
            for _ in range(40):
                Q = z * z * Mm + z * Cm + Km
                D = 2 * z * Mm + Cm
                step = 1 / sum((mpmath.inverse(Q) * D)[i, i] for i in range(n))
                z -= step
                if abs(step) <= mpmath.mpf(10) ** -35 * abs(z):
                    break
            else:
                raise AssertionError(f"Newton did not converge from {g}")
            assert all(abs(z - r) > mpmath.mpf(10) ** -20 * abs(z) for r in roots)
            roots.append(z)
        assert sum(2 if abs(mpmath.im(r)) > 1e-30 * abs(r) else 1 for r in roots) == 2 * n - zeros
        return np.array([complex(r) for r in roots])


ROTOR_CASES = [("leadlag_validation", "engine", "damping", c) for c in (1e10, 1e16, 1e25)] + [
    ("leadlag_validation", "hub", "damping", 1e20),
    ("leadlag_validation", "r1", "lag_damper", 1e12),
    ("leadlag_validation", "r1", "lag_damper", 1e20),
    ("xv15_config1", "r2", "lag_damper", 1e15)]


@pytest.mark.parametrize("name, element, field, c", ROTOR_CASES)
def test_huge_dampers_on_rotor_models(name, element, field, c):
    """Bundled rotor models with a huge disk or lag damper: every FEM eigenvalue (the
    certified first-order path, fem/pencil_dense.py) within 1e-9 of Newton in mpmath on
    the FEM's reduced matrices, Re s <= 0, no RuntimeWarning; the fuzzer's cases."""
    base = load_bundled(name)
    value = c if field == "damping" else (c,) * base.rotors[0].blades
    model = replace_element(base, element, **{field: value})
    res = quiet_fem(model)
    assert_equals_matrix_roots(model, res, 1 if field == "damping" else 2, c)



def assert_equals_matrix_roots(model, res, free_zeros, c):
    """Every elastic FEM root within RTOL of Newton in mpmath on the FEM's own matrices
    (free_zeros rigid zero roots on a free model: 1 with a ground damper, 2 without; digits
    grow with the damper c), and Re s <= 0."""
    got = _nonzero(res)
    zeros = free_zeros if any(res.rigid_body) else 0
    ref = fem_matrix_roots(model, got, zeros, dps=50 + 2 * int(math.log10(c)))
    err = matched_errors(got, ref)
    assert err is not None and np.all(err <= RTOL), err
    assert np.all(got.real <= 0.0)

FUZZER_CASES = [("xv15_config2_drivetrain", "disk", 5, 1e15),   # the fuzzer's #13 item 3
                ("leadlag_validation", "disk", 0, 1e16),        # xfails (RuntimeWarnings)
                ("leadlag_validation", "disk", 0, 1e25),
                ("leadlag_validation", "shaft", 0, 1e14),       # shaft dampers: certified
                ("leadlag_validation", "shaft", 0, 1e19),       # in twist coordinates
                ("xv15_config1_table7", "disk", 5, 1e28)]       # refused, the root named


@pytest.mark.parametrize("name, kind, index, c", FUZZER_CASES)
def test_fuzzer_huge_damper_cases(name, kind, index, c):
    """The fuzzer's huge dampers on bundled models: either every eigenvalue within 1e-9 of
    Newton in mpmath on the FEM's matrices with Re s <= 0, or a refusal naming the least
    accurate root (exit 2 in the CLI), never a RuntimeWarning. xv15_config1_table7 with a
    1e28 damper on PG2 is refused today (7 of 17 roots certified)."""
    base = load_bundled(name)
    el = (base.disks if kind == "disk" else base.shafts)[index]
    model = replace_element(base, el.id, damping=c)
    try:
        res = quiet_fem(model)
    except RotortrainError as exc:
        assert re.search(r"\d+ of \d+ eigenvalues certified to 1e-09 relative; the least "
                         r"accurate root s = .* Hz\) has an estimated relative error", str(exc))
        assert (name, c) == ("xv15_config1_table7", 1e28), str(exc)   # the only one today
        return
    assert_equals_matrix_roots(model, res, 1 if kind == "disk" else 2, c)


@pytest.mark.parametrize("name", ["leadlag_validation", "xv15_config1", "xv15_config2_table7"])
def test_gyroscopic_rotor_roots_never_read_unstable(name):
    """mbc (gyroscopic, first-order): a root whose Re s is below its own certified
    accuracy reads Re s = 0, never > 0 (leadlag_validation at 565 rpm gave +1.7e-15 on
    its 15.88 Hz mode); with a disk damper of 1e12 on the first disk too."""
    base = load_bundled(name)
    for model in (base, replace_element(base, base.disks[0].id, damping=1e12)):
        for rpm in (458.0, 565.0):
            s = np.asarray(quiet_fem_mbc(model, rpm).s)
            assert np.all(s.real <= 0.0), (name, rpm, s[s.real > 0])


def quiet_fem_mbc(model, rpm):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return rotortrain.fem.modes(model, rpm=rpm, rotor="mbc")


def test_fem_sensitivity_of_a_slow_damper_root():
    """leadlag_validation with a lag damper of 1e12 N m s/rad: the slow root s ~ -k/c
    (-2.4e-6 1/s) next to the rigid zero. Its ds/dk_xi (-1/c = -1e-12) by eq. 14 on the
    quadratic pencil equals a central difference of the certified fem.modes root and the
    TMM's forward-mode value to 1e-6 (the state-space bordered solve gave -1e-31: its
    absolute error eps ||A|| swamps |s|)."""
    base = rotortrain.load("leadlag_validation")
    key = f"{base.rotors[0].id}.k_xi"
    model = with_parameters(base, {f"{base.rotors[0].id}.c_xi": 1.0e12})
    fem = rotortrain.fem.sensitivity(model, params=["k_xi"])
    tmm = rotortrain.tmm.sensitivity(model, params=["k_xi"])
    j = fem.sensitivity_parameters.index(key)
    i = int(np.argmin(np.abs(fem.s - (-2.4318e-6))))
    v = fem.parameter_values[j]
    h = 1e-5 * v
    fd = (rotortrain.fem.modes(with_parameters(model, {key: v + h})).s[i]
          - rotortrain.fem.modes(with_parameters(model, {key: v - h})).s[i]) / (2.0 * h)
    got = fem.ds[i, j]
    assert abs(got - fd) <= 1e-6 * abs(fd)
    assert abs(got - tmm.ds[i, tmm.sensitivity_parameters.index(key)]) <= 1e-6 * abs(fd)
    assert abs(fd + 1.0e-12) <= 1e-6 * 1.0e-12
