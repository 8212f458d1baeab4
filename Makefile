# Two entry points: `make demo` and `make test`. Each bootstraps .venv from nothing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: demo test lint bench install clean

$(STAMP): pyproject.toml
	@$(PYTHON) -m venv $(VENV) 2>/dev/null || { \
	  echo "python3 -m venv failed; installing Debian's python3-venv"; \
	  apt-get update -qq && apt-get install -y -qq python3-venv && $(PYTHON) -m venv $(VENV); }
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	-$(BIN)/rerun analytics disable >/dev/null 2>&1
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/negotiation run --scenario crossing --seed 0 --rrd results/demo.rrd

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy negotiation agents levels scenarios

test: lint
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/negotiation bench env

clean:
	rm -rf $(VENV) results build *.egg-info
