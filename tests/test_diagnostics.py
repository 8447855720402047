"""Every diagnostic field of both back-ends against an independent recomputation.

A diagnostic that reads as failure on a correct result (or the reverse) is a defect (issue
#14 item 8: the TMM reported ``max_relative_residual`` 1.0 for correct 'mbc' modes at rest,
where a blade coordinate is a station alone and its impedance J s^2 + k~ is rounding at the
root). Truth, on every bundled model, every rotor representation, 0 and 565 rpm, with and
without lag dampers (and a 4-bladed variant, whose differential coordinate xi2 is a
station alone at every speed):

* residual: ||(s^2 M + s C + K) q|| / ((|s|^2 ||M|| + |s| ||C|| + ||K||) ||q||) of each
  returned shape on the FEM's assembled RCS matrices (q = Z^T x, Z the orthonormal null
  space of the gear constraints); the reported maximum must agree with it (within a factor,
  or both at rounding level), and the TMM's kernel residual of a wrong shape must read as
  large as the independent one (the reverse failure);
* counts: the FEM's eigenvalues (QZ / Jacobi SVD, no count involved) clustered at 1e-8
  relative: certificate intervals, multiplicities, winding numbers, the degree, the roots
  at zero, ``certificate_ok``;
* dof, rigid_body_modes, constraints, first_order: the FEM's matrices (their size, the
  eigenvalues at 0, the Coriolis / damper matrix C), free_components: the connected
  components of the pattern of |M| + |C| + |K|;
* conditioning: the model data (stiffness and inertia ratios over the tree's stations, i.e.
  the diagonal of the FEM's physical M and the shaft/ground/blade stiffnesses) and the FEM's
  frequencies (frequency ratio, minimum relative gap).

Fields that record the path of the search, not a property of the result, cannot be
recomputed independently; they are checked for consistency with one another and with the
result: function_evaluations (= the sum over the roots of their evaluations; at least one
per root), evaluations_per_root (= evaluations / entries), brackets (= the Laguerre rows,
the simple roots), bisection_roots (= the count-bisection rows, the clusters), poles_rejected
and cancelled_roots (cancelled <= entries; a pole is a sign change without a root, it has no
FEM counterpart), certificate_evaluations (two counts per root, two more where a pole is
next to it), search_range_hz
(must hold every FEM tree root), aberth_sweeps / aberth_converged /
max_relative_correction (converged and the eigenvalues = FEM to 1e-8),
undamped_skeleton_evaluations (<= function_evaluations), radius (the circle holds the FEM
root and no other), steps_per_blade / magnus_order / steps_refined (integration settings).
"""
import math

import numpy as np
import pytest
import scipy.sparse.csgraph

import rotortrain
from rotortrain import fem, tmm
from rotortrain.common import replace_element, with_parameters
from rotortrain.fem.modes import reduced_matrices

# the recomputation needs M, C and K: a shaft with inertia has none (the TMM uses its exact
# transfer); those models' certificates are in tests/test_distributed_*.py
MODELS = [n for n in rotortrain.bundled_models()
          if not any(s.inertia > 0 for s in rotortrain.load(n).shafts)]
RPMS = (0.0, 565.0)
CLUSTER = 1e-8      # FEM = TMM to 1e-9 (test_tmm_rotor); distinct roots are >= 1e-3 apart
ROUNDING = 1e-12    # a correct root: count bisection stops at 1e-13 relative width, so
#                     |d omega| / omega <= 5e-14 and the residual 2 |d omega| / omega
#                     <= 1e-13; measured max 3.4e-14 (TMM) and 6.5e-11 (FEM, mbc QZ)
TMM_RESIDUAL = 1e-13  # the README's 'up to ~1e-13 for a count-bisected one': the bound
#                     derived above for every TMM shape, rigid and damped ones included
FACTOR = 30.0       # reported vs recomputed residual (different norms: max-row over the
#                     largest term sum vs 2-norms); on correct roots both are at
#                     rounding level (measured max 3.4e-14 TMM, 6.5e-11 FEM mbc QZ)


def _load(name):
    return rotortrain.load(name)


def _variants():
    """(label, model, representations) for every bundled model, its damped variant and a
    4-bladed one."""
    out = []
    for name in MODELS:
        m = _load(name)
        reps = [None]
        if m.rotors:
            reps = ["collective", "blades"] + (["mbc"] if all(r.blades >= 2 for r in m.rotors)
                                               else [])
        out.append((name, m, reps))
        if m.rotors and any(r.lag_spring > 0 for r in m.rotors):
            damped = with_parameters(m, {f"{r.id}.c_xi": 1000.0 for r in m.rotors})
            out.append((name + "+c_xi", damped, reps))
    four = replace_element(_load("leadlag_validation"), "r1", blades=4)
    out.append(("leadlag_validation/4 blades", four, ["collective", "mbc", "blades"]))
    out.append(("leadlag_validation/4 blades+c_xi",
                with_parameters(four, {"r1.c_xi": 1000.0}), ["mbc"]))
    return out


CASES = [(label, m, rep, rpm) for label, m, reps in _variants() for rep in reps
         for rpm in RPMS]


def _matrices(model, rpm, rep, blades="rigid"):
    M, C, K, Z, names = reduced_matrices(model, "rcs", rpm, rep, blades)
    return M, C, K, Z, names


def independent_residual(mats, mode):
    """Relative residual of (s, shape) on the FEM's RCS matrices, and the part of the shape
    that violates the gear constraints (relative)."""
    M, C, K, Z, names = mats
    x = np.array([complex(mode.shape.get(n, 0.0)) for n in names])
    q = Z.T @ x
    off = np.linalg.norm(x - Z @ q) / np.linalg.norm(x)
    s = complex(mode.eigenvalue)
    r = np.linalg.norm((s * s) * (M @ q) + s * (C @ q) + K @ q)
    nM, nC, nK = (np.linalg.norm(a, 2) if a.size else 0.0 for a in (M, C, K))
    scale = (abs(s) ** 2 * nM + abs(s) * nC + nK) * np.linalg.norm(q)
    return (r / scale if scale > 0 else 0.0), off


def _agree(reported, recomputed):
    """Same figure within FACTOR, or both at rounding level."""
    if max(reported, recomputed) <= ROUNDING:
        return True
    return recomputed / FACTOR <= reported <= recomputed * FACTOR


def _clusters(values, scale):
    """[(value, size)] of sorted values, runs closer than CLUSTER * scale merged."""
    out = []
    for v in sorted(values):
        if out and abs(v - out[-1][0]) <= CLUSTER * max(scale, abs(v)):
            out[-1] = (out[-1][0], out[-1][1] + 1)
        else:
            out.append((v, 1))
    return out


def _apart(model, rep, rpm):
    """Coordinates the TMM keeps out of its tree: the gyroscopic 'mbc' cyclic pairs."""
    if rep != "mbc" or rpm == 0.0:
        return set()
    return {f"{r.id}.xi{k}{c}" for r in model.rotors for k in range(1, (r.blades - 1) // 2 + 1)
            for c in "cs"}


def _free_graph(model, rpm, rep):
    """(names, free mask, adjacency) of the physical coordinates: the pattern of |M| + |C| +
    |K| (shafts, dampers, blade couplings) plus the gear groups (the projector Z Z^T onto the
    constraint null space, unique whatever basis Z is)."""
    from rotortrain.common.blade import rpm_to_rad_s
    from rotortrain.fem.assemble import physical_matrices

    M, C, K = physical_matrices(model, rpm_to_rad_s(rpm), rep or "collective", "rigid")
    Z, names = _matrices(model, rpm, rep)[3:]
    P = Z @ Z.T
    free = np.diag(P) > 1e-12
    A = np.abs(M) + np.abs(C) + np.abs(K) + np.abs(P)
    return names, free, A, M, K


def _components(graph, apart):
    names, free, A = graph[:3]
    idx = [i for i, n in enumerate(names) if free[i] and n not in apart]
    sub = A[np.ix_(idx, idx)] > 1e-12 * A.max()
    return scipy.sparse.csgraph.connected_components(sub, directed=False)[0]


def _stiffness_and_inertia_ratio(graph, apart):
    """The data spread the TMM's conditioning reports: the shaft stiffnesses between free
    coordinates (-K_ij), the springs to ground (row sums of K) and the inertias (diag M),
    from the FEM's physical matrices."""
    names, free, _, M, K = graph
    idx = [i for i, n in enumerate(names) if free[i] and n not in apart]
    Ks = K[np.ix_(idx, idx)]
    tiny = 1e-12 * np.abs(Ks).max()        # rounding of the mbc transform, of k - k
    ks = [-Ks[i, j] for i in range(len(idx)) for j in range(i) if -Ks[i, j] > tiny]
    ks += [r for r in Ks.sum(axis=1) if r > tiny]
    js = np.diag(M)[idx]
    return (max(ks) / min(ks) if ks else 1.0), js.max() / js.min()


def _fem_roots(result, apart):
    """The FEM's eigenvalues of the tree (s with Im s >= 0, no rigid-body entry, no mode on
    the cyclic pairs kept apart) and those on the pairs."""
    tree, cyc = [], []
    for m in result.modes:
        if m.rigid_body:
            continue
        on = [(abs(complex(v)), k) for k, v in m.shape.items() if k in apart]
        if on and max(on)[0] > 0.5:
            cyc.append((complex(m.eigenvalue), max(on)[1][:-1]))     # (s, ROTOR.xik)
        else:
            tree.append(complex(m.eigenvalue))
    return tree, cyc


@pytest.mark.parametrize("label,model,rep,rpm", CASES,
                         ids=[f"{c[0]}-{c[2]}-{c[3]:g}" for c in CASES])
def test_diagnostics_against_recomputation(label, model, rep, rpm):
    mats = _matrices(model, rpm, rep)
    apart = _apart(model, rep, rpm)
    graph = _free_graph(model, rpm, rep)
    f = fem.modes(model, rpm=rpm, rotor=rep)
    t = tmm.modes(model, rpm=rpm, rotor=rep)
    fd, td = f.diagnostics, t.diagnostics
    # residuals of every returned shape, both back-ends
    res_f = [independent_residual(mats, m) for m in f.modes]
    res_t = [independent_residual(mats, m) for m in t.modes]
    assert max(o for _, o in res_f + res_t) <= 1e-13       # gear constraints hold
    assert max(r for r, _ in res_t) <= TMM_RESIDUAL, (label, max(r for r, _ in res_t))
    assert _agree(fd["max_relative_residual"], max(r for r, _ in res_f)), \
        (fd["max_relative_residual"], max(r for r, _ in res_f))
    tree_t = [r for (r, _), m in zip(res_t, t.modes) if not m.rigid_body
              and max((abs(complex(v)) for k, v in m.shape.items() if k in apart),
                      default=0) <= 0.5 and abs(m.eigenvalue) > 0]
    cyc_t = [r for (r, _), m in zip(res_t, t.modes)
             if max((abs(complex(v)) for k, v in m.shape.items() if k in apart),
                    default=0) > 0.5]
    assert _agree(td["max_relative_residual"], max(tree_t, default=0.0)), \
        (label, td["max_relative_residual"], max(tree_t, default=0.0))
    # sizes and the rigid-body motion
    n_fem = fd["dof"]
    big = max(abs(m.eigenvalue) for m in f.modes)
    n_zero = sum(1 for m in f.modes if abs(m.eigenvalue) <= 1e-9 * big)
    assert fd["modes_total"] == len(f.modes) == n_fem
    assert td["modes_total"] == len(t.modes) == n_fem
    assert td["dof"] == n_fem - len(apart)
    assert td["rigid_body_modes"] == fd["rigid_body_modes"] \
        == sum(m.rigid_body for m in f.modes)
    assert fd["constraints"] == 0
    assert fd["first_order"] == bool(np.any(mats[1] != 0.0))
    assert td["free_components"] == _components(graph, apart)
    # conditioning: the data spread and the FEM's roots
    tree_f, cyc_f = _fem_roots(f, apart)
    k_ratio, j_ratio = _stiffness_and_inertia_ratio(graph, apart)
    cond = td["conditioning"]
    assert cond["stiffness_ratio"] == pytest.approx(k_ratio, rel=1e-12)
    assert cond["inertia_ratio"] == pytest.approx(j_ratio, rel=1e-12)
    mags = sorted(abs(z) for z in tree_f if abs(z) > 1e-9 * big)
    distinct = [v for v, _ in _clusters(mags, mags[-1] if mags else 1.0)]
    if distinct:
        assert cond["frequency_ratio"] == pytest.approx(distinct[-1] / distinct[0], rel=1e-8)
    gaps = [(b - a) / b for a, b in zip(distinct, distinct[1:])]
    if gaps:
        assert cond["min_relative_gap"] == pytest.approx(min(gaps), rel=1e-6, abs=1e-8)
    if "winding_certificate" in td:
        ok = _check_damped(td, tree_f, mats, apart, n_fem)
    else:
        ok = _check_search(td, tree_f, n_zero)
    if apart:
        ok &= _check_cyclic(td["cyclic_pairs"], cyc_f, cyc_t, mats, model)
    assert ok                       # every result here is correct (= FEM), so is each count
    assert td["certificate_ok"] == ok


def _check_search(td, tree_f, n_zero):
    """Undamped count-certified search: rows against the FEM's clusters of frequencies."""
    big = max((abs(z) for z in tree_f), default=1.0)
    om = sorted(abs(z) for z in tree_f if abs(z) > 1e-9 * big)
    clusters = _clusters(om, om[-1] if om else 1.0)
    rows = td["roots"]
    assert len(rows) == len(clusters)
    hz = 1.0 / (2.0 * math.pi)
    ok = True
    below = n_zero
    for row, (w, size) in zip(rows, clusters):
        assert row["frequency_hz"] == pytest.approx(w * hz, rel=1e-9)
        lo, hi = row["certificate_hz"]
        n_lo = sum(1 for v in om if v * hz < lo) + n_zero
        n_in = sum(1 for v in om if lo <= v * hz <= hi)
        ok &= (row["multiplicity"] == size == n_in == row["expected"] == row["found"]
               and n_lo == below)
        below += size
        a, b = row["bracket_hz"]
        assert a <= row["frequency_hz"] <= b
        if row["method"] == "count-bisection":
            assert b - a <= 1e-13 * b * (1 + 1e-9)
    # the path of the search: consistency only (see the module docstring)
    entries = sum(r["multiplicity"] for r in rows)
    assert td["function_evaluations"] == sum(r["evaluations"] for r in rows) or not rows
    assert all(r["evaluations"] >= 0 for r in rows)
    if entries:
        assert td["evaluations_per_root"] == pytest.approx(td["function_evaluations"] / entries,
                                                           rel=1e-15)
    assert td["brackets"] == sum(r["method"] == "laguerre" for r in rows)
    assert td["bisection_roots"] == sum(r["method"] == "count-bisection" for r in rows)
    assert all((r["method"] == "laguerre") == (r["multiplicity"] == 1) for r in rows)
    assert 0 <= td["cancelled_roots"] <= entries
    assert td["poles_rejected"] >= 0
    # two counts per root, two more (1e-13 apart) where the clamped count jumps next to it
    assert 2 * len(rows) <= td["certificate_evaluations"] <= 4 * len(rows)
    lo, hi = td["search_range_hz"]
    assert all(lo <= v * hz <= hi for v in om)
    return ok


def _complex_clusters(values):
    """[(value, size)] of complex values, members within CLUSTER |value| of the first."""
    out = []
    for z in sorted(values, key=lambda v: (v.imag, v.real)):
        for j, (c, n) in enumerate(out):
            if abs(z - c) <= CLUSTER * max(abs(c), 1e-300):
                out[j] = (c, n + 1)
                break
        else:
            out.append((z, 1))
    return out


def _zero_roots(mats):
    """Eigenvalues s = 0 of the quadratic pencil: 2 per rigid motion (null vector of K), one
    fewer for each rigid motion a damper acts on (rank of N^T C N)."""
    M, C, K = mats[:3]
    w, V = np.linalg.eigh(K)
    N = V[:, np.abs(w) <= 1e-10 * np.abs(w).max()]
    d = N.shape[1]
    return 2 * d - (np.linalg.matrix_rank(N.T @ C @ N, tol=1e-10 * max(np.abs(C).max(), 1))
                    if d else 0)


def _check_damped(td, tree_f, mats, apart, n_fem):
    """Damped (Aberth + winding): certificate rows against the FEM's eigenvalues."""
    big = max((abs(z) for z in tree_f), default=1.0)
    nonzero = [z for z in tree_f if abs(z) > 1e-9 * big]
    clusters = _complex_clusters(nonzero)
    rows = td["winding_certificate"]
    assert len(rows) == len(clusters)
    every = nonzero + [z.conjugate() for z in nonzero]
    ok = True
    for row in rows:
        s = complex(*row["s"])
        c, size = min(clusters, key=lambda cl: abs(cl[0] - s))
        assert abs(s - c) <= 1e-8 * abs(c)
        ok &= row["multiplicity"] == size == row["winding"]
        inside = sum(1 for z in every if abs(z - s) < row["radius"])
        assert inside == size                      # the circle holds this root only
    zero = _zero_roots(mats)
    assert td["roots_at_zero"]["expected"] == zero
    ok &= td["roots_at_zero"]["winding"] == zero
    assert td["degree"]["expected"] == 2 * (n_fem - len(apart))
    ok &= td["degree"]["winding_total"] == td["degree"]["expected"]
    assert td["conjugate_pairs_ok"] and td["aberth_converged"]
    assert 0 <= td["max_relative_correction"] <= 1e-8    # eigenvalues = FEM to 1e-8 above
    assert 0 < td["undamped_skeleton_evaluations"] <= td["function_evaluations"]
    assert td["aberth_sweeps"] >= 1
    return ok


def _check_cyclic(cd, cyc_f, cyc_t, mats, model):
    """'mbc' cyclic pairs at speed: roots, windings, residuals and the soft in-plane flag."""
    M, C, K, Z, names = mats
    rows = cd["roots"]
    assert len(rows) == len(cyc_f)
    ok = True
    for row in rows:
        s = complex(*row["s"])
        assert min(abs(z - s) for z, _ in cyc_f) <= 1e-9 * abs(s)
        # identical rotors have identical pairs (a FEM eigenvector may mix them): the circle
        # must hold as many FEM roots as there are pair roots there, one per pair
        fem_in = sum(1 for z, _ in cyc_f if abs(z - s) < row["radius"])
        tmm_in = sum(1 for r in rows if abs(complex(*r["s"]) - s) < row["radius"])
        ok &= row["winding"] == 1 and fem_in == tmm_in
    assert _agree(cd["max_relative_residual"], max(cyc_t, default=0.0))
    assert max(r["relative_residual"] for r in rows) <= cd["max_relative_residual"]
    for p in cd["pairs"]:
        base = p["pair"][:-1]                          # ROTOR.xik
        idx = [names.index(base + "c"), names.index(base + "s")]
        Kp = (Z @ K @ Z.T)[np.ix_(idx, idx)]
        Cp = (Z @ C @ Z.T)[np.ix_(idx, idx)]
        assert p["expected"] == 4 == 2 * len(idx)      # degree of the 2x2 quadratic
        ok &= p["winding_all_roots"] == 4
        eps = 1e-9 * np.abs(Kp).max() / max(np.abs(Cp).max(), 1e-300)
        neg = int(np.sum(np.linalg.eigvalsh(Kp + 1j * eps * Cp) < 0))
        assert p["symmetric_count_at_0"] == neg
        assert p["soft_in_plane"] == bool(np.linalg.eigvalsh(Kp).min() < 0)
    assert cd["certificate_ok"] == ok
    return ok


@pytest.mark.parametrize("name,rep,rpm,c", [("leadlag_validation", "mbc", 0.0, 0.0),
                                            ("xv15_config1", "blades", 565.0, 1000.0),
                                            ("wang_xia_2022", None, 0.0, 0.0)])
def test_tmm_residual_reads_a_wrong_shape_as_wrong(name, rep, rpm, c):
    """The reverse failure: the TMM's kernel residual of a shape moved off the mode (by 1e-6
    in the constraint-satisfying coordinates) reads at least the independent residual /
    FACTOR, never rounding."""
    from rotortrain.tmm import _shape_kernels as _kernels
    from rotortrain.tmm._compile import compile_model

    model = rotortrain.load(name)
    if c:
        model = with_parameters(model, {f"{r.id}.c_xi": c for r in model.rotors})
    mats = _matrices(model, rpm, rep)
    cm = compile_model(model, rpm, rep)
    Z, names = mats[3], mats[4]
    rng = np.random.default_rng(3)
    checked = 0
    for mode in tmm.modes(model, rpm=rpm, rotor=rep).modes:
        if mode.rigid_body:
            continue
        x = np.array([complex(mode.shape[n]) for n in names])
        if np.max(np.abs(x[cm.disk_of])) < 0.5:
            continue                                 # a mode on the cyclic pairs kept apart
        x = x + 1e-6 * (Z @ rng.standard_normal(Z.shape[1]))
        wrong = type(mode)(eigenvalue=mode.eigenvalue, shape=dict(zip(names, x)),
                           shaft_torque={}, damped=True)
        recomputed = independent_residual(mats, wrong)[0]
        kernel = _kernels.residual(cm.tree, cm.damping, complex(mode.eigenvalue),
                                   np.ascontiguousarray(x[cm.disk_of]))
        assert recomputed > 1e-9                     # the perturbation is not rounding
        # never better than the truth; larger by at most 1000 (max-row over the largest
        # term sum of that row vs 2-norms over ||K||: measured 0.94 .. 298)
        assert recomputed / FACTOR <= kernel <= 1e3 * recomputed, (kernel, recomputed)
        checked += 1
    assert checked >= 2
