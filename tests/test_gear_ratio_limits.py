"""Extreme gear ratios (issue 13 item 5): the product of the gear ratios along any path of the
tree is refused beyond common.topology.GEAR_PRODUCT_LIMIT (one check in validation, both
back-ends), and both back-ends are right up to it.

Truth: the exact characteristic polynomial of the reduced matrices written out here from the
description (one coordinate per gear-locked group, angle(disk) = f x q with f the product of
the ratios from the group's heavy end, seed eq. 4-7, in fractions), its roots in mpmath at 50
digits (tests/test_tmm_large_dampers.py::reference_roots). No back-end code.
"""
from fractions import Fraction

import pytest

import rotortrain
from rotortrain.cli import main
from rotortrain.common import ModelError, from_dict
from rotortrain.common.topology import GEAR_PRODUCT_LIMIT

from test_tmm_large_dampers import assert_matches, reference_roots, toml_text


def geared_chain(gears, ratio, J_heavy=1.0, J_light=1.0, k=1.0e6, c=0.0, heavy_first=True,
                 at_heavy=True):
    """d1 -g- d2 -g- ... -g- d(gears+1) (every gear `ratio`: angle(d_i+1) = ratio x angle(d_i)),
    a shaft s1 (k, c) from the heavy or the light end to disk x, a shaft s2 (1e6) from d3
    (or the last disk) to y.
    Returns (model dict, reduced (M, C, K) in fractions over (group, x, y))."""
    n = gears + 1
    mid = min(2, n - 1)
    ids = [f"d{i}" for i in range(1, n + 1)]
    J = [1.0] * n
    heavy = n - 1 if abs(ratio) > 1 else 0             # the largest angle factor
    light = 0 if heavy else n - 1
    J[heavy], J[light] = J_heavy, J_light
    disks = [{"id": i, "inertia": j} for i, j in zip(ids, J)]
    disks += [{"id": "x", "inertia": 1.0}, {"id": "y", "inertia": 1.0}]
    gear = [{"id": f"g{i}", "between": [ids[i - 1], ids[i]], "ratio": ratio}
            for i in range(1, n)]
    a = ids[heavy] if at_heavy else ids[light]
    shafts = [{"id": "s1", "between": [a, "x"], "stiffness": k, "damping": c},
              {"id": "s2", "between": [ids[mid], "y"], "stiffness": 1.0e6}]
    if not heavy_first:
        disks, gear = disks[::-1], gear[::-1]
    data = {"schema": 1, "name": "geared", "disk": disks, "shaft": shafts, "gear": gear}
    r = Fraction(ratio)
    f = [r ** (i - heavy) for i in range(n)]           # relative to the heavy end: |f| <= 1
    fa, f3 = f[ids.index(a)], f[mid]
    M = [[sum(Fraction(j) * x * x for j, x in zip(J, f)), 0, 0], [0, 1, 0], [0, 0, 1]]
    K = [[Fraction(k) * fa * fa + Fraction(10 ** 6) * f3 * f3, -Fraction(k) * fa,
          -Fraction(10 ** 6) * f3],
         [-Fraction(k) * fa, Fraction(k), 0], [-Fraction(10 ** 6) * f3, 0, Fraction(10 ** 6)]]
    C = [[Fraction(c) * fa * fa, -Fraction(c) * fa, 0], [-Fraction(c) * fa, Fraction(c), 0],
         [0, 0, 0]]
    return data, (M, C, K)


def test_six_gears_of_1e30_are_refused_naming_the_gears_and_the_product(model_file, capsys):
    """The issue's case: FEM ValueError (infs) and TMM IndexError before; now one ModelError
    from validation, exit 2 from every verb on both back-ends, no traceback."""
    data, _ = geared_chain(6, 1e30)
    with pytest.raises(ModelError) as err:
        from_dict(data)
    msg = str(err.value)
    assert "gears g1, g2, g3, g4, g5, g6" in msg and "1e+180" in msg and "field 'ratio'" in msg


def test_six_gears_cli_exit_2_on_every_verb(model_file, capsys):
    path = model_file(toml_text(geared_chain(6, 1e30)[0]))
    for argv in (["validate", path], ["modes", path], ["modes", path, "--solver", "tmm"],
                 ["sensitivity", path, "--solver", "tmm"], ["roots", path]):
        assert main(argv) == 2, argv
        out = capsys.readouterr()
        assert "Traceback" not in out.err and "gears g1, g2, g3, g4, g5, g6" in out.err


def test_limit_is_inclusive_and_just_beyond_is_refused():
    """4 gears of 1e15 multiply to exactly the limit (accepted); of 10^15.05, refused."""
    assert GEAR_PRODUCT_LIMIT == 1e60
    from_dict(geared_chain(4, 1e15)[0])
    from_dict(geared_chain(4, 1e-15)[0])
    with pytest.raises(ModelError, match=r"1e\+60\.2 .*gears g1, g2, g3, g4"):
        from_dict(geared_chain(4, 10 ** 15.05)[0])
    with pytest.raises(ModelError, match=r"gears g1, g2, g3"):
        from_dict(geared_chain(3, 1e30)[0])


CASES = [dict(J_heavy=1.0, J_light=1.0), dict(J_heavy=1e30, J_light=1e-30, k=1e30),
         dict(J_heavy=1e-30, J_light=1e30, k=1e30), dict(J_heavy=1e30, J_light=1.0,
                                                         k=1e30, at_heavy=False)]


@pytest.mark.parametrize("ratio", [1e15, 1e-15])
@pytest.mark.parametrize("heavy_first", [True, False])
@pytest.mark.parametrize("case", range(len(CASES)))
def test_at_the_limit_both_back_ends_match_mpmath(ratio, heavy_first, case):
    """Products of 1e60 (the limit), inertias and stiffnesses at the ends of their
    ranges, heavy end first or last in the file: every frequency to 1e-12 (FEM and TMM);
    with a damper on s1 and one to ground on y every eigenvalue to 1e-9 (TMM; the damped
    FEM on such graded models is issue 13 item 1)."""
    data, mck = geared_chain(4, ratio, heavy_first=heavy_first, **CASES[case])
    model = from_dict(data)
    ref = reference_roots(*mck)
    for solver in (rotortrain.fem, rotortrain.tmm):
        assert_matches(solver.modes(model).s, ref, rel=1e-12)
    data, (M, C, K) = geared_chain(4, ratio, heavy_first=heavy_first, c=3.0, **CASES[case])
    next(d for d in data["disk"] if d["id"] == "y")["damping"] = 0.5
    C[2][2] += Fraction(0.5)
    assert_matches(rotortrain.tmm.modes(from_dict(data)).s, reference_roots(M, C, K))


@pytest.mark.parametrize("ratio", [1e-30, 1e30])
def test_single_extreme_gear_matches_mpmath(ratio):
    """One gear at the end of the ratio range (1e-30, 1e30), damped and undamped."""
    for c in (0.0, 3.0):
        data, mck = geared_chain(1, ratio, c=c)
        if c:
            data["disk"][1]["damping"] = 0.5      # a simple rigid root when damped
        model = from_dict(data)
        M, C, K = mck
        if c:
            C[0][0] += Fraction(0.5) * (Fraction(ratio) ** (1 - (1 if ratio > 1 else 0))) ** 2
        ref = reference_roots(M, C, K)
        for solver in ((rotortrain.fem, rotortrain.tmm) if not c else (rotortrain.tmm,)):
            assert_matches(solver.modes(model).s, ref, rel=1e-12 if not c else 1e-9)


def test_single_gear_of_1e150_is_refused_by_the_value_range():
    with pytest.raises(ModelError, match=r"gear 'g1': field 'ratio': is out of range: 1e\+150"):
        from_dict(geared_chain(1, 1e150)[0])
