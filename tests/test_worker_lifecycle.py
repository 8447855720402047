"""Worker processes never outlive their parent (issue 13, item 11; README "Limits and bad
input"): a real ``rotortrain campbell --workers 2`` killed mid-sweep (SIGKILL, SIGTERM,
Ctrl-C to its process group) leaves no worker alive within a few seconds, and SIGTERM /
SIGINT end it with one line on stderr and exit 143 / 130. Also the API's pool: the
parent-watch thread alone (a pool made off the main thread gets no PR_SET_PDEATHSIG) and an
exception inside ``with process_pool(...)`` stopping busy workers at once.

Linux only (/proc). Cost: ~3-4 s per case warm (two spawned workers importing numpy and
rotortrain; the sweep is cut short), ~20 s in all."""
import os
import signal
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="needs /proc")

RUN = [sys.executable, "-m", "rotortrain.cli", "campbell", "xv15_config1", "--rotor", "mbc",
       "--rpm", "0:600:3000", "--workers", "2"]       # ~1 min of work: cut short below
GONE_WITHIN = 5.0          # s for every worker to exit once the parent is gone


def _children(pid):
    """Live (not zombie) processes whose parent is ``pid``."""
    out = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            out.append(int(d))
    return out


def _is_worker(pid):
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return b"spawn_main" in f.read()
    except OSError:
        return False


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _wait_for_workers(proc, n=2, timeout=60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        kids = [k for k in _children(proc.pid) if _is_worker(k)]
        if len(kids) >= n:
            return kids
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.05)
    raise AssertionError("the workers did not start")


def _survivors(pids, within=GONE_WITHIN):
    end = time.monotonic() + within
    while time.monotonic() < end:
        alive = [p for p in pids if _alive(p)]
        if not alive:
            return []
        time.sleep(0.05)
    for p in alive:                                   # do not leave them to the machine
        os.kill(p, signal.SIGKILL)
    return alive


def _start(**kw):
    proc = subprocess.Popen(RUN, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env=dict(os.environ, PYTHONWARNINGS="ignore"), **kw)
    workers = _wait_for_workers(proc)
    time.sleep(0.5)                                   # busy in the sweep
    return proc, workers


def test_sigkill_of_the_cli_leaves_no_worker():
    proc, workers = _start()
    proc.kill()
    proc.wait(10)
    assert _survivors(workers) == []


@pytest.mark.parametrize("sig,code,line", [
    (signal.SIGTERM, 143, "rotortrain: terminated (SIGTERM); stopped\n"),
    (signal.SIGINT, 130, "rotortrain: interrupted (SIGINT); stopped\n"),
])
def test_sigterm_and_ctrl_c_stop_the_pool_with_one_line(sig, code, line):
    """SIGINT goes to the whole process group, as a terminal's Ctrl-C does: the workers
    ignore it, the CLI stops them and prints one line (no traceback from any process)."""
    proc, workers = _start(start_new_session=True)
    if sig == signal.SIGINT:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    # 130 or death by SIGINT (-2, which a shell reports as 130 too): CPython exits by the
    # signal when a KeyboardInterrupt ever went unhandled in a nested run of code, even one
    # caught later; the one line is printed either way
    assert proc.wait(10) in ((code, -sig) if sig == signal.SIGINT else (code,))
    assert proc.stderr.read().decode() == line
    assert _survivors(workers) == []


PARENT = """
import os, sys, threading, time
from rotortrain.sweep import process_pool
box = {}
t = threading.Thread(target=lambda: box.setdefault("pool", process_pool(2)))
t.start(); t.join()                       # made off the main thread: no PR_SET_PDEATHSIG
pool = box["pool"]
print(" ".join(str(p) for p in pool._processes), flush=True)
for _ in range(2):
    pool.submit(time.sleep, 60)
time.sleep(60)
"""


def test_the_watch_thread_alone_stops_orphaned_workers():
    proc = subprocess.Popen([sys.executable, "-c", PARENT], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL)
    workers = [int(p) for p in proc.stdout.readline().split()]
    assert len(workers) == 2 and all(_alive(p) for p in workers)
    time.sleep(0.3)
    proc.kill()
    proc.wait(10)
    assert _survivors(workers) == []


def test_an_exception_in_the_pool_block_stops_busy_workers_at_once():
    from rotortrain.sweep import process_pool

    start = time.monotonic()
    with pytest.raises(ZeroDivisionError):
        with process_pool(2) as pool:
            workers = list(pool._processes)
            futures = [pool.submit(time.sleep, 60) for _ in range(2)]
            time.sleep(0.2)
            1 / 0
    assert time.monotonic() - start < 15.0            # not the 60 s of the running tasks
    assert _survivors(workers) == []
    assert all(f.cancelled() or f.done() for f in futures)
