"""Upper bounds of the size options (issue 13, item 9; README "Limits and bad input").

Every option that sets the work or memory of a call is refused beyond its bound with exit 2
(CLI) / RotortrainError (API) naming the option and the bound, before anything large is
allocated: each refusal here runs under tracemalloc (numpy's arrays are traced) and must
peak below PEAK_BYTES (issue 13 measured 21-24 GB for --steps and --elements 1e9). The sweep memory
estimate is checked against the bytes a real sweep holds; the worker clamp against
os.sched_getaffinity. Cost: ~12 s warm (measured under load; one 2-process pool, a short
CLI campbell on it, two small sweeps, one converge refusal)."""
import contextlib
import tracemalloc

import numpy as np
import pytest

import rotortrain
from rotortrain import backends, fem, tmm
from rotortrain.cli import main
from rotortrain.common import RotortrainError
from rotortrain.common import limits
from rotortrain.common.limits import (MAX_CONVERGE_COUNT, MAX_ELEMENTS, MAX_FLEXIBLE_MODES,
                                      MAX_HARMONICS, MAX_POINTS, MAX_REFINED_STEPS,
                                      MAX_REPEATS, MAX_STEPS, check_size, usable_cpus)

PEAK_BYTES = 100e6          # a refusal allocates (far) less than this
HUGE = 10 ** 9
FLEX = "xv15_config1_table7"     # two 3-bladed rotors with [[rotor.segment]] data


@contextlib.contextmanager
def small_peak():
    tracemalloc.start()
    try:
        yield
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < PEAK_BYTES, f"refusal allocated {peak / 1e6:.0f} MB"


@pytest.mark.parametrize("argv,flag,bound", [
    (["modes", FLEX, "--blades", "flexible", "--elements", str(HUGE)], "--elements",
     MAX_ELEMENTS),
    (["modes", FLEX, "--blades", "flexible", "--solver", "tmm", "--steps", str(HUGE)],
     "--steps", MAX_STEPS),
    (["sensitivity", FLEX, "--blades", "flexible", "--elements", str(MAX_ELEMENTS + 1)],
     "--elements", MAX_ELEMENTS),
    (["sensitivity", FLEX, "--blades", "flexible", "--solver", "tmm", "--steps",
      str(MAX_STEPS + 1)], "--steps", MAX_STEPS),
    (["campbell", "xv15_config1", "--rpm", "0:600:5", "--harmonics", str(HUGE)],
     "--harmonics", MAX_HARMONICS),
    (["campbell", "xv15_config1", "--rpm", f"0:600:{MAX_POINTS + 1}"], "points", MAX_POINTS),
    (["converge", FLEX, "--count", str(HUGE)], "--count", MAX_CONVERGE_COUNT),
    (["campbell", FLEX, "--blades", "flexible", "--solver", "tmm", "--rpm", "0:600:3",
      "--count", str(HUGE)], "modes asked for", MAX_FLEXIBLE_MODES),
    (["campbell", FLEX, "--blades", "flexible", "--fast", "--solver", "tmm", "--rpm",
      "0:600:3", "--count", str(HUGE)], "modes asked for", MAX_FLEXIBLE_MODES),
    (["modes", FLEX, "--blades", "flexible", "--solver", "tmm", "--fmax", "1e300"],
     "--fmax", MAX_REFINED_STEPS),
    (["bench", "--repeats", str(HUGE)], "--repeats", MAX_REPEATS),
    (["bench", "--blas-threads", "10000"], "--blas-threads", usable_cpus()),
])
def test_cli_refuses_each_option_beyond_its_bound(argv, flag, bound, capsys):
    with small_peak():
        assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert flag in err and str(bound) in err, err


@pytest.mark.parametrize("call,name", [
    (lambda m: fem.modes(m, blades="flexible", elements=HUGE), "elements"),
    (lambda m: tmm.modes(m, blades="flexible", steps=HUGE), "steps"),
    (lambda m: backends.get("fem").modes(m, blades="flexible", elements=HUGE), "elements"),
    (lambda m: backends.get("tmm").sensitivity(m, blades="flexible", steps=HUGE), "steps"),
    (lambda m: fem.flexible_frequencies(m, [0.0], 3, elements=HUGE), "elements"),
    (lambda m: tmm.flexible_frequencies(m, [0.0], 3, steps=HUGE), "steps"),
    (lambda m: rotortrain.campbell.campbell(m, [0.0, 300.0], harmonics=HUGE), "harmonics"),
    (lambda m: rotortrain.campbell_fast.campbell_flexible(m, [0.0, 300.0], harmonics=HUGE),
     "harmonics"),
    (lambda m: rotortrain.sweep.sweep(m, np.linspace(0, 600, MAX_POINTS + 1)), "points"),
    (lambda m: rotortrain.converge.convergence(m, count=HUGE), "count"),
    (lambda m: rotortrain.studies.fan("hinged", np.linspace(0, 600, MAX_POINTS // 2 + 1)),
     "points"),
])
def test_api_refuses_each_option_beyond_its_bound(call, name):
    import rotortrain.campbell  # noqa: F401
    import rotortrain.campbell_fast  # noqa: F401
    import rotortrain.converge  # noqa: F401
    import rotortrain.studies  # noqa: F401
    import rotortrain.sweep  # noqa: F401

    model = rotortrain.load(FLEX)
    with small_peak(), pytest.raises(RotortrainError, match=f"{name}.*limit of|limit of.*"
                                                           f"{name}"):
        call(model)


def test_flexible_tmm_mode_count_is_refused_from_count_or_fmax():
    """The TMM's flexible-blade search is asked for too many modes by count (refused before
    any step) or by fmax (counted first: 724 modes below 10 MHz on table7_blade_hinged, one
    blade)."""
    model = rotortrain.load("table7_blade_hinged")
    with small_peak(), pytest.raises(RotortrainError, match=f"501 modes asked for .*limit "
                                                           f"of {MAX_FLEXIBLE_MODES}"):
        tmm.modes(model, blades="flexible", count=MAX_FLEXIBLE_MODES + 1)
    with small_peak(), pytest.raises(RotortrainError, match=r"\d+ modes asked for"):
        tmm.modes(model, blades="flexible", fmax=1e7)
    with small_peak(), pytest.raises(RotortrainError, match="Magnus steps per blade"):
        tmm.modes(model, blades="flexible", fmax=1e100)


def test_converge_beyond_the_coarsest_mesh_is_refused_by_name():
    """Within MAX_CONVERGE_COUNT but beyond what table7_blade_hingeless's coarsest mesh (6
    elements) resolves: refused with the count (README: at 19)."""
    from rotortrain.converge import convergence

    with pytest.raises(RotortrainError, match="fewer than 19 modes of nonzero frequency"):
        convergence(rotortrain.load("table7_blade_hingeless"), count=19)


def test_check_size_accepts_the_bound_and_refuses_one_above():
    assert check_size("steps", MAX_STEPS, MAX_STEPS) == MAX_STEPS
    assert check_size("steps", np.int64(7), MAX_STEPS) == 7
    with pytest.raises(RotortrainError, match="steps = 10001 is above the limit of 10000"):
        check_size("steps", MAX_STEPS + 1, MAX_STEPS)
    for bad in (0, -3, 2.5, True, "5"):
        with pytest.raises(RotortrainError, match="whole number >= 1"):
            check_size("steps", bad, MAX_STEPS)
    # the registry takes the bound itself (nothing is solved here)
    assert backends.get("fem").check("modes", {"elements": MAX_ELEMENTS},
                                     "flexible") == {"elements": MAX_ELEMENTS}


def test_flexible_fem_size_is_refused_with_its_estimate():
    """--elements within its bound, but the blades representation of two 3-bladed rotors
    multiplies the coordinates: 6 x 2 x 401 + 7 disks = 4795 > 3300, refused before the
    dense matrices (which would take ~2.3 GB) are allocated."""
    model = rotortrain.load(FLEX)
    with small_peak(), pytest.raises(RotortrainError) as err:
        fem.modes(model, blades="flexible", rotor="blades", elements=400)
    msg = str(err.value)
    assert "4795 coordinates" in msg and f"limit of {limits.MAX_FLEXIBLE_COORDINATES}" in msg
    assert "--elements" in msg and "2.3 GB estimated" in msg


def test_sweep_memory_estimate_bounds_the_bytes_it_holds(monkeypatch):
    """The estimate from the first point is >= the shapes and torques a sweep really keeps
    (its per-point results and the tracked arrays), and a sweep whose estimate exceeds
    MAX_SWEEP_BYTES (here lowered to just below it) is refused."""
    from rotortrain import sweep as sweep_module

    model = rotortrain.load("xv15_config2")
    grid = np.linspace(0.0, 600.0, 40)
    res = sweep_module.sweep(model, grid, count=6)
    first = fem.modes(model, rpm=0.0, count=6 + 4)         # count + the sweep's margin
    held = len(grid) * (first.shapes.nbytes + first.shaft_torques.nbytes + first.s.nbytes) \
        + res.shapes.nbytes + res.shaft_torque.nbytes + res.eigenvalues.nbytes
    estimate, modes, width = sweep_module.sweep_bytes(first, len(grid), 6)
    assert (modes, width) == (10, len(first.coordinates) + len(model.shafts))
    assert held <= estimate <= 1.5 * held     # 16 B per entry: the undamped shapes are real
    monkeypatch.setattr(sweep_module, "MAX_SWEEP_BYTES", estimate - 1)
    with pytest.raises(RotortrainError, match="above the limit of .* GiB: use fewer points"):
        sweep_module.sweep(model, grid, count=6)
    monkeypatch.setattr(sweep_module, "MAX_SWEEP_BYTES", estimate)
    sweep_module.sweep(model, grid[:4], count=6)            # within: solved


def test_workers_are_clamped_to_the_cpus_and_the_grid(capsys):
    from rotortrain.sweep import plan_workers, process_pool

    cpus = usable_cpus()
    assert plan_workers(10_000) == cpus
    assert plan_workers(10_000, 5) == min(cpus, 5) and plan_workers(3, 1) == 1
    with process_pool(10_000) as pool:                     # not 10 000 processes
        assert len(pool._processes) == cpus
    assert main(["campbell", "xv15_config1", "--rpm", "0:600:3", "--workers", "10000",
                 "--count", "3", "--harmonics", "1"]) == 0
    err = capsys.readouterr().err
    assert f"--workers 10000: {min(cpus, 3)} process" in err
