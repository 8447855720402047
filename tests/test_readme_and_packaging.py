"""Set-up promises: every README command and Python block works as written; packaging."""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from readme_blocks import SHAPE_BLOCK, SHAPE_GROUP, run_block

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
VENV_BIN = Path(sys.executable).parent


def blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_readme_opens_with_make_reproduce_and_make_test():
    first = blocks("bash")[0]
    commands = [line.split("#")[0].strip() for line in first.splitlines()]
    assert commands[:2] == ["make reproduce", "make test"]
    assert README.index("make reproduce") < README.index("## Quick start")


def _shell_params():
    """The README's shell blocks after the first; the shape block (which
    tests/test_shapes.py checks line by line from the same cached run) in its xdist group."""
    return [pytest.param(b, marks=pytest.mark.xdist_group(SHAPE_GROUP)) if SHAPE_BLOCK in b
            else b for b in blocks("bash")[1:]]


@pytest.mark.parametrize("block", _shell_params(), ids=lambda b: b.splitlines()[0][:40])
def test_readme_shell_block_runs_as_written(block):
    """The quick-start shell lines, run in the checkout with bash -e; each `rotortrain`
    command (exit 0, no traceback) in this process, its stdout written where the block
    redirects it (tests/readme_blocks.py)."""
    if not (ROOT / ".venv" / "bin" / "activate").exists():
        # CI (CI=true) runs `make test`, which builds .venv first: missing there is a failure
        if os.environ.get("CI") == "true":
            pytest.fail("CI=true but no .venv in the checkout: `make test` should have built it")
        pytest.skip("no .venv in the checkout (the README assumes `make` built it)")
    runs = run_block(block)
    assert runs, "a README shell block without a rotortrain command"
    for argv, code, _, err in runs:
        assert code == 0, ("rotortrain " + " ".join(argv), err)
        assert "Traceback" not in err


def test_readme_shell_block_in_real_processes():
    """One README block (the units example: a heredoc, `convert`, two `modes`) exactly as a
    user runs it: bash -e and the venv's real `rotortrain` script."""
    if not (ROOT / ".venv" / "bin" / "activate").exists():
        if os.environ.get("CI") == "true":
            pytest.fail("CI=true but no .venv in the checkout: `make test` should have built it")
        pytest.skip("no .venv in the checkout (the README assumes `make` built it)")
    block = next(b for b in blocks("bash") if "out/units.toml" in b)
    proc = subprocess.run(["bash", "-e", "-c", block], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "rpm" in proc.stdout and (ROOT / "out" / "units.json").stat().st_size > 100


@pytest.mark.parametrize("block", blocks("python"), ids=lambda b: b.splitlines()[1][:40])
def test_readme_python_block_runs_as_written(block, monkeypatch, capsys):
    """Each Python block as a script in the checkout. A block with an ``if __name__ ==
    "__main__":`` guard (it starts worker processes, which re-import the main module) runs
    as ``python -c``, a real process; the others run in this process (exec in a fresh
    namespace: the interpreter start and imports cost ~1 s of CPU a block)."""
    if '__name__ == "__main__"' in block:
        proc = subprocess.run([sys.executable, "-c", block], cwd=ROOT, capture_output=True,
                              text=True, timeout=300)   # a cold Numba cache compiles here
        assert proc.returncode == 0, proc.stderr
        return
    monkeypatch.chdir(ROOT)
    exec(compile(block, "<README block>", "exec"), {"__name__": "__readme__"})
    assert capsys.readouterr().out          # every such block prints what it computes


def test_one_readme_python_block_spawns_workers_in_a_real_process():
    """The guarded block (the process-pool sweep) is among the README's blocks, so the real
    process path of test_readme_python_block_runs_as_written runs."""
    assert sum('__name__ == "__main__"' in b for b in blocks("python")) >= 1


def test_readme_toml_example_is_a_valid_model_fragment():
    """The schema example loads once the rotor's hub disk it names exists."""
    from rotortrain.common import ModelError, loads

    text = blocks("toml")[0]
    with pytest.raises(ModelError, match="unknown disk"):
        loads(text)   # d2, d3, d9 are not declared in the fragment
    for d in ("d2", "d3", "d9"):
        text += f'\n[[disk]]\nid = "{d}"\ninertia = 1.0\n'
    text += '\n[[shaft]]\nid = "s9"\nbetween = ["d3", "d9"]\nstiffness = 1.0\n'
    model = loads(text)
    assert model.rotors[0].lag_damper == (0.0, 0.0, 0.0)


def run_outside_checkout(code, tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                          text=True, env=env, timeout=120)


@pytest.mark.parametrize("bare", ["tmm", "fem", "common"])
def test_bare_solver_folders_do_not_resolve_to_this_project(bare, tmp_path):
    code = (f"import importlib.util, sys\nspec = importlib.util.find_spec({bare!r})\n"
            f"print(spec.origin if spec else 'none')")
    proc = run_outside_checkout(code, tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert str(ROOT) not in proc.stdout


def test_installed_subpackages_resolve_to_the_solver_folders(tmp_path):
    code = ("import rotortrain.common, rotortrain.fem, rotortrain.tmm\n"
            "print(rotortrain.common.__file__); print(rotortrain.fem.__file__); "
            "print(rotortrain.tmm.__file__)")
    proc = run_outside_checkout(code, tmp_path)
    assert proc.returncode == 0, proc.stderr
    paths = proc.stdout.split()
    assert paths[0].endswith(os.path.join("common", "__init__.py"))
    assert paths[1].endswith(os.path.join("fem", "__init__.py"))
    assert paths[2].endswith(os.path.join("tmm", "__init__.py"))


def test_import_and_fem_path_do_not_load_numba_or_matplotlib(tmp_path):
    code = ("import sys, rotortrain\n"
            "assert 'numba' not in sys.modules and 'matplotlib' not in sys.modules\n"
            "from rotortrain.cli import main\n"
            "main(['modes', 'wang_xia_2022', '--solver', 'fem', '--json'])\n"
            "print('numba' in sys.modules, 'matplotlib' in sys.modules, file=sys.stderr)")
    proc = run_outside_checkout(code, tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.strip() == "False False"


def test_bundled_models_are_package_data_with_provenance():
    import rotortrain

    names = rotortrain.bundled_models()
    assert {"wang_xia_2022", "xv15_config2_drivetrain", "xv15_config1_drivetrain"} <= set(names)
    for name in names:
        model = rotortrain.load(name)
        assert model.name == name
        assert len(model.provenance) > 100 and "seed" in model.provenance.lower()


def test_version_flag():
    proc = subprocess.run([str(VENV_BIN / "rotortrain"), "--version"], capture_output=True,
                          text=True)
    assert proc.returncode == 0 and proc.stdout.startswith("rotortrain ")
