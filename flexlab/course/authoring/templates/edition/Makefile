# The flexible-shaft lab: set up and open your workspace.
#   make lab      set up (the first time, a few minutes), then open JupyterLab in work/
#   make setup    set up without opening JupyterLab: .venv/ with what the notebooks need (installed again only
#                 when a new version of this folder needs other packages), and the exercises copied into work/
#                 (new ones added, never over your own files)
#   make handin   zip your notebooks and results into hand-in.zip, to hand in
#   make clean    remove .venv/ (your work/ stays as it is)

PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
WORKSPACE ?= work
# the set-up is named by what it installs, by content: unpacking a new version over this folder reinstalls only
# when pyproject.toml or constraints.txt really changed, whatever the files' times say
DEPS := $(shell $(PYTHON) -c 'import hashlib; print(hashlib.sha256(open("pyproject.toml", "rb").read() + open("constraints.txt", "rb").read()).hexdigest()[:16])' 2>/dev/null)
STAMP := $(VENV)/.flexlab-installed-$(DEPS)

.PHONY: lab setup handin clean

$(STAMP):
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "the lab needs Python 3.11 or newer: run make with PYTHON=python3.11 (or newer)")'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-compile -c constraints.txt -e ".[lab]"
	@# compiled here, once, on every core (pip compiles one file after the other): a kernel where
	@# PYTHONDONTWRITEBYTECODE is set (containers, some hubs) would otherwise compile scipy and control every time
	$(BIN)/python -m compileall -q -j 0 $(VENV)/lib flexlab
	@rm -f $(VENV)/.flexlab-installed*
	@touch $@

# root (a container) must say so to JupyterLab; everyone else starts it plainly
ROOT_FLAG := $(if $(filter 0,$(shell id -u 2>/dev/null)),--allow-root,)

setup: $(STAMP)
	$(BIN)/flexlab workspace $(WORKSPACE)

lab: setup
	$(BIN)/jupyter lab $(ROOT_FLAG) $(WORKSPACE)

handin: $(STAMP)
	$(BIN)/flexlab handin $(WORKSPACE)

clean:
	rm -rf $(VENV)
