"""The forced-response specification (common/response.py): what may be excited and measured,
the grid's checks (issue 15), and the result's JSON/CSV layout."""
import json

import numpy as np
import pytest

from rotortrain.common import RotortrainError, loads
from rotortrain.common.response import (FrequencyResponse, check_frequencies, parse_excite,
                                        parse_grid, probes)
from rotortrain.common.response import loads as response_loads

CHAIN = """
schema = 1
name = "two"
[[disk]]
id = "a"
inertia = 2.0
[[disk]]
id = "b"
inertia = 3.0
[[shaft]]
id = "s"
between = ["a", "b"]
stiffness = 100.0
"""


def test_loads_and_probes_of_a_chain():
    model = loads(CHAIN)
    (ld,) = response_loads(model, "a=2.5".split("=") and {"a": 2.5})
    assert (ld.kind, ld.element, ld.amplitude) == ("disk", "a", 2.5 + 0j)
    assert parse_excite("a") == ("a", 1.0) and parse_excite("b=-3") == ("b", -3.0)
    p = probes(model, "a,s")
    assert [(x.id, x.quantity, x.unit) for x in p] == [("a", "angle", "rad"),
                                                       ("s", "torque", "N m")]


@pytest.mark.parametrize("excite, words", [({"s": 1.0}, "is a shaft"),
                                           ({"zz": 1.0}, "not a disk"),
                                           ({}, "no excitation"),
                                           ({"a": float("nan")}, "finite")])
def test_bad_excitations_are_refused(excite, words):
    with pytest.raises(RotortrainError, match=words):
        response_loads(loads(CHAIN), excite)


def test_unknown_measure_lists_the_ids_by_kind():
    """The error of an unknown measured id lists disks and shafts apart (it called every id
    a disk)."""
    with pytest.raises(RotortrainError) as err:
        probes(loads(CHAIN), "zz")
    assert str(err.value).endswith("(disks: a, b; shafts: s)")


@pytest.mark.parametrize("text, words", [("1:1:5", "above START"), ("5:1:5", "reversed"),
                                         ("0:1:0", "N must be"), ("0:1", "START:STOP:N")])
def test_bad_grids_are_refused(text, words):
    with pytest.raises(RotortrainError, match=words):
        parse_grid(text)


def test_zero_hz_on_a_free_model_is_refused():
    model = loads(CHAIN)
    with pytest.raises(RotortrainError, match="no steady state at 0 Hz"):
        check_frequencies(model, parse_grid("0:10:11"))
    assert check_frequencies(model, parse_grid("1:10:10"))[-1] == 10.0
    grounded = loads(CHAIN.replace('inertia = 2.0', 'inertia = 2.0\ngrounded = true'))
    assert check_frequencies(grounded, [0.0, 1.0]).tolist() == [0.0, 1.0]


def test_result_json_and_csv_layout():
    model = loads(CHAIN)
    lds, prs = response_loads(model, {"a": 1.0}), probes(model, ["b", "s"])
    vals = np.array([[1 + 2j, 3 - 1j], [np.nan, np.nan]])
    r = FrequencyResponse.of(model, "fem", 0.0, lds, prs, [1.0, 2.0], vals,
                             resonant=np.array([False, True]))
    d = json.loads(json.dumps(r.to_dict()))
    assert d["response"]["b"] == {"quantity": "angle", "unit": "rad",
                                  "values": [[1.0, 2.0], [None, None]]}
    assert d["excitation"] == {"a": 1.0} and d["diagnostics"]["resonance_hz"] == [2.0]
    assert r["s"][0] == 3 - 1j
    head = r.to_csv().splitlines()[0]
    assert head.startswith("frequency_hz,b.re [rad],b.im [rad],b.abs [rad]")
