"""Record the golden CLI JSON that `tests/test_golden.py` holds every later change to.

Run from the checkout:  `.venv/bin/python tests/golden/record.py`  (rewrites every
`tests/golden/*.json`; `--out DIR` writes elsewhere, `--only GROUP[,GROUP]` re-records some).
Re-record ONLY when a change of numbers is intended, and say so (and why) in the commit.

Every case is one `rotortrain` command line run in-process through the public CLI,
`rotortrain.cli.main([..., "--json"])`; the golden holds the exact JSON object the CLI prints
(its keys and Python's full float repr: json round-trips every float exactly, nothing is
rounded). A command the CLI refuses (error exit with a message) is recorded as the refusal:
its exit code and its stderr message, so that a change in what is refused is caught too.

Adding a bundled model: `.venv/bin/python tests/golden/record.py --model NAME` records that
model's cases only, into files of its own (`modes_NAME.json`, and `sensitivity_NAME.json` /
`campbell_NAME.json` for a model not in FIRST_RECORDING, the models whose sensitivity and
Campbell cases the shared `sensitivity.json` / `campbell.json` hold), so no recorded file is
rewritten (check with `git diff --stat tests/golden`).

Cases (one JSON file per group, `modes_<model>.json`, `sensitivity.json`, `campbell.json`):
  modes:        every bundled model (`rotortrain models`) x solver fem / tmm x rotor
                representation collective / mbc / blades (models without rotors: the default
                only) x rpm 0, 458, 565 x blades rigid / flexible (flexible only for models
                whose rotors have blade segments), and FEM `--method rcs` for every
                rigid-blade (lumped) case (models with shafts with inertia: MESHED_RCS). Flexible TMM at its default steps and default mode
                range; flexible FEM at its default 96 elements with `--count 30` (without it the
                JSON holds every mode of the mesh, up to 1161 modes and 2.4 MB per case).
  sensitivity:  every bundled model x fem / tmm x rpm 0, 565, rigid blades, default
                representation (models with shafts with inertia: FEM also MESHED_FEM_SENS); flexible blades on the cheap `table7_blade_hinged` (both
                solvers, both rpm).
  campbell:     every model with rotors x fem / tmm, rigid blades, `--rpm 0:600:13` (the
                critical speeds and the tracked curves); `leadlag_validation` with flexible
                blades `--rpm 0:600:7 --count 6`: TMM tracked, TMM `--fast`, FEM `--fast`.

Limits (measured at load ~5 on the 2-core machine; no case of the matrix is dropped):
  - flexible FEM on the multi-blade models (dof = 2 x 96 per blade + drive train at the
    default mesh) runs at a coarser mesh for some rpm (COARSE_FEM below):
    leadlag_validation 'blades' (579 dof, ~8 s a case) at 24 elements for 0 and 458 rpm, the
    default mesh at 565; xv15_config1/2_table7 'collective' at 12 elements for 0 and 458 rpm,
    the default mesh at 565 (~5 s); xv15_config1/2_table7 'blades' (1161 dof) at 12 elements
    for every rpm: at the default mesh they cost 30-45 s each, almost all of it in
    `fem/eigen.py:_residual` (a Python loop of dense products over every mode of the mesh,
    whatever --count asks). All other flexible FEM cases are at the default mesh.
  - the flexible Campbell sweep: FEM only `--fast` (the shape-tracked FEM flexible sweep of
    7 points costs ~150 s, the same `_residual` cost per point); TMM both ways.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import pathlib
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
RPMS = ("0", "458", "565")
SENS_RPMS = ("0", "565")
CAMPBELL_GRID = "0:600:13"
FLEXIBLE_SENS_MODEL = "table7_blade_hinged"
FLEXIBLE_CAMPBELL = ("leadlag_validation", "0:600:7", "6")
FLEXIBLE_FEM_COUNT = "30"
# the models of the first recording (369 cases): their sensitivity and Campbell cases share
# sensitivity.json / campbell.json; a model bundled later gets sensitivity_<name>.json and
# campbell_<name>.json, so that recording it rewrites no existing file
FIRST_RECORDING = ("leadlag_validation", "table7_blade_hinged", "table7_blade_hingeless",
                   "wang_xia_2022", "xv15_config1", "xv15_config1_drivetrain",
                   "xv15_config1_table7", "xv15_config2", "xv15_config2_drivetrain",
                   "xv15_config2_table7")
# fem.sensitivity of a model with shafts with inertia refuses without count or fmax (recorded
# as the refusal); its numbers are held on a coarse shaft mesh: at the default 800 elements
# per shaft the dense sensitivity of xv15_config1_interconnect costs ~4 CPU minutes a case
MESHED_FEM_SENS = ("--count", "12", "--shaft-elements", "20")
# FEM `--method rcs` of a model with shafts with inertia: on 100 elements per shaft (0.8 s a
# case; at the default 800, ~25 CPU s a case, the dense RCS transform of 1607 coordinates)
MESHED_RCS = ("--shaft-elements", "100")
# (model, representation) -> (coarse FEM elements per blade, rpm kept at the default mesh)
COARSE_FEM = {("leadlag_validation", "blades"): ("24", ("565",)),
              ("xv15_config1_table7", "collective"): ("12", ("565",)),
              ("xv15_config2_table7", "collective"): ("12", ("565",)),
              ("xv15_config1_table7", "blades"): ("12", ()),
              ("xv15_config2_table7", "blades"): ("12", ())}


def _models():
    from rotortrain.models import bundled_names, load_bundled

    return [(name, load_bundled(name)) for name in bundled_names()]


def model_groups(name: str) -> list[str]:
    """The groups that hold bundled model ``name``'s cases (``--model NAME``)."""
    if name in FIRST_RECORDING:
        return [f"modes_{name}", "sensitivity", "campbell"]
    return [f"modes_{name}", f"sensitivity_{name}", f"campbell_{name}"]


def cases() -> dict[str, list[list[str]]]:
    """Group name -> the CLI argument lists of its cases (without `--json`); groups without
    cases (a later model without rotors has no Campbell cases) are left out."""
    groups: dict[str, list[list[str]]] = {}
    shared_sens: list[list[str]] = []
    shared_camp: list[list[str]] = []
    for name, model in _models():
        if name in FIRST_RECORDING:
            sens, camp = shared_sens, shared_camp
        else:
            sens = groups.setdefault(f"sensitivity_{name}", [])
            camp = groups.setdefault(f"campbell_{name}", [])
        reps = [["--rotor", r] for r in ("collective", "mbc", "blades")] if model.rotors else [[]]
        flexible = bool(model.rotors) and all(r.segments for r in model.rotors)
        blades = ["rigid", "flexible"] if flexible else ["rigid"]
        group = []
        for solver in ("fem", "tmm"):
            for rep in reps:
                for blade in blades:
                    for rpm in RPMS:
                        argv = ["modes", name, "--solver", solver, "--rpm", rpm, *rep]
                        if blade == "flexible":
                            argv += ["--blades", "flexible"]
                            if solver == "fem":
                                argv += ["--count", FLEXIBLE_FEM_COUNT]
                                coarse = COARSE_FEM.get((name, rep[-1]))
                                if coarse is not None and rpm not in coarse[1]:
                                    argv += ["--elements", coarse[0]]
                        group.append(argv)
                        if solver == "fem" and blade == "rigid":
                            meshed = any(s.inertia > 0 for s in model.shafts)
                            group.append(argv + ["--method", "rcs",
                                                 *(MESHED_RCS if meshed else ())])
        groups[f"modes_{name}"] = group
        for solver in ("fem", "tmm"):
            for rpm in SENS_RPMS:
                sens.append(["sensitivity", name, "--solver", solver, "--rpm", rpm])
                if solver == "fem" and any(s.inertia > 0 for s in model.shafts):
                    sens.append(["sensitivity", name, "--solver", solver, "--rpm", rpm,
                                 *MESHED_FEM_SENS])
                if name == FLEXIBLE_SENS_MODEL:
                    sens.append(["sensitivity", name, "--solver", solver, "--rpm", rpm,
                                 "--blades", "flexible"])
        if model.rotors:
            for solver in ("fem", "tmm"):
                camp.append(["campbell", name, "--solver", solver, "--rpm", CAMPBELL_GRID])
    fname, fgrid, fcount = FLEXIBLE_CAMPBELL
    for solver, fast in (("fem", ["--fast"]), ("tmm", []), ("tmm", ["--fast"])):
        shared_camp.append(["campbell", fname, "--solver", solver, "--rpm", fgrid, "--count",
                            fcount, "--blades", "flexible", *fast])
    groups["sensitivity"] = shared_sens
    groups["campbell"] = shared_camp
    return {g: argvs for g, argvs in groups.items() if argvs}


def run(argv: list[str]) -> dict:
    """Run one CLI command in-process: {"argv", "exit", "json"} on success, {"argv", "exit",
    "error"} (the stderr message) on a refusal."""
    from rotortrain import cli

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main([*argv, "--json"])
        except SystemExit as exc:                     # argparse refusals
            code = exc.code
    if code == 0:
        return {"argv": argv, "exit": 0, "json": json.loads(out.getvalue())}
    return {"argv": argv, "exit": code, "error": err.getvalue().strip()}


def host() -> dict:
    """What the goldens' last digits depend on besides the code: the CPU Numba compiles for
    and the OpenBLAS kernel (DYNAMIC_ARCH picks it per CPU), and the library versions. On
    another kernel path (measured with OPENBLAS_CORETYPE=Prescott: 135 of 369 cases differ)
    FEM values move by up to ~3e-10 relative and some shapes of (near-)degenerate pairs flip
    sign or take another basis of the pair, so
    the goldens are a same-host contract: re-record on the host that checks the refactor."""
    import ctypes

    import llvmlite.binding
    import numba
    import numpy
    import scipy
    import scipy.linalg  # noqa: F401  (loads scipy's OpenBLAS)

    cores, threads = set(), set()
    try:
        maps = open("/proc/self/maps").read().splitlines()
    except OSError:
        maps = []
    for path in sorted({ln.split()[-1] for ln in maps if "openblas" in ln}):
        lib = ctypes.CDLL(path)
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename",
                     "openblas_get_corename64_", "openblas_get_corename"):
            f = getattr(lib, name, None)
            if f is not None:
                f.restype = ctypes.c_char_p
                cores.add(f().decode())
                break
        for name in ("scipy_openblas_get_num_threads64_", "scipy_openblas_get_num_threads",
                     "openblas_get_num_threads64_", "openblas_get_num_threads"):
            f = getattr(lib, name, None)
            if f is not None:
                threads.add(int(f()))
                break
    # the BLAS thread count changes the blocking of the FEM's dense solves: measured with
    # OPENBLAS_NUM_THREADS=1 against goldens of 2 threads, 42 cases differ at 1e-10..1e-12
    return {"cpu": llvmlite.binding.get_host_cpu_name(), "openblas": sorted(cores),
            "openblas_threads": sorted(threads),
            "numpy": numpy.__version__, "scipy": scipy.__version__,
            "numba": numba.__version__}


def _commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(HERE), "describe", "--always", "--dirty"],
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(HERE), help="directory (default: tests/golden)")
    p.add_argument("--only", help="comma-separated group names")
    p.add_argument("--model", help="one bundled model's groups only (see model_groups)")
    args = p.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    groups = cases()
    only = None if args.only is None else set(args.only.split(","))
    if args.model is not None:
        from rotortrain.models import bundled_names

        if args.model not in bundled_names():
            p.error(f"--model: no bundled model named {args.model!r}")
        if args.model in FIRST_RECORDING:
            p.error(f"--model {args.model}: its cases share sensitivity.json / campbell.json "
                    "with other models; re-record with --only")
        only = (only or set()) | set(model_groups(args.model))
    commit = _commit()
    fingerprint = host()
    t_all = time.perf_counter()
    for group, argvs in groups.items():
        if only is not None and group not in only:
            continue
        t0 = time.perf_counter()
        records = [run(a) for a in argvs]
        doc = {"recorded_from": commit, "host": fingerprint, "cases": records}
        path = out / f"{group}.json"
        path.write_text(json.dumps(doc, separators=(",", ":"), allow_nan=False) + "\n")
        refused = sum(r["exit"] != 0 for r in records)
        print(f"{group:32s} {len(records):4d} cases ({refused} refused) "
              f"{path.stat().st_size / 1024:8.1f} kB {time.perf_counter() - t0:7.1f} s",
              flush=True)
    print(f"total {time.perf_counter() - t_all:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
