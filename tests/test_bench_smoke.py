"""`rotortrain bench`: the quick table runs end to end; the collector's contract.

The smoke run asserts structure and agreement, never speed: the header states the BLAS and
thread settings, every row has the shared keys, the frequencies section ran on the bundled
model and on synthetic chains and trees, and no section failed or found TMM and FEM (or
openTorsion and FEM) disagreeing -- the sections refuse to time solvers that disagree.
"""
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"
CLI = [str(Path(sys.executable).with_name("rotortrain"))]
if not Path(CLI[0]).exists():
    CLI = [sys.executable, "-m", "rotortrain.cli"]
SHARED_KEYS = {"section", "case", "what", "median_s", "spread", "ratio", "target", "note"}


@pytest.fixture
def run_all(monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))
    import run_all

    return run_all


def test_quick_bench_prints_header_and_sections(tmp_path):
    out_json = tmp_path / "bench.json"
    # one repeat: the checks are of structure and agreement, never of timing statistics
    # (start-up section 11.7 s -> 4.7 s, frequencies 4.1 s -> 2.9 s, measured under load)
    proc = subprocess.run(CLI + ["bench", "--quick", "--repeats", "1", "--json", str(out_json)],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    text = proc.stdout
    for key in ("machine:", "versions:", "numpy_blas:", "thread_pools:", "thread_env:",
                "numba_threads:", "blas_threads: 1"):
        assert f"  {key}" in text, key
    data = json.loads(out_json.read_text())
    assert set(data) == {"header", "rows"}
    rows = data["rows"]
    for r in rows:
        assert SHARED_KEYS <= set(r), r
        assert r["median_s"] is None or r["median_s"] > 0, r
        assert "FAILED" not in r["note"] and "DISAGREE" not in r["note"], r
    freq = [r for r in rows if r["section"] == "frequencies"]
    cases = {r["case"] for r in freq}
    assert {"wang_xia_2022", "chain_10", "tree_10", "chain_100", "tree_100"} <= cases
    wx = next(r for r in freq if r["case"] == "wang_xia_2022" and r["what"] == "tmm.frequencies")
    assert wx["target"].startswith(">= 10x") and wx["ratio"] > 0 and "evaluations/root" in wx["note"]
    assert {r["section"] for r in rows} >= {"frequencies", "modes", "start-up", "compile",
                                           "campbell"}
    startup = {r["what"]: r for r in rows if r["section"] == "start-up"}
    assert startup["rotortrain --version"]["target"] == "< 0.3 s"
    assert startup["python -c 'import rotortrain'"]["note"].endswith("numba imported: False")
    for r in rows:                       # every row is printed in the table
        assert r["what"] in text


def test_missing_and_failing_sections_are_reported(run_all, monkeypatch, tmp_path):
    broken = tmp_path / "bench_broken_for_test.py"
    broken.write_text("def rows(repeats=7, quick=False):\n    raise ValueError('boom')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(run_all, "SECTIONS", [("bench_no_such_module_for_test", "absent"),
                                              ("bench_broken_for_test", "broken")])
    rows, failed = run_all.collect(quick=True, log=open("/dev/null", "w"))
    assert failed
    assert rows[0]["section"] == "absent" and "not present" in rows[0]["note"]
    assert rows[1]["section"] == "broken" and rows[1]["note"] == "FAILED: ValueError: boom"


def test_met_column_reads_the_target(run_all):
    from _benchlib import met, row

    assert met(row("s", "c", "w", ratio=6.0, target=">= 5x (stretch 10x)")) == "yes"
    assert met(row("s", "c", "w", ratio=4.9, target=">= 5x")) == "NO"
    assert met(row("s", "c", "w", median_s=0.25, target="< 0.3 s")) == "yes"
    assert met(row("s", "c", "w", median_s=2.5, target="< 2 s")) == "NO"
    assert met(row("s", "c", "w", median_s=0.2, target="<= 0.2 s")) == "yes"
    assert met(row("s", "c", "w", median_s=0.2, target="< 0.2 s")) == "NO"
    assert met(row("s", "c", "w", median_s=0.21, target="<= 0.2 s")) == "NO"
    assert met(row("s", "c", "w", ratio=3.0)) == ""


@pytest.mark.parametrize("argv, needle", [
    (["--repeats", "0"], "--repeats must be >= 1"),
    (["--blas-threads", "-1"], "--blas-threads must be >= 0"),
    (["--only", "no_such_section"], "unknown section"),
    (["--json", "/no/such/dir/out.json"], "no such directory"),
    (["--json", "/tmp"], "is a directory"),
    (["--json", "/proc/out.json"], "cannot write it"),
])
def test_bad_bench_arguments_exit_2_without_traceback(capsys, argv, needle):
    from rotortrain.cli import main

    assert main(["bench", *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_bench_outside_a_checkout_fails_clearly(monkeypatch, tmp_path):
    import rotortrain.bench as bench
    from rotortrain.common import RotortrainError

    monkeypatch.setattr(bench, "__file__", str(tmp_path / "site" / "rotortrain" / "bench.py"))
    with pytest.raises(RotortrainError, match="benchmarks/ folder of a source checkout"):
        bench.benchmarks_dir()


def test_memory_probe_sees_the_dense_matrices():
    """The dense path of a 1000-disk chain holds the reduced M and K, 1000 x 1000 float64 =
    8 MB each: the probe (fresh process, peak reset before the solve) must see at least
    those 16 MB, both traced and in the resident set; the TMM path on the same chain keeps
    O(n) arrays (well under one such matrix)."""
    probe = str(BENCH / "_memprobe.py")

    def measure(solver):
        out = subprocess.run([sys.executable, probe, "chain_1000", solver, "10"],
                             capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout.strip().splitlines()[-1])

    dense, tmm = measure("eigh"), measure("tmm")
    assert dense["traced_mb"] >= 16.0 and tmm["traced_mb"] < 8.0
    if dense["method"] == "VmHWM":
        assert dense["rss_delta_mb"] >= 15.0 and tmm["rss_delta_mb"] < 8.0
    assert dense["rss_mb"] >= dense["rss_delta_mb"] > 0.0
