"""Exhaustive search of the tree topologies of seed Table 5 against seed Table 6.

The seed's Fig. 11 (the topology of the geared branch system, after Wang & Xia 2022, seed
ref. [10]) is missing; Table 5 gives 10 disk inertias I_1..I_10 (kg m^2), 6 shaft
stiffnesses k_1..k_6 (N m/rad) and 3 gear ratios n_1 = N2/N3, n_2 = N2/N7, n_3 = N8/N9.
This script answers: which topologies reproduce Table 6, with the printed n_2 = 51/11 and
with the 53/11 of the bundled ``wang_xia_2022`` model (see its provenance)?

Search space (every member is solved; nothing is sampled)
--------------------------------------------------------
* Gears as Table 5 labels them: d2-d3 (n_1 = 51/22), d2-d7 (n_2), d8-d9 (n_3 = 450/53),
  with angle(d3) = n_1 angle(d2), angle(d7) = n_2 angle(d2), angle(d9) = n_3 angle(d8)
  (the bundled model's convention, seed eq. 2-3). So {d2, d3, d7} and {d8, d9} are two
  kinematic groups (one degree of freedom each) and d1, d4, d5, d6, d10 are five more:
  7 groups.
* The 6 shafts form a spanning tree of the 7 groups (no loops, connected, free-free: no
  disk grounded); a shaft end on a geared group may sit on any disk of that group. There are
  (sum of group sizes)^(7-2) x prod(group sizes) = 10^5 x 3 x 2 = 600 000 such disk-level
  trees (weighted Cayley formula; the script counts them).
* Each of the 720 assignments of the six printed stiffnesses to the six shafts of a tree.
Total: 432 000 000 models per gear ratio. Rigid inertias, massless shafts, no damping.

How it is solved
----------------
For a free tree with group inertias J (J_G = sum of I_d f_d^2 over the group's disks, f_d
the disk's angle factor) and shaft incidence B (row e: +f_a at one end's group, -f_b at
the other's), the six elastic eigenvalues lambda = Omega^2 are those of D^1/2 G D^1/2,
G = B J^-1 B^T, D = diag(shaft stiffnesses) (shaft-twist coordinates, seed eq. 4-7 in
another basis). G depends on the tree only; the stiffness assignment only permutes D.
A necessary condition is applied first to all 432e6 models with two matrix products per
batch: if every Omega_i (i = 1..5) is within tau relative of Table 6, then
p_-1 = tr (DG)^-1 = sum 1/lambda_i and p_-2 = tr (DG)^-2 = sum 1/lambda_i^2 (over all six
elastic modes, lambda_6 >= lambda_5 unknown) lie in bounds computed from the table;
those two are dominated by Omega_1 and Omega_2 and reject almost every model. The
survivors get their eigenvalues (numpy eigvalsh). The deviation of a model is
max_i |Omega_i / Omega_i(table) - 1| over the five tabulated modes; the script reports it
against both Table 6 rows (Present and Ref. [10]). Finally the best few are rebuilt as
rotortrain models and solved with ``rotortrain.fem.frequencies`` (an independent check of
the reduced formulation above; the printed 'fem check' is the largest relative gap).

Usage: ``python tools/table6_topology_search.py [--tau 0.03] [--top 5]``; prints its run
time (wall and CPU; about 25 s of CPU on one core, BLAS limited to one thread).
"""
from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")          # one core (set before numpy is imported)

import argparse
import itertools
import time
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

INERTIA = (1098.21, 111.45, 4.07, 45.42, 26.44, 26.44, 0.41, 33.90, 0.04, 9.22)  # Table 5
STIFFNESS = (616897.0, 196594.0, 3986105.0, 7762058.0, 219191.0, 242917.0)      # Table 5
N1, N3 = Fraction(51, 22), Fraction(450, 53)                                    # Table 5
RATIOS = {"printed n2 = 51/11": Fraction(51, 11),
          "n2 = 53/11 (bundled wang_xia_2022)": Fraction(53, 11)}


def _groups(n2):
    """The 7 kinematic groups: [(disk numbers 1-based, angle factors)], geared ones first."""
    return [((2, 3, 7), (1.0, float(N1), float(n2))), ((8, 9), (1.0, float(N3))),
            ((1,), (1.0,)), ((4,), (1.0,)), ((5,), (1.0,)), ((6,), (1.0,)), ((10,), (1.0,))]


def _pruefer_trees(n):
    """Every labelled tree on n nodes, as a list of n - 1 edges (Pruefer decoding)."""
    for seq in itertools.product(range(n), repeat=n - 2):
        degree = [1] * n
        for x in seq:
            degree[x] += 1
        edges = []
        for x in seq:
            leaf = min(i for i in range(n) if degree[i] == 1)
            edges.append((leaf, x))
            degree[leaf] -= 1
            degree[x] -= 1
        u, v = [i for i in range(n) if degree[i] == 1]
        edges.append((u, v))
        yield edges


def disk_trees(groups, batch=4000, trees=None):
    """Every disk-level tree, in batches: (B, DA, DB) with B [n, n-1, n] the group incidence
    of angle factors (row e: +f at one end's group, -f at the other's) and DA, DB [n, n-1]
    the disk numbers at the two ends of each tree edge. trees: the group-level trees (lists
    of (group, group) edges, indices into ``groups``); None: all of them."""
    n = len(groups)
    buf = []
    size = 0
    for tree in (_pruefer_trees(n) if trees is None else trees):
        opts = []                                 # per edge: (f_a, f_b, d_a, d_b) arrays
        for ga, gb in tree:
            pairs = [(fa, fb, da, db) for da, fa in zip(*groups[ga])
                     for db, fb in zip(*groups[gb])]
            opts.append(np.array(pairs).T)
        idx = np.indices([o.shape[1] for o in opts]).reshape(len(opts), -1)
        m = idx.shape[1]
        B = np.zeros((m, n - 1, n))
        DA = np.zeros((m, n - 1), int)
        DB = np.zeros((m, n - 1), int)
        for e, ((ga, gb), o) in enumerate(zip(tree, opts)):
            B[:, e, ga] = o[0, idx[e]]
            B[:, e, gb] = -o[1, idx[e]]
            DA[:, e], DB[:, e] = o[2, idx[e]], o[3, idx[e]]
        buf.append((B, DA, DB))
        size += m
        if size >= batch:
            yield tuple(np.concatenate(x) for x in zip(*buf))
            buf, size = [], 0
    if buf:
        yield tuple(np.concatenate(x) for x in zip(*buf))


@dataclass
class Hit:
    deviation: float          # max relative deviation over Omega_1..5 from the target row
    omega: tuple              # the six elastic Omega (rad/s)
    shafts: tuple             # ((disk a, disk b, stiffness), ...) in Table 5's shaft order


def _bounds(targets, tau):
    """Bounds on p_-1 = sum 1/lambda and p_-2 = sum 1/lambda^2 (six elastic modes) that
    hold when every Omega_1..5 is within tau of one of the target rows (lambda_6 >=
    lambda_5)."""
    lo1 = lo2 = np.inf
    hi1 = hi2 = 0.0
    for target in targets:
        lam = np.asarray(target, float) ** 2
        s1, s2 = np.sum(1 / lam), np.sum(1 / lam ** 2)
        lo1, hi1 = min(lo1, s1 / (1 + tau) ** 2), max(hi1, (s1 + 1 / lam[-1]) / (1 - tau) ** 2)
        lo2 = min(lo2, s2 / (1 + tau) ** 4)
        hi2 = max(hi2, (s2 + 1 / lam[-1] ** 2) / (1 - tau) ** 4)
    return lo1, hi1, lo2, hi2


def search(n2, targets, tau=0.03, top=5, max_models=None, trees=None):
    """Exhaustive search (module docstring) for gear ratio n2 (d7 = n2 x d2) against each
    row of ``targets`` (name -> the five Omega, rad/s). Returns ({name: best ``top`` hits
    within tau, with distinct spectra, sorted by deviation}, counts). Every model within tau of a row
    is solved; counts['within 0.01'][name] is exact for tau >= 0.01. max_models: stop after
    about this many models; trees: only these group-level trees (``disk_trees``; groups in
    the order of ``_groups``). Both for a quick test; None: all 432e6 models."""
    groups = _groups(n2)
    J = np.array([sum(INERTIA[d - 1] * f * f for d, f in zip(*g)) for g in groups])
    perms = np.array(list(itertools.permutations(range(6))))      # perm[p, e] = shaft index
    kp = np.array(STIFFNESS)[perms]                               # (720, 6) stiffness of edge e
    ikp = 1.0 / kp
    lo1, hi1, lo2, hi2 = _bounds(targets.values(), tau)
    names = list(targets)
    rows = np.array([targets[k] for k in names])                  # (rows, 5)
    hits = {k: [] for k in names}
    counts = {"disk-level trees": 0, "models": 0, "pass p_-1": 0, "pass p_-2 (solved)": 0,
              f"within {tau:g}": dict.fromkeys(names, 0), "within 0.01": dict.fromkeys(names, 0)}
    for B, DA, DB in disk_trees(groups, trees=trees):
        counts["disk-level trees"] += len(B)
        counts["models"] += len(B) * len(perms)
        G = np.einsum("tei,i,tfi->tef", B, 1 / J, B)
        Gi = np.linalg.inv(G)
        p1 = np.einsum("tii->ti", Gi) @ ikp.T                      # (trees, 720)
        t_idx, p_idx = np.nonzero((p1 >= lo1) & (p1 <= hi1))
        counts["pass p_-1"] += len(t_idx)
        w = ikp[p_idx]                                             # (n, 6)
        p2 = np.einsum("nij,ni,nj->n", Gi[t_idx] ** 2, w, w)
        keep = (p2 >= lo2) & (p2 <= hi2)
        t_idx, p_idx = t_idx[keep], p_idx[keep]
        counts["pass p_-2 (solved)"] += len(t_idx)
        if len(t_idx):
            d = np.sqrt(kp[p_idx])
            om = np.sqrt(np.linalg.eigvalsh(d[:, :, None] * G[t_idx] * d[:, None, :]))
            devs = np.max(np.abs(om[None, :, :5] / rows[:, None, :] - 1), axis=2)
            for name, dev in zip(names, devs):
                counts[f"within {tau:g}"][name] += int(np.sum(dev <= tau))
                counts["within 0.01"][name] += int(np.sum(dev <= 0.01))
                for i in np.argsort(dev)[:top * 8]:
                    if dev[i] > tau:              # beyond tau the ranking is not exhaustive
                        break
                    t, p = t_idx[i], p_idx[i]
                    shafts = [None] * 6
                    for e, s in enumerate(perms[p]):
                        shafts[s] = (int(DA[t, e]), int(DB[t, e]), STIFFNESS[s])
                    hits[name].append(Hit(float(dev[i]), tuple(om[i]), tuple(shafts)))
                hits[name].sort(key=lambda h: h.deviation)
                del hits[name][top * 8:]
        if max_models is not None and counts["models"] >= max_models:
            break
    return {k: _distinct(v, top) for k, v in hits.items()}, counts


def _distinct(hits, top):
    """The best ``top`` hits with distinct frequencies (d5 and d6 are equal, so a tree and
    its d5 <-> d6 mirror give the same spectrum; such twins are listed once)."""
    out = []
    for h in hits:
        if all(max(abs(a / b - 1) for a, b in zip(h.omega, o.omega)) > 1e-9 for o in out):
            out.append(h)
        if len(out) == top:
            break
    return out


def as_model(hit, n2):
    """A rotortrain model of one hit: wang_xia_2022's disks, gears g1, g3 and g2 = n2, with
    the hit's shafts (built in one step: an intermediate model could close a loop)."""
    import dataclasses

    import rotortrain
    from rotortrain.common import from_dict, model_to_dict

    base = rotortrain.load("wang_xia_2022")
    shafts = tuple(dataclasses.replace(s, between=(f"d{a}", f"d{b}"), stiffness=k)
                   for s, (a, b, k) in zip(base.shafts, hit.shafts))
    gears = tuple(dataclasses.replace(g, teeth=(n2.numerator, n2.denominator),
                                      ratio=float(n2)) if g.id == "g2" else g
                  for g in base.gears)
    return from_dict(model_to_dict(dataclasses.replace(base, shafts=shafts, gears=gears)))


def fem_check(hit, n2):
    """Largest relative gap between the hit's Omega and rotortrain.fem.frequencies."""
    import rotortrain

    f = rotortrain.fem.frequencies(as_model(hit, n2))
    omega = 2 * np.pi * np.asarray(f[1:7])
    return float(np.max(np.abs(omega / np.array(hit.omega) - 1)))


def main(argv=None):
    from rotortrain.published import TABLE_6

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tau", type=float, default=0.03,
                        help="count and solve models within this relative deviation")
    parser.add_argument("--top", type=int, default=5, help="distinct best topologies shown")
    args = parser.parse_args(argv)
    start, cpu = time.perf_counter(), time.process_time()
    for ratio_label, n2 in RATIOS.items():
        t0 = time.perf_counter()
        hits, counts = search(n2, {k: np.array(v) for k, v in TABLE_6.rows.items()},
                              args.tau, args.top)
        print(f"== {ratio_label} ({time.perf_counter() - t0:.1f} s wall)")
        print("   " + "; ".join(f"{k}: {v}" for k, v in counts.items()))
        for row_label, row_hits in hits.items():
            print(f"   best against Table 6 '{row_label}':")
            if not row_hits:
                print(f"   none within {args.tau:g}")
            for rank, h in enumerate(row_hits, start=1):
                shafts = ", ".join(f"s{i} d{a}-d{b}" for i, (a, b, _) in
                                   enumerate(h.shafts, start=1))
                print(f"   #{rank}: max rel. deviation {h.deviation:.3e}; {shafts}")
                print("       Omega_1..6 = " + " ".join(f"{w:.4f}" for w in h.omega)
                      + f" rad/s (fem.frequencies check {fem_check(h, n2):.1e})")
    print(f"total run time {time.perf_counter() - start:.1f} s wall, "
          f"{time.process_time() - cpu:.1f} s CPU")


if __name__ == "__main__":
    main()
