"""The process pool of ``sweep(..., workers=N)`` / ``campbell(..., workers=N)`` (issue 13,
items 9 and 11): spawned processes with one BLAS / Numba thread each, at most one per
usable CPU, that never outlive the process that started them.

- *One thread each*: WORKER_ENV is in the environment while the processes are spawned
  (they inherit it before their first import of numpy), then the parent's environment is
  put back.
- *The parent dies* (SIGKILL, a crash, a time-out's kill): every worker watches its parent
  from a daemon thread (os.getppid() no longer the parent's pid: ``os._exit``, checked
  every ``WATCH_INTERVAL`` s) and, on Linux, asks the kernel for SIGKILL when its parent
  goes (``prctl(PR_SET_PDEATHSIG)`` via ctypes; this also stops a worker busy in a
  compiled kernel that holds the GIL, which the thread cannot). Only set when the pool is
  made on the main thread: the kernel signals on the death of the spawning *thread*.
- *Ctrl-C (SIGINT) and SIGTERM*: the workers ignore SIGINT (a terminal sends it to the
  whole process group; the parent alone decides; it is ignored from their exec on, as they
  are spawned with SIGINT ignored), and leaving the pool's ``with`` block by
  an exception (KeyboardInterrupt, the CLI's SIGTERM handler, any error) terminates the
  workers at once instead of waiting for their running tasks (``_Pool.__exit__``).

An executor given by the caller (``executor=``, e.g. dask's ``Client.get_executor()``) is
the caller's: its processes live as long as it does (dask's nanny watches its own workers).
"""
from __future__ import annotations

import concurrent.futures
import contextlib
import os
import signal
import sys
import threading

WORKER_ENV = {name: "1" for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                     "MKL_NUM_THREADS", "VECLIB_MAXIMUM_THREADS",
                                     "BLIS_NUM_THREADS", "NUMBA_NUM_THREADS")}
WATCH_INTERVAL = 0.25        # s between a worker's checks that its parent is alive
_PR_SET_PDEATHSIG = 1        # linux/prctl.h


@contextlib.contextmanager
def _worker_environment():
    """WORKER_ENV in os.environ while worker processes are spawned (they inherit it before
    their first import), then the parent's environment back."""
    saved = {k: os.environ.get(k) for k in WORKER_ENV}
    os.environ.update(WORKER_ENV)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored in this process for the block (main thread only: elsewhere Python
    cannot set handlers and the block runs as is)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _worker_start(parent, deathsig):
    """Initializer of every worker: ignore SIGINT, and exit when ``parent`` (pid) is gone
    (kernel signal where available and ``deathsig``; a watch thread everywhere)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if deathsig and sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL),
                                                    0, 0, 0)
        except (OSError, AttributeError):          # no libc prctl: the thread still watches
            pass
    if os.getppid() != parent:                     # gone before the signal was asked for
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True,
                     name="rotortrain-parent-watch").start()


def _watch_parent(parent):
    event = threading.Event()
    while not event.wait(WATCH_INTERVAL):
        if os.getppid() != parent:
            os._exit(1)


class _Pool(concurrent.futures.ProcessPoolExecutor):
    """ProcessPoolExecutor whose ``with`` block, left by an exception, terminates the
    workers (SIGTERM, then SIGKILL after ``grace`` s) rather than waiting for their tasks."""

    grace = 2.0

    def _spawn_process(self):
        # SIGINT ignored across the fork + exec: the new interpreter then installs no
        # KeyboardInterrupt handler, so a Ctrl-C while it is still importing prints nothing
        with _sigint_ignored():
            super()._spawn_process()

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            return super().__exit__(exc_type, exc, tb)
        self.terminate()
        return False

    def terminate(self):
        """Stop every worker now; pending tasks are cancelled."""
        procs = list((getattr(self, "_processes", None) or {}).values())
        # taken before shutdown(), which sets the executor's thread attribute to None
        manager = getattr(self, "_executor_manager_thread", None)
        self.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            with contextlib.suppress(Exception):
                p.terminate()
        for p in procs:
            with contextlib.suppress(Exception):
                p.join(self.grace)
                if p.is_alive():
                    p.kill()
                    p.join(self.grace)
        # the executor's manager thread marks the running tasks' futures broken once it sees
        # the workers gone: wait for it, so that every future is done when this returns
        if manager is not None:
            with contextlib.suppress(Exception):
                manager.join(self.grace)


def process_pool(workers: int):
    """A process pool (concurrent.futures API) of ``workers`` spawned processes, clamped to
    the usable CPUs (``rotortrain.sweep.plan_workers``), one BLAS / Numba thread each
    (WORKER_ENV), which exit when this process dies and ignore SIGINT (module docstring).
    The processes start here, so the pool can be reused warm."""
    import multiprocessing

    from rotortrain.sweep import plan_workers

    workers = plan_workers(workers)
    deathsig = threading.current_thread() is threading.main_thread()
    pool = _Pool(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                 initializer=_worker_start, initargs=(os.getpid(), deathsig))
    try:
        with _worker_environment():       # spawn every process now, inside the environment
            for f in [pool.submit(os.getpid) for _ in range(workers)]:
                f.result()
            # a submit spawns a process only while no task has finished; should one have
            # finished within the loop above (the first process up in microseconds), the
            # rest are spawned here rather than later, outside the environment
            processes = getattr(pool, "_processes", None)
            spawn = getattr(pool, "_spawn_process", None)
            if processes is not None and spawn is not None:
                for _ in range(workers - len(processes)):
                    spawn()
    except BaseException:
        pool.terminate()
        raise
    return pool
