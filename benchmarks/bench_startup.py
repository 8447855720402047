"""Start-up section of the bench table: wall time of fresh processes (not a test).

Run: .venv/bin/python benchmarks/bench_startup.py [--repeats 7] [--quick]

Each command runs once untimed (Numba cache and OS file cache warm), then ``repeats`` times
in a fresh process, timed from spawn to exit; median and spread over the repeats. Targets
(issue 8): ``rotortrain --version`` < 0.3 s; the CLI's first result in a fresh process
with a warm Numba cache < 2 s. The ``import rotortrain`` row also checks that Numba was
not imported (the note says so). --quick: the first three commands only. The ``rotortrain`` script next to this interpreter is
used when present, else ``python -m rotortrain.cli``.

Cold rows (not in --quick): the first ``rotortrain modes wang_xia_2022 --solver tmm`` on
a fresh empty ``NUMBA_CACHE_DIR`` (once; the note counts the cold-start notice lines it
printed on stderr: one expected), and, only with ``ROTORTRAIN_BENCH_CLONE=1`` (it takes
minutes), ``git clone`` of this checkout and ``make test`` in the clone, timed from clone
to exit (fresh venv, empty Numba cache).
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _benchlib import main_for, median_spread, row  # noqa: E402

SECTION = "start-up"


def cli():
    exe = os.path.join(os.path.dirname(sys.executable), "rotortrain")
    return [exe] if os.access(exe, os.X_OK) else [sys.executable, "-m", "rotortrain.cli"]


def commands():
    """(label, argv, target) of the timed commands."""
    r = cli()
    py = [sys.executable, "-c", "import sys, rotortrain; print('numba' in sys.modules)"]
    return [("rotortrain --version", r + ["--version"], "< 0.3 s"),
            ("python -c 'import rotortrain'", py, None),
            ("rotortrain modes wang_xia_2022 --solver tmm",
             r + ["modes", "wang_xia_2022", "--solver", "tmm"], "< 2 s"),
            ("rotortrain modes wang_xia_2022 --solver fem",
             r + ["modes", "wang_xia_2022", "--solver", "fem"], "< 2 s"),
            ("rotortrain modes xv15_config2 --solver tmm",
             r + ["modes", "xv15_config2", "--solver", "tmm"], "< 2 s")]


def run(argv):
    t = time.perf_counter()
    out = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    dt = time.perf_counter() - t
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} exited {out.returncode}: {out.stderr[-300:]}")
    return dt, out.stdout


def rows(repeats: int = 7, quick: bool = False) -> list[dict]:
    cmds = commands()
    if quick:
        repeats, cmds = min(repeats, 3), cmds[:3]
    out = []
    for label, argv, target in cmds:
        try:
            _, text = run(argv)                      # warm-up: caches, not timed
            times = [run(argv)[0] for _ in range(repeats)]
        except (RuntimeError, subprocess.SubprocessError, OSError) as exc:
            out.append(row(SECTION, "fresh process", label, target=target,
                           note=f"FAILED: {exc}"))
            continue
        med, spread = median_spread(times)
        note = f"{repeats} fresh processes, warm Numba cache"
        if label.startswith("python"):
            note += "; numba imported: " + text.strip()
        out.append(row(SECTION, "fresh process", label, med, spread, target=target, note=note))
    return out if quick else out + cold_rows()


def cold_rows() -> list[dict]:
    """The first CLI result on an empty Numba cache; the fresh-clone ``make test`` (opt-in)."""
    label = "rotortrain modes wang_xia_2022 --solver tmm"
    out = []
    with tempfile.TemporaryDirectory(prefix="rotortrain-bench-numba-") as cache:
        t = time.perf_counter()
        proc = subprocess.run(cli() + ["modes", "wang_xia_2022", "--solver", "tmm"],
                              capture_output=True, text=True, timeout=1800,
                              env=dict(os.environ, NUMBA_CACHE_DIR=cache))
        dt = time.perf_counter() - t
    said = [ln for ln in proc.stderr.splitlines() if ln.startswith("rotortrain: compiling")]
    out.append(row(SECTION, "empty Numba cache", f"{label}: first result, cold",
                   dt if proc.returncode == 0 else None,
                   note=(f"one fresh process and NUMBA_CACHE_DIR; {len(said)} notice line(s)"
                         if proc.returncode == 0 else f"FAILED: {proc.stderr[-300:]}")))
    what = "git clone + make test (fresh venv, empty Numba cache)"
    if os.environ.get("ROTORTRAIN_BENCH_CLONE") != "1":
        return out + [row(SECTION, "fresh clone", what,
                          note="skipped: set ROTORTRAIN_BENCH_CLONE=1 (takes minutes)")]
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with tempfile.TemporaryDirectory(prefix="rotortrain-bench-clone-") as tmp:
        t = time.perf_counter()
        proc = subprocess.run(f"git clone -q {here} {tmp}/x && make -C {tmp}/x test",
                              shell=True, capture_output=True, text=True, timeout=7200)
        dt = time.perf_counter() - t
    tail = proc.stdout.strip().splitlines()[-1:] or ["?"]
    return out + [row(SECTION, "fresh clone", what, dt if proc.returncode == 0 else None,
                      target="< 240 s", note=(tail[0] if proc.returncode == 0
                                              else f"FAILED: {tail[0]}"))]


if __name__ == "__main__":
    main_for(rows, __doc__)
