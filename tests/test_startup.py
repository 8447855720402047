"""Start-up behaviour (issue 8 item 4), checked in fresh interpreters; no timing asserts
(the times are reported by `rotortrain bench`, section start-up).

* ``import rotortrain`` (and its back-end packages, the CLI) does not import Numba;
* importing every Numba kernel module compiles nothing and writes nothing to the cache
  (every dispatcher has no signature; the fresh NUMBA_CACHE_DIR stays empty) -- with a
  positive control: the first solve in the same process does compile and write the cache,
  so the check can fail;
* ``rotortrain --version`` imports neither numpy nor Numba; verbs that do not solve
  (models, validate) do not import Numba; the first TMM solve does;
* the cold-start notice (tmm/_coldstart.py): the first TMM solve on an empty cache prints
  exactly one line on stderr (what compiles, roughly how long, where the cache is), a
  second process on the same cache prints nothing. The cold run is the one the import check
  above pays anyway (tmm.frequencies on wang_xia_2022, the smallest kernel module: a few
  seconds cold); the warm one costs an interpreter start and a cache load (~1 s).
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

# one xdist worker for the whole module (`make test`: --dist loadgroup): the cold-cache run
# (cold_run, a compile on an empty cache) is shared by two tests
pytestmark = pytest.mark.xdist_group("test_startup")

KERNELS = sorted(p.stem for p in (Path(__file__).resolve().parents[1] / "tmm").glob("_*kernels.py"))


def fresh(code, env=None, tmp_path=None, stderr=False):
    """stdout of ``code`` run in a fresh interpreter (fails the test on a non-zero exit);
    (stdout, stderr) with ``stderr=True``."""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return (proc.stdout.strip(), proc.stderr) if stderr else proc.stdout.strip()


def test_kernel_modules_found():
    assert {"_tree_kernels", "_root_kernels", "_undamped_kernels"} <= set(KERNELS)


def test_import_rotortrain_and_backends_do_not_import_numba():
    code = ("import sys, rotortrain, rotortrain.tmm, rotortrain.fem, rotortrain.common, "
            "rotortrain.cli\n"
            "print(json.dumps(sorted(m for m in ('numba', 'llvmlite', 'matplotlib', "
            "'rotortrain.bench') if m in sys.modules)))")
    assert json.loads(fresh("import json\n" + code)) == []


FIRST_SOLVE = 'import rotortrain\nrotortrain.tmm.frequencies(rotortrain.load("wang_xia_2022"))\n'


@pytest.fixture(scope="module")
def cold_run(tmp_path_factory):
    """(result, stderr, cache) of the first solve on an empty NUMBA_CACHE_DIR, after every
    kernel module was imported and its dispatchers and the cache were looked at."""
    cache = tmp_path_factory.mktemp("numba-cache")
    code = f"""
import importlib, json, os
from numba.core.dispatcher import Dispatcher
out = {{}}
for name in {KERNELS!r}:
    mod = importlib.import_module("rotortrain.tmm." + name)
    for attr, obj in vars(mod).items():
        if isinstance(obj, Dispatcher) and obj.__module__ == mod.__name__:
            out[name + "." + attr] = len(obj.signatures) + len(obj.overloads)
files = [f for _, _, fs in os.walk({str(cache)!r}) for f in fs]
from rotortrain.tmm import _undamped_kernels
{FIRST_SOLVE}
after = [f for _, _, fs in os.walk({str(cache)!r}) for f in fs]
print(json.dumps({{"dispatchers": out, "files": files,
                  "solve_signatures": len(_undamped_kernels.tree_frequencies.signatures),
                  "index_files_after": sum(f.endswith(".nbi") for f in after)}}))
"""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    out, err = fresh(code, env=env, stderr=True)
    return json.loads(out.splitlines()[-1]), err, cache


def test_kernel_import_compiles_nothing_and_first_solve_does(cold_run):
    got = cold_run[0]
    assert len(got["dispatchers"]) >= 10, got["dispatchers"]
    compiled = {k: v for k, v in got["dispatchers"].items() if v}
    assert compiled == {}, f"compiled at import: {compiled}"
    assert got["files"] == [], f"cache written at import: {got['files']}"
    # positive control: the first solve compiles the fast kernel and writes its cache
    assert got["solve_signatures"] >= 1
    assert got["index_files_after"] >= 1


def test_version_imports_neither_numpy_nor_numba():
    code = ("import sys\nfrom rotortrain.cli import main\n"
            "try:\n    main(['--version'])\nexcept SystemExit as e:\n    code = e.code\n"
            "print(code, 'numpy' in sys.modules, 'numba' in sys.modules, file=sys.stderr)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "rotortrain 0.1.0"
    assert proc.stderr.strip() == "0 False False"


def test_verbs_that_do_not_solve_do_not_import_numba_and_first_tmm_solve_does():
    code = ("import io, contextlib, sys\nfrom rotortrain.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    main(['models']); main(['validate', 'xv15_config2'])\n"
            "before = 'numba' in sys.modules\n"
            "with contextlib.redirect_stdout(io.StringIO()) as buf:\n"
            "    main(['modes', 'wang_xia_2022', '--solver', 'tmm'])\n"
            "print(before, 'numba' in sys.modules, 'Hz' in buf.getvalue())")
    assert fresh(code) == "False True True"


def test_cold_solve_prints_one_line_and_a_warm_one_nothing(cold_run):
    got, err, cache = cold_run
    assert got["index_files_after"] >= 1          # it did compile (and cache) the kernels
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("rotortrain: compiling the TMM kernels "
                               "(_undamped_kernels.tree_frequencies) once, ")
    assert lines[0].split("; cache in ")[1].startswith(str(cache)), lines[0]
    # a later process on the same cache: nothing on stderr, and the same cache is used
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    out, err = fresh(FIRST_SOLVE + "print('done')", env=env, stderr=True)
    assert out == "done" and err == ""
