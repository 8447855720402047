"""``rotortrain bench``: run the benchmark table of the source checkout's ``benchmarks/``.

The benchmarks are not installed with the package: they are found next to the package
source (an editable install, ``pip install -e .``, or running from the checkout), else the
command fails with a clear message. Nothing here is imported by ``import rotortrain``.
"""
from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path

from rotortrain.common.errors import RotortrainError


def benchmarks_dir() -> Path:
    """The ``benchmarks/`` folder beside the ``rotortrain`` package source."""
    here = Path(__file__).resolve().parent.parent / "benchmarks"
    if not (here / "run_all.py").is_file():
        raise RotortrainError(
            f"rotortrain bench needs the benchmarks/ folder of a source checkout; none at "
            f"{here} (the benchmarks are not installed: clone the repository and "
            "`pip install -e '.[bench]'`, then run `rotortrain bench` or `make bench`)")
    return here


def run(quick=False, repeats=7, json_out=None, only=None, blas_threads=1) -> int:
    """Collect and print every section (see ``benchmarks/run_all.py``); exit status.
    ``only``: comma-separated section labels or module names; ``blas_threads``: BLAS threads
    during the run (0: as the environment sets them)."""
    from rotortrain.common.limits import MAX_REPEATS, check_size, usable_cpus

    if repeats < 1:
        raise RotortrainError(f"--repeats must be >= 1 (got {repeats})")
    check_size("repeats", repeats, MAX_REPEATS, "--repeats")
    if blas_threads < 0:
        raise RotortrainError(f"--blas-threads must be >= 0 (got {blas_threads})")
    check_size("blas_threads", blas_threads, usable_cpus(), "--blas-threads", low=0,
               why="the CPUs this process may use; more BLAS threads only share them")
    if json_out is not None:
        parent = os.path.dirname(os.path.abspath(json_out))
        if not json_out.strip() or not os.path.isdir(parent):
            raise RotortrainError(f"--json {json_out!r}: no such directory {parent!r}")
        if os.path.isdir(json_out):
            raise RotortrainError(f"--json {json_out!r} is a directory: give a file name")
        existed = os.path.exists(json_out)
        try:                                  # fail now, not after minutes of benchmarking
            with open(json_out, "a"):
                pass
        except OSError as exc:
            raise RotortrainError(f"--json {json_out!r}: cannot write it ({exc.strerror})") \
                from None
        if not existed:
            os.remove(json_out)
    if only is not None:
        only = [s.strip() for s in only.split(",") if s.strip()]
        if not only:
            raise RotortrainError("--only needs at least one section name")
    folder = str(benchmarks_dir())
    if folder not in sys.path:
        sys.path.insert(0, folder)
    run_all = importlib.import_module("run_all")
    known = {name for pair in run_all.SECTIONS for name in pair}
    unknown = [s for s in only or () if s not in known]
    if unknown:
        labels = ", ".join(label for _, label in run_all.SECTIONS)
        raise RotortrainError(f"--only {','.join(unknown)}: unknown section (sections: {labels})")
    return run_all.run(repeats=repeats, quick=quick, json_out=json_out, only=only,
                       blas_threads=blas_threads)
