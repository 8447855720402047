"""Parameter and speed sweeps with mode tracking by MAC (both back-ends).

At every grid point the modes are solved independently (optionally in parallel); then
each tracked mode is followed from point to point by the assignment that maximises the
modal assurance criterion between neighbouring shapes (scipy's linear_sum_assignment), so
that veering and crossing modes keep their identity and close or repeated pairs do not swap.

Parallel points: ``workers=N`` solves the points in N spawned processes
(``concurrent.futures.ProcessPoolExecutor``), ``executor=`` on any
``concurrent.futures.Executor`` (a thread or process pool, ``dask.distributed``'s
``Client.get_executor()``, ...). The points travel in chunks (``chunksize`` points per task,
the model pickled once per chunk) to the module-level :func:`_solve_chunk`, and come back in
grid order, so the result is the serial one. The processes of ``workers=N`` start with
one BLAS / OpenMP / Numba thread each (``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``,
``MKL_NUM_THREADS``, ``VECLIB_MAXIMUM_THREADS``, ``BLIS_NUM_THREADS``, ``NUMBA_NUM_THREADS``
= 1 in their environment, set before they import numpy): N processes use N cores, not
N x the BLAS threads (and give the serial result bitwise when it was computed with one BLAS
thread too: a multi-threaded BLAS rounds large matrices differently, which moves close pairs
of flexible-blade modes by ~1e-7 relative and mixes their shapes). A script that uses
``workers`` needs the usual
``if __name__ == "__main__":`` guard (spawned processes import the main module).
``workers`` is clamped to the usable CPUs and the tasks (:func:`plan_workers`); the pool
(``rotortrain.pool``) never outlives this process and stops at once on Ctrl-C / SIGTERM /
an exception. Bounds: at most MAX_POINTS grid values, and at most MAX_SWEEP_BYTES of shapes
(:func:`sweep_bytes`, estimated after the first point; ``rotortrain.common.limits``).
"""
from __future__ import annotations

import csv
import dataclasses
import io
import math
import sys
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

from rotortrain import backends
from rotortrain.common import RotortrainError, get_parameter, with_parameters
from rotortrain.common.limits import MAX_POINTS, MAX_SWEEP_BYTES, usable_cpus
from rotortrain.pool import process_pool  # noqa: F401  (re-exported: rotortrain.sweep.process_pool)


def parse_grid(text: str) -> np.ndarray:
    """'START:STOP:N' -> N points, ends included (e.g. '0:600:61')."""
    try:
        start, stop, n = text.split(":")
        start, stop, n = float(start), float(stop), int(n)
    except ValueError:
        raise RotortrainError(f"grid must be START:STOP:N, N points with the ends included "
                              f"(got {text!r})") from None
    if not (math.isfinite(start) and math.isfinite(stop)) or max(abs(start), abs(stop)) > 1e6:
        raise RotortrainError(f"grid {text!r}: START and STOP must be finite values within "
                              "+-1e6")
    if n < 2 or stop <= start:
        raise RotortrainError(f"grid {text!r} has no room: need STOP > START and N >= 2")
    if n > MAX_POINTS:
        raise RotortrainError(f"grid {text!r}: at most {MAX_POINTS} points (each point is a "
                              "full eigen-solve and its shapes are kept for the tracking)")
    return np.linspace(start, stop, n)


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """MAC matrix between the columns of a and b: |a_i^H b_j|^2 / (|a_i|^2 |b_j|^2); two
    columns of zeros (modes with every coordinate at rest, e.g. a shaft with inertia between
    two disks at rest, tmm.isolated) have MAC 1 (the tracking then goes by the eigenvalue)."""
    num = np.abs(a.conj().T @ b) ** 2
    na, nb = np.sum(np.abs(a) ** 2, axis=0), np.sum(np.abs(b) ** 2, axis=0)
    den = np.outer(na, nb)
    out = num / np.where(den > 0, den, 1.0)
    out[np.ix_(na == 0, nb == 0)] = 1.0
    return out


@dataclass
class SweepResult:
    """Tracked modes over a grid: arrays indexed [point, mode]."""

    model: str
    solver: str
    parameter: str                 # 'rpm' or an ELEMENT.field key
    values: np.ndarray
    eigenvalues: np.ndarray        # complex, 1/s
    shapes: np.ndarray             # complex [point, mode, coordinate]
    coordinates: list[str]
    shaft_torque: np.ndarray       # complex [point, mode, shaft]
    shafts: list[str]
    rigid: np.ndarray              # bool [mode]
    min_mac: np.ndarray            # [point, mode]: MAC with the previous point (1 at the first)
    notes: list[str] = field(default_factory=list)

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.eigenvalues.imag / (2 * math.pi)

    @property
    def damping_ratio(self) -> np.ndarray:
        mag = np.abs(self.eigenvalues)
        return np.where(mag > 0, -self.eigenvalues.real / np.where(mag > 0, mag, 1.0),
                        0.0) + 0.0            # + 0.0: no negative zero (Re s = 0)

    def labels(self) -> list[str]:
        """'mode k (f Hz)' with k and f at the first grid point."""
        return [f"mode {k + 1} ({self.frequencies_hz[0, k]:.3f} Hz)"
                for k in range(self.eigenvalues.shape[1])]

    def to_csv(self) -> str:
        """Tidy CSV: one row per (point, mode)."""
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow([self.parameter, "mode", "frequency_hz", "damping_ratio", "re_s", "im_s",
                    "mac_to_previous"])
        for i, v in enumerate(self.values):
            for k in range(self.eigenvalues.shape[1]):
                s = self.eigenvalues[i, k]
                w.writerow([repr(float(v) + 0.0), k + 1,
                            repr(float(s.imag / (2 * math.pi)) + 0.0),
                            repr(float(self.damping_ratio[i, k])), repr(float(s.real) + 0.0),
                            repr(float(s.imag) + 0.0), repr(float(self.min_mac[i, k]) + 0.0)])
        return buf.getvalue()


def _solve_point(args):
    model, parameter, value, solver, options = args
    solve = backends.get(solver).modes
    if parameter == "rpm":
        return solve(model, rpm=float(value), **options)
    rpm = options.pop("rpm", 0.0)
    return solve(with_parameters(model, {parameter: float(value)}), rpm=rpm, **options)


@dataclasses.dataclass
class _PointArrays:
    """What the tracking needs of one solved point (eigenvalues, shapes over ``coords``,
    shaft torques, rigid flags): computed in the worker, so that a pool ships a few arrays
    per point instead of a pickled ModalResult and the parent's serial share stays small."""

    coords: list
    s: np.ndarray
    x: np.ndarray
    t: np.ndarray
    rigid: np.ndarray


def _solve_chunk(chunk):
    """The tracking arrays (:class:`_PointArrays`) of a chunk (model, parameter, values,
    solver, options), in order: the task that executors and worker processes run (module
    level, so that it pickles)."""
    model, parameter, values, solver, options = chunk
    shafts = [sh.id for sh in model.shafts]
    out = []
    for v in values:
        result = _solve_point((model, parameter, v, solver, dict(options)))
        coords = list(result.coordinates)
        out.append(_PointArrays(coords, *_arrays(result, coords, shafts)))
    return out


def check_workers(workers) -> int:
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise RotortrainError(f"workers must be a whole number >= 1 (got {workers!r})")
    return int(workers)


def plan_workers(workers, tasks=None) -> int:
    """The processes ``workers=N`` starts: N clamped to :func:`usable_cpus` (more processes
    than CPUs only share them, and each holds its own copy of numpy, the model and the
    kernels) and to the ``tasks`` there are (grid chunks, points); the result is the same
    for any number of processes."""
    n = min(check_workers(workers), usable_cpus())
    return max(1, min(n, tasks)) if tasks is not None else n


def check_points(n_points, where="a sweep"):
    """RotortrainError if a grid has more than MAX_POINTS points."""
    if n_points > MAX_POINTS:
        raise RotortrainError(f"{where} of {n_points} points is above the limit of "
                              f"{MAX_POINTS} points: each point is a full eigen-solve and its "
                              "shapes are kept for the tracking")


def sweep_bytes(first, n_points, count=None):
    """(bytes, modes, width): the memory a sweep of ``n_points`` keeps for its shapes and
    torques (the per-point results until the tracking is done, then the tracked arrays),
    estimated from its first solved point ``first`` (a ModalResult or worker arrays)."""
    s = np.asarray(first.s)
    if isinstance(first, _PointArrays):
        width = np.shape(first.x)[1] + np.shape(first.t)[1]
    else:
        width = len(first.coordinates) + len(first.shafts)
    tracked = len(s) if count is None else min(int(count), len(s))
    return n_points * 16 * (len(s) + tracked) * (width + 1), len(s), width


def check_memory(first, n_points, count=None):
    """RotortrainError when :func:`sweep_bytes` exceeds MAX_SWEEP_BYTES; checked after the
    first point, before the others are held."""
    total, modes, width = sweep_bytes(first, n_points, count)
    if total > MAX_SWEEP_BYTES:
        raise RotortrainError(
            f"a sweep of {n_points} points would keep about {total / 1e9:.3g} GB of mode "
            f"shapes ({modes} modes x {width} coordinates and shafts per point, estimated from "
            f"the first point), above the limit of {MAX_SWEEP_BYTES / 1024 ** 3:.3g} GiB: use "
            "fewer points or track fewer modes (count, --count)")


def _chunks(model, parameter, values, solver, opts, size):
    """Jobs of ``size`` grid values; the model without private caches (they hold compiled
    kernels that need not travel)."""
    clean = dataclasses.replace(model)
    return [(clean, parameter, tuple(float(v) for v in values[i:i + size]), solver, dict(opts))
            for i in range(0, len(values), size)]


def _chunk_size(n_points, workers, chunksize):
    """chunksize if given, else about 4 tasks per worker (workers None: unknown, as on a
    cluster: n_points / 256), at most 1000 points per task."""
    if chunksize is not None:
        if isinstance(chunksize, bool) or not isinstance(chunksize, (int, np.integer)) \
                or chunksize < 1:
            raise RotortrainError(f"chunksize must be a whole number >= 1 (got {chunksize!r})")
        return int(chunksize)
    tasks = 4 * workers if isinstance(workers, int) and workers > 0 else 256
    return max(1, min(1000, math.ceil(n_points / tasks)))


def _run_chunks(executor, chunks, n_points, parameter, progress, count=None):
    results, done = [], 0
    for part in executor.map(_solve_chunk, chunks):
        if not results and part:
            check_memory(part[0], n_points, count)
        results.extend(part)
        done += len(part)
        if progress:
            print(f"\rsweep {parameter}: {done}/{n_points}", end="", file=sys.stderr)
    if progress:
        print(file=sys.stderr)
    return results


def sweep(model, values, parameter="rpm", solver=backends.DEFAULT, count=None, rpm=0.0,
          rotor=None,
          blades=None, executor=None, progress=False, margin=4, workers=1, chunksize=None,
          **options) -> SweepResult:
    """Solve the model at every grid value and track the modes by MAC.

    parameter: 'rpm' (rotor speed, rev/min) or an ELEMENT.field key (then ``rpm`` is fixed,
    rev/min). solver: a name of ``rotortrain.backends.SOLVERS``; options: the back-end's
    own options of ``modes`` (fem: method, elements; tmm: steps; an option it does not use
    is an error).
    count: modes tracked (default: all at the first point); up to ``margin`` more are solved
    at the other points so that a mode entering from above can take over a crossing.
    workers: solve the points in this many processes (1: in this process; see the module
    docstring); executor: any concurrent.futures.Executor instead (not both);
    chunksize: grid points per task (default: about 4 tasks per worker, at most 1000).
    The result is the same with or without workers / executor.
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or len(values) < 1:
        raise RotortrainError("a sweep needs a 1-D grid of values")
    check_points(len(values))
    backend = backends.get(solver)
    solver = backend.name
    backend.check("modes", options, blades)
    workers = check_workers(workers)
    if workers > 1 and executor is not None:
        raise RotortrainError("give workers or executor, not both")
    if parameter != "rpm":
        get_parameter(model, parameter)
    if count is not None and (isinstance(count, bool) or int(count) != count or count < 1):
        raise RotortrainError(f"count must be a whole number >= 1 (got {count!r})")
    opts = dict(options)
    if rotor is not None:
        opts["rotor"] = rotor
    if blades not in (None, "rigid"):
        opts["blades"] = blades
    if parameter != "rpm":
        opts["rpm"] = rpm
    if count is not None:
        opts["count"] = int(count) + margin
    size = _chunk_size(len(values), workers if executor is None else
                       getattr(executor, "_max_workers", None), chunksize)   # pools know it
    if executor is None and workers == 1:
        jobs = [(model, parameter, v, solver, dict(opts)) for v in values]
        results = []
        for i, job in enumerate(jobs):
            results.append(_solve_point(job))
            if i == 0:
                check_memory(results[0], len(jobs), count)
            if progress and (i % max(1, len(jobs) // 20) == 0 or i == len(jobs) - 1):
                print(f"\rsweep {parameter}: {i + 1}/{len(jobs)}", end="", file=sys.stderr)
        if progress:
            print(file=sys.stderr)
    elif executor is None:
        chunks = _chunks(model, parameter, values, solver, opts, size)
        with process_pool(plan_workers(workers, len(chunks))) as pool:
            results = _run_chunks(pool, chunks, len(values), parameter, progress, count)
    else:
        chunks = _chunks(model, parameter, values, solver, opts, size)
        results = _run_chunks(executor, chunks, len(values), parameter, progress, count)
    return track(model, parameter, values, solver, results, count)


def _arrays(result, coords, shafts):
    """(s, x, t, rigid) of a ModalResult from its arrays: shapes over ``coords`` (a
    coordinate the result lacks is 0), torques over ``shafts`` (complex)."""
    x = _columns(result.shapes, result.coordinates, coords)
    t = _columns(result.shaft_torques, result.shafts, shafts)
    return result.s, x, t, np.asarray(result.rigid_body, bool)


def _columns(a, have, want):
    """The columns ``want`` of a [m, len(have)] (complex; a missing label gives 0)."""
    a = np.asarray(a, complex)
    have, want = list(have), list(want)
    if have == want:
        return a
    where = {c: j for j, c in enumerate(have)}
    out = np.zeros((a.shape[0], len(want)), complex)
    for j, c in enumerate(want):
        if c in where:
            out[:, j] = a[:, where[c]]
    return out


def _point(result, coords, shafts):
    """(s, x, t, rigid) of a ModalResult or of a worker's _PointArrays, shapes over coords."""
    if not isinstance(result, _PointArrays):
        return _arrays(result, coords, shafts)
    return result.s, _columns(result.x, result.coords, coords), result.t, result.rigid


def track(model, parameter, values, solver, results, count=None) -> SweepResult:
    """Follow modes through a list of ModalResults (or worker arrays) by maximum-MAC
    assignment."""
    first = results[0]
    coords = list(first.coords if isinstance(first, _PointArrays) else first.coordinates)
    shafts = [s.id for s in model.shafts]
    s0, x0, t0, rigid0 = _point(first, coords, shafts)
    n = len(s0) if count is None else min(int(count), len(s0))
    S = np.zeros((len(values), n), complex)
    X = np.zeros((len(values), n, len(coords)), complex)
    T = np.zeros((len(values), n, len(shafts)), complex)
    MAC = np.ones((len(values), n))
    S[0], X[0], T[0] = s0[:n], x0[:n], t0[:n]
    notes = []
    for i in range(1, len(values)):
        s, x, t, _ = _point(results[i], coords, shafts)
        if len(s) < n:
            raise RotortrainError(f"{parameter} = {values[i]:g}: only {len(s)} modes, "
                                  f"{n} are tracked")
        m = mac(X[i - 1].T, x.T)                       # [tracked, candidate]
        scale = np.maximum(np.abs(S[i - 1])[:, None], 1e-9)
        closeness = np.abs(S[i - 1][:, None] - s[None, :]) / scale
        cost = (1.0 - m) + 1e-3 * np.minimum(closeness, 10.0)
        rows, cols = scipy.optimize.linear_sum_assignment(cost)
        order = cols[np.argsort(rows)]
        S[i], X[i], T[i] = s[order], x[order], t[order]
        MAC[i] = m[np.arange(n), order]
        weak = np.flatnonzero(MAC[i] < 0.5)
        if len(weak):
            notes.append(f"{parameter} = {values[i]:g}: weak MAC for mode(s) "
                         f"{', '.join(str(k + 1) for k in weak)} (a coarse grid near veering?)")
    return SweepResult(model=model.name, solver=solver, parameter=parameter,
                       values=np.asarray(values), eigenvalues=S, shapes=X, coordinates=coords,
                       shaft_torque=T, shafts=shafts, rigid=rigid0[:n], min_mac=MAC,
                       notes=notes)
