"""Compile section of the bench table: Numba compile time, cold and from cache (not a test).

Run: .venv/bin/python benchmarks/bench_compile.py [--repeats 3] [--quick]

Each repeat: a fresh empty ``NUMBA_CACHE_DIR``; ``benchmarks/_compileprobe.py`` runs twice
in fresh interpreters with it -- the first compiles every TMM kernel ("cold"), the second
loads them from that cache ("from cache"). Rows: the first-call time of each entry point
(lumped: tmm.frequencies, tmm.modes undamped / damped / rotor, tmm.sensitivity; flexible
blades: the blade alone, tmm.modes, tmm.flexible_frequencies, tmm.modes damped,
tmm.sensitivity; each pays only for the kernels the earlier ones did not load),
``import rotortrain.tmm`` and ``import numba``, the flexible entries' sum and the total;
then one row per kernel module (``_compileprobe.py --events`` in the cold probes: the
exclusive compile CPU time of its dispatchers, with the LLVM part and the number of
dispatchers and signatures compiled) and their sum.
Times are the probe's process CPU time (Numba compiles on one thread, so on a loaded
machine CPU time is the stable figure; the median wall time is in the note). Ratio = cold /
cached. The warm solve itself is microseconds to milliseconds (see the frequencies and
modes sections), so a first call is almost all compile or cache load. The cold rows' note
gives the estimate the cold-start notice (tmm/_coldstart.py) printed before that call; a
cached row says whether any notice was printed (it must not be). Repeats are capped at 3
(a cold compile of all kernels takes about a minute on 2 loaded cores); --quick skips the
section.

For one group and the kernels that cost the time (exclusive compile time per dispatcher,
its LLVM part, the number of signatures compiled):
``NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/_compileprobe.py --group flexible --events``.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _benchlib import main_for, median_spread, row  # noqa: E402

SECTION = "compile"
ENTRIES = [("import", "import rotortrain.tmm", ""),
           ("numba", "import numba", ""),
           ("frequencies", "tmm.frequencies", "wang_xia_2022"),
           ("modes", "tmm.modes", "wang_xia_2022"),
           ("damped", "tmm.modes damped", "2-disk damped"),
           ("rotor", "tmm.modes rotor", "leadlag_validation"),
           ("sensitivity", "tmm.sensitivity", "wang_xia_2022"),
           ("blade", "tmm.blade (blade alone: frequencies, shape, hub impedance)",
            "table7_blade_hinged"),
           ("flexible", "tmm.modes flexible blades", "table7_blade_hinged"),
           ("flexible_frequencies", "tmm.flexible_frequencies", "xv15_config2_table7"),
           ("flexible_damped", "tmm.modes flexible blades, dampers", "leadlag_validation"),
           ("flexible_sensitivity", "tmm.sensitivity flexible blades", "table7_blade_hinged")]
FLEXIBLE = ("blade", "flexible", "flexible_frequencies", "flexible_damped",
            "flexible_sensitivity")


def probe(cache, events=False):
    script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "_compileprobe.py")
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, script] + (["--events"] if events else []),
                         env=env, capture_output=True, text=True, check=True, timeout=1800)
    return json.loads(out.stdout.strip().splitlines()[-1])


def by_module(events: dict) -> dict:
    """{kernel module: [exclusive compile s, of which LLVM, dispatchers, signatures]} from
    the probe's "_events" ({module.dispatcher: [s, llvm s, signatures]})."""
    out = {}
    for name, (sec, llvm, sigs) in events.items():
        tot = out.setdefault(name.split(".", 1)[0], [0.0, 0.0, 0, 0])
        tot[0] += sec
        tot[1] += llvm
        tot[2] += 1
        tot[3] += sigs
    return out


def module_rows(modules: list[dict]) -> list[dict]:
    """One row per kernel module: its exclusive cold compile time (the process CPU time of its
    dispatchers' compiles minus the compiles nested in them; median over the repeats)."""
    names = sorted({m for d in modules for m in d}, key=lambda m: -modules[0].get(m, [0])[0])
    out = []
    for name in names:
        sec = [d.get(name, [0.0, 0.0, 0, 0])[0] for d in modules]
        m, s = median_spread(sec)
        llvm, disp, sigs = modules[0].get(name, [0.0, 0.0, 0, 0])[1:]
        out.append(row(SECTION, name, "kernel module: exclusive compile, cold", m, s,
                       note=f"process CPU, {len(sec)} repeats; LLVM {llvm:.1f} s, {disp} dispatchers,"
                            f" {sigs} signatures compiled"))
    total = [sum(v[0] for v in d.values()) for d in modules]
    m, s = median_spread(total)
    out.append(row(SECTION, "-", "all kernel modules: exclusive compile, cold", m, s,
                   note="process CPU, sum of the rows above (compile events only)"))
    return out


def _estimate(line):
    """The estimate in a cold-start notice line ('about 20 s', 'a few seconds'), or 'none'."""
    if not line:
        return "none"
    return line.split(" once, ", 1)[-1].split(";", 1)[0]


def rows(repeats: int = 7, quick: bool = False) -> list[dict]:
    if quick:
        return [row(SECTION, "-", "Numba compile cold / from cache",
                    note="skipped in --quick (a cold compile takes about a minute)")]
    cold, cached, said_cold, said_cached, modules = [], [], {}, set(), []
    for _ in range(max(1, min(repeats, 3))):
        with tempfile.TemporaryDirectory(prefix="rotortrain-bench-numba-") as cache:
            c, w = probe(cache, events=True), probe(cache)
            modules.append(by_module(c.pop("_events")))
            said_cold = c.pop("_notices")
            said_cached |= {k for k, v in w.pop("_notices").items() if v}
            cold.append(c)
            cached.append(w)

    def pick(d, key, i):
        if key == "total":
            return sum(v[i] for v in d.values())
        if key == "flexible_total":
            return sum(d[k][i] for k in FLEXIBLE)
        return d[key][i]

    out = []
    for key, what, case in ENTRIES + [("flexible_total", "all flexible-blade entries", ""),
                                      ("total", "all of the above", "")]:
        c = [pick(d, key, 0) for d in cold]
        w = [pick(d, key, 0) for d in cached]
        wall = median_spread([pick(d, key, 1) for d in cold])[0]
        label = case or "-"
        if key in ("import", "numba"):           # nothing compiled: one row, all processes
            m, s = median_spread(c + w)
            out.append(row(SECTION, label, what, m, s,
                           note=f"{len(c + w)} fresh processes (no compile at import), CPU"))
            continue
        (mc, sc), (mw, sw) = median_spread(c), median_spread(w)
        total = key in ("total", "flexible_total")
        notice = "" if total else f"; notice: {_estimate(said_cold.get(key))}"
        warm = ("" if total else
                "; NOTICE PRINTED FROM CACHE" if key in said_cached else "; no notice")
        out.append(row(SECTION, label, f"{what}: first call, cold", mc, sc,
                       note=f"process CPU time, fresh NUMBA_CACHE_DIR, {len(c)} repeats; "
                            f"wall {wall:.1f} s{notice}"))
        out.append(row(SECTION, label, f"{what}: first call, from cache", mw, sw,
                       mc / mw if mw > 0 else None, note=f"ratio = cold/cached{warm}"))
    return out + module_rows(modules)


if __name__ == "__main__":
    main_for(rows, __doc__)
