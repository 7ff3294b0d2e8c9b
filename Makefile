# `make run` and `make test` work on a fresh machine: each creates .venv and installs first.
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
DOMAIN := planexec_env/domains/delivery/domain.pddl
EXAMPLE:= planexec_env/domains/delivery/examples/running_example.pddl

.PHONY: run test lint lock bench docs clean

LOCK   := requirements/lock.txt

# Installs come from the lock (exact versions of every distribution); `make lock` refreshes it
$(STAMP): pyproject.toml $(LOCK)
	python3 -m venv $(VENV)
	# torch first: this exact version is the CPU build on this machine's disk
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -c $(LOCK) -e ".[test]"
	touch $(STAMP)

# Re-resolves pyproject.toml's dependencies in a throwaway venv and rewrites the lock
lock:
	requirements/lock.sh

RUNS    ?= 10
WORKERS ?= $(shell nproc 2>/dev/null || echo 2)

# The main job: paper 000's Table 4a on the 39-task suite, RO and RP (a fresh plan on every
# trigger, as the paper's), $(RUNS) runs per task (the paper's count), beside rp_reuse (RP
# reusing the rest of its plan first) and our shipped learned dispatcher
# (policies/pretrained/graph); neither is in the paper. Results go to results/paper/results.sqlite as episodes end; a killed run
# resumes where it stopped.
run: $(STAMP)
	$(VENV)/bin/planexec plan $(DOMAIN) $(EXAMPLE)
	$(VENV)/bin/planexec eval --suite paper --policies ro,rp,rp_reuse,learned --runs $(RUNS) \
		--workers $(WORKERS) --out results/paper

# pytest-xdist: one worker per core (2 on the CI machine); a test file stays on one worker,
# so its module fixtures are built once
test: $(STAMP)
	$(PY) -m pytest -q -p no:cacheprovider -n $(WORKERS) --dist loadfile --durations=25

lint: $(STAMP)
	$(VENV)/bin/ruff check planexec_env baselines policies training tests benchmarks
	$(VENV)/bin/mypy

bench: $(STAMP)
	$(PY) benchmarks/planning.py

# The documentation site (mkdocs-material + mkdocstrings, from the test extra) into site/
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict -d site

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
