"""Shared pieces of the benchmark sections (not a test): synthetic models, the timer, the
row format of the one bench table, and the stand-alone runner of a section.

A section is a module ``benchmarks/bench_*.py`` with ``rows(repeats=7, quick=False)``
returning a list of dicts with the keys of :data:`KEYS` (see :func:`row`); the collector
``benchmarks/run_all.py`` prints all sections as one table.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import time

import numpy as np

KEYS = ("section", "case", "what", "median_s", "spread", "ratio", "target", "note")
# optional keys: peak_rss_mb (peak resident set of the measuring subprocess during the
# call, MB), rss_delta_mb (what the call added to it), solve_mb (tracemalloc peak of the
# call: Python / NumPy allocations, MB), memory_method ('VmHWM' or 'ru_maxrss')
SIZES = (10, 100, 1000, 10_000)
QUICK_SIZES = (10, 100)


def row(section, case, what, median_s=None, spread=None, ratio=None, target=None, note="",
        **extra) -> dict:
    """One table row; ``median_s`` seconds (median over repeats), ``spread`` = (max - min) /
    median over the repeats, ``ratio`` the row's figure of merit, ``target`` e.g. '>= 5x'."""
    out = {"section": section, "case": case, "what": what,
           "median_s": None if median_s is None else float(median_s),
           "spread": None if spread is None else float(spread),
           "ratio": None if ratio is None or not math.isfinite(ratio) else float(ratio),
           "target": target, "note": note}
    out.update(extra)
    return out


# ------------------------------------------------------------------ synthetic models
def chain(n, seed=0):
    """Free-free chain of ``n`` disks: J ~ U(1, 10) kg m^2, k ~ U(1e5, 1e6) N m/rad."""
    from rotortrain.common import from_dict

    rng = np.random.default_rng(seed)
    disks = [{"id": f"c{i}", "inertia": float(J)} for i, J in enumerate(rng.uniform(1, 10, n))]
    shafts = [{"id": f"k{i}", "between": [f"c{i}", f"c{i + 1}"], "stiffness": float(k)}
              for i, k in enumerate(rng.uniform(1e5, 1e6, n - 1))]
    return from_dict({"schema": 1, "name": f"chain_{n}", "disk": disks, "shaft": shafts})


def chain_arrays(n, seed=0):
    """(J, k) of :func:`chain` (same draws), for building the chain in other codes."""
    rng = np.random.default_rng(seed)
    return rng.uniform(1, 10, n), rng.uniform(1e5, 1e6, n - 1)


def tree(n, seed=0):
    """Random branched geared tree of ``n`` disks: disk i hangs from disk i-1 (p = 0.7) or
    from a random earlier disk, by a shaft (k ~ U(1e5, 1e6) N m/rad) or, with p = 0.15, an
    ideal gear of ratio U(0.5, 3); J ~ U(1, 10) kg m^2. Free (one rigid-body mode)."""
    from rotortrain.common import from_dict

    rng = np.random.default_rng(seed + 1000)
    disks = [{"id": "d0", "inertia": float(rng.uniform(1, 10))}]
    shafts, gears = [], []
    for i in range(1, n):
        parent = i - 1 if rng.random() < 0.7 else int(rng.integers(i))
        disks.append({"id": f"d{i}", "inertia": float(rng.uniform(1, 10))})
        if rng.random() < 0.15:
            gears.append({"id": f"g{len(gears)}", "between": [f"d{parent}", f"d{i}"],
                          "ratio": float(rng.uniform(0.5, 3.0))})
        else:
            shafts.append({"id": f"s{len(shafts)}", "between": [f"d{parent}", f"d{i}"],
                           "stiffness": float(rng.uniform(1e5, 1e6))})
    spec = {"schema": 1, "name": f"tree_{n}", "disk": disks, "shaft": shafts}
    if gears:
        spec["gear"] = gears
    return from_dict(spec)


def hub(branches):
    """A hub (J = 50 kg m^2) carrying ``branches`` identical one-disk branches (J = 2 kg m^2,
    k = 3e6 N m/rad): sqrt(k/J) with multiplicity branches - 1."""
    from rotortrain.common import from_dict

    disks = [{"id": "h", "inertia": 50.0}] + [{"id": f"b{i}", "inertia": 2.0}
                                              for i in range(branches)]
    shafts = [{"id": f"s{i}", "between": ["h", f"b{i}"], "stiffness": 3e6}
              for i in range(branches)]
    return from_dict({"schema": 1, "name": f"hub_{branches}", "disk": disks, "shaft": shafts})


def build_case(name):
    """A bench case by name: 'chain_N', 'tree_N', 'hub_N' or a bundled model name."""
    m = re.fullmatch(r"(chain|tree|hub)_(\d+)", name)
    if m:
        return {"chain": chain, "tree": tree, "hub": hub}[m.group(1)](int(m.group(2)))
    import rotortrain

    return rotortrain.load(name)


# ------------------------------------------------------------------ timing
def timed(fn, repeats=7, budget=0.5, first=None):
    """(median, spread) seconds per call of ``fn``: one warm-up call, then ``repeats``
    batches, each of as many calls as fit in about budget / repeats (at least one);
    spread = (max - min) / median of the per-call batch times. ``first``: the seconds of a
    call already made (a slow call is then not repeated for the warm-up)."""
    if first is None:
        t = time.perf_counter()
        fn()
        first = time.perf_counter() - t
    batch = max(1, int(budget / repeats / max(first, 1e-7)))
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(batch):
            fn()
        times.append((time.perf_counter() - t) / batch)
    return median_spread(times)


def cpu_per_call(fn, budget=0.2, repeats=5):
    """The least process CPU seconds per call of ``fn`` over ``repeats`` batches of about
    budget / repeats each (warm; on a shared machine less inflated than the wall median)."""
    t = time.process_time()
    fn()
    first = max(time.process_time() - t, 1e-7)
    batch = max(1, int(budget / repeats / first))
    best = float("inf")
    for _ in range(repeats):
        t = time.process_time()
        for _ in range(batch):
            fn()
        best = min(best, (time.process_time() - t) / batch)
    return best


def median_spread(times):
    """(median, (max - min) / median) of a list of seconds."""
    med = float(np.median(times))
    return med, (max(times) - min(times)) / med if med > 0 else 0.0


_LIMITS = []            # the threadpoolctl limiter stays alive for the run


def limit_blas(threads):
    """Limit every BLAS / LAPACK thread pool to ``threads`` (0: leave the environment's
    setting): the environment variables for the fresh processes the sections start and for
    libraries loaded later, threadpoolctl for the ones already loaded. Returns a note."""
    if not threads:
        return "as the environment sets them (--blas-threads 0)"
    for key in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[key] = str(threads)
    import numpy  # noqa: F401  (load both OpenBLAS copies, then limit them)
    import scipy.linalg  # noqa: F401

    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return (f"{threads} by OPENBLAS_NUM_THREADS / MKL_NUM_THREADS for fresh processes only: "
                "threadpoolctl (bench extra) is not installed, the BLAS already loaded here "
                "keeps its threads")
    _LIMITS.append(threadpool_limits(limits=threads, user_api="blas"))
    return f"{threads} (--blas-threads; threadpoolctl and OPENBLAS_NUM_THREADS / MKL_NUM_THREADS)"


# ------------------------------------------------------------------ table
def met(r) -> str:
    """'yes' / 'NO' for a target '>= Nx' / '<= Nx' (on ratio) or '< X s' / '<= X s' (on
    median_s), else ''."""
    target = r.get("target") or ""
    m = re.match(r"\s*(>=|<=)\s*([\d.]+)\s*x", target)
    if m and r.get("ratio") is not None:
        ok = r["ratio"] >= float(m.group(2)) if m.group(1) == ">=" else \
            r["ratio"] <= float(m.group(2))
        return "yes" if ok else "NO"
    m = re.match(r"\s*(<=?)\s*([\d.]+)\s*s", target)
    if m and r.get("median_s") is not None:
        limit = float(m.group(2))
        ok = r["median_s"] <= limit if m.group(1) == "<=" else r["median_s"] < limit
        return "yes" if ok else "NO"
    return ""


def _time(t):
    if t is None:
        return "-"
    if t >= 1.0:
        return f"{t:.2f} s"
    if t >= 1e-3:
        return f"{t * 1e3:.2f} ms"
    return f"{t * 1e6:.1f} us"


def _mb(x):
    return "-" if x is None else f"{x:.1f}"


def format_rows(rows) -> str:
    """The rows as one fixed-width text table (columns: section, case, what, median, spread,
    ratio, target, met, peak RSS MB, +RSS MB, solve MB, note)."""
    cols = ("section", "case", "what", "median", "spread", "ratio", "target", "met",
            "RSS MB", "+RSS MB", "solve MB", "note")
    body = []
    for r in rows:
        body.append((r["section"], r["case"], r["what"], _time(r.get("median_s")),
                     "-" if r.get("spread") is None else f"{r['spread']:.0%}",
                     "-" if r.get("ratio") is None else f"{r['ratio']:.3g}x",
                     r.get("target") or "", met(r), _mb(r.get("peak_rss_mb")),
                     _mb(r.get("rss_delta_mb")), _mb(r.get("solve_mb")), r.get("note") or ""))
    width = [max(len(c), *(len(b[i]) for b in body)) if body else len(c)
             for i, c in enumerate(cols)]
    width[-1] = len(cols[-1])
    right = {3, 4, 5, 8, 9, 10}

    def line(cells):
        return "  ".join(c.rjust(w) if i in right else c.ljust(w)
                         for i, (c, w) in enumerate(zip(cells, width))).rstrip()

    out = [line(cols), "  ".join("-" * w for w in width)]
    out += [line(b) for b in body]
    return "\n".join(out)


def main_for(rows_fn, doc):
    """Stand-alone run of one section: ``python benchmarks/bench_x.py [--repeats N] [--quick]``."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--blas-threads", type=int, default=1, metavar="N",
                    help="BLAS/LAPACK threads (default 1; 0: as the environment sets them)")
    args = ap.parse_args()
    print(f"BLAS threads: {limit_blas(args.blas_threads)}")
    print(format_rows(rows_fn(repeats=args.repeats, quick=args.quick)))
