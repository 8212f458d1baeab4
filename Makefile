# Two entry points: `make demo` and `make test`. Each bootstraps .venv from nothing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
RAY_STAMP := $(VENV)/.ray-stamp

.PHONY: demo test lint bench install install-ray clean

$(STAMP): pyproject.toml
	@$(PYTHON) -m venv $(VENV) 2>/dev/null || { \
	  echo "python3 -m venv failed; installing Debian's python3-venv"; \
	  apt-get update -qq && apt-get install -y -qq python3-venv && $(PYTHON) -m venv $(VENV); }
	$(BIN)/python -m pip install --quiet --upgrade pip
	@# setuptools warns on every editable install that a folder named like the package
	@# (negotiation/) may shadow it; here that folder is the package itself.
	PYTHONWARNINGS="ignore:Editable installation" $(BIN)/python -m pip install --quiet -e '.[dev]'
	-$(BIN)/rerun analytics disable >/dev/null 2>&1
	touch $(STAMP)

install: $(STAMP)

# The optional Ray extra (`negotiation evaluate --ray`): the tests run through a real cluster.
$(RAY_STAMP): $(STAMP)
	PYTHONWARNINGS="ignore:Editable installation" $(BIN)/python -m pip install --quiet -e '.[dev,ray]'
	touch $(RAY_STAMP)

install-ray: $(RAY_STAMP)

# The paper's two evaluations (Tables I and II) with the shipped (tuned) parameters:
# 100 held-out runs x 3 controllers x 2 scenarios, a report with plots, and one Rerun
# recording per controller of a representative run (the one with the median J).
CONTROLLERS := rule-based,implicit-mpc,explicit-mpc
demo: $(STAMP)
	@start=$$(date +%s); \
	$(BIN)/negotiation evaluate --scenario paper-sfm --controllers $(CONTROLLERS) --runs 100 \
	  --seed 0 --out results/paper-sfm --record --force && \
	$(BIN)/negotiation evaluate --scenario paper-mixed --controllers $(CONTROLLERS) --runs 100 \
	  --seed 0 --out results/paper-mixed --record --force && \
	echo "make demo: both evaluations and recordings in $$(( $$(date +%s) - start )) s"

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy negotiation agents levels scenarios tests

# The tests' system packages (PostgreSQL, Xvfb + software Vulkan; as root), then the suite.
test: lint $(RAY_STAMP)
	bash scripts/test_packages.sh
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/negotiation bench env
	$(BIN)/negotiation bench pedestrians
	$(BIN)/negotiation bench mpc

clean:
	rm -rf $(VENV) results build *.egg-info
