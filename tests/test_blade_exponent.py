"""The Magnus exponent of a blade step written out entry by entry
(tmm/_blade_algebra.py::_exponent and the g entries of magnus_step) is the dense 4x4
evaluation of the order-2/4/6 formulas (midpoint; two Gauss points and one commutator;
Blanes, Casas & Ros 2000) to the last bit: an independent dense evaluation in plain Python
(4x4 lists, the products of every matrix product summed in index order from 0.0, the
commutators and linear combinations as the formulas read), for real lam and complex lam
(every entry complex, as the damped TMM's complex128 arrays hold them). Costs ~1 s (the
_exponent kernel's compile) plus milliseconds."""
import math

import numpy as np

G2 = 0.5 - math.sqrt(3.0) / 6.0
G3 = 0.5 - math.sqrt(15.0) / 10.0


def _mm(a, b):
    out = [[0.0] * 4 for _ in range(4)]
    for i in range(4):
        for k in range(4):
            acc = 0.0
            for q in range(4):
                acc += a[i][q] * b[q][k]
            out[i][k] = acc
    return out


def _comm(a, b):
    p, q = _mm(a, b), _mm(b, a)
    return [[p[i][k] - q[i][k] for k in range(4)] for i in range(4)]


def _ew(f, *ms):
    return [[f(*(m[i][k] for m in ms)) for k in range(4)] for i in range(4)]


def dense_exponent(order, r, g, alpha, cast):
    """The dense formulas; alpha(t) the (2, 1) entry, cast the entry type (float/complex)."""
    def a_at(t):
        a = [[cast(0.0)] * 4 for _ in range(4)]
        a[0][1] = a[1][2] = a[2][3] = cast(r)
        a[2][1] = cast(alpha(t))
        a[3][0] = cast(g)
        return a
    if order == 2:
        return a_at(0.5)
    if order == 4:
        a1, a2 = a_at(G2), a_at(1.0 - G2)
        c1 = _comm(a2, a1)
        c = math.sqrt(3.0) / 12.0
        return _ew(lambda x, y, z: 0.5 * (x + y) + c * z, a1, a2, c1)
    a1, b1, a3 = a_at(G3), a_at(0.5), a_at(1.0 - G3)
    f2 = math.sqrt(15.0) / 3.0
    b2 = _ew(lambda x, y: f2 * (x - y), a3, a1)
    b3 = _ew(lambda x, y, z: (10.0 / 3.0) * (x - 2.0 * y + z), a3, b1, a1)
    c1 = _comm(b1, b2)
    c2 = _ew(lambda x: x * -(1.0 / 60.0),
             _comm(b1, _ew(lambda x, y: 2.0 * x + y, b3, c1)))
    t1 = _ew(lambda x, y, z: -20.0 * x - y + z, b1, b3, c1)
    t2 = _ew(lambda x, y: x + y, b2, c2)
    om = _comm(t1, t2)
    return _ew(lambda x, y, z: x + y / 12.0 + (1.0 / 240.0) * z, b1, b3, om)


def written_out(order, j, arrays, om2, ell, r, g):
    """The exponent as magnus_step assembles it from _exponent and g."""
    from rotortrain.tmm import _blade_algebra as ba

    e01, e02, e11, e12, e13, e21, e22, e23, k20, k31 = ba._exponent(j, *arrays, om2, order,
                                                                    ell, r)
    om = [[0.0 * g] * 4 for _ in range(4)]
    om[0][1], om[0][2], om[1][1], om[1][2], om[1][3] = e01, e02, e11, e12, e13
    om[2][1], om[2][2], om[2][3], om[3][0] = e21, e22, e23, g
    if order == 6:
        x_30 = -20.0 * g
        om[2][0] = (1.0 / 240.0) * -(k20 * x_30)
        om[3][1] = (1.0 / 240.0) * (x_30 * k31)
    return om


def test_written_out_exponent_equals_dense_formulas_to_the_last_bit():
    from rotortrain.tmm import _blade_algebra as ba

    rng = np.random.default_rng(7)
    n = 4
    checked = 0
    for _ in range(12):
        xa = np.sort(rng.uniform(0.1, 5.0, n))
        h, m = rng.uniform(0.01, 0.5, n), rng.uniform(1.0, 30.0, n)
        ei, pc = 10.0 ** rng.uniform(3.0, 7.0, n), rng.uniform(0.0, 50.0, n)
        om2 = rng.uniform(0.0, 2000.0)
        arrays = (xa, h, m, ei, pc)
        for j in range(n):
            ell = h[j] / rng.uniform(1.0, 3.0)
            r = h[j] / ell
            for g, cast in ((rng.uniform(-1e3, 1e3), float),
                            (complex(rng.uniform(-1e3, 1e3), rng.uniform(-1e3, 1e3)), complex)):
                for order in (2, 4, 6):
                    ref = dense_exponent(order, r, g,
                                         lambda t: ba._alpha(t, j, *arrays, om2, r, ell), cast)
                    got = written_out(order, j, arrays, om2, ell, r, g)
                    for i in range(4):
                        for k in range(4):
                            assert got[i][k] == ref[i][k], (order, i, k, got[i][k], ref[i][k])
                    checked += 1
    assert checked == 12 * n * 2 * 3
