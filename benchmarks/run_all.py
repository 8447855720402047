"""The one bench table: every section of benchmarks/ collected and printed together.

Run: ``make bench``, ``rotortrain bench [--quick] [--repeats N] [--json out.json]`` or
``.venv/bin/python benchmarks/run_all.py [same flags]``.

A section is a module ``benchmarks/bench_*.py`` exposing ``rows(repeats=7, quick=False)``
(list of dicts: section, case, what, median_s, spread, ratio, target, note; optional
peak_rss_mb, rss_delta_mb, solve_mb, memory_method); :data:`SECTIONS` lists them in table order. A listed module that
is not present is skipped with a note; a section that raises is reported as FAILED (exit
status 1). The header (machine, BLAS, thread settings, Numba threading layer, versions,
load average) is taken after the sections ran, so the threading layer a parallel section
started is known. Progress goes to stderr, the table to stdout.
"""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import os
import platform
import subprocess
import sys
import time
import traceback

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from _benchlib import KEYS, format_rows, limit_blas, row  # noqa: E402

# (module, section label) in table order; bench_parallel and bench_campbell_flexible are
# written by other work and may be absent.
SECTIONS = [("bench_frequencies", "frequencies"),
            ("bench_tmm", "modes"),
            ("bench_opentorsion", "openTorsion"),
            ("bench_fem_modes", "fem.modes"),
            ("bench_large", "large"),
            ("bench_compile", "compile"),
            ("bench_startup", "start-up"),
            ("bench_parallel", "parallel"),
            ("bench_campbell", "campbell"),
            ("bench_campbell_flexible", "campbell_flexible"),
            ("bench_distributed", "shafts with inertia"),
            ("bench_response", "response"),
            ("bench_tmm_response", "forced response")]
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
               "NUMBA_NUM_THREADS", "NUMBA_THREADING_LAYER", "NUMBA_CACHE_DIR")


def collect(repeats=7, quick=False, only=None, log=None):
    """(rows, failed): the rows of every listed section (``only``: labels or module names
    to keep), and whether any section raised; progress lines on ``log`` (default: the
    sys.stderr of the call, not of the import)."""
    log = sys.stderr if log is None else log
    out, failed = [], False
    for module, label in SECTIONS:
        if only and label not in only and module not in only:
            continue
        if importlib.util.find_spec(module) is None:
            out.append(row(label, "-", f"benchmarks/{module}.py",
                           note="module not present: section skipped"))
            continue
        t = time.perf_counter()
        print(f"[bench] {label} ({module}) ...", file=log, flush=True)
        try:
            got = importlib.import_module(module).rows(repeats=repeats, quick=quick)
        except Exception as exc:  # a broken section must not hide the others
            failed = True
            tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
            out.append(row(label, "-", f"benchmarks/{module}.py", note=f"FAILED: {tb}"))
            continue
        for r in got:
            for key in KEYS:
                r.setdefault(key, {"section": label, "note": ""}.get(key))
        out += got
        print(f"[bench] {label}: {len(got)} rows in {time.perf_counter() - t:.1f} s",
              file=log, flush=True)
    return out, failed


def _blas(config_module):
    try:
        info = config_module.show_config(mode="dicts")["Build Dependencies"]["blas"]
        return " ".join(str(info.get(k, "")) for k in ("name", "version")).strip() + (
            f" ({info['openblas configuration']})" if info.get("openblas configuration")
            else "")
    except Exception as exc:  # older numpy / scipy: no dict mode
        return f"unknown ({type(exc).__name__})"


def header() -> dict:
    """Machine, libraries, BLAS and thread settings of this run."""
    import numba
    import numpy as np
    import scipy

    import rotortrain

    h = {"date_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()),
         "machine": f"{platform.system()} {platform.machine()}, {os.cpu_count()} cpus "
                    f"({len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else '?'}"
                    " usable)",
         "load_average": " ".join(f"{x:.2f}" for x in os.getloadavg()),
         "versions": f"python {platform.python_version()}, rotortrain {rotortrain.__version__}, "
                     f"numpy {np.__version__}, scipy {scipy.__version__}, "
                     f"numba {numba.__version__}"}
    try:
        with open("/proc/cpuinfo") as fh:
            model = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")),
                         None)
        if model:
            h["machine"] += f", {model}"
    except OSError:
        pass
    try:
        from importlib.metadata import version

        h["versions"] += f", opentorsion {version('opentorsion')}"
    except Exception:
        h["versions"] += ", opentorsion not installed"
    try:
        commit = subprocess.run(["git", "-C", HERE, "rev-parse", "--short", "HEAD"],
                                capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", HERE, "status", "--porcelain"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
        if commit:
            h["versions"] += f", git {commit}{' (modified)' if dirty else ''}"
    except (OSError, subprocess.SubprocessError):
        pass
    h["numpy_blas"] = _blas(np)
    h["scipy_blas"] = _blas(scipy)
    try:
        from threadpoolctl import threadpool_info

        h["thread_pools"] = "; ".join(
            f"{i.get('internal_api')} {i.get('version')} threads={i.get('num_threads')} "
            f"({i.get('threading_layer')}, {os.path.basename(i.get('filepath', ''))})"
            for i in threadpool_info())
    except ImportError:
        h["thread_pools"] = "threadpoolctl not installed (bench extra): BLAS threads unknown"
    h["thread_env"] = ", ".join(f"{k}={os.environ.get(k, 'unset')}" for k in THREAD_VARS)
    try:
        active = numba.threading_layer()
    except ValueError:
        active = "not initialised (no parallel kernel ran in this process)"
    h["numba_threads"] = (f"NUMBA_NUM_THREADS={numba.config.NUMBA_NUM_THREADS}, "
                          f"get_num_threads()={numba.get_num_threads()}, threading layer "
                          f"config={numba.config.THREADING_LAYER}, active={active}")
    return h


LEGEND = ("median: per call, over repeats (each repeat a batch of warm calls unless said); "
          "spread = (max - min) / median; ratio: the row's figure of merit (see note); "
          "met: target reached in this run; RSS MB: peak resident set of a fresh process "
          "during the solve (Linux VmHWM reset before it; libraries included); +RSS MB: what "
          "the solve added; solve MB: tracemalloc peak of the solve (Python/NumPy "
          "allocations). Timings on a loaded machine are provisional.")


def format_table(head, rows) -> str:
    lines = ["rotortrain bench"] + [f"  {k}: {v}" for k, v in head.items()]
    lines += [f"  {LEGEND}", "", format_rows(rows)]
    return "\n".join(lines)


def run(repeats=7, quick=False, json_out=None, only=None, blas_threads=1) -> int:
    """Collect, print the table, optionally write {'header', 'rows'} as JSON; exit status.

    blas_threads: BLAS / LAPACK threads during the run (default 1: every solve timed here is
    serial and small, and on 2 cores two OpenBLAS copies -- numpy's and scipy's wheels each
    bundle one -- with 2 threads each oversubscribe the machine: dense eigh then runs 10-30x
    slower on a loaded machine; 0 keeps the environment's setting)."""
    t = time.perf_counter()
    load0 = " ".join(f"{x:.2f}" for x in os.getloadavg())
    blas_note = limit_blas(blas_threads)
    rows, failed = collect(repeats=repeats, quick=quick, only=only)
    head = header()
    head["blas_threads"] = blas_note
    head["load_average"] = f"{load0} at start, {head['load_average']} at end"
    head["settings"] = (f"repeats={repeats}, quick={quick}, wall {time.perf_counter() - t:.0f} s"
                        + (f", sections {','.join(only)}" if only else ""))
    print(format_table(head, rows))
    if json_out:
        with open(json_out, "w") as fh:
            json.dump({"header": head, "rows": rows}, fh, indent=1)
        print(f"wrote {json_out}", file=sys.stderr)
    return 1 if failed else 0


def parser():
    ap = argparse.ArgumentParser(prog="rotortrain bench", description=__doc__.splitlines()[0])
    add_arguments(ap)
    return ap


def add_arguments(ap):
    ap.add_argument("--quick", action="store_true",
                    help="tiny cases only (well under a minute; no compile, no memory)")
    ap.add_argument("--repeats", type=int, default=7, help="repeats per timed case (default 7)")
    ap.add_argument("--json", metavar="OUT.json", help="also write the table as JSON")
    ap.add_argument("--only", metavar="SECTION[,SECTION]",
                    help="only these sections (labels or module names)")
    ap.add_argument("--blas-threads", type=int, default=1, metavar="N",
                    help="BLAS/LAPACK threads during the run (default 1; 0: as the "
                         "environment sets them)")


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    if args.repeats < 1 or args.blas_threads < 0:
        print("rotortrain bench: error: --repeats must be >= 1 and --blas-threads >= 0 "
              f"(got {args.repeats}, {args.blas_threads})", file=sys.stderr)
        return 2
    only = [s.strip() for s in args.only.split(",") if s.strip()] if args.only else None
    return run(repeats=args.repeats, quick=args.quick, json_out=args.json, only=only,
               blas_threads=args.blas_threads)


if __name__ == "__main__":
    sys.exit(main())
