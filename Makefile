# `make run` and `make test` work on a fresh machine: each creates .venv and installs first.
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
DOMAIN := planexec_env/domains/delivery/domain.pddl
EXAMPLE:= planexec_env/domains/delivery/examples/running_example.pddl

.PHONY: run test bench clean

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	# torch first: this exact version is the CPU build on this machine's disk
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e ".[test]"
	touch $(STAMP)

# The main job. At this stage: plan and validate the running example, then the paper suite.
run: $(STAMP)
	$(VENV)/bin/planexec plan $(DOMAIN) $(EXAMPLE)
	$(VENV)/bin/planexec suite

test: $(STAMP)
	$(PY) -m pytest -q -p no:cacheprovider

bench: $(STAMP)
	$(PY) benchmarks/planning.py

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
