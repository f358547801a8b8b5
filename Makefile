# tubedem: two commands for a new user, `make demo` and `make test` (both set up what is missing).
SHELL   := /bin/bash
PYTHON  ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.tubedem-installed
SUDO    := $(shell if [ "$$(id -u)" != 0 ] && command -v sudo >/dev/null; then echo sudo; fi)
SCENE   ?= inputs/scenes/default.toml
OUT     ?= results/default

.PHONY: setup liggghts venv demo test test-fast bench docs clean

setup: liggghts venv

# LIGGGHTS-PUBLIC 3.8.0 from Debian's package, only when no liggghts is on PATH.
liggghts:
	@if ! command -v liggghts >/dev/null 2>&1; then \
	  echo "installing the Debian package liggghts (apt-get)"; \
	  $(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get update -q && \
	  $(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends liggghts openmpi-bin; \
	fi

venv: $(STAMP)
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	@touch $@

demo: setup
	$(BIN)/tubedem run $(SCENE) --out $(OUT) --overwrite

# every engine test must run: a missing liggghts or lmp is an error, not a skip; two test processes
# (pytest-xdist), as most engine tests run LIGGGHTS on one process
TEST_JOBS ?= 2
test: setup
	TUBEDEM_REQUIRE_ENGINES=1 $(BIN)/pytest -q -n $(TEST_JOBS) --durations=15

# the pure-Python tests only (no engine needed); `pytest -m "not slow"` keeps the quicker engine tests too
test-fast: venv
	$(BIN)/pytest -q -m "not liggghts and not lammps"

bench: setup
	$(BIN)/python bench/run_all.py

# the documentation site (MkDocs) in build/site; any warning, such as a broken link, is an error
docs: venv
	$(BIN)/python docs/build_site.py --strict

clean:
	rm -rf results .pytest_cache
