# Two entry points: `make demo` and `make test`. Both create and use .venv.
# Also: `make test-fast` (the inner loop, < 1 min), `make docs`, `make bench`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DOCS_OUT := build/docs

export MUJOCO_GL ?= egl

.PHONY: demo test test-fast docs lint typecheck bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,robots,docs]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/ezr demo --out out/demo

# The replay's browser tests use Debian's Chromium: installed here where apt-get can (as
# root); elsewhere those tests skip and say why.
CHROMIUM_STAMP := $(VENV)/.chromium
$(CHROMIUM_STAMP): | $(STAMP)
	@command -v chromium >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 \
	  && apt-get update -qq >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; } \
	  || echo "make: no Chromium could be installed: the replay's browser tests will skip"
	touch $@

test: $(STAMP) $(CHROMIUM_STAMP)
	$(BIN)/ruff check src tests benchmarks docs
	$(BIN)/ruff format --check src tests benchmarks docs
	$(BIN)/mypy
	$(BIN)/python -m sphinx -W --keep-going -q -b html docs $(DOCS_OUT)
	$(BIN)/python -m pytest

test-fast: $(STAMP)
	$(BIN)/ruff check src tests benchmarks docs
	$(BIN)/ruff format --check src tests benchmarks docs
	$(BIN)/python -m pytest -q -m "not slow"

docs: $(STAMP)
	$(BIN)/python -m sphinx -W --keep-going -b html docs $(DOCS_OUT)
	@echo "open $(DOCS_OUT)/index.html"

bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py

clean:
	rm -rf $(VENV) out build src/*.egg-info
