PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench mutate clean

# Real records (the paper's El Centro among them) are read from outside the project.
STICKSLIP_RECORDS ?= $(CURDIR)/../shared/records
export STICKSLIP_RECORDS

# The venv is rebuilt when pyproject.toml changes.
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# The demo study: 52 800 simulations, about 30 s; run again, it only rebuilds the report.
demo: $(STAMP)
	$(BIN)/stickslip study examples/demo.toml --out reports/demo --resume

# Two workers: the reference-solver tests are single-threaded Python (scipy's Radau) and take
# half the suite; `make test WORKERS=0` runs it in one process.
WORKERS ?= 2
test: $(STAMP)
	$(BIN)/python -m pytest -q -n $(WORKERS) --dist worksteal

bench: $(STAMP)
	$(BIN)/stickslip bench

# Mutation testing (not part of `make test`; hours for everything on 2 cores):
# `make mutate MUTATE="--only sampling,kernels"` picks targets, `--sample N` draws N mutants each.
MUTATE_STAMP := $(VENV)/.mutate-installed
$(MUTATE_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test,mutate]'
	touch $(MUTATE_STAMP)

mutate: $(MUTATE_STAMP)
	$(BIN)/python tests/mutation/run.py $(MUTATE)

clean:
	rm -rf $(VENV) build *.egg-info
