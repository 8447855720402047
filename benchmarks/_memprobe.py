"""Peak memory of one solve, measured in a fresh interpreter (run by bench_frequencies).

    python benchmarks/_memprobe.py CASE SOLVER COUNT

CASE: 'chain_N', 'tree_N', 'hub_N' or a bundled model; SOLVER: tmm | fem | eigh | tmm.modes |
fem.modes; COUNT: number of modes or 'all'. The solver is first run on a second, identical
instance of the case (Numba kernels loaded, caches of that instance only), then the
measured instance is solved once from cold arrays (array / matrix build included; for eigh
the dense reduced matrices are assembled inside the measurement). Prints one JSON object:

* ``rss_mb``: the process's peak resident set during the solve (MB, interpreter and
  libraries included), Linux ``VmHWM`` of /proc/self/status after resetting it to the
  current RSS just before the solve (``echo 5 > /proc/self/clear_refs``);
  ``rss_delta_mb``: that peak minus the RSS before the solve, i.e. what the solve added.
  (``ru_maxrss`` is not used where this works: Linux keeps it across fork and exec, so a
  child of a large bench process would report the parent's size.) Elsewhere: ru_maxrss,
  ``method`` says which;
* ``traced_mb``: tracemalloc peak during the solve (Python and NumPy allocations; memory
  LAPACK or Numba allocate outside NumPy is not traced).
"""
from __future__ import annotations

import json
import os
import resource
import sys
import tracemalloc

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _benchlib import build_case  # noqa: E402


def solver_fn(solver, count):
    import scipy.linalg

    from rotortrain import fem, tmm

    if solver == "tmm":
        return lambda m: tmm.frequencies(m, count=count)
    if solver == "fem":
        return lambda m: fem.frequencies(m, count=count)
    if solver == "tmm.modes":
        return lambda m: tmm.modes(m, count=count)
    if solver == "fem.modes":
        return lambda m: fem.modes(m, count=count)
    if solver == "eigh":
        def eigh(m):
            M, _, K = fem.reduced_matrices(m)[:3]
            sub = None if count is None else (0, min(count, len(M)) - 1)
            return scipy.linalg.eigh(K, M, eigvals_only=True, subset_by_index=sub)
        return eigh
    raise SystemExit(f"unknown solver {solver!r}")


def _status_mb(key):
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024.0
    raise KeyError(key)


def _reset_peak():
    """Reset VmHWM to the current RSS; the method used ('VmHWM' or 'ru_maxrss')."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        _status_mb("VmHWM")
        return "VmHWM"
    except OSError:
        return "ru_maxrss"
    except KeyError:
        return "ru_maxrss"


def main(argv):
    case, solver, count = argv
    count = None if count == "all" else int(count)
    fn = solver_fn(solver, count)
    fn(build_case(case))                       # kernels loaded / compiled, other instance
    model = build_case(case)
    method = _reset_peak()
    if method == "VmHWM":
        before = _status_mb("VmRSS")
    else:
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    tracemalloc.start()
    fn(model)
    traced = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    if method == "VmHWM":
        peak = _status_mb("VmHWM")
    else:
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(json.dumps({"rss_mb": peak, "rss_delta_mb": max(0.0, peak - before),
                      "traced_mb": traced, "method": method}))


if __name__ == "__main__":
    main(sys.argv[1:])
