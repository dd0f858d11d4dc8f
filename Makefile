# flexlab: set up, open, test and run the course pack.
#   make lab        set up the environment, release the exercises into work/ (never overwriting your files),
#                   then open JupyterLab there: the student's door
#   make solutions  open JupyterLab on notebooks/, the instructor's sources with the solutions
#   make test       set up the environment, then run the whole test suite (notebooks included)
#   make quick      the fast part of the suite (no notebooks, browsers, hub, sandboxed classes): a minute or two
#   make lint       ruff over the code (what CI runs before the tests)
#   make run        execute every notebook headlessly into build/run, with HTML copies
#   make bench      run the benchmarks (full size); exits non-zero naming every missed goal
#   make edition    write the student edition into build/edition (and build/edition.zip): what students get
# Maintainers: make refresh (re-execute the committed notebooks in place), make lock (re-pin constraints.txt).

PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# the set-up is named by what it installs, by content (a checkout that only touched the files' times reinstalls nothing)
DEPS := $(shell $(PYTHON) -c 'import hashlib; print(hashlib.sha256(open("pyproject.toml", "rb").read() + open("constraints.txt", "rb").read()).hexdigest()[:16])' 2>/dev/null)
STAMP := $(VENV)/.flexlab-installed-$(DEPS)

WORKSPACE ?= work

.PHONY: lab solutions test quick lint run bench edition refresh lock clean

$(STAMP):
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "flexlab needs Python 3.11 or newer: run make with PYTHON=python3.11 (or newer)")'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-compile -c constraints.txt -e ".[test]"
	@# compiled once, on every core, as the edition's set-up does: the grader's kernels and the notebooks' would
	@# otherwise compile flexlab again each time where PYTHONDONTWRITEBYTECODE is set (containers, CI)
	$(BIN)/python -m compileall -q -j 0 $(VENV)/lib flexlab
	@rm -f $(VENV)/.flexlab-installed*
	@touch $@

# root (a container) must say so to JupyterLab; everyone else starts it plainly
ROOT_FLAG := $(if $(filter 0,$(shell id -u 2>/dev/null)),--allow-root,)

lab: $(STAMP)
	$(BIN)/flexlab workspace $(WORKSPACE)
	$(BIN)/jupyter lab $(ROOT_FLAG) $(WORKSPACE)

solutions: $(STAMP)
	$(BIN)/jupyter lab $(ROOT_FLAG) notebooks

test: $(STAMP)
	$(BIN)/python -m pytest

# the slow tests left out: executed notebooks, browsers, the hub, whole classes graded in sandboxes, benchmarks
QUICK_SKIP := $(foreach t,notebooks e2e hub course/course_path course/hostile_class course/authoring/release benchmarks \
	slurm_example,--ignore=tests/$(t)_test.py)

quick: $(STAMP)
	$(BIN)/python -m pytest flexlab tests $(QUICK_SKIP)

lint: $(STAMP)
	$(BIN)/ruff check flexlab tests benchmarks examples hub .ci

run: $(STAMP)
	$(BIN)/flexlab run --out build/run

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

edition: $(STAMP)
	$(BIN)/flexlab edition --out build/edition

refresh: $(STAMP)
	$(BIN)/flexlab refresh

# held back when re-pinning: scipy 1.17 parses the docstring of every special function when scipy.signal is
# imported (xp_capabilities), 0.7 s more of every kernel's import cell on two cores; lift it when a release stops
LOCK_HOLD := "scipy<1.17"

lock:
	rm -rf build/lock-venv
	$(PYTHON) -m venv build/lock-venv
	build/lock-venv/bin/python -m pip install --quiet --disable-pip-version-check -e ".[test]" $(LOCK_HOLD)
	{ sed -n '1,3p' constraints.txt; build/lock-venv/bin/python -m pip freeze --exclude-editable; } > constraints.txt.new
	mv constraints.txt.new constraints.txt
	rm -rf build/lock-venv

clean:
	rm -rf $(VENV) build
