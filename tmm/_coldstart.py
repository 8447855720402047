"""The cold-start notice: one line on stderr before the TMM kernels compile (issue 12 item 5).

A first TMM solve on an empty Numba cache compiles its kernels, which takes seconds to a
minute with no output (it looks hung). A driver calls :func:`notice` with the entry
kernels (or kernel modules) it is about to call, right after importing them (importing a
kernel module compiles nothing): if an entry dispatcher has no fresh cache index (a module:
if none of its dispatchers, nor of the kernel modules it takes dispatchers from, has one),
it is about to compile, and one line says so::

    rotortrain: compiling the TMM kernels (_kernels) once, about 25 s; cache in DIR

Nothing is printed when the cache is warm, and each module is looked at once per process
(a later call is a set lookup). "Fresh" is Numba's own rule, read through the dispatcher's
cache object (``Dispatcher._cache._cache_file._load_index()``): the index file
``<module>.<function>-<line>.py<ver>.nbi`` exists in the directory Numba caches that
function in (``NUMBA_CACHE_DIR/<folder>_<sha1>`` when that variable is set, else
``__pycache__`` next to the module when writable, else the user-wide cache), was written by
the installed Numba version and stamps the current source (a content hash in recent Numba,
mtime and size in older ones). A cached entry compiled for other argument types compiles the new
signature without a notice (the damped/complex paths have entries of their own), and so
does a module with any fresh index (hence entries where a module is shared by paths). If
the private cache API is missing (another Numba) or jitting is disabled, nothing is
printed.

The estimate is the source lines about to compile (a cold module: all of it; a cold
entry: its own function and, transitively, the kernels it calls that have no fresh index and
are not compiled yet) times :data:`SECONDS_PER_LINE`, the cold compile of all TMM kernels
divided by their lines (``benchmarks/bench_compile.py`` prints both the
measured time and this estimate, so the rate can be checked after a refactor). Only the
standard library is imported here; Numba is already loaded by the kernel modules.
"""
from __future__ import annotations

import importlib
import sys

# s per source line of a kernel: ~51 s cold (idle-machine equivalent of the 58 s measured at
# load average 7 by benchmarks/bench_compile.py, branch h-compile) for the ~3 070 lines of
# the kernel functions of tmm/_*kernels.py and _blade_algebra.py on the 2-core machine
# (issue 12; was 66 s for ~3 600 module lines before the cold-compile cuts); a module
# argument counts its whole file; bench_compile.py prints the estimate beside the time
SECONDS_PER_LINE = 51.0 / 3070.0

_looked_at: set[str] = set()        # kernel modules looked at in this process
_calls: set[tuple] = set()          # notice() arguments seen in this process


def _dispatchers(module):
    from numba.core.dispatcher import Dispatcher

    return [obj for obj in vars(module).values() if isinstance(obj, Dispatcher)]


def _with_dependencies(modules):
    """The given kernel modules and, transitively, those they import dispatchers from."""
    out, todo = {}, list(modules)
    while todo:
        mod = todo.pop()
        if mod.__name__ in out:
            continue
        out[mod.__name__] = mod
        todo += [sys.modules[d.__module__] for d in _dispatchers(mod)
                 if d.__module__ != mod.__name__ and d.__module__ in sys.modules]
    return list(out.values())


def _index(dispatcher):
    """(fresh, cache directory) of one dispatcher; fresh is None when it cannot be told."""
    cache = getattr(dispatcher, "_cache", None)
    index = getattr(cache, "_cache_file", None)
    if index is None or not hasattr(index, "_load_index"):
        return None, None
    try:
        return bool(index._load_index()), getattr(cache, "_cache_path", None)
    except Exception:  # an unreadable index: Numba recompiles too, but do not guess
        return None, None


def cold(module):
    """The cache directory of ``module``'s kernels if none of them has a fresh cache index
    (so its first call compiles), else None (cached, or cannot be told)."""
    folder = None
    for d in _dispatchers(module):
        if d.__module__ != module.__name__:
            continue
        fresh, path = _index(d)
        if fresh is None or fresh:
            return None
        folder = folder or path
    return folder


def lines(module) -> int:
    """Source lines of ``module`` (0 if its file cannot be read)."""
    try:
        with open(module.__file__, "rb") as fh:
            return sum(1 for _ in fh)
    except (OSError, TypeError, AttributeError):
        return 0


def estimate(modules) -> float:
    """Rough cold compile time (s) of the kernels of ``modules`` on the 2-core machine."""
    return SECONDS_PER_LINE * sum(lines(m) for m in modules)


def _module(kernels):
    """A kernel module from a module, a dispatcher or function in it, or its name in
    ``rotortrain.tmm`` (imported: importing a kernel module compiles nothing)."""
    if isinstance(kernels, str):
        return importlib.import_module(f"{__package__}.{kernels}")
    if hasattr(kernels, "__file__"):
        return kernels
    return sys.modules[kernels.__module__]


def _closure_lines(entries) -> int:
    """Source lines of the kernels a cold compile of ``entries`` compiles: the entries and,
    transitively, the dispatchers their functions name (module globals), less those with
    a fresh cache index or already compiled in this process (they load or link)."""
    import inspect
    from numba.core.dispatcher import Dispatcher

    seen, todo, total = set(), list(entries), 0
    while todo:
        d = todo.pop()
        fn = getattr(d, "py_func", None)
        if fn is None or id(d) in seen:
            continue
        seen.add(id(d))
        if d not in entries and (d.signatures or _index(d)[0]):
            continue
        try:
            total += len(inspect.getsourcelines(fn)[0])
        except (OSError, TypeError):
            pass
        todo += [g for g in (fn.__globals__.get(n) for n in fn.__code__.co_names)
                 if isinstance(g, Dispatcher)]
    return total


def _entry_cold(dispatcher):
    """The cache directory of one entry dispatcher if it has no fresh index, else None (its
    callees compile with it and load from its cache entry with it)."""
    fresh, path = _index(dispatcher)
    return path if fresh is False else None


def notice(*kernels, stream=None) -> bool:
    """Print one line on ``stream`` (stderr) if ``kernels`` are about to compile cold; True
    if printed. Each is an entry dispatcher the driver is about to call (cold when it has
    no fresh cache index), or a kernel module, or its name in ``rotortrain.tmm`` (cold when
    none of its dispatchers, nor of the kernel modules it draws dispatchers from, has
    one). Name every kernel of the driver's path in its first call, so a cold path prints
    one line. Each is looked at once per process: a later call is a set lookup."""
    if kernels in _calls:                 # the per-solve cost: one tuple hash, one lookup
        return False
    _calls.add(kernels)
    entries = [k for k in kernels if not isinstance(k, str) and not hasattr(k, "__file__")]
    modules = _with_dependencies([_module(k) for k in kernels if k not in entries])
    todo = [(f"{e.__module__}.{e.__name__}", _module(e), _entry_cold, e) for e in entries]
    todo += [(m.__name__, m, cold, m) for m in modules]
    todo = [t for t in todo if t[0] not in _looked_at]
    if not todo:
        return False
    _looked_at.update(t[0] for t in todo)
    found = [(name, mod, check(obj)) for name, mod, check, obj in todo]
    found = [(name, mod, folder) for name, mod, folder in found if folder is not None]
    if not found:
        return False
    cold_names = {name for name, _, _ in found}
    seconds = (estimate(list({id(m): m for n, m, _ in found if n == m.__name__}.values()))
               + SECONDS_PER_LINE * _closure_lines([k for k in entries if
                                                    f"{k.__module__}.{k.__name__}" in cold_names]))
    names = ", ".join(name.split(".", 2)[-1] for name, _, _ in found)
    rough = f"about {5 * round(seconds / 5):.0f} s" if seconds >= 7.5 else "a few seconds"
    print(f"rotortrain: compiling the TMM kernels ({names}) once, {rough}; cache in "
          f"{found[0][2]}", file=stream or sys.stderr, flush=True)
    return True
