PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench clean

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

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/stickslip bench

clean:
	rm -rf $(VENV) build *.egg-info
