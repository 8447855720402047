"""Order tracking (issue 15 item 2, ``rotortrain orders`` / ``rotortrain.order_tracking``).

Acceptance: the resonance peaks of a lightly damped model (modal damping 0.2 %) sit at the
critical speeds that ``campbell`` reports for that order, within one grid step. A peak is a
local maximum of |amplitude| with a prominence of at least a factor 10 (log10 prominence >= 1,
``scipy.signal.find_peaks``): the resonances of a 0.2 % damped mode stand ~1/(2 zeta) = 250 x
above their surroundings, the humps between antiresonances do not. Cost: about 5 s warm
(xv15_config2, 551 speeds x 2 excitations per solver, with their Campbell runs)."""
import json

import numpy as np
import pytest
import scipy.signal

import rotortrain
from rotortrain import backends
from rotortrain.cli import main
from rotortrain.common import RotortrainError
from rotortrain.order_tracking import order_excitations, order_tracking, parse_order_excite

GRID = np.linspace(50.0, 600.0, 551)          # 1 rpm steps
STEP = GRID[1] - GRID[0]
SOLVERS = ["fem", "tmm"]


@pytest.fixture(scope="module")
def xv15():
    return rotortrain.load("xv15_config2")


class _Tracked(dict):
    def __init__(self, model):
        super().__init__()
        self.model = model

    def __missing__(self, key):               # computed on first use, once per module
        solver, exc = key
        self[key] = order_tracking(self.model, [exc], ["KPG1", "KCG1", "H1", "E1"], GRID,
                                   solver=solver, modal_damping=0.002)
        return self[key]


@pytest.fixture(scope="module")
def tracked(xv15):
    return _Tracked(xv15)


def _peaks(result):
    out = {}
    for j, m in enumerate(result.measured):
        a = np.log10(np.abs(result.values[:, j]))
        out[m] = result.rpm[scipy.signal.find_peaks(a, prominence=1.0)[0]]
    return out


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("exc", ["E1:3", "r1.lag:6"])
def test_peaks_sit_at_the_campbell_critical_speeds(tracked, solver, exc):
    r = tracked[solver, exc]
    crit = np.array([c.rpm for c in r.critical_speeds])
    assert len(crit) >= 2
    peaks = _peaks(r)
    found = np.concatenate(list(peaks.values()))
    assert len(found) >= 2
    for rpm in found:                           # every resonance peak at a critical speed
        assert np.min(np.abs(crit - rpm)) <= STEP, (rpm, crit)
    inner = crit[(crit > GRID[0] + STEP) & (crit < GRID[-1] - STEP)]
    for c in inner:                             # every interior critical speed shows a peak
        assert np.min(np.abs(found - c)) <= STEP, (c, peaks)


def test_critical_speeds_are_campbells(tracked, xv15):
    """The same crossings as ``campbell --orders E1:3`` (the order of E1's own speed)."""
    from rotortrain.campbell import campbell

    ref = campbell(xv15, GRID, solver="tmm", harmonics=0, orders=["E1:3"])
    got = tracked["tmm", "E1:3"].critical_speeds
    assert [c.rpm for c in got] == [c.rpm for c in ref.crossings]
    assert [round(c.rpm, 4) for c in got] == [220.2575, 264.8062]


@pytest.mark.parametrize("exc", [
    "E1:3",
    "r1.lag:6",
])
def test_fem_equals_tmm(tracked, exc):
    """Both back-ends' order tracking: the same complex amplitudes (1e-9 relative to the
    largest of each measured quantity) and the same critical speeds (1e-8 rpm)."""
    a, b = tracked["fem", exc], tracked["tmm", exc]
    assert np.allclose([c.rpm for c in a.critical_speeds],
                       [c.rpm for c in b.critical_speeds], rtol=0, atol=1e-8)
    scale = np.max(np.abs(b.values), axis=0)
    assert np.max(np.abs(a.values - b.values) / scale) < 1e-9


def test_each_speed_is_the_response_at_that_speed(xv15):
    """At every speed: the back-end's response at per_rev x rpm / 60 Hz and THAT rpm (the rotor
    model changes with speed: the same frequency at 0 rpm differs)."""
    rpm = np.array([200.0, 458.0, 565.0])
    r = order_tracking(xv15, ["r1.lag:3=2.5"], "KPG1,E1", rpm, solver="tmm",
                       modal_damping=0.01, critical_speeds=False)
    assert np.allclose(r.frequency_hz, 3 * rpm / 60, rtol=1e-15)
    tmm = backends.get("tmm")
    for i, (w, f) in enumerate(zip(rpm, r.frequency_hz)):
        direct = tmm.response(xv15, {"r1.lag": 2.5}, ["KPG1", "E1"], [f], rpm=w,
                              modal_damping=0.01).values[0]
        assert np.array_equal(r.values[i], direct)
        at_rest = tmm.response(xv15, {"r1.lag": 2.5}, ["KPG1", "E1"], [f], rpm=0.0,
                               modal_damping=0.01).values[0]
        assert np.max(np.abs(at_rest - direct) / np.abs(direct)) > 1e-3
    assert r.critical_speeds == []


def test_disk_order_uses_its_own_speed():
    """An order of a geared disk counts its own speed: frequency = order x ratio x rpm / 60
    (the ratio from the gears, as ``campbell --orders``)."""
    from rotortrain.common import loads
    from conftest import toml_model

    model = loads(toml_model("""
        [[disk]]
        id = "a"
        inertia = 1.0
        grounded = true
        [[disk]]
        id = "b"
        inertia = 2.0
        [[disk]]
        id = "c"
        inertia = 3.0
        [[shaft]]
        id = "s1"
        between = ["a", "b"]
        stiffness = 1e4
        [[gear]]
        id = "g"
        between = ["b", "c"]
        ratio = 2.0
        """))
    (e,) = order_excitations(model, ["c:3"])
    ratio = e.line.speed_ratio
    assert ratio in (0.5, 2.0)
    r = order_tracking(model, ["c:3"], "b", [100.0, 200.0], solver="tmm",
                       critical_speeds=False)
    assert np.allclose(r.frequency_hz, 3 * ratio * np.array([100.0, 200.0]) / 60)


def test_parse_and_refusals(xv15):
    assert parse_order_excite("r1.lag:3=2") == ("r1.lag", 3.0, 2.0)
    assert parse_order_excite("E1:0.5") == ("E1", 0.5, 1.0)
    for bad, msg in (("E1", "ID:ORDER"), ("E1:x", "order"), ("E1:0", "order"),
                     ("E1:2=z", "amplitude"), (":2", "ID:ORDER")):
        with pytest.raises(RotortrainError, match=msg):
            parse_order_excite(bad)
    with pytest.raises(RotortrainError, match="different frequencies"):
        order_excitations(xv15, ["E1:2", "E2:3"])
    assert len(order_excitations(xv15, ["E1:3", "r2.lag:3=-1"])) == 2     # one frequency
    with pytest.raises(RotortrainError, match="0 Hz"):
        order_tracking(xv15, ["E1:3"], "E1", [0.0, 100.0])
    with pytest.raises(RotortrainError, match="increasing"):
        order_tracking(xv15, ["E1:3"], "E1", [200.0, 100.0])
    with pytest.raises(RotortrainError, match="is a shaft"):
        order_tracking(xv15, ["KE1:3"], "E1", [100.0])
    with pytest.raises(RotortrainError, match="not a disk"):
        order_tracking(xv15, ["E1:3"], "nope", [100.0])
    with pytest.raises(RotortrainError, match="limit of 10000"):
        order_tracking(xv15, ["E1:3"], "E1", np.linspace(1.0, 600.0, 10_001))
    one = order_tracking(xv15, ["E1:3"], "E1", [565.0], solver="tmm", modal_damping=0.01)
    assert one.critical_speeds == [] and one.values.shape == (1, 1)


def test_cli(capsys, tmp_path):
    argv = ["orders", "xv15_config2", "--excite", "E1:3", "--measure", "KPG1,E1", "--rpm",
            "200:300:11", "--solver", "tmm", "--modal-damping", "0.01"]
    assert main(argv + ["--json", "--csv", str(tmp_path / "o.csv"),
                        "--plot", str(tmp_path / "o.png")]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert list(doc) == ["model", "solver", "rpm", "frequency_hz", "excitation", "response",
                         "critical_speeds", "diagnostics"]
    assert doc["rpm"][0] == 200.0 and len(doc["rpm"]) == 11
    assert doc["excitation"]["E1"]["order"] == 3.0
    assert doc["response"]["KPG1"]["unit"] == "N m" and len(doc["response"]["E1"]["values"]) == 11
    assert [round(c["rpm"], 4) for c in doc["critical_speeds"]] == [220.2575, 264.8062]
    assert (tmp_path / "o.png").stat().st_size > 0
    assert (tmp_path / "o.csv").read_text().startswith("rpm,frequency_hz,KPG1.re [N m]")
    assert main(argv) == 0
    assert "critical speeds of this order" in capsys.readouterr().out
    for bad, msg in ((["--excite", "E1"], "ID:ORDER"), (["--rpm", "0:600:7"], "0 Hz"),
                     (["--excite", "KE1:1"], "is a shaft")):
        base = dict(zip(argv[2::2], argv[3::2]))
        base.update(dict(zip(bad[::2], bad[1::2])))
        code = main(["orders", "xv15_config2"] + [x for kv in base.items() for x in kv])
        err = capsys.readouterr().err
        assert code == 2 and msg in err and "Traceback" not in err


def test_workers_give_the_serial_result(xv15):
    """Two processes: the same amplitudes and critical speeds, bitwise (one BLAS thread each,
    as the serial run under the test suite)."""
    kw = dict(solver="tmm", modal_damping=0.01)
    a = order_tracking(xv15, ["E1:3"], "KPG1,E1", np.linspace(100, 600, 21), **kw)
    b = order_tracking(xv15, ["E1:3"], "KPG1,E1", np.linspace(100, 600, 21), workers=2, **kw)
    assert np.array_equal(a.values, b.values)
    assert [c.rpm for c in a.critical_speeds] == [c.rpm for c in b.critical_speeds]
    from rotortrain.common.limits import usable_cpus

    assert b.diagnostics["workers"] == min(2, usable_cpus())
