# abhv_auto -- the two commands that matter: `make run-cases` and `make test`.
PY ?= python3
OUT ?= out
export MPLBACKEND = Agg
# Always this checkout's package, whatever else is installed.
export PYTHONPATH := $(CURDIR)/src$(if $(PYTHONPATH),:$(PYTHONPATH))
# The interpreter: tools/py runs .venv/bin/python once tools/setup.sh has made .venv (where
# pip may not install into $(PY): PEP 668, no write access), else $(PY).  It decides at each
# call: on a fresh clone `make test` makes .venv in its own setup step, after make read this.
export PY
PYTHON = tools/py

.PHONY: setup run-cases test asan compare bench fuzz sweep-demo clean

setup:
	@bash tools/setup.sh

# Cases 1-4 of the paper: AUTO files, diagrams, figures and the summary table in $(OUT)/.
run-cases: setup
	$(PYTHON) -m abhv_auto cases --out $(OUT)

test: setup
	$(PYTHON) -m pytest -q

# The fuzz suite of `make test` at 12x its budget (> 3000 generated inputs over the API, the
# CLI, scripts, sweeps, Fortran, reruns, header widths and symbol clashes), tally printed;
# it fails on any bug outside the PENDING/KNOWN lists of tests/fuzzing.py (both empty now).
fuzz: setup
	ABHV_FUZZ_SCALE=12 $(PYTHON) -m pytest -q -s -p no:cacheprovider tests/test_fuzz.py

# The kernel under AddressSanitizer/UBSan: C harnesses, then the kernel-facing
# Python tests with the sanitised library preloaded into the interpreter.
asan: setup
	PY="$$($(PYTHON) -c 'import sys; print(sys.executable)')" bash tools/asan.sh

# Labelled points of every shipped constants file and example: ours vs the stock AUTO-07p.
compare: setup
	$(PYTHON) -m abhv_auto compare

# Ours against the stock AUTO-07p, solver alone and end to end; not a test.
bench: setup
	$(PYTHON) -m abhv_auto bench --out $(OUT)/bench.json
	$(PYTHON) -m abhv_auto.study.sweep.bench --out $(OUT)/bench.json

# A small study on Dask (local cluster, 2 workers): fold/Hopf under coefficient
# uncertainty and the EBA schedules for a family of climb angles, into $(OUT)/sweep/.
sweep-demo: setup
	$(PYTHON) -m abhv_auto sweep examples/studies/demo_aero.toml --workers 2 --out $(OUT)/sweep
	$(PYTHON) -m abhv_auto sweep examples/studies/demo_eba.toml --workers 2 --out $(OUT)/sweep/eba

clean:
	rm -rf $(OUT) build .pytest_cache
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
