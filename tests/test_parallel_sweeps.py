"""Parallel sweeps (issue 8, items 2-3): the TMM prange grid kernel, the process-pool and
executor sweeps, and a dask.distributed cluster.

Truth: the per-point ``tmm.frequencies`` (the grid must reproduce it bitwise: README "Row p
is exactly ..."; the prange loop runs the same per-point kernel), the
other solver per point (``fem.frequencies``, 1e-9), the two-disk closed form, and the
serial sweep (every parallel sweep must equal it exactly)."""
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import rotortrain
from rotortrain import fem, tmm
from rotortrain.common import RotortrainError, get_parameter, loads, with_parameters
from rotortrain.sweep import process_pool, sweep

from conftest import toml_model

WANG_XIA = rotortrain.load("wang_xia_2022")
SWEEP_FIELDS = ("values", "eigenvalues", "shapes", "shaft_torque", "min_mac", "rigid")

# a grounded, geared tree: the k_ground sum of two shafts to ground on one geared group
# (a, b geared 1:3; a held by ka to the grounded disk g, b by kb to the grounded g2), a
# chain c1-c2 hung on b
GROUNDED = loads(toml_model("""
[[disk]]
id = "g"
inertia = 1.0
grounded = true
[[disk]]
id = "g2"
inertia = 1.0
grounded = true
[[disk]]
id = "a"
inertia = 2.0
[[disk]]
id = "b"
inertia = 0.7
[[disk]]
id = "c1"
inertia = 3.1
[[disk]]
id = "c2"
inertia = 0.9
[[shaft]]
id = "ka"
between = ["g", "a"]
stiffness = 4.0e5
[[shaft]]
id = "kb"
between = ["b", "g2"]
stiffness = 1.5e5
[[shaft]]
id = "k1"
between = ["b", "c1"]
stiffness = 2.2e5
[[shaft]]
id = "k2"
between = ["c1", "c2"]
stiffness = 7.0e4
[[gear]]
id = "gab"
between = ["a", "b"]
ratio = 3.0
""", name="grounded_geared"))


def per_point(model, key, values, **kw):
    return [tmm.frequencies(with_parameters(model, {key: float(v)}), **kw) for v in values]


def assert_sweeps_equal(a, b):
    for name in SWEEP_FIELDS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.coordinates == b.coordinates and a.shafts == b.shafts and a.notes == b.notes


# --- the grid kernel -------------------------------------------------------------------

@pytest.mark.parametrize("model,key", [(WANG_XIA, k) for k in
                                       ("s1.stiffness", "s4.stiffness", "s6.stiffness",
                                        "d1.inertia", "d3.inertia", "d9.inertia",
                                        "g1.ratio", "g3.ratio")]
                         + [(GROUNDED, k) for k in ("ka.stiffness", "kb.stiffness",
                                                    "k2.stiffness", "a.inertia", "b.inertia",
                                                    "c2.inertia", "g.inertia", "gab.ratio")])
def test_grid_equals_tmm_frequencies_per_point(model, key):
    values = get_parameter(model, key) * np.geomspace(0.2, 5.0, 23)
    grid = tmm.frequencies_grid(model, key, values)
    want = np.array(per_point(model, key, values))
    assert grid.shape == want.shape == (23, tmm.frequencies(model).size)
    np.testing.assert_array_equal(grid, want)          # "exactly" (README): bitwise
    assert not np.array_equal(grid[0], grid[-1]) or key == "g.inertia"   # the key acts
    if not key.endswith(".ratio"):      # the vectorised one-entry edit, not the slow path
        from rotortrain.tmm import fast, grid as grid_module

        element, field = key.split(".")
        assert grid_module._arrays_edit(model, key, element, field, values,
                                        fast.compiled(model)) is not None


@pytest.mark.parametrize("key", ["s2.stiffness", "d5.inertia", "g2.ratio"])
def test_grid_equals_fem_frequencies_per_point(key):
    values = get_parameter(WANG_XIA, key) * np.linspace(0.5, 2.0, 9)
    grid = tmm.frequencies_grid(WANG_XIA, key, values)
    for row, v in zip(grid, values):
        want = fem.frequencies(with_parameters(WANG_XIA, {key: float(v)}))
        np.testing.assert_allclose(row, want, rtol=1e-9, atol=1e-9 * want[-1])


def test_gear_ratio_grid_in_blocks_equals_tmm_frequencies_per_point(monkeypatch):
    from rotortrain.tmm import grid as grid_module

    monkeypatch.setattr(grid_module, "_BLOCK_FLOATS", 3 * 7 * 4)     # 4 points per call
    values = np.linspace(2.0, 6.0, 11)
    grid = tmm.frequencies_grid(WANG_XIA, "g2.ratio", values, count=5)
    np.testing.assert_array_equal(grid, per_point(WANG_XIA, "g2.ratio", values, count=5))


def test_grid_on_two_disks_is_the_closed_form():
    """Free-free J1 -k- J2: f = sqrt(k (J1 + J2) / (J1 J2)) / (2 pi) and the rigid mode 0."""
    model = loads(toml_model('[[disk]]\nid = "a"\ninertia = 2.0\n[[disk]]\nid = "b"\n'
                             'inertia = 3.0\n[[shaft]]\nid = "k"\nbetween = ["a", "b"]\n'
                             'stiffness = 1.0\n'))
    k = np.geomspace(1e-2, 1e9, 40)
    grid = tmm.frequencies_grid(model, "k.stiffness", k)
    np.testing.assert_array_equal(grid[:, 0], 0.0)
    np.testing.assert_allclose(grid[:, 1], np.sqrt(k * 5.0 / 6.0) / (2 * math.pi), rtol=1e-12)


def test_grid_count_and_fmax_select_like_tmm_frequencies():
    values = np.linspace(3e5, 9e5, 17)
    grid = tmm.frequencies_grid(WANG_XIA, "s1.stiffness", values, count=3)
    np.testing.assert_array_equal(grid, per_point(WANG_XIA, "s1.stiffness", values, count=3))
    grid = tmm.frequencies_grid(WANG_XIA, "d1.inertia", np.linspace(200, 3000, 17), fmax=40.0)
    want = per_point(WANG_XIA, "d1.inertia", np.linspace(200, 3000, 17), fmax=40.0)
    assert grid.shape[1] == max(len(w) for w in want)
    for row, w in zip(grid, want):
        np.testing.assert_array_equal(row[~np.isnan(row)], w)
        assert np.all(np.isnan(row[len(w):]))


def test_grid_is_the_same_on_one_and_two_threads():
    values = np.linspace(1e5, 1e6, 64)
    one, stats = tmm.frequencies_grid(WANG_XIA, "s3.stiffness", values, threads=1, stats=True)
    np.testing.assert_array_equal(tmm.frequencies_grid(WANG_XIA, "s3.stiffness", values,
                                                       threads=2), one)
    assert stats.shape == (64, 4) and np.all(stats[:, 0] > 0) and np.all(stats[:, 3] == 0)


@pytest.mark.parametrize("key,values,match", [
    ("s9.stiffness", [1.0], "no element 's9'"),
    ("s1.mass", [1.0], "no parameter 'mass'"),
    ("s1.damping", [1.0], "covers stiffness, inertia, ratio"),
    ("rpm", [100.0], "does not depend on the rotor"),
    ("s1.stiffness", [], "at least one value"),
    ("s1.stiffness", [[1.0, 2.0]], "1-D grid"),
    ("s1.stiffness", [1.0, 0.0], "value 0.0 at index 1"),
    ("d1.inertia", [1.0, float("nan")], "finite and > 0"),
    ("g1.ratio", [-2.0], "finite and > 0"),
])
def test_bad_grids_are_refused_by_name(key, values, match):
    with pytest.raises(RotortrainError, match=match):
        tmm.frequencies_grid(WANG_XIA, key, values)


def test_grid_refuses_rotors_threads_and_selection():
    with pytest.raises(RotortrainError, match="has rotors"):
        tmm.frequencies_grid(rotortrain.load("xv15_config2"), "KE1.stiffness", [1.0])
    for threads in (0, 10_000, 1.5, True):
        with pytest.raises(RotortrainError, match="threads must be"):
            tmm.frequencies_grid(WANG_XIA, "s1.stiffness", [1e5], threads=threads)
    with pytest.raises(RotortrainError, match="count or fmax"):
        tmm.frequencies_grid(WANG_XIA, "s1.stiffness", [1e5], count=2, fmax=10.0)


def test_grid_module_does_not_import_numba():
    code = ("import sys, rotortrain.tmm.grid, rotortrain.sweep; "
            "assert 'numba' not in sys.modules, 'numba imported'")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


# --- process pools and executors --------------------------------------------------------

def test_workers_sweep_equals_the_serial_sweep_fem_rpm():
    model = rotortrain.load("xv15_config2")
    grid = np.linspace(0.0, 600.0, 11)
    serial = sweep(model, grid, count=6)
    assert_sweeps_equal(sweep(model, grid, count=6, workers=2, chunksize=2), serial)


def test_workers_equal_a_one_blas_thread_serial_sweep_on_flexible_blades():
    """Large FEM matrices (3 flexible blades per hub): the workers' one-thread BLAS gives
    the serial result bitwise when the serial run has one BLAS thread too (README)."""
    import os

    code = ("import numpy as np, rotortrain\n"
            "from rotortrain.sweep import sweep\n"
            "m = rotortrain.load('xv15_config2_table7')\n"
            "a = sweep(m, [0.0, 565.0], blades='flexible', count=6)\n"
            "b = sweep(m, [0.0, 565.0], blades='flexible', count=6, workers=2)\n"
            "n = len(rotortrain.fem.modes(m, blades='flexible').modes)\n"
            "assert n > 300, n\n"
            "for f in ('eigenvalues', 'shapes', 'shaft_torque', 'min_mac'):\n"
            "    assert np.array_equal(getattr(a, f), getattr(b, f)), f\n")
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr


def test_reused_pool_sweep_equals_the_serial_sweep_tmm_parameter():
    grid = np.geomspace(1e5, 1e7, 9)
    serial = sweep(WANG_XIA, grid, "s2.stiffness", solver="tmm")
    with process_pool(2) as pool:
        assert_sweeps_equal(sweep(WANG_XIA, grid, "s2.stiffness", solver="tmm",
                                  executor=pool), serial)
        assert_sweeps_equal(sweep(WANG_XIA, grid, "s2.stiffness", solver="tmm",
                                  executor=pool, chunksize=1), serial)


def test_pool_workers_run_with_one_blas_thread_and_the_parent_env_is_restored():
    import os

    keys = ["OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"]
    before = [os.environ.get(k) for k in keys]
    with process_pool(2) as pool:
        assert len(pool._processes) == 2             # both spawned in the environment
        assert list(pool.map(os.getenv, keys * 4)) == ["1"] * 16
    assert [os.environ.get(k) for k in keys] == before


@pytest.mark.parametrize("kwargs,match", [
    ({"workers": 0}, "workers must be a whole number >= 1"),
    ({"workers": -2}, "workers must be a whole number >= 1"),
    ({"workers": 1.5}, "workers must be a whole number >= 1"),
    ({"workers": True}, "workers must be a whole number >= 1"),
    ({"chunksize": 0}, "chunksize must be a whole number >= 1"),
    ({"workers": 2, "executor": object()}, "workers or executor, not both"),
])
def test_bad_parallel_options_are_refused(kwargs, match):
    with pytest.raises(RotortrainError, match=match):
        sweep(WANG_XIA, [1e5, 2e5], "s1.stiffness", solver="tmm", **kwargs)


def test_thread_pool_sweep_and_campbell_equal_the_serial_ones():
    """Any concurrent.futures.Executor: a thread pool, with chunks of one and of three."""
    from concurrent.futures import ThreadPoolExecutor

    from rotortrain.campbell import campbell

    model = rotortrain.load("xv15_config2")
    grid = np.linspace(0.0, 600.0, 15)
    serial = campbell(model, grid, count=5)
    assert len(serial.crossings) >= 5
    with ThreadPoolExecutor(max_workers=2) as pool:
        for chunksize in (1, 3):
            assert_sweeps_equal(sweep(model, grid, count=5, executor=pool,
                                      chunksize=chunksize), serial.sweep)
        threaded = campbell(model, grid, count=5, executor=pool)
    assert_sweeps_equal(threaded.sweep, serial.sweep)
    assert [c.to_dict() for c in threaded.crossings] == [c.to_dict() for c in serial.crossings]
    with pytest.raises(RotortrainError, match="workers or executor, not both"):
        campbell(model, grid, workers=2, executor=pool)


def test_default_chunks_are_about_four_tasks_per_worker_and_at_most_1000_points():
    from rotortrain.sweep import _chunk_size

    assert _chunk_size(200, 2, None) == 25 and _chunk_size(201, 2, None) == 26
    assert _chunk_size(3, 8, None) == 1 and _chunk_size(200, 2, 7) == 7
    assert _chunk_size(10**6, None, None) == 1000 and _chunk_size(1000, None, None) == 4


def test_cli_campbell_workers_gives_the_serial_json(capsys):
    from rotortrain.cli import main

    args = ["campbell", "xv15_config2", "--rpm", "300:600:7", "--count", "5", "--json"]
    assert main(args) == 0
    serial = json.loads(capsys.readouterr().out)
    assert len(serial["critical_speeds"]) >= 3       # refined on the pool below
    assert main(args + ["--workers", "2"]) == 0
    assert json.loads(capsys.readouterr().out) == serial
    assert main(args + ["--workers", "0"]) == 2
    assert "--workers must be >= 1 (got 0)" in capsys.readouterr().err


def test_dask_local_cluster_sweep_equals_the_serial_sweep():
    distributed = pytest.importorskip("distributed")
    model = rotortrain.load("xv15_config2")
    grid = np.linspace(0.0, 600.0, 12)
    serial = sweep(model, grid, count=6)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        executor = client.get_executor()
        assert_sweeps_equal(sweep(model, grid, count=6, executor=executor, chunksize=3),
                            serial)


def test_bench_section_rows_follow_the_shared_interface():
    """The grid part of benchmarks/bench_parallel.py (the pool part spawns processes; the
    bench smoke test runs ``rows(quick=True)`` whole)."""
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        import bench_parallel
    finally:
        sys.path.pop(0)
    rows = bench_parallel.grid_rows(1, True)
    keys = {"section", "case", "what", "median_s", "spread", "ratio", "target", "note"}
    assert len(rows) == 6 and all(keys <= set(r) for r in rows)
    assert all(r["section"] == "parallel" and r["median_s"] > 0 for r in rows)
    assert [r["target"] for r in rows].count(">= 1.8x") == 2
    assert "bitwise equal results" in rows[1]["note"]
