"""The Numba cache directory of rotortrain's kernels, keyed on their sources (issue 13).

Numba's ``cache=True`` checks only the source stamp of the module a kernel is defined in:
a cached kernel is *not* recompiled when a jitted callee or a global constant in *another*
module changes (an in-place update over an old cache gave 2 of 7 modes, silently). So
every kernel module of the package decorates with :func:`njit` from here instead of
``numba.njit``: it is ``numba.njit`` with the cache directory set, while each kernel is
decorated, to a folder named after :func:`source_key` -- a SHA-256 of the source bytes of
every module of the package that imports Numba (the kernel modules of ``tmm/``, ``fem/``
and ``common/``) and, transitively, of every package module they import from (e.g.
``tmm/_compile.py``, whose constants the kernels freeze), plus the Numba and Python
versions. Any change of such a source gives a new folder, hence a cold compile; a driver
module (``tmm/modes.py``, ``fem/``'s solvers) is not hashed and may change freely.

Where (:func:`cache_root`): ``NUMBA_CACHE_DIR/rotortrain-<key>`` when the user sets
``NUMBA_CACHE_DIR`` (honoured, keyed inside), else the per-user cache
``$XDG_CACHE_HOME/rotortrain/numba/<key>`` (``~/.cache`` when unset; ``%LOCALAPPDATA%``
on Windows), which works for read-only installs too; if that folder cannot be written,
``<tempdir>/rotortrain-numba-<user>/<key>``; if neither can, the kernels are compiled
without a cache (correct, only slow), never into an unkeyed one. Inside it Numba keeps one
sub-folder per source directory (``tmm_<sha1 of its path>``), so two checkouts never share
entries. Old folders: when a key's folder is first created, sibling key folders that are
not among the :data:`KEEP` most recently used and were not used within :data:`RECENT_S`
are deleted (each process marks its folder used, one ``utime``). Clear the cache by
deleting the folder the cold-start notice names (or its parent).

The global ``numba.config.CACHE_DIR`` is restored after each decoration, so a caller's own
cached Numba functions are not moved. Only the standard library is imported at module
import; Numba is imported on the first decoration (importing a kernel module compiles
nothing).
"""
from __future__ import annotations

import hashlib
import os
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

KEEP = 4                  # key folders kept besides the recent ones when a new one is made
RECENT_S = 3600.0         # a folder used within this many seconds is never pruned
PREFIX = "rotortrain-"    # key folders inside a user-set NUMBA_CACHE_DIR
# a kernel module: imports Numba or this module's njit at module level (column 0)
_KERNEL_MODULE = re.compile(rb"^(?:import numba|from numba[\s.]|from [\w.]*numba_cache import)",
                            re.M)

_state: dict = {}         # per process: {"dir": keyed folder or "", "key": key}


def package_dirs() -> dict[str, Path]:
    """{dotted package name: source folder} of the package (the checkout or the install)."""
    here = Path(__file__).resolve().parent
    out = {"rotortrain.common": here}
    import importlib.util
    for name in ("rotortrain", "rotortrain.tmm", "rotortrain.fem"):
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.submodule_search_locations:
            out[name] = Path(list(spec.submodule_search_locations)[0]).resolve()
    return out


def module_files(dirs: dict[str, Path]) -> dict[str, Path]:
    """{dotted module name: source file} of every module of the package's folders."""
    out = {}
    for pkg, d in dirs.items():
        for f in os.scandir(d):
            if f.name.endswith(".py") and f.is_file():
                stem = f.name[:-3]
                out[pkg if stem == "__init__" else f"{pkg}.{stem}"] = Path(f.path)
    return out


_FROM = re.compile(rb"^[ \t]*from[ \t]+(\.*[\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)", re.M)
_IMPORT = re.compile(rb"^[ \t]*import[ \t]+(rotortrain[\w.]*)", re.M)


def _imports(package: str, source: bytes, modules: dict[str, Path]) -> set[Path]:
    """Package source files that a module imports from (``from ... import`` and ``import
    rotortrain...`` statements anywhere in it, function-level ones too; a regular expression
    rather than ``ast``, 50x cheaper and it can only over-include); ``package`` is the package
    the file belongs to (for an ``__init__.py``, the package itself)."""
    out = set()
    for what, names in _FROM.findall(source):
        what = what.decode()
        level = len(what) - len(what.lstrip("."))
        mod = what[level:]
        if level:
            base = package.split(".")
            mod = ".".join(base[:len(base) - level + 1] + ([mod] if mod else []))
        if not (mod == "rotortrain" or mod.startswith("rotortrain.")):
            continue
        # `from PKG import a`: the module PKG.a if it is one, else PKG itself (a name
        # defined or re-exported there)
        for name in re.split(rb"[\s,()]+", re.sub(rb"#[^\n]*", b"", names)):
            if name and name != b"as" and re.fullmatch(rb"\w+", name):
                f = modules.get(f"{mod}.{name.decode()}") or modules.get(mod)
                if f is not None:
                    out.add(f)
    for name in _IMPORT.findall(source):
        f = modules.get(name.decode())
        if f is not None:
            out.add(f)
    return out


def kernel_sources(dirs: dict[str, Path] | None = None) -> list[Path]:
    """The hashed files: every module of ``tmm/``, ``fem/`` and ``common/`` that imports
    Numba or this module's :func:`njit` at module level, and the package modules they
    import from, transitively (sorted)."""
    dirs = dirs or package_dirs()
    modules = module_files(dirs)
    package_of = {f: name if f.name == "__init__.py" else name.rsplit(".", 1)[0]
                  for name, f in modules.items()}
    todo = [f for name, f in sorted(modules.items())
            if name.rsplit(".", 1)[0] in ("rotortrain.tmm", "rotortrain.fem",
                                          "rotortrain.common")
            and _KERNEL_MODULE.search(f.read_bytes())]
    seen: set[Path] = set()
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        todo += _imports(package_of[f], f.read_bytes(), modules) - seen
    return sorted(seen)


def source_key(files: list[Path] | None = None) -> str:
    """20 hex digits of SHA-256 over the Numba and Python versions and, per hashed file,
    its name relative to its package and its bytes."""
    import numba
    dirs = package_dirs()
    files = kernel_sources(dirs) if files is None else files
    h = hashlib.sha256(f"numba {numba.__version__}; python {sys.version}\n".encode())
    roots = sorted(dirs.values(), key=lambda p: len(str(p)), reverse=True)
    for f in files:
        root = next((r for r in roots if f.is_relative_to(r)), f.parent)
        h.update(f"{root.name}/{f.relative_to(root)}\n".encode())
        data = f.read_bytes()
        h.update(len(data).to_bytes(8, "little") + data)
    return h.hexdigest()[:20]


def _user_cache() -> Path:
    if os.name == "nt" and os.environ.get("LOCALAPPDATA"):
        return Path(os.environ["LOCALAPPDATA"]) / "rotortrain" / "numba"
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "rotortrain" / "numba"


def _writable(folder: Path) -> bool:
    """Create ``folder`` if needed; True if a file can be written in it."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
        return True
    except OSError:
        return False


def candidates(key: str, user_dir: str | None) -> list[tuple[Path, str]]:
    """[(keyed folder, sibling prefix)] in order of preference."""
    if user_dir:
        return [(Path(user_dir) / f"{PREFIX}{key}", PREFIX)]
    try:
        user = os.getlogin()
    except OSError:
        user = str(os.getuid()) if hasattr(os, "getuid") else "user"
    return [(_user_cache() / key, ""),
            (Path(tempfile.gettempdir()) / f"rotortrain-numba-{user}" / key, "")]


def prune(folder: Path, prefix: str, keep: int = KEEP, recent: float = RECENT_S) -> list[Path]:
    """Delete sibling key folders of ``folder`` (names ``prefix`` + 20 hex digits) that are
    neither among the ``keep`` most recently used nor used within ``recent`` s; the deleted."""
    pat = re.compile(re.escape(prefix) + r"[0-9a-f]{20}$")
    now, sib = time.time(), []
    for p in folder.parent.iterdir():
        if p != folder and pat.match(p.name) and p.is_dir():
            try:
                sib.append((p.stat().st_mtime, p))
            except OSError:
                continue
    sib.sort(reverse=True)
    gone = [p for i, (t, p) in enumerate(sib) if i >= keep and now - t > recent]
    for p in gone:
        shutil.rmtree(p, ignore_errors=True)
    return gone


def cache_dir() -> str:
    """The keyed cache folder of this process ('' if none is writable: no caching); computed
    once per process, on the first kernel decoration."""
    if "dir" in _state:
        return _state["dir"]
    from numba.core import config
    key = source_key()
    _state["key"], _state["dir"] = key, ""
    for folder, prefix in candidates(key, os.environ.get("NUMBA_CACHE_DIR") or
                                     getattr(config, "CACHE_DIR", "")):
        new = not folder.is_dir()
        if _writable(folder):
            try:
                os.utime(folder)                      # mark used (pruning keeps recent ones)
                if new:
                    prune(folder, prefix)
            except OSError:
                pass
            _state["dir"] = str(folder)
            break
    return _state["dir"]


def njit(*args, **kwargs):
    """``numba.njit`` with the cache in :func:`cache_dir` (same arguments): ``@njit``,
    ``@njit(...)`` or ``k = njit(...)`` then ``@k``."""
    import numba
    from numba.core import config

    def decorate(fn, kw):
        if not kw.get("cache"):
            return numba.njit(**kw)(fn)
        folder = cache_dir()
        if not folder:                               # nowhere keyed to write: no cache
            return numba.njit(**dict(kw, cache=False))(fn)
        saved = config.CACHE_DIR
        config.CACHE_DIR = folder
        try:
            return numba.njit(**kw)(fn)
        finally:
            config.CACHE_DIR = saved

    if len(args) == 1 and callable(args[0]) and not kwargs:
        return decorate(args[0], {})
    if args:
        raise TypeError("rotortrain.common.numba_cache.njit takes keyword arguments only")
    return lambda fn: decorate(fn, kwargs)
