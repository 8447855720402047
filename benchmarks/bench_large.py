"""Large-models section of the bench table: ``modes --count 5`` on huge lumped trees (issue 13).

Run: .venv/bin/python benchmarks/bench_large.py [--repeats 3] [--quick]

Cases (benchmarks/_benchlib.py): the 50 000-disk chain ``chain_50000`` (J ~ U(1, 10) kg m^2,
k ~ U(1e5, 1e6) N m/rad) and hubs carrying 1 000 and 2 000 identical one-disk branches
(``hub_1000``, ``hub_2000``: sqrt(k/J) with multiplicity 999 / 1 999); ``--quick``:
chain_5000, hub_300 and hub_600 (and chain_5001 for the refusal). Rows, per back-end, timed in one run:

* ``modes(model, count=5)`` on a fresh model object each call (the O(n) assembly included,
  model parsing not), with the peak memory of the same call in a fresh interpreter
  (benchmarks/_memprobe.py: rss_delta_mb = what the call added to the resident set; the
  chain and the larger hub; not with --quick).
  Target on the 50 000-disk chain: <= 10 s and <= 2 GB (issue 13: "in seconds within 2 GB";
  before it the FEM allocated 18.6 GiB). The back-ends must agree (frequencies to 1e-10)
  before anything is timed;
* the hubs: time(hub_2000) / time(hub_1000) (the fastest of 2 repeats + 1), target <= 3x (linear in the branches: 2x; the
  old cost, cubic in the multiplicity, 8x; the TMM took 21.7 s on hub_1000 before);
* every mode of the larger hub (2 001 modes, one root of multiplicity 1 999: an
  M-orthonormal basis of its eigenspace by one QR of the block, O(n m^2) at BLAS speed);
* every mode of the 50 000-disk chain: the refusal (RotortrainError before any shape is
  allocated), its time.
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _benchlib import build_case, main_for, median_spread, row  # noqa: E402
from bench_frequencies import memory  # noqa: E402

SECTION = "large"
COUNT = 5
AGREE = 1e-10


def _fresh_times(backend, name, repeats):
    """(median, spread, result) of backend.modes(count=5) on a fresh model per call."""
    models = [build_case(name) for _ in range(repeats + 1)]
    result = backend.modes(models[0], count=COUNT)            # warm: kernels loaded
    times = []
    for m in models[1:]:
        t = time.perf_counter()
        backend.modes(m, count=COUNT)
        times.append(time.perf_counter() - t)
    return (*median_spread(times), result, min(times))


def case_rows(name, repeats, target=None, with_memory=True):
    from rotortrain import fem, tmm

    out, results = [], {}
    timing = {}
    for backend in (fem, tmm):
        med, spread, res, best = _fresh_times(backend, name, repeats)
        timing[backend.__name__], results[backend.__name__] = (med, spread, best), res
    a, b = (results[k] for k in ("rotortrain.fem", "rotortrain.tmm"))
    el = ~a.rigid_body
    diff = float(np.max(np.abs(np.abs(a.s[el]) / np.abs(b.s[el]) - 1.0), initial=0.0))
    if not diff <= AGREE:
        return [row(SECTION, name, "fem vs tmm modes(count=5)",
                    note=f"DISAGREE: {diff:.1e} > {AGREE:g}")], timing
    for key, res in results.items():
        label = key.split(".")[1]
        med, spread = timing[key][:2]
        mult = [r.get("multiplicity", 1) for r in res.diagnostics.get("roots", [])]
        mem = memory(name, f"{label}.modes", COUNT) if with_memory else {}
        out.append(row(SECTION, name, f"{label}.modes(count=5), fresh model", med, spread,
                       target=target,
                       note=f"agree {diff:.1e}; largest multiplicity {max(mult, default=1)}; "
                            f"{res.diagnostics.get('eigen_solver') or 'tmm'}"[:160],
                       **mem))
    return out, timing


def every_mode_rows(name):
    """Every mode of a hub (allowed: (B + 1)^2 shape entries): one timed call per back-end,
    the repeated root listed with its full multiplicity."""
    from rotortrain import fem, tmm

    out = []
    for backend in (fem, tmm):
        model = build_case(name)
        t = time.perf_counter()
        res = backend.modes(model)
        dt = time.perf_counter() - t
        f = np.abs(res.s)
        rep = int(np.sum(np.abs(f / f[1] - 1.0) < 1e-12)) if len(f) > 1 else 0
        out.append(row(SECTION, name, f"{backend.__name__.split('.')[1]}.modes(), every mode",
                       dt, note=f"{len(f)} modes; the repeated root listed {rep} times (one call)"))
    return out


def refusal_rows(name):
    from rotortrain import fem, tmm
    from rotortrain.common import RotortrainError

    out = []
    for backend in (fem, tmm):
        model = build_case(name)
        t = time.perf_counter()
        try:
            backend.modes(model)
            note = "NOT REFUSED"
        except RotortrainError as exc:
            note = f"refused: {str(exc)[:90]}..."
        out.append(row(SECTION, name, f"{backend.__name__.split('.')[1]}.modes(), every mode",
                       time.perf_counter() - t, target="refused", note=note))
    return out


def rows(repeats: int = 3, quick: bool = False) -> list[dict]:
    repeats = max(1, min(repeats, 3))
    chain, hubs = ("chain_5000", ("hub_300", "hub_600")) if quick else \
        ("chain_50000", ("hub_1000", "hub_2000"))
    out = case_rows(chain, repeats, None if quick else "<= 10 s, <= 2 GB",
                    with_memory=not quick)[0]
    small, t_small = case_rows(hubs[0], 2 * repeats + 1, with_memory=False)
    big, t_big = case_rows(hubs[1], 2 * repeats + 1, with_memory=not quick)
    out += small + big
    for key in t_small:
        ratio = t_big[key][2] / t_small[key][2]
        out.append(row(SECTION, f"{hubs[1]} / {hubs[0]}", f"{key.split('.')[1]}.modes(count=5)"
                       " time ratio", ratio=ratio, target="<= 3x",
                       note="fastest of the repeats (a loaded machine's outliers aside); "
                            "linear in the branches: 2x; cubic in the multiplicity: 8x"))
    out += every_mode_rows(hubs[1])
    out += refusal_rows("chain_5001" if quick else chain)   # 5 001^2 > MAX_SHAPE_ENTRIES
    return out


if __name__ == "__main__":
    main_for(rows, __doc__)
