# Two commands do all the set-up on a fresh Debian 12 machine:
#   make demo        the paper's nominal crawler with the FEM and the box solver: table, VTK, GIF, figure in out/nominal
#   make test        the test suite, on both cores (pytest-xdist)
#   make test-fast   the tests that take under about 2 s each (day-to-day work)
#   make docs        the manual (Sphinx, warnings are errors), tutorials executed: docs/_build/html
#   make reproduce   every table and figure of docs/reproduction.md (about an hour on 2 cores)
VENV ?= .venv
VENV_DOLFINX_NEW ?= .venv-dolfinx-new
PY := $(VENV)/bin/python

.PHONY: setup warm demo test test-fast test-fem-current fuzz bench docs reproduce clean
WORKERS ?= 2

setup:
	@bash scripts/bootstrap.sh

# Compile the numba kernels and the FEM forms of every demo scene, so that the first run of any
# of them is fast (caches: ~/.cache/fem_rod/numba and ~/.cache/fenics).
warm: setup
	$(VENV)/bin/fem-rod warm demos/scenes/*.toml

demo: warm
	$(VENV)/bin/fem-rod demo demos/scenes/nominal.toml --out out/nominal

# All tests on Debian's DOLFINx 0.5.2, then the FEM tests marked compat again on current DOLFINx (when
# bootstrap could make that venv): every call of fem/compat.py and every solver path, not every physics
# check twice. Each on $(WORKERS) cores. pytest exits 5 when it collects nothing: not a failure.
test: setup
	$(PY) -m pytest -q -n $(WORKERS) --dist worksteal; status=$$?; [ $$status -eq 0 ] || [ $$status -eq 5 ]
	@if [ -x $(VENV_DOLFINX_NEW)/bin/python ]; then \
		echo "== FEM tests on current DOLFINx (-m 'fem and compat') =="; \
		$(VENV_DOLFINX_NEW)/bin/python -m pytest -q -n $(WORKERS) --dist worksteal -m "fem and compat"; status=$$?; [ $$status -eq 0 ] || [ $$status -eq 5 ]; \
	fi

# Every FEM test on current DOLFINx as well (what make test did before the compat subset).
test-fem-current: setup
	$(VENV_DOLFINX_NEW)/bin/python -m pytest -q -n $(WORKERS) --dist worksteal -m fem

# The command-line fuzzer (tests/test_fuzz.py) with a long budget: new random examples each time, larger
# scenes solved. make test runs it too, with 200 fixed examples. FUZZ_EXAMPLES=20000 make fuzz for longer.
FUZZ_EXAMPLES ?= 5000
fuzz: setup
	FEM_ROD_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) FEM_ROD_FUZZ_SOLVE_COST=40000 $(PY) -m pytest -q -p no:cacheprovider \
		tests/test_fuzz.py --hypothesis-show-statistics

test-fast: setup
	$(PY) -m pytest -q -n $(WORKERS) --dist worksteal -m "not slow"; status=$$?; [ $$status -eq 0 ] || [ $$status -eq 5 ]

# Every study of docs/reproduction.md from the committed code, then the page itself (the data go to
# demos/reproduction/data with a manifest). Resumes after an interruption; studies whose data were
# made by other code are computed again. Progress is shown and appended to out/reproduce.log.
# REPRODUCE_ARGS: e.g. "--only maps", "--fresh", "--report-only", "--quick" (fem-rod reproduce --help).
reproduce: setup
	@mkdir -p out
	bash -o pipefail -c '$(VENV)/bin/fem-rod reproduce $(REPRODUCE_ARGS) 2>&1 | tee -a out/reproduce.log'

# The manual: every warning is an error (broken internal links and references among them); the
# tutorials (the demos) are executed with short runs and cached in docs/_build/.jupyter_cache.
# make test builds it without executing them (tests/test_docs.py). DOCS_EXECUTE=off skips execution.
DOCS_EXECUTE ?= cache
docs: setup
	FEM_ROD_DOCS_EXECUTE=$(DOCS_EXECUTE) $(VENV)/bin/sphinx-build -b html -W --keep-going -n docs docs/_build/html
	@echo "manual: docs/_build/html/index.html"

bench: setup
	$(PY) benchmarks/bench_box.py

clean:
	rm -rf out .pytest_cache docs/_build
