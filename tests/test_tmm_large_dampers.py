"""Lumped damped TMM with huge dampers (issue 13 item 2): shaft dampers 1e4 ... 1e30 N m s/rad
on a 3-disk chain and a lag damper of 1e12 on a rigid-blade rotor.

A huge damper locks its shaft: the roots tend to those of the model with that shaft rigid,
plus a slow real root ~ -k/c and a fast one ~ -c (1/J1 + 1/J2); they span up to 54 decades.
Truth: the exact characteristic polynomial det(s^2 M + s C + K) (rational coefficients from
the float inputs, Laplace expansion in fractions), its roots by mpmath.polyroots at 50 digits,
Newton-polished on the exact polynomial (no back-end code). Before the fix the modal-damping
predictor's (-c + sqrt(c^2 - 4 m k)) / 2m cancelled to exactly 0 for c >= 1e16 and the
corrector divided by it (ZeroDivisionError in solve_damped).
"""
from fractions import Fraction

import mpmath
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import rotortrain
from rotortrain.cli import main
from rotortrain.common import RotortrainError, from_dict, with_parameters
from rotortrain.common.blade import rigid_blade

from test_fem_rotor import rotor_model

DAMPERS = [1e4, 1e10, 1e16, 1e20, 1e30]
REL = 1e-9                      # every eigenvalue, relative to its own |s|


def _mul(a, b):
    out = [Fraction(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out


def _det(P):
    """det of a square matrix of polynomials (ascending coefficient lists), exactly."""
    if len(P) == 1:
        return P[0][0]
    out = [Fraction(0)]
    for j in range(len(P)):
        term = _mul(P[0][j], _det([row[:j] + row[j + 1:] for row in P[1:]]))
        sign = -1 if j % 2 else 1
        out = [(out[i] if i < len(out) else 0) + sign * (term[i] if i < len(term) else 0)
               for i in range(max(len(out), len(term)))]
    return out


def _trim(a):
    while len(a) > 1 and a[-1] == 0:
        a = a[:-1]
    return a


def _divmod(a, b):
    """Quotient and remainder of polynomials (ascending coefficients, Fractions)."""
    a, q = list(a), [Fraction(0)] * max(len(a) - len(b) + 1, 1)
    while len(a) >= len(b) and any(a):
        f = a[-1] / b[-1]
        q[len(a) - len(b)] = f
        for i, y in enumerate(b):
            a[len(a) - len(b) + i] -= f * y
        a = _trim(a[:-1]) if len(a) > 1 else a
    return _trim(q), _trim(a)


def _gcd(a, b):
    while any(b):
        a, b = b, _divmod(a, b)[1]
    return [c / a[-1] for c in a]


def _square_free(p):
    """Yun: [(q_m, m)] with p = const x prod q_m^m, every q_m square-free (exactly)."""
    dp = _trim([i * c for i, c in enumerate(p)][1:])
    g = _gcd(p, dp)
    w, y = _divmod(p, g)[0], _divmod(dp, g)[0]
    out, m = [], 1
    while len(w) > 1:
        dw = _trim([i * c for i, c in enumerate(w)][1:])
        z = [a - b for a, b in zip(y + [0] * len(dw), dw + [0] * len(y))]
        z = _trim(z)
        h = _gcd(w, z) if any(z) else w
        out.append((h, m))
        w, y = _divmod(w, h)[0], _divmod(z, h)[0] if any(z) else [Fraction(0)]
        m += 1
    return out


def _simple_roots(coeffs):
    """Roots of a square-free polynomial (ascending mpf coefficients), Newton-polished."""
    if len(coeffs) < 2:
        return []
    out = []
    for x in mpmath.polyroots(coeffs, maxsteps=500, extraprec=400, asc=True):
        for _ in range(6):
            v, dv = mpmath.polyval(coeffs, x, derivative=True, asc=True)
            x -= v / dv
        assert abs(mpmath.polyval(coeffs, x, asc=True)) <= mpmath.mpf(10) ** (
            -mpmath.mp.dps + 15) * mpmath.polyval([abs(c) for c in coeffs], abs(x), asc=True)
        out.append(x)
    return out


def reference_roots(M, C, K, dps=50):
    """Roots s (Im s >= 0) of det(s^2 M + s C + K), each as often as its multiplicity
    (square-free factors of the exact polynomial); the s = 0 roots of the free model's
    rigid rotation (a double root when undamped) are its one rigid-body mode."""
    n = len(M)
    p = _trim(_det([[[Fraction(K[i][j]), Fraction(C[i][j]), Fraction(M[i][j])]
                     for j in range(n)] for i in range(n)]))
    assert len(p) - 1 == 2 * n              # M regular: degree 2n
    zeros = next(i for i, c in enumerate(p) if c != 0)
    out = [0j] * min(zeros, 1)
    with mpmath.workdps(dps + 20):
        for q, mult in _square_free(p[zeros:]):
            for x in _simple_roots([mpmath.mpf(c.numerator) / c.denominator for c in q]):
                im = 0.0 if abs(x.imag) <= 10 ** (5 - dps) * abs(x) else x.imag
                out += [complex(x.real, im)] * mult
    return np.array([z for z in out if z.imag >= 0])


def assert_matches(got, ref, rel=REL):
    """Same number of roots; every one within rel of its reference (by |s|), zeros exact."""
    assert len(got) == len(ref)
    d = np.abs(got[:, None] - ref[None, :]) / np.where(ref == 0, 1.0, np.abs(ref))[None, :]
    i, j = linear_sum_assignment(np.minimum(d, 1e6))
    err = d[i, j]
    assert np.all(got[i][ref[j] == 0] == 0)
    assert np.max(err[ref[j] != 0]) <= rel, (err, got[i], ref[j])
    # a real root stays real, and no root crosses the imaginary axis (Re s of the other sign;
    # an exact 0 only where |Re s| is below rel |s|)
    assert np.all((got[i].imag == 0) == (ref[j].imag == 0))
    a, b = got[i].real, ref[j].real
    assert np.all((a * b > 0) | ((a == 0) & (np.abs(b) <= rel * np.abs(ref[j]))) | (b == 0))


def chain(c, last="d3"):
    """3-disk chain d1 -s1(1e6, c)- d2 -s2(4e6)- d3 (the last disk's id `last`), as a dict."""
    return {"schema": 1, "name": "chain", "title": "t",
            "disk": [{"id": "d1", "inertia": 1.0}, {"id": "d2", "inertia": 2.0},
                     {"id": last, "inertia": 3.0}],
            "shaft": [{"id": "s1", "between": ["d1", "d2"], "stiffness": 1.0e6, "damping": c},
                      {"id": "s2", "between": ["d2", last], "stiffness": 4.0e6}]}


def toml_text(data):
    """TOML text of a model dict of [[disk]], [[gear]] and [[shaft]] tables."""
    lines = ["schema = 1", f'name = "{data["name"]}"', 'title = "t"']
    for table in ("disk", "gear", "shaft"):
        for row in data.get(table, []):
            lines.append(f"[[{table}]]")
            lines += [f"{key} = {v!r}".replace("'", '"') for key, v in row.items()]
    return "\n".join(lines) + "\n"


def chain_matrices(c):
    k1, k2 = 1.0e6, 4.0e6
    return ([[1.0, 0, 0], [0, 2.0, 0], [0, 0, 3.0]], [[c, -c, 0], [-c, c, 0], [0, 0, 0]],
            [[k1, -k1, 0], [-k1, k1 + k2, -k2], [0, -k2, k2]])


@pytest.mark.parametrize("c", DAMPERS)
def test_chain_with_huge_shaft_damper_matches_mpmath(c):
    """Every eigenvalue to 1e-9 of its |s|, the locked pair's tiny Re s < 0 included by
    sign; the certificate holds."""
    model = from_dict(chain(c))
    res = rotortrain.tmm.modes(model)
    assert res.diagnostics["certificate_ok"]
    assert_matches(res.s, reference_roots(*chain_matrices(c)))


def rotor_matrices(model, representation):
    """Rigid-blade rotor at rest (eq. 41 / 47): (blades..., hub, engine) coordinates."""
    rot = model.rotors[0]
    b, n, c, k = rigid_blade(rot), rot.blades, rot.lag_damper[0], rot.lag_spring
    J_E, J_H = model.disk("engine").inertia, model.disk("hub").inertia
    km = model.shafts[0].stiffness
    nb = 1 if representation == "collective" else n
    w = Fraction(n) if representation == "collective" else Fraction(1)
    size = nb + 2
    M = [[Fraction(0)] * size for _ in range(size)]
    C = [[Fraction(0)] * size for _ in range(size)]
    K = [[Fraction(0)] * size for _ in range(size)]
    h, e = nb, nb + 1
    for i in range(nb):
        M[i][i] = w * Fraction(b.J_xixi)
        M[i][h] = M[h][i] = -w * Fraction(b.J_xipsi)
        C[i][i] = w * Fraction(c)
        K[i][i] = w * Fraction(k)
    M[h][h] = n * Fraction(b.J_psipsi) + Fraction(J_H)
    M[e][e] = Fraction(J_E)
    K[h][h] = K[e][e] = Fraction(km)
    K[h][e] = K[e][h] = -Fraction(km)
    return M, C, K


@pytest.mark.parametrize("representation", ["collective", "blades"])
def test_rigid_blade_rotor_with_huge_lag_damper_matches_mpmath(representation):
    """Lag damper 1e12 N m s/rad per blade (hinged, spring 2e5): the blades lock to the hub
    (the engine-mast-hub pair of the locked rotor), slow roots ~ -k/c, fast ~ -c/J."""
    model = rotor_model(dampers=1.0e12)
    res = rotortrain.tmm.modes(model, rotor=representation)
    assert res.diagnostics["certificate_ok"]
    assert_matches(res.s, reference_roots(*rotor_matrices(model, representation)))


@pytest.mark.parametrize("c", [1e16, 1e30])
def test_sensitivities_of_huge_damper_roots_match_mpmath(c):
    """ds/dk and ds/dc of shaft s1 (where the huge damper sits) against central differences
    of the mpmath roots (relative step 1e-20 at 50 digits), every mode, to 1e-8 of the
    normalised sensitivity (p/|s|) ds/dp."""
    model = from_dict(chain(c))
    res = rotortrain.tmm.sensitivity(model, params=["s1.stiffness", "s1.damping"])
    keys = list(res.sensitivity_parameters)
    k1 = 1.0e6
    for key, p in (("s1.stiffness", k1), ("s1.damping", c)):
        col = keys.index(key)
        with mpmath.workdps(60):
            h = mpmath.mpf(p) * mpmath.mpf(10) ** -20

            def roots(delta, key=key):
                M, C, K = chain_matrices(c)
                C = [[Fraction(x) for x in r] for r in C]
                K = [[Fraction(x) for x in r] for r in K]
                d = Fraction(mpmath.nstr(delta, 60, strip_zeros=False))
                if key == "s1.damping":
                    for i, j, sg in ((0, 0, 1), (1, 1, 1), (0, 1, -1), (1, 0, -1)):
                        C[i][j] += sg * d
                else:
                    for i, j, sg in ((0, 0, 1), (1, 1, 1), (0, 1, -1), (1, 0, -1)):
                        K[i][j] += sg * d
                return _roots_mp(M, C, K)

            up, dn = roots(h), roots(-h)
        for z, ds in zip(res.s, res.ds[:, col]):
            if z == 0:
                continue
            a = up[np.argmin([abs(complex(u) - z) for u in up])]
            b = dn[np.argmin([abs(complex(v) - z) for v in dn])]
            fd = complex((a - b) / (2 * h))
            assert abs(ds - fd) * p / abs(z) <= 1e-8, (key, z, ds, fd)


def _roots_mp(M, C, K):
    """All nonzero roots of det(s^2 M + s C + K) (simple here) at the caller's precision."""
    n = len(M)
    p = _trim(_det([[[Fraction(K[i][j]), Fraction(C[i][j]), Fraction(M[i][j])]
                     for j in range(n)] for i in range(n)]))
    zeros = next(i for i, c in enumerate(p) if c != 0)
    return _simple_roots([mpmath.mpf(c.numerator) / c.denominator for c in p[zeros:]])


@pytest.mark.parametrize("c", DAMPERS)
def test_cli_modes_roots_sensitivity_exit_0(c, model_file, capsys):
    path = model_file(toml_text(chain(c)))
    for argv in (["modes", path, "--solver", "tmm", "--json"], ["roots", path],
                 ["sensitivity", path, "--solver", "tmm"]):
        assert main(argv) == 0, argv
        out = capsys.readouterr()
        assert "Traceback" not in out.err and "nan" not in out.out.lower()


ROTOR = """
[[rotor]]
id = "r1"
hub = "hub"
blades = 3
root = "hinged"
root_radius = 0.3
lag_spring = 2.0e5
lag_damper = 1.0e12
[rotor.rigid_blade]
J_xixi = 256.0
J_xipsi = 284.8
J_psipsi = 317.0
S_xi = 96.0
"""


def test_cli_rotor_with_huge_lag_damper_exit_0(model_file, capsys):
    text = toml_text(chain(0.0, last="hub")) + ROTOR
    path = model_file(text)
    for argv in (["modes", path, "--solver", "tmm"], ["modes", path, "--solver", "tmm",
                                                      "--rotor", "mbc"],
                 ["roots", path], ["sensitivity", path, "--solver", "tmm"]):
        assert main(argv) == 0, argv
        out = capsys.readouterr()
        assert "Traceback" not in out.err and "nan" not in out.out.lower()


def test_flexible_blades_huge_lag_damper_refused_naming_the_rotor(model_file, capsys):
    """Damped flexible TMM: a lag damper of 1e12 (slow root -k/c = -2e-7 1/s) is below the
    resolution next to s = 0 (it returned a spurious root +3.7e-8 1/s with a failed
    certificate and exit 0): refused, exit 2; 1e8 (-k/c = -2e-3 1/s) is solved, its slow
    root within 1e-6 of -k/c (the inertia correction is ~ J k / c^2 ~ 1e-7) and certified."""
    from rotortrain.tmm.flexible_damped import SLOW_ROOT_FLOOR
    assert SLOW_ROOT_FLOOR == 1e-6                           # the README's figure
    with pytest.raises(RotortrainError, match=r"rotor 'r1': field 'lag_damper': 1e\+12 .*"
                                              r"below 1e-06 x"):
        rotortrain.tmm.modes(rotor_model(dampers=1.0e12), blades="flexible", count=4)
    res = rotortrain.tmm.modes(rotor_model(dampers=1.0e8), blades="flexible", count=4)
    assert res.diagnostics["certificate_ok"]
    real = res.s[(res.s.imag == 0) & (res.s != 0)]
    assert np.min(np.abs(real / (-2.0e5 / 1.0e8) - 1.0)) <= 1e-6
    text = toml_text(chain(0.0, last="hub")) + ROTOR.split("[rotor.rigid_blade]")[0]
    path = model_file(text + "[[rotor.segment]]\nspan = [0.3, 4.3]\nmass = 12.0\n"
                             "lag_stiffness = 1.0e6\n")
    assert main(["modes", path, "--solver", "tmm", "--blades", "flexible"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "lag_damper" in err


def test_flexible_blades_failed_certificate_is_refused():
    """A mast damper of 1e10 with flexible blades: its fast root (~ -c / J) lies beyond the
    blade steps' range on the real axis, so the certificate fails; that used to print the
    other roots with exit 0, now it is refused naming the check and the damper (the rigid-
    blade TMM solves it, certified)."""
    model = with_parameters(rotor_model(), {"mast.damping": 1.0e10})
    with pytest.raises(RotortrainError, match=r"certificate failed \(real axis: 1 real root.*"
                                              r"shaft 'mast' damping 1e\+10"):
        rotortrain.tmm.modes(model, blades="flexible", count=5)
    assert rotortrain.tmm.modes(model).diagnostics["certificate_ok"]


def test_flexible_hinge_damper_root_beyond_the_steps_is_stated_not_refused():
    """A free hinge (no lag spring) with a small lag damper at 565 rpm: the real-axis count
    stops at the blade steps' limit one short of its end value (a root of the continuous
    blade beyond |s| ~ 1e8 1/s, which no FEM mesh has either). The result is kept, the
    diagnostics state the unresolved root and where, and the listed roots equal the FEM's
    (96 elements) to 1e-6; the hinge's centrifugal stiffness (k = 0 spring) is no slow root
    to refuse."""
    model = with_parameters(rotortrain.load("table7_blade_hinged"),
                            {"r1.c_xi": 1.0, "hub.damping": 0.01})
    tmm = rotortrain.tmm.modes(model, rpm=565.0, blades="flexible", count=5)
    fem = rotortrain.fem.modes(model, rpm=565.0, blades="flexible", count=5)
    ra = tmm.diagnostics["real_axis"]
    assert tmm.diagnostics["certificate_ok"]
    assert ra["unresolved_real_roots_beyond"]["roots"] == 1
    assert ra["unresolved_real_roots_beyond"]["abs_s"] >= 1e6 * 18.0
    assert not np.any(np.abs(fem.s.imag) < 1e-9)              # no real root in the FEM
    np.testing.assert_allclose(tmm.s, fem.s, rtol=1e-6)


@pytest.mark.parametrize("c", [1.0e20, 1.0e25, 1.0e30])
def test_huge_lag_damper_on_a_rigid_blade_rotor_equals_the_certified_fem(c):
    """leadlag_validation with a lag damper of 1e20 ... 1e30: the tree recursion's pivots
    reach 1e-300, whose square underflowed to 0 (ZeroDivisionError at 1e25). Every root
    equals the FEM's, which fem.pencil_dense certifies to 1e-9, to 1e-9 of its |s|."""
    base = rotortrain.load("leadlag_validation")
    model = with_parameters(base, {f"{base.rotors[0].id}.c_xi": c})
    tmm = rotortrain.tmm.modes(model)
    fem = rotortrain.fem.modes(model)
    assert tmm.diagnostics["certificate_ok"] and len(tmm.s) == len(fem.s)
    assert np.all(np.abs(tmm.s - fem.s) <= 1e-9 * np.maximum(np.abs(fem.s), 1e-300))
