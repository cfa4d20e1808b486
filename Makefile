# The two commands of the README: `make demo` and `make test`. Each creates .venv when missing.
# `make demo` installs only what the package needs to run; `make test` adds the dev extras.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEV_STAMP := $(VENV)/.installed-dev

.PHONY: demo test lint typecheck pytest bench system clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

# runtime dependencies only (pyproject.toml `dependencies`)
$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install -q -e .
	touch $(STAMP)

# the runtime dependencies plus the `dev` extra (pytest, hypothesis, ruff, mypy, ...)
$(DEV_STAMP): $(STAMP)
	$(BIN)/pip install -q -e '.[dev]'
	touch $(DEV_STAMP)

# Debian packages the test suite drives for real: a broker, a Verilog simulator, a browser.
system:
	bash scripts/install-system-deps.sh

demo: $(STAMP)
	$(BIN)/python -m beamfilter.demo
	@echo
	@echo "To run the beamfilter command yourself:  . $(BIN)/activate"

test: $(DEV_STAMP) system
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy
	$(BIN)/pytest -n 2 -q

bench: $(DEV_STAMP)
	$(BIN)/python -m benchmarks.run

clean:
	rm -rf $(VENV) build dist *.egg-info out
