# Set-up promises: `make reproduce` and `make test` work on a fresh clone.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.rotortrain-installed

.PHONY: test reproduce env clean

env: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# two pytest-xdist workers (the test extra), capped at the cores there are (at most 2:
# the suite's kernels are serial and the machine is shared); PYTEST_JOBS=0 runs serially
PYTEST_JOBS ?= $(shell n=$$(nproc 2>/dev/null || echo 1); [ $$n -gt 2 ] && n=2; echo $$n)

# --dist loadgroup: a module marked xdist_group (its tests share an expensive module-level
# computation: tests/test_damped_property.py, test_segment_sensitivity.py, ...) runs on one
# worker, so it is not computed once per worker; every other test is spread as with `load`
# PYTHONDONTWRITEBYTECODE emptied for the run: set (as in some shells and sandboxes), every
# worker re-parsed and assertion-rewrote every test module (pytest --collect-only 3.7 s ->
# 1.8 s CPU a process with the cache); the caches go to the ignored __pycache__/ folders
test: $(STAMP)
	PYTHONDONTWRITEBYTECODE= $(BIN)/pytest -q -n $(PYTEST_JOBS) --dist loadgroup

reproduce: $(STAMP)
	$(BIN)/rotortrain reproduce --out out/report

clean:
	rm -rf $(VENV) build *.egg-info

# the one benchmark table (benchmarks/run_all.py; the bench extra: openTorsion, threadpoolctl)
.PHONY: bench
BENCH_STAMP := $(VENV)/.rotortrain-bench-installed

$(BENCH_STAMP): pyproject.toml $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test,bench]'
	touch $(BENCH_STAMP)

bench: $(BENCH_STAMP)
	$(BIN)/rotortrain bench
