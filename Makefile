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

demo: $(STAMP)
	$(BIN)/stickslip run --building paper-4story --record elcentro_1940_s00e --model FM3 --mu-d 0.05 --mu-s 0.10 --v-s 0.0423 --delta 1 --duration 30

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/stickslip bench

clean:
	rm -rf $(VENV) build *.egg-info
