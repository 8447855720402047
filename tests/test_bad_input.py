"""Hostile files and plot paths (issue #13 items 7-8): each refused with exit 2 and a message
saying what is wrong, before any analysis; never a traceback, never a wait."""
import os
import subprocess
import sys

import pytest

from rotortrain.cli import main
from rotortrain.common import ModelError, loads
from rotortrain.common.source import MAX_FILE_BYTES, MAX_NESTING

from conftest import toml_model
from test_validation_cli import D12, S12

CHAIN = D12 + S12      # d1 (1 kg m^2) -- s1 (10 N m/rad) -- d2 (2 kg m^2)
ROTOR = """
[[rotor]]
id = "r1"
hub = "d2"
blades = 3
root = "hingeless"
root_radius = 0.4
lag_spring = 1000.0
[[rotor.segment]]
span = [0.4, 0.7]
mass = 55.0
lag_stiffness = 8.0e6
"""


def _err(capsys, argv):
    code = main(argv)
    out = capsys.readouterr()
    assert "Traceback" not in out.err
    return code, out.err


@pytest.mark.parametrize("kind, expected", [("directory", "is a directory"),
                                            ("null", "is a character device"),
                                            ("fifo", "is a named pipe (FIFO)")])
def test_not_a_regular_file(tmp_path, capsys, kind, expected):
    """A directory, /dev/null and a FIFO are named as such (a FIFO without a writer would
    block a reader forever: the test would hang, not fail, if it were opened)."""
    if kind == "directory":
        path = str(tmp_path / "models.toml")
        os.mkdir(path)
    elif kind == "null":
        path = os.devnull
    else:
        path = str(tmp_path / "pipe.toml")
        os.mkfifo(path)
    code, err = _err(capsys, ["validate", path])
    assert code == 2 and expected in err and "no such model file" not in err


def test_directory_without_suffix_and_missing_file(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    os.mkdir("mydir")
    assert _err(capsys, ["validate", "mydir"]) == (2, "rotortrain: error: mydir is a directory, "
                                                      "not a model file: give a TOML file\n")
    code, err = _err(capsys, ["validate", "missing.toml"])
    assert code == 2 and "no such model file: missing.toml" in err
    os.mkdir("wang_xia_2022")               # a directory does not shadow a bundled name
    assert main(["validate", "wang_xia_2022"]) == 0


@pytest.mark.parametrize("data, expected", [
    (b"\xff\xfes\x00c\x00", "UTF-16 text"),
    (b'schema = 1\nname = "a\xe9"\n', "not UTF-8 text (byte 0xe9 at offset 20)"),
    (b"\x7fELF\x02\x01\x01\x00\x00", "binary, not TOML text (NUL byte at offset 7)"),
])
def test_wrong_encodings(tmp_path, capsys, data, expected):
    path = tmp_path / "m.toml"
    path.write_bytes(data)
    code, err = _err(capsys, ["validate", str(path)])
    assert code == 2 and expected in err


def test_too_large_file_is_refused_before_reading(tmp_path, capsys):
    path = tmp_path / "huge.toml"
    with open(path, "wb") as fh:            # sparse: nothing is written
        fh.truncate(MAX_FILE_BYTES + 1)
    code, err = _err(capsys, ["validate", str(path)])
    assert code == 2 and f"too large: {MAX_FILE_BYTES + 1} bytes" in err and "64 MiB" in err


@pytest.mark.parametrize("opener, closer", [("[", "]"), ("{a = ", "}")])
def test_deep_nesting_is_refused_before_parsing(capsys, model_file, opener, closer):
    """100 000 levels (a RecursionError in tomllib before); MAX_NESTING levels still parse
    and fail on the unknown key, one more is refused by depth with the line."""
    deep = model_file(toml_model(CHAIN + "x = " + opener * 100_000 + "1" + closer * 100_000 + "\n"))
    code, err = _err(capsys, ["validate", deep])
    assert code == 2 and f"nested deeper than {MAX_NESTING} levels" in err and "line 16" in err
    body = CHAIN + 'x = ' + opener * MAX_NESTING + "1" + closer * MAX_NESTING + "\n"
    with pytest.raises(ModelError, match="unknown key.*'x'"):
        loads(toml_model(body))
    with pytest.raises(ModelError, match="nested deeper"):
        loads(toml_model(CHAIN + "x = " + opener * (MAX_NESTING + 1) + "1"
                         + closer * (MAX_NESTING + 1) + "\n"))
    # brackets inside strings (with escaped quotes) and comments do not count
    quoted = ('# ' + "[" * 99 + '\ntitle = "\\"' + "[" * 99 + '"\nprovenance = """\n'
              + "{" * 99 + '"\n"""\n')
    model = loads('schema = 1\nname = "q"\n' + quoted + CHAIN)
    assert model.title == '"' + "[" * 99 and model.provenance == "{" * 99 + '"\n'


def test_nesting_scan_is_linear_on_unterminated_strings():
    """An unterminated string of 60 MB must not make the scan quadratic (possessive
    repeats): it ends with TOML's own syntax error, not a hang (60 s guard)."""
    import time

    t0 = time.process_time()
    with pytest.raises(ModelError, match="TOML syntax error"):
        loads('schema = 1\nx = ' + "[" * 20 + '"""' + "y" * 60_000_000 + "[" * 20)
    assert time.process_time() - t0 < 60


def test_integer_beyond_python_str_limit(capsys, model_file):
    path = model_file(toml_model(CHAIN.replace("inertia = 2.0", "inertia = 1" + "0" * 5000)))
    code, err = _err(capsys, ["validate", path])
    assert code == 2 and "line 10: an integer of more than 4000 digits is out of range" in err


def test_id_of_wrong_type_names_the_position(capsys, model_file):
    body = CHAIN + '[[disk]]\nid = "d3"\ninertia = 1.0\n[[disk]]\nid = 5\ninertia = 1.0\n'
    code, err = _err(capsys, ["validate", model_file(toml_model(body))])
    assert code == 2
    assert "disk #4 (the 4th [[disk]]): field 'id': must be a non-empty string (got 5)" in err
    code, err = _err(capsys, ["validate", model_file(toml_model(
        CHAIN.replace('id = "s1"', 'id = ["s", "1"]')))])
    assert "shaft #1 (the 1st [[shaft]]): field 'id'" in err


def test_huge_values_are_shown_shortened(capsys, model_file):
    body = CHAIN.replace('between = ["d1", "d2"]', "between = [" + "1, " * 10000 + "2]")
    code, err = _err(capsys, ["validate", model_file(toml_model(body))])
    assert code == 2 and "shaft 's1': field 'between'" in err and len(err) < 400


def test_span_out_of_range_names_the_segment_not_rigid_blade(capsys, model_file):
    """span [0.4, 1e29] m: J_xixi = m (r1^3 - r0^3) / 3 with r = x - e_r = 55 (1e29)^3 / 3
    = 1.83e88 kg m^2 (the closed form of eq. 31)."""
    body = CHAIN + ROTOR.replace("span = [0.4, 0.7]", "span = [0.4, 1e29]")
    code, err = _err(capsys, ["validate", model_file(toml_model(body))])
    assert code == 2 and "rigid_blade" not in err
    assert "rotor 'r1' segment #1: field 'span'" in err and "J_xixi" in err and "1.83e+88" in err


def test_blade_inertia_lost_in_rounding_is_refused(capsys, model_file):
    """A 1e9 m blade of 1e-3 kg/m on a 2 kg m^2 hub: the hub's net inertia (>= J_hub = 2 by
    Cauchy-Schwarz) is below the rounding of N J_psipsi = 1e24: refused, naming the segments."""
    body = CHAIN + ROTOR.replace("span = [0.4, 0.7]", "span = [0.4, 1e9]").replace(
        "mass = 55.0", "mass = 1e-3")
    code, err = _err(capsys, ["validate", model_file(toml_model(body))])
    assert code == 2 and "rotor 'r1': field 'segment span, mass'" in err and "rounding" in err


def test_nothing_free_to_move(capsys, model_file):
    """Every disk grounded or geared to a grounded one, no rotor: refused (exit 2) by
    validation, so by every verb; a rotor on a grounded hub still moves and is accepted."""
    body = CHAIN.replace('id = "d1"', 'id = "d1"\ngrounded = true').replace(
        "[[shaft]]\nid = \"s1\"\nbetween = [\"d1\", \"d2\"]\nstiffness = 10.0",
        "[[gear]]\nid = \"g1\"\nbetween = [\"d1\", \"d2\"]\nratio = 3.0")
    path = model_file(toml_model(body))
    for verb in (["validate"], ["modes"], ["modes", "--solver", "tmm"]):
        code, err = _err(capsys, verb[:1] + [path] + verb[1:])
        assert code == 2 and "disk 'd1': field 'grounded': nothing is free to move" in err
    held = model_file(toml_model(body + ROTOR), "rotor.toml")
    assert main(["modes", held, "--json"]) == 0


@pytest.mark.parametrize("argv", [["roots", "wang_xia_2022"], ["campbell", "wang_xia_2022",
                                                              "--rpm", "0:10:2"],
                                  ["sensitivity", "wang_xia_2022"],
                                  ["converge", "table7_blade_hinged"]])
def test_plot_paths(tmp_path, capsys, argv):
    """Unsupported suffix and a directory: exit 2 before any analysis (no output on
    stdout), saying what is supported; no suffix: '.png' added and reported as written."""
    code, err = _err(capsys, argv + ["--plot", str(tmp_path / "p.txt")])
    assert code == 2 and "unsupported file type '.txt'" in err and ".png, .pdf, .svg" in err
    code, err = _err(capsys, argv + ["--plot", str(tmp_path)])
    assert code == 2 and "it is a directory" in err
    if argv[0] in ("roots", "campbell"):     # the cheap ones: write a plot
        assert main(argv + ["--plot", str(tmp_path / "fig")]) == 0
        out = capsys.readouterr().out
        assert str(tmp_path / "fig.png") in out and (tmp_path / "fig.png").is_file()
        assert not (tmp_path / "fig").exists()


def test_real_process_fifo_does_not_block(tmp_path):
    path = str(tmp_path / "p.toml")
    os.mkfifo(path)
    proc = subprocess.run([sys.executable, "-m", "rotortrain.cli", "validate", path],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "FIFO" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize("j_hub, accepted", [(1e-11, True), (1e-13, False)])
def test_pivot_tolerance(j_hub, accepted):
    """One blade with J_xixi = J_xipsi = J_psipsi = 1 adds nothing to the hub's net inertia
    (1 - 1^2 / 1 = 0), so the pivot is J_hub exactly and its scale J_hub + 1: accepted above
    PIVOT_TOLERANCE = 1e-12 of the scale, refused below."""
    from rotortrain.common.schema import PIVOT_TOLERANCE

    assert PIVOT_TOLERANCE == 1e-12
    body = (f'[[disk]]\nid = "hub"\ninertia = {j_hub}\n[[rotor]]\nid = "r1"\nhub = "hub"\n'
            'blades = 1\nroot_radius = 0.0\nlag_spring = 1.0\n[rotor.rigid_blade]\n'
            'J_xixi = 1.0\nJ_xipsi = 1.0\nJ_psipsi = 1.0\nS_xi = 1.0\n')
    if accepted:
        assert loads(toml_model(body)).rotors[0].id == "r1"
    else:
        with pytest.raises(ModelError, match="rotor 'r1'.*rigid_blade.*rounding"):
            loads(toml_model(body))


@pytest.mark.parametrize("verb", [["modes", "--solver", "fem"], ["modes", "--solver", "tmm"],
                                  ["sensitivity", "--solver", "tmm"]])
def test_rpm_upper_bound(verb, capsys):
    """0 <= rpm <= 1e6 rev/min (the Campbell grid's bound): 1e308 rpm gave an infinite speed
    sensitivity and a JSON traceback in `sensitivity` (found by tests/test_fuzz_cli.py)."""
    assert main([verb[0], "leadlag_validation", "--rpm", "1e6", "--json", *verb[1:]]) == 0
    capsys.readouterr()
    for rpm in ("1.000001e6", "1e308", "-1"):
        code, err = _err(capsys, [verb[0], "leadlag_validation", "--rpm", rpm, *verb[1:]])
        assert code == 2 and "rpm must be a finite speed, 0 <= rpm <= 1e+06 rev/min" in err
