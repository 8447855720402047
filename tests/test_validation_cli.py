"""Every validation error, through the CLI: exit code 2, a message naming element and field."""
import json
import subprocess
import sys

import pytest

from rotortrain.cli import main

from conftest import toml_model

D12 = """
[[disk]]
id = "d1"
inertia = 1.0
[[disk]]
id = "d2"
inertia = 2.0
"""
S12 = """
[[shaft]]
id = "s1"
between = ["d1", "d2"]
stiffness = 10.0
"""
ROTOR = """
[[disk]]
id = "hub"
inertia = 5.0
[[shaft]]
id = "mast"
between = ["d2", "hub"]
stiffness = 1.0e5
[[rotor]]
id = "r1"
hub = "hub"
blades = 3
root = "hingeless"
root_radius = 0.4
lag_spring = 2.4e6
lag_damper = 0.0
[[rotor.segment]]
span = [0.4, 0.7]
mass = 55.0
lag_stiffness = 8.0e6
[[rotor.segment]]
span = [0.7, 0.9]
mass = 40.0
lag_stiffness = 1.0e7
"""

CASES = {
    "missing id": (D12 + '[[disk]]\ninertia = 3.0\n' + S12, ["disk #3", "'id'", "required"]),
    "duplicate id": (D12 + '[[disk]]\nid = "d1"\ninertia = 3.0\n' + S12,
                     ["disk 'd1'", "'id'", "duplicate"]),
    "duplicate id across kinds": (D12 + S12.replace('id = "s1"', 'id = "d2"'),
                                  ["shaft 'd2'", "duplicate", "disk"]),
    "shaft to unknown disk": (D12 + S12.replace('"d2"]', '"d9"]'),
                              ["shaft 's1'", "'between'", "unknown disk 'd9'"]),
    "gear to unknown disk": (D12 + '[[gear]]\nid = "g1"\nbetween = ["d1", "dx"]\nratio = 2.0\n',
                             ["gear 'g1'", "'between'", "unknown disk 'dx'"]),
    "shaft to itself": (D12 + S12.replace('["d1", "d2"]', '["d1", "d1"]'),
                        ["shaft 's1'", "'between'", "itself"]),
    "negative inertia": (D12.replace("inertia = 2.0", "inertia = -2.0") + S12,
                         ["disk 'd2'", "'inertia'", "> 0"]),
    "zero inertia": (D12.replace("inertia = 2.0", "inertia = 0") + S12,
                     ["disk 'd2'", "'inertia'", "> 0"]),
    "missing inertia": (D12.replace("inertia = 2.0\n", "") + S12,
                        ["disk 'd2'", "'inertia'", "required"]),
    "inertia not a number": (D12.replace("inertia = 2.0", 'inertia = "big"') + S12,
                             ["disk 'd2'", "'inertia'", "number"]),
    "zero stiffness": (D12 + S12.replace("stiffness = 10.0", "stiffness = 0.0"),
                       ["shaft 's1'", "'stiffness'", "> 0"]),
    "negative disk damping": (D12.replace("inertia = 2.0", "inertia = 2.0\ndamping = -1.0") + S12,
                              ["disk 'd2'", "'damping'", ">= 0"]),
    "negative shaft damping": (D12 + S12 + "damping = -0.1\n",
                               ["shaft 's1'", "'damping'", ">= 0"]),
    "zero gear ratio": (D12 + '[[gear]]\nid = "g1"\nbetween = ["d1", "d2"]\nratio = 0.0\n',
                        ["gear 'g1'", "'ratio'", "> 0"]),
    "negative gear ratio": (D12 + '[[gear]]\nid = "g1"\nbetween = ["d1", "d2"]\nratio = -2.0\n',
                            ["gear 'g1'", "'ratio'", "> 0"]),
    "zero teeth": (D12 + '[[gear]]\nid = "g1"\nbetween = ["d1", "d2"]\nteeth = [51, 0]\n',
                   ["gear 'g1'", "'teeth'", "> 0"]),
    "teeth and ratio": (D12 + '[[gear]]\nid = "g1"\nbetween = ["d1", "d2"]\nteeth = [5, 2]\n'
                        'ratio = 2.5\n', ["gear 'g1'", "exactly one"]),
    "neither teeth nor ratio": (D12 + '[[gear]]\nid = "g1"\nbetween = ["d1", "d2"]\n',
                                ["gear 'g1'", "exactly one"]),
    "disconnected": (D12 + '[[disk]]\nid = "d3"\ninertia = 1.0\n' + S12,
                     ["disk 'd3'", "disconnected"]),
    "gear loop": (D12 + '[[disk]]\nid = "d3"\ninertia = 1.0\n'
                  '[[gear]]\nid = "g1"\nbetween = ["d1", "d2"]\nratio = 2.0\n'
                  '[[gear]]\nid = "g2"\nbetween = ["d2", "d3"]\nratio = 2.0\n'
                  '[[shaft]]\nid = "s9"\nbetween = ["d3", "d1"]\nstiffness = 1.0\n',
                  ["gear 'g2'", "gear loop", "g1", "s9", "closed kinematic chain"]),
    "shaft loop": (D12 + S12 + S12.replace('id = "s1"', 'id = "s2"'),
                   ["shaft 's2'", "loop", "s1"]),
    "unknown key": (D12.replace("inertia = 2.0", "inertia = 2.0\nmass = 3.0") + S12,
                    ["disk 'd2'", "unknown key", "'mass'"]),
    "unknown top-level key": ("colour = 'red'\n" + D12 + S12, ["unknown key", "'colour'"]),
    "no disks": ("", ["no disk"]),
    "non-positive blades": (D12 + S12 + ROTOR.replace("blades = 3", "blades = 0"),
                            ["rotor 'r1'", "'blades'", ">= 1"]),
    "negative lag_spring": (D12 + S12 + ROTOR.replace("lag_spring = 2.4e6", "lag_spring = -1.0"),
                            ["rotor 'r1'", "'lag_spring'", ">= 0"]),
    "negative lag_damper": (D12 + S12 + ROTOR.replace("lag_damper = 0.0", "lag_damper = -5.0"),
                            ["rotor 'r1'", "'lag_damper'", ">= 0"]),
    "negative lag_damper in list": (D12 + S12 + ROTOR.replace("lag_damper = 0.0",
                                                              "lag_damper = [1.0, -1.0, 1.0]"),
                                    ["rotor 'r1'", "'lag_damper'", ">= 0"]),
    "lag_damper list length": (D12 + S12 + ROTOR.replace("lag_damper = 0.0",
                                                         "lag_damper = [1.0, 1.0]"),
                               ["rotor 'r1'", "'lag_damper'", "2 values for 3 blades"]),
    "negative root_radius": (D12 + S12 + ROTOR.replace("root_radius = 0.4", "root_radius = -0.4"),
                             ["rotor 'r1'", "'root_radius'", ">= 0"]),
    "bad root": (D12 + S12 + ROTOR.replace('root = "hingeless"', 'root = "teetering"'),
                 ["rotor 'r1'", "'root'", "hinged"]),
    "segments overlap": (D12 + S12 + ROTOR.replace("span = [0.7, 0.9]", "span = [0.6, 0.9]"),
                         ["rotor 'r1' segment #2", "'span'", "overlap"]),
    "segments leave a gap": (D12 + S12 + ROTOR.replace("span = [0.7, 0.9]", "span = [0.8, 0.9]"),
                             ["rotor 'r1' segment #2", "'span'", "gap"]),
    "gap at the root": (D12 + S12 + ROTOR.replace("span = [0.4, 0.7]", "span = [0.5, 0.7]"),
                        ["rotor 'r1' segment #1", "'span'", "gap", "root"]),
    "hub is a shaft": (D12 + S12 + ROTOR.replace('hub = "hub"', 'hub = "mast"'),
                       ["rotor 'r1'", "'hub'", "'mast' is a shaft, not a disk"]),
    "hub unknown": (D12 + S12 + ROTOR.replace('hub = "hub"', 'hub = "nohub"'),
                    ["rotor 'r1'", "'hub'", "unknown disk"]),
    "no blade data": (D12 + S12 + ROTOR.split("[[rotor.segment]]")[0],
                      ["rotor 'r1'", "no blade data"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("verb", ["validate", "modes"])
def test_validation_error_through_cli(case, verb, model_file, capsys):
    body, needles = CASES[case]
    path = model_file(toml_model(body))
    code = main([verb, path])
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    assert err.startswith("rotortrain: error: ")
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, (needle, err)


def test_toml_syntax_error_reports_line(model_file, capsys):
    text = toml_model(D12 + S12 + "[[disk]\nid = 'x'\n")
    line = text.splitlines().index("[[disk]") + 1
    assert main(["validate", model_file(text)]) == 2
    err = capsys.readouterr().err
    assert "TOML syntax error" in err and f"line {line}," in err


@pytest.mark.parametrize("schema", ["", "schema = 2\n"])
def test_schema_version(schema, model_file, capsys):
    text = toml_model(D12 + S12).replace("schema = 1\n", schema)
    assert main(["validate", model_file(text)]) == 2
    assert "'schema'" in capsys.readouterr().err


@pytest.mark.parametrize("args, needle", [
    (["--fmax", "0"], "no room"),
    (["--fmax", "-3"], "no room"),
    (["--count", "0"], "count"),
    (["--rpm", "-10"], "rpm"),
    (["--rpm", "nan"], "rpm"),
])
def test_bad_selection_arguments(args, needle, capsys):
    assert main(["modes", "wang_xia_2022", *args]) == 2
    assert needle in capsys.readouterr().err


def test_unknown_model_name(capsys):
    assert main(["modes", "no_such_model"]) == 2
    err = capsys.readouterr().err
    assert "no_such_model" in err and "wang_xia_2022" in err


def test_missing_file(capsys):
    assert main(["validate", "does/not/exist.toml"]) == 2
    assert "no such model file" in capsys.readouterr().err


def test_rotor_model_validates_and_refuses_collective_when_anisotropic(model_file, capsys):
    path = model_file(toml_model(D12 + S12 + ROTOR))
    assert main(["validate", path]) == 0
    assert "1 rotors" in capsys.readouterr().out
    assert main(["modes", path, "--rotor", "collective"]) == 0
    capsys.readouterr()
    odd = model_file(toml_model(D12 + S12 + ROTOR.replace("lag_damper = 0.0",
                                                           "lag_damper = [100.0, 100.0, 0.0]")),
                     "odd.toml")
    for rep in ("collective", "mbc"):
        assert main(["modes", odd, "--rotor", rep]) == 2
        err = capsys.readouterr().err
        assert "rotor 'r1' is not isotropic" in err and "blades" in err


def test_indefinite_rigid_blade_is_refused(model_file, capsys):
    """Validation refuses what both solvers would refuse, naming rotor and fields; the hub
    pivot it prints is the closed form J_hub + N (J_psipsi - J_xipsi^2 / J_xixi) =
    5 + 3 (1 - 100) = -292 kg m^2. A Model built in code (no validation) is still refused by
    both solvers."""
    import dataclasses

    import rotortrain
    from rotortrain.common import RigidBlade, RotortrainError

    body = D12 + S12 + ROTOR.split("[[rotor.segment]]")[0] + (
        "[rotor.rigid_blade]\nJ_xixi = 1.0\nJ_xipsi = 10.0\nJ_psipsi = 1.0\nS_xi = 1.0\n")
    assert main(["validate", model_file(toml_model(body))]) == 2
    err = capsys.readouterr().err
    assert "rotor 'r1'" in err and "J_xipsi" in err and "not positive definite" in err
    assert "= -292 kg m^2" in err
    valid = rotortrain.load(model_file(toml_model(D12 + S12 + ROTOR), "ok.toml"))
    bad_rotor = dataclasses.replace(valid.rotors[0], segments=(),
                                    rigid_blade=RigidBlade(1.0, 10.0, 1.0, 1.0))
    bad = dataclasses.replace(valid, rotors=(bad_rotor,))
    for solver in ("fem", "tmm"):
        with pytest.raises(RotortrainError, match="not positive definite"):
            getattr(rotortrain, solver).modes(bad)


def test_real_process_exit_code_and_no_traceback(model_file):
    path = model_file(toml_model(D12.replace("inertia = 2.0", "inertia = -2.0") + S12))
    proc = subprocess.run([sys.executable, "-m", "rotortrain.cli", "modes", path],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "disk 'd2'" in proc.stderr and "Traceback" not in proc.stderr
    assert proc.stdout == ""


def test_json_document_keys(capsys):
    assert main(["modes", "wang_xia_2022", "--solver", "fem", "--json", "--count", "2"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) == {"model", "solver", "rpm", "modes", "diagnostics"}
    assert doc["model"] == "wang_xia_2022" and doc["solver"] == "fem" and doc["rpm"] == 0.0
    assert len(doc["modes"]) == 2
    mode = doc["modes"][1]
    assert set(mode) == {"index", "frequency_hz", "omega_rad_s", "damping_ratio", "rigid_body",
                         "shape", "shaft_torque", "eigenvalue"}
    assert set(mode["shape"]) == {f"d{i}" for i in range(1, 11)}
    assert set(mode["shaft_torque"]) == {f"s{i}" for i in range(1, 7)}
    assert mode["index"] == 2 and mode["rigid_body"] is False
    assert mode["omega_rad_s"] == pytest.approx(23.0899, rel=1e-5)
    assert max(abs(v) for v in mode["shape"].values()) == 1.0


BAD_NUMBERS = {
    "integer too large for a float": (D12.replace("inertia = 2.0", "inertia = " + "9" * 400) + S12,
                                      ["disk 'd2'", "'inertia'", "out of range"]),
    "denormal inertia": (D12.replace("inertia = 2.0", "inertia = 1e-320") + S12,
                         ["disk 'd2'", "'inertia'", "out of range"]),
    "huge stiffness": (D12 + S12.replace("stiffness = 10.0", "stiffness = 1e300"),
                       ["shaft 's1'", "'stiffness'", "out of range"]),
    "huge teeth": (D12 + '[[gear]]\nid = "g1"\nbetween = ["d1", "d2"]\nteeth = [' + "9" * 400
                   + ', 1]\n', ["gear 'g1'", "'teeth'"]),
    "too many blades": (D12 + S12 + ROTOR.replace("blades = 3", "blades = 100000000000"),
                        ["rotor 'r1'", "'blades'", "<= 1000"]),
    "id with a newline": (D12.replace('id = "d2"', 'id = "d2\\n"') + S12.replace('"d2"]', '"d2\\n"]'),
                          ["disk", "'id'", "letters"]),
    "schema as a float": (D12 + S12, ["'schema'"]),
    "shaft without id numbered among shafts": (D12 + S12.replace('id = "s1"\n', ""),
                                               ["shaft #1", "'id'", "required"]),
}


@pytest.mark.parametrize("case", sorted(BAD_NUMBERS))
def test_bad_numbers_and_ids(case, model_file, capsys):
    body, needles = BAD_NUMBERS[case]
    text = toml_model(body)
    if case == "schema as a float":
        text = text.replace("schema = 1\n", "schema = 1.0\n")
    assert main(["validate", model_file(text)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, (needle, err)


def test_non_utf8_file(tmp_path, capsys):
    path = tmp_path / "latin1.toml"
    path.write_bytes(toml_model(D12 + S12).replace("test model", "caf\xe9").encode("latin-1"))
    assert main(["validate", str(path)]) == 2
    assert "not UTF-8" in capsys.readouterr().err


def test_utf8_bom_is_accepted(tmp_path, capsys):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + toml_model(D12 + S12).encode())
    assert main(["validate", str(path)]) == 0


def test_reproduce_out_on_a_file_is_a_clean_error(tmp_path, capsys):
    target = tmp_path / "a_file"
    target.write_text("x")
    assert main(["reproduce", "--out", str(target)]) == 2
    assert "--out" in capsys.readouterr().err


@pytest.mark.parametrize("args", [["validate", "no/such.toml"], ["modes", "wang_xia_2022", "--fmax", "0"],
                                  ["modes", "wang_xia_2022", "--count", "x"]])
def test_real_process_errors(args):
    proc = subprocess.run([sys.executable, "-m", "rotortrain.cli", *args], capture_output=True,
                          text=True)
    assert proc.returncode == 2 and proc.stdout == ""
    assert "Traceback" not in proc.stderr and "error" in proc.stderr


def test_graded_model_json_is_finite_and_exact(model_file, capsys):
    """Stiffnesses 1e12 and 1e-6 on unit inertias: the soft mode is not lost (closed form:
    w^2 roots of l^2 - b l + c, b = 2 k1 + 2 k2, c = 3 k1 k2)."""
    k1, k2 = 1e12, 1e-6
    text = toml_model('[[disk]]\nid = "a"\ninertia = 1.0\n[[disk]]\nid = "b"\ninertia = 1.0\n'
                      '[[disk]]\nid = "c"\ninertia = 1.0\n'
                      f'[[shaft]]\nid = "s1"\nbetween = ["a", "b"]\nstiffness = {k1}\n'
                      f'[[shaft]]\nid = "s2"\nbetween = ["b", "c"]\nstiffness = {k2}\n')
    assert main(["modes", model_file(text), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    b, c = 2 * k1 + 2 * k2, 3 * k1 * k2
    big = (b + (b * b - 4 * c) ** 0.5) / 2
    small = c / big
    omegas = [m["omega_rad_s"] for m in doc["modes"]]
    assert omegas[0] == 0.0
    assert omegas[1] == pytest.approx(small ** 0.5, rel=1e-13)
    assert omegas[2] == pytest.approx(big ** 0.5, rel=1e-13)
