"""Shared helpers for the tests: small models written as TOML text; BLAS threads.

BLAS runs on one thread in the suite (and the subprocesses it starts, which inherit the
environment), unless OPENBLAS_NUM_THREADS is set already: numpy's and scipy's wheels each
bundle an OpenBLAS that starts a pool per core, and on the 2 shared cores the 4 spinning
threads made the dense FEM solves of the flexible-blade tests 4-15x slower (measured:
tests/test_tmm_flexible_damped.py 177 s -> 44 s warm; one damped flexible fem.modes 107 s ->
6.8 s). Set here, before any test imports numpy (with the threads' idle spin cut, below). No
tolerance depends on it; the goldens do (their last digits follow the BLAS blocking), so
tests/test_golden.py runs at the thread count recorded with them (:func:`blas_threads`).
"""
import contextlib
import ctypes
import os
import textwrap

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# OpenBLAS threads spin 2**28 cycles (~0.1 s) after each threaded call before they sleep
# (THREAD_TIMEOUT, read at load): the golden test's 2-thread BLAS then burned a core per
# worker -- tests/test_golden.py alone 37.7 s -> 20.3 s CPU (49 s -> 34 s wall, load 4) with
# 2**4. Only the idle wait changes: the thread count, hence the blocking and every digit, not.
os.environ.setdefault("OPENBLAS_THREAD_TIMEOUT", "4")

import pytest  # noqa: E402


def pytest_configure(config):
    """With pytest-xdist (``make test``: ``-n 2``), in the controller only, before the workers
    start: compile (cold cache) or load (warm) the TMM kernels once, the lumped and the
    flexible-blade group of ``benchmarks/_compileprobe.py`` in two processes at once, so that
    two workers on a fresh clone do not both compile every kernel of the same cache. Warm it
    costs two interpreters loading the kernels from the cache (a few CPU seconds)."""
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return
    import subprocess
    import sys
    from pathlib import Path

    probe = Path(__file__).resolve().parents[1] / "benchmarks" / "_compileprobe.py"
    if not probe.exists():
        return
    procs = [subprocess.Popen([sys.executable, str(probe), "--group", group],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for group in ("lumped", "flexible")]
    for proc in procs:
        proc.wait()


def toml_model(body: str, name: str = "t") -> str:
    """A schema-1 model with the given element tables."""
    return f'schema = 1\nname = "{name}"\ntitle = "test model"\n' + textwrap.dedent(body)


@pytest.fixture
def model_file(tmp_path):
    """Write TOML text to a file and return its path (as str)."""
    def write(text: str, filename: str = "model.toml") -> str:
        path = tmp_path / filename
        path.write_text(text)
        return str(path)
    return write


def uniform_blade_rotor(root="hingeless", ei=1.0, m=1.0, e=0.0, length=1.0, spring=0.0,
                        segments=1):
    """One uniform blade (EI N m^2, m kg/m) from root radius e to e + length, on a grounded
    hub, split into equal [[rotor.segment]] sections; returns the Rotor."""
    from rotortrain.common import loads

    body = (f'[[disk]]\nid = "hub"\ninertia = 1.0\ngrounded = true\n[[rotor]]\nid = "r1"\n'
            f'hub = "hub"\nblades = 1\nroot = "{root}"\nroot_radius = {e}\n'
            f'lag_spring = {spring}\n')
    edges = [e + length * i / segments for i in range(segments + 1)]
    for a, b in zip(edges[:-1], edges[1:]):
        body += f"[[rotor.segment]]\nspan = [{a}, {b}]\nmass = {m}\nlag_stiffness = {ei}\n"
    return loads(toml_model(body)).rotors[0]


def _openblas_libraries():
    """(get, set) thread functions of every OpenBLAS loaded in this process (numpy's and
    scipy's; load them first)."""
    out = []
    try:
        maps = open("/proc/self/maps").read().splitlines()
    except OSError:
        return out
    for path in sorted({ln.split()[-1] for ln in maps if "openblas" in ln}):
        lib = ctypes.CDLL(path)
        for prefix in ("scipy_openblas_", "openblas_"):
            for suffix in ("64_", ""):
                get = getattr(lib, f"{prefix}get_num_threads{suffix}", None)
                put = getattr(lib, f"{prefix}set_num_threads{suffix}", None)
                if get is not None and put is not None:
                    out.append((get, put))
                    break
            else:
                continue
            break
    return out


@contextlib.contextmanager
def blas_threads(n):
    """Run the block with every loaded OpenBLAS on ``n`` threads (restored afterwards)."""
    import numpy  # noqa: F401  (load both BLAS libraries)
    import scipy.linalg  # noqa: F401

    libs = _openblas_libraries()
    before = [get() for get, _ in libs]
    for _, put in libs:
        put(int(n))
    try:
        yield
    finally:
        for (_, put), b in zip(libs, before):
            put(int(b))
