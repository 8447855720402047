"""CLI gaps of issue 15's second round: ``--freq-unit`` on ``campbell`` and ``roots`` (as on
``modes``), and ``--rotor`` on a model without rotors refused by every verb that has it."""
import json
import math

import pytest

from rotortrain.cli import main

RPM_PER_HZ, RAD_PER_HZ = 60.0, 2.0 * math.pi


@pytest.mark.parametrize("argv", [
    ["modes", "wang_xia_2022", "--rotor", "mbc"],
    ["roots", "xv15_config1_drivetrain", "--rotor", "collective"],
    ["sensitivity", "wang_xia_2022", "--rotor", "blades"],
    ["campbell", "xv15_config2_drivetrain", "--rpm", "0:600:3", "--rotor", "mbc"],
    ["converge", "wang_xia_2022", "--rotor", "collective"],
    ["response", "wang_xia_2022", "--excite", "d1", "--measure", "d2", "--freq", "1:2:3",
     "--rotor", "mbc"],
    ["orders", "wang_xia_2022", "--excite", "d1:1", "--measure", "d2", "--rpm", "100:200:3",
     "--rotor", "mbc"],
    ["transient", "wang_xia_2022", "--torque", "d1=1", "--time", "0:0.1:11", "--measure",
     "d2", "--rotor", "blades"],
])
def test_rotor_flag_on_a_rotorless_model_is_refused(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"--rotor {argv[argv.index('--rotor') + 1]}" in err
    assert f"model '{argv[1]}' has no rotors" in err and "Traceback" not in err


def test_rotor_flag_on_a_rotor_model_still_works(capsys):
    assert main(["modes", "leadlag_validation", "--rotor", "mbc", "--rpm", "200"]) == 0


def test_roots_freq_unit(capsys):
    assert main(["roots", "wang_xia_2022", "--json"]) == 0
    hz = json.loads(capsys.readouterr().out)
    assert "frequency_unit" not in hz and "poles" not in hz
    for unit, per_hz in (("rpm", RPM_PER_HZ), ("rad/s", RAD_PER_HZ)):
        assert main(["roots", "wang_xia_2022", "--json", "--freq-unit", unit]) == 0
        doc = json.loads(capsys.readouterr().out)
        assert doc["frequency_unit"] == unit
        for m, m0 in zip(doc["modes"], hz["modes"]):
            assert m["frequency_hz"] == m0["frequency_hz"]
            assert m["frequency"] == pytest.approx(per_hz * m0["frequency_hz"], rel=1e-15)
        assert doc["poles"] == pytest.approx([per_hz * p for p in hz["poles_hz"]], rel=1e-15)
    assert main(["roots", "wang_xia_2022", "--freq-unit", "rpm"]) == 0
    text = capsys.readouterr().out
    assert "f [rpm]" in text and "poles [rpm]:" in text
    row = next(line for line in text.splitlines() if line.split()[:1] == ["2"])
    root = [m for m in hz["modes"] if m["frequency_hz"] > 0][0]["frequency_hz"]
    assert float(row.split()[1]) == pytest.approx(RPM_PER_HZ * root, abs=1e-8)


def test_campbell_freq_unit(capsys):
    base = ["campbell", "leadlag_validation", "--rpm", "0:600:7", "--solver", "tmm"]
    assert main(base + ["--json"]) == 0
    hz = json.loads(capsys.readouterr().out)
    assert "frequency_unit" not in hz
    assert main(base + ["--json", "--freq-unit", "rad/s"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["frequency_unit"] == "rad/s"
    for m, m0 in zip(doc["modes"], hz["modes"]):
        assert m["frequency_hz"] == m0["frequency_hz"]
        assert m["frequency"] == pytest.approx([RAD_PER_HZ * f for f in m0["frequency_hz"]],
                                               rel=1e-15)
    assert hz["critical_speeds"]
    for c, c0 in zip(doc["critical_speeds"], hz["critical_speeds"]):
        assert c["frequency"] == pytest.approx(RAD_PER_HZ * c0["frequency_hz"], rel=1e-15)
    assert main(base + ["--freq-unit", "rpm"]) == 0
    text = capsys.readouterr().out
    assert "f [rpm]" in text
    c0 = hz["critical_speeds"][0]
    row = next(line for line in text.splitlines() if f"{c0['rpm']:14.6f}" in line)
    assert float(row.split()[-1]) == pytest.approx(RPM_PER_HZ * c0["frequency_hz"], abs=1e-4)
