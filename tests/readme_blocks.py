"""The README's shell blocks as the tests run them: bash parses each block as written, its
`rotortrain` commands run in the test process (tests/test_readme_and_packaging.py, and
tests/test_shapes.py for the output of the shape block).

bash runs the block (sourcing the venv, heredocs, continuation lines, comments,
redirections) with `rotortrain` defined as a shell function that records its arguments and
where its stdout goes; then each command runs through ``rotortrain.cli.main`` here, in
order, in the checkout, its stdout written where the block redirects it. A process per
command cost ~1 s of CPU each in start-up, imports and kernel loading (~35 commands).
tests/test_readme_and_packaging.py::test_readme_shell_block_in_real_processes runs one
block with the venv's real `rotortrain` script, so the entry point itself stays covered.
A block's run is cached per process (:func:`run_block`): the shape block's is shared by
the two modules that check it, both in the xdist group :data:`SHAPE_GROUP`.
"""
from __future__ import annotations

import contextlib
import io
import os
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHAPE_BLOCK = "--refer-to H1 --plot out/shapes.png"     # a line of the README's shape block
SHAPE_GROUP = "readme_shape_block"

_SHIM = r"""rotortrain() {
  printf '%s\037' "$(readlink /proc/$$/fd/1)" "$@" >> "$RT_README_LOG"
  printf '\036' >> "$RT_README_LOG"
}
"""


def bash_commands(block):
    """[(stdout target, argv)] of every `rotortrain` command of the block, as bash parsed
    them; the block's other commands (mkdir, cat > file <<...) have run for real."""
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "rotortrain_calls"
        log.write_text("")
        env = dict(os.environ, RT_README_LOG=str(log))
        proc = subprocess.run(["bash", "-e", "-c", _SHIM + block], cwd=ROOT,
                              capture_output=True, text=True, timeout=120, env=env)
        assert proc.returncode == 0, proc.stderr
        records = log.read_text().split("\036")[:-1]
    calls = []
    for record in records:
        target, *argv = record.split("\037")[:-1]
        calls.append((target, argv))
    return calls


def run_in_process(argv):
    """(exit code, stdout, stderr) of `rotortrain ARGV` run through rotortrain.cli.main; the
    environment and BLAS thread counts it changes (`bench` sets them) are restored."""
    from conftest import _openblas_libraries
    from rotortrain import cli

    libs = _openblas_libraries()
    threads = [get() for get, _ in libs]
    environ = dict(os.environ)
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = cli.main(argv)
            except SystemExit as exc:                 # argparse: --help, refusals
                code = exc.code
    finally:
        os.environ.clear()
        os.environ.update(environ)
        for (_, put), n in zip(libs, threads):
            put(int(n))
    return code, out.getvalue(), err.getvalue()


_RUNS: dict = {}


def run_block(block):
    """[(argv, exit code, stdout, stderr)] of the block's `rotortrain` commands, run once
    per process (cached by the block's text) in the checkout."""
    if block not in _RUNS:
        here = os.getcwd()
        os.chdir(ROOT)
        try:
            runs = []
            for target, argv in bash_commands(block):
                code, out, err = run_in_process(argv)
                runs.append((argv, code, out, err))
                if os.path.isfile(target):   # `> file`: bash opened (or truncated) it already
                    with open(target, "a") as fh:
                        fh.write(out)
        finally:
            os.chdir(here)
        _RUNS[block] = runs
    return _RUNS[block]
