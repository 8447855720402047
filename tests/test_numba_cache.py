"""The Numba cache keyed on the kernel sources (common/numba_cache.py, issue 13).

The hazard: Numba's ``cache=True`` does not recompile a cached kernel when a jitted callee
or a global constant in *another* module changes. The main test reproduces it on a copy of
the package in a temp dir with two tiny kernel modules (a callee module and a caller that
freezes the callee's constant): an unkeyed copy (``numba.njit``, Numba's own cache) gives
the stale value after the callee is edited -- the control, so the test can fail -- while
the keyed one (``rotortrain.common.numba_cache.njit``) moves to a new cache folder,
recompiles and gives the new value; a third run on unchanged sources loads from the cache
(no compile, no cold-start notice). Three fresh interpreters, each importing Numba and
compiling two scalar kernels at most: ~5 s on a loaded 2-core machine. The other tests are
in-process and cost milliseconds (importing the kernel modules compiles nothing).
"""
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rotortrain.common import numba_cache

ROOT = Path(__file__).resolve().parents[1]

CALLEE = '''{njit_import}
OFFSET = {offset}


@njit(cache=True)
def callee(x):
    return {factor} * x
'''
CALLER = '''{njit_import}
from .{callee} import OFFSET, callee


@njit(cache=True)
def probe(x):
    return callee(x) + OFFSET
'''
KEYED = "from rotortrain.common.numba_cache import njit"
UNKEYED = "from numba import njit"

RUN = '''
import json, sys, io, contextlib
import rotortrain
from rotortrain.common import numba_cache
from rotortrain.tmm import _coldstart
from rotortrain.tmm._probe_keyed import probe as keyed
from rotortrain.tmm._probe_plain import probe as plain
err = io.StringIO()
with contextlib.redirect_stderr(err):
    _coldstart.notice(keyed)
out = {"file": rotortrain.__file__, "key": numba_cache._state["key"],
       "dir": numba_cache._state["dir"], "keyed": keyed(1.0), "plain": plain(1.0),
       "compiled": [len(keyed.stats.cache_misses), len(plain.stats.cache_misses)],
       "hits": sum(keyed.stats.cache_hits.values()), "notice": err.getvalue()}
print(json.dumps(out))
'''


def write_probes(tmm_dir: Path, factor: float, offset: float, callers: bool) -> None:
    """The callee modules, and the callers' with ``callers`` (rewriting a caller would
    change its own stamp, which Numba does check)."""
    for tag, imp in (("keyed", KEYED), ("plain", UNKEYED)):
        (tmm_dir / f"_probe_{tag}_callee.py").write_text(
            CALLEE.format(njit_import=imp, factor=factor, offset=offset))
        if callers:
            (tmm_dir / f"_probe_{tag}.py").write_text(
                CALLER.format(njit_import=imp, callee=f"_probe_{tag}_callee"))


def copy_package(dest: Path) -> Path:
    """A copy of the package laid out as installed (site/rotortrain/{tmm,common,fem})."""
    site = dest / "site"
    skip = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc")
    shutil.copytree(ROOT / "rotortrain", site / "rotortrain", ignore=skip)
    for sub in ("tmm", "common", "fem"):
        shutil.copytree(ROOT / sub, site / "rotortrain" / sub, ignore=skip)
    return site


def run(site: Path, env: dict) -> dict:
    proc = subprocess.run([sys.executable, "-c", RUN], capture_output=True, text=True,
                          env=env, cwd=site.parent, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_an_edited_callee_in_another_module_is_recompiled_and_unchanged_sources_load(
        tmp_path):
    site = copy_package(tmp_path)
    tmm_dir = site / "rotortrain" / "tmm"
    write_probes(tmm_dir, 2.0, 0.0, callers=True)
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(PYTHONPATH=str(site), XDG_CACHE_HOME=str(tmp_path / "xdg"))
    first = run(site, env)
    assert Path(first["file"]).is_relative_to(site)          # the copy, not the checkout
    assert first["dir"] == str(tmp_path / "xdg" / "rotortrain" / "numba" / first["key"])
    assert (first["keyed"], first["plain"]) == (2.0, 2.0)
    assert first["compiled"] == [1, 1]
    assert first["notice"].count("\n") == 1 and first["dir"] in first["notice"]

    time.sleep(0.05)
    write_probes(tmm_dir, 3.0, 0.5, callers=False)  # the callee's body and constant
    second = run(site, env)                          # change, the callers do not
    assert second["plain"] == 2.0, "control: Numba's own cache should be stale here"
    assert second["key"] != first["key"] and second["dir"] != first["dir"]
    assert second["keyed"] == 3.5                            # recompiled: 3 * 1 + 0.5
    assert second["compiled"][0] == 1 and second["notice"].count("\n") == 1

    third = run(site, env)                                   # unchanged sources
    assert third["key"] == second["key"] and third["keyed"] == 3.5
    assert third["compiled"][0] == 0 and third["hits"] >= 1  # loaded from the cache
    assert third["notice"] == ""
    # the first key's folder is kept (one of the KEEP most recent), the new one is used
    assert Path(first["dir"]).is_dir() and Path(third["dir"]).is_dir()


def test_every_kernel_module_decorates_with_the_keyed_njit():
    """No module of the package uses numba.njit / numba.jit directly (its cache would not
    be keyed); every ``_*kernels.py`` is hashed, with the modules its kernels import from."""
    direct = re.compile(r"^\s*from numba import[^\n]*\b(njit|jit)\b|numba\.n?jit\(", re.M)
    offenders = [str(p.relative_to(ROOT)) for sub in ("tmm", "fem", "common", "rotortrain")
                 for p in (ROOT / sub).glob("*.py")
                 if p.name != "numba_cache.py" and direct.search(p.read_text())]
    assert offenders == []
    hashed = {f"{p.parent.name}/{p.name}" for p in numba_cache.kernel_sources()}
    kernels = {f"tmm/{p.name}" for p in (ROOT / "tmm").glob("_*kernels.py")}
    assert kernels | {"tmm/_blade_algebra.py", "tmm/_compile.py", "fem/_tree_ldl.py",
                      "common/numba_cache.py"} <= hashed
    assert "tmm/modes.py" not in hashed and "fem/modes.py" not in hashed   # drivers


def test_kernels_cache_in_a_keyed_subfolder_of_a_user_numba_cache_dir(tmp_path):
    code = '''
import importlib, json
from pathlib import Path
from numba.core.dispatcher import Dispatcher
from rotortrain.common import numba_cache
paths = set()
for p in Path(numba_cache.__file__).parents[1].joinpath("tmm").glob("_*kernels.py"):
    mod = importlib.import_module("rotortrain.tmm." + p.stem)
    paths |= {str(Path(d._cache._cache_path).parent) for d in vars(mod).values()
              if isinstance(d, Dispatcher)}
print(json.dumps([sorted(paths), numba_cache._state["key"]]))
'''
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    paths, key = json.loads(proc.stdout.strip().splitlines()[-1])
    assert paths == [str(tmp_path / f"rotortrain-{key}")]
    assert re.fullmatch(r"[0-9a-f]{20}", key)


def test_prune_keeps_the_recent_and_the_most_recently_used(tmp_path):
    now = time.time()
    folders = []
    for i in range(7):                  # i = 0 newest; ages 0, 1, ..., 6 days
        p = tmp_path / f"{i:020x}"
        p.mkdir()
        os.utime(p, (now - i * 86400.0,) * 2)
        folders.append(p)
    (tmp_path / "not-a-key").mkdir()
    current = tmp_path / ("f" * 20)
    current.mkdir()
    gone = numba_cache.prune(current, "", keep=2, recent=1.5 * 86400.0)
    assert sorted(gone) == folders[2:]
    assert [p.is_dir() for p in folders] == [True, True] + [False] * 5
    assert (tmp_path / "not-a-key").is_dir() and current.is_dir()


def test_an_unwritable_user_cache_falls_back_to_the_temp_dir(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker / "below"))   # below a file: no dir
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(numba_cache, "_state", {})
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", None)
    (tmp_path / "tmp").mkdir()
    monkeypatch.setattr("numba.core.config.CACHE_DIR", "")
    folder = Path(numba_cache.cache_dir())
    assert folder.parent.parent == tmp_path / "tmp"
    assert folder.name == numba_cache._state["key"] and folder.is_dir()


def test_readme_states_the_pruning_rule_and_the_folders():
    text = " ".join((ROOT / "README.md").read_text().split())
    assert (f"beyond the {numba_cache.KEEP} most recently used and unused for an hour"
            in text) and numba_cache.RECENT_S == 3600.0
    assert "~/.cache/rotortrain/numba/<key>/" in text
    assert f"$NUMBA_CACHE_DIR/{numba_cache.PREFIX}<key>/" in text
