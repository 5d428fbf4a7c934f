# sasaki: derivation, code generation, tests and the paper's experiment.
#
# Works on a fresh clone with only python3 and gcc: `make test` and
# `make demo` create the virtual environment .venv themselves.
#
# Variables (override on the command line, e.g. `make test PYTHON=python3.12`):
#   PYTHON  interpreter used to create the venv          (python3)
#   VENV    virtual environment directory                (.venv)
#   PY      interpreter that runs everything             ($(VENV)/bin/python)
#   PYTEST_ARGS  extra arguments for every pytest run    (empty)
#   PYTEST_PAR   parallelism of the default pytest pass   (-n 2 --dist loadgroup)

SHELL := /bin/sh
PYTHON ?= python3
VENV ?= .venv
PY ?= $(VENV)/bin/python
PYTEST_ARGS ?=
PYTEST_PAR ?= -n 2 --dist loadgroup
STAMP := $(VENV)/.stamp
CHECK_RECORD := .cache/derive-check
LINT_PATHS := $(wildcard sasaki derive tests benchmarks)

export PIP_DISABLE_PIP_VERSION_CHECK := 1
export PIP_NO_INPUT := 1

.PHONY: install derive check-generated derive-timings test test-slow test-battery test-battery-so3 test-battery-se3 test-faults lint bench bench-derive demo figures clean distclean

install: $(STAMP)

# Re-run only when pyproject.toml changes (dependencies or packaging).
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install -e '.[dev,derive,ocp,sweep,docs]'
	touch $@

# Re-derives only the units whose inputs changed (cache: .cache/derive,
# keyed by the content of each unit's inputs; see derive/cache.py).
derive: $(STAMP)
	$(PY) -m sasaki.derive

# The full re-derivation, without the cache, into a temporary directory,
# diffed file by file against generated/ (what CI runs).
check-generated: $(STAMP)
	$(PY) -m sasaki.derive --check

# A cold run's CPU seconds per unit and phase (the uncached --check), a
# Markdown table on stdout (docs/benchmarks.md, `make derive`).
derive-timings: $(STAMP)
	$(PY) -m sasaki.derive --check --timings

# Full suite, the generated-code check, the examples of the runtime's docstrings
# (pytest --doctest-modules sasaki), then the numpy_only tests again with
# the pure-numpy backend and no C compiler (pytest exit 5 = nothing collected).
#
# The generated-code check (the same as `make check-generated`: a full
# re-derivation diffed against generated/) runs alongside pytest at a lower
# priority, so it uses the CPU time the pytest workers leave idle; make test
# fails if either fails, and prints the check's log after pytest's.
#
# The check saves the units it derives into $(CHECK_RECORD) (emptied first), which
# `make test-slow`'s warm-cache test reuses instead of a second cold derivation.
#
# The default pass runs on two pytest-xdist workers; the tests that share the
# sympy derivation caches stay in one of them (xdist_group "derive", see
# tests/conftest.py).  Meanwhile a background job compiles the generated C
# libraries the default tests use into the build cache (~/.cache/sasaki,
# keyed by source hash; the tests build the same libraries through the same
# call, and the cache's lock makes each build happen once), largest first, so
# the compiles overlap the single-threaded sympy work.  Its exit status is
# ignored: a build failure is reported by the tests.  (sasaki_t2so3's C, ~90 s
# of gcc, is only used by `make test-slow`.)
PREBUILD := $(PY) -c 'from sasaki.dynamics import load_system as L; \
  [L(n, "c") for n in ("min_command", "tracking_min_command_plant", "tracking_quintic_tension", \
  "tracking_quintic_tension_plant", "tracking_cubic", "tracking_cubic_plant", "quintic_tension", \
  "quintic", "sasaki_tso3", "cubic_tension", "cubic")]'

test: $(STAMP)
	@rm -f .check-generated.log .check-generated.rc
	( nice -n 10 $(PY) -m sasaki.derive --check --record $(CHECK_RECORD) >.check-generated.log 2>&1; \
	  echo $$? >.check-generated.rc ) & cg=$$!; \
	pid=; if [ "$${SASAKI_BACKEND:-auto}" != numpy ] && command -v "$${CC:-cc}" >/dev/null 2>&1; then \
	  $(PREBUILD) >/dev/null 2>&1 & pid=$$!; fi; \
	$(PY) -m pytest -q $(PYTEST_PAR) $(PYTEST_ARGS); rc=$$?; \
	if [ -n "$$pid" ]; then wait $$pid; fi; \
	echo "== check-generated (ran alongside pytest)"; wait $$cg; cat .check-generated.log; \
	cgrc=$$(cat .check-generated.rc); rm -f .check-generated.log .check-generated.rc; \
	test $$rc -eq 0 && test "$$cgrc" = 0
	$(PY) -m pytest -q -p no:xdist --doctest-modules sasaki $(PYTEST_ARGS)
	SASAKI_BACKEND=numpy CC=/nonexistent $(PY) -m pytest -q -m 'numpy_only and not slow' $(PYTEST_ARGS) \
	  || test $$? -eq 5

# The checks marked slow (full re-derivations, exhaustive backend agreement, the wheel
# in a fresh venv, fuzzing at 1,500 examples), on the default pass's two xdist workers.
test-slow: $(STAMP)
	$(PY) -m pytest -q -m 'slow and not battery and not battery_se3' $(PYTEST_PAR) $(PYTEST_ARGS) || test $$? -eq 5

# The robustness batteries: SO(3)'s and SE(3)'s.
test-battery: test-battery-so3 test-battery-se3

# The full BVP robustness battery (tests/battery.py): 3 seeds x 800 solves on SO(3),
# each under the 20 s time limit, ~3-4 min per seed on 2 cores (one solver per core);
# a 24-solve subset runs in the default suite.  CI runs this one.
test-battery-so3: $(STAMP)
	$(PY) -m pytest -q -m battery $(PYTEST_ARGS) || test $$? -eq 5

# The SE(3) battery: 2 seeds x 800 solves with coupled metrics
# (tests/test_battery_se3.py, floor 99.5 %, every failure a clean error inside its
# time limit in CPU seconds).  Not in CI: its 1600 solves take about 45 minutes on 2
# cores, past CI's budget (at the floor, 1592/1600: docs/benchmarks.md); a 4-solve subset runs in make
# test-slow.
test-battery-se3: $(STAMP)
	$(PY) -m pytest -q -m battery_se3 $(PYTEST_ARGS) || test $$? -eq 5

# The sweep store's fault tests (tests/test_faults_store.py): the real CLI on a process
# pool against concurrent writers, damaged and stray parts; each then rerun once.
test-faults: $(STAMP)
	$(PY) -m pytest -q -m faults $(PYTEST_ARGS) || test $$? -eq 5

# Rewrite the code generator's golden files (tests/golden/, checked by
# tests/test_golden.py) after an intended codegen change; review their diff.
.PHONY: update-golden
update-golden: $(STAMP)
	$(PY) -m pytest -q tests/test_golden.py --update-golden $(PYTEST_ARGS)

lint: $(STAMP)
	$(PY) -m ruff check $(LINT_PATHS)
	$(PY) -m mypy sasaki

bench: $(STAMP)
	$(PY) benchmarks/run.py

# Wall and CPU time of make derive (cold, one functional edited, nothing
# changed) and of make check-generated; also part of make bench.
bench-derive: $(STAMP)
	$(PY) benchmarks/bench_derive.py

demo: $(STAMP)
	$(PY) -m sasaki.cli paper --out results/paper

# Refresh the README's copies of the figures from a demo run (and the spline's).
figures: demo
	cp results/paper/tracking_errors.png results/paper/weighted_L2.png docs/figures/
	$(PY) -m sasaki.cli plan --waypoints scenarios/waypoints.toml --nominal cubic --out results/spline
	cp results/spline/spline_cubic.png docs/figures/

# Build artefacts and caches (the derivation cache too); keeps .venv and results/.
clean:
	rm -rf build dist .pytest_cache .ruff_cache sasaki.egg-info .cache/derive
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -exec rm -rf {} +

# Also the virtual environment and the experiment outputs.
distclean: clean
	rm -rf $(VENV) results

# The documentation site (Sphinx, docs/) into docs/_build/html, warnings as
# errors; the gallery (examples/) is executed.  When the pages are written, every
# internal link and every public name's API entry is checked (docs/_ext/sasaki_checks.py).  Installs the docs extra once
# (its own stamp, so `make test`'s install is unchanged).
DOCS_STAMP := $(VENV)/.stamp-docs
$(DOCS_STAMP): $(STAMP)
	$(PY) -m pip install -e '.[docs]'
	touch $@

.PHONY: docs
docs: $(DOCS_STAMP)
	MPLBACKEND=Agg $(PY) -m sphinx -b html -W --keep-going docs docs/_build/html
