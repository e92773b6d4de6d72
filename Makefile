# `make report` and `make test` work on a fresh machine with only Python 3.11:
# both create .venv/ and install the project (once; again only when pyproject.toml changes).
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
STAMP  := $(VENV)/.installed

.PHONY: install test report clean

# A shell that sets PYTHONDONTWRITEBYTECODE makes every Python process compile the project again:
# the tests and the report start hundreds of them (the command line in a child, engines in
# children), 0.25 s each; the byte code goes to the git-ignored __pycache__/ beside numba's cache.
unexport PYTHONDONTWRITEBYTECODE

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(VENV)/bin/python
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	@# --no-compile: pip byte-compiles every module of every package it installs (40 of its 65 s
	@# here: sympy's, vtk's, taichi's, ...); Python compiles the few that a run imports on their
	@# first import instead, into the same __pycache__ folders
	$(VENV)/bin/python -m pip install --quiet --no-compile -e '.[test]'
	@# lifelib compiles a rule's C++ on its first use (~47 s of one core): once here, not in a test
	@# or a timed run; without g++ its peer is n/a (validate/adapters/lifelib_engine.py). Beside it,
	@# on the core it leaves idle, the costliest numba kernels compile into their disk cache
	@# (partival.validate.warm, up to ~46 s of one core that the tests or the report would spend;
	@# it starts no further case once lifelib's build has ended)
	-if command -v g++ >/dev/null; then \
	  ( $(VENV)/bin/python -c 'from partival.validate.adapters.lifelib_engine import load_rules; load_rules("b3s23")' 2>&1 | tail -1 ) & \
	  $(VENV)/bin/python -m partival.validate.warm --while $$!; \
	  wait; fi
	touch $(STAMP)

install: $(STAMP)

# the suite on every core (pytest-xdist); the model-coverage check joins the workers' sets
test: $(STAMP)
	@# worksteal: an idle worker takes queued tests from the busy one, so a long test near the end
	@# (the dask cluster's, 35-70 s on this machine) does not leave the other core idle
	@# --durations: the slowest tests at the end, where the 8-minute budget goes
	$(VENV)/bin/python -m pytest -q -n auto --dist worksteal --durations=25

JOBS ?= $(shell nproc 2>/dev/null || echo 1)

report: $(STAMP)
	$(VENV)/bin/partival report -j $(JOBS)

clean:
	rm -rf $(VENV) reports/runs reports/html
