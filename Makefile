# quatanim developer commands. `make` alone lists them.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# npm tools, pinned in tests/validator/package.json: the Khronos glTF validator and meshoptimizer (tests), gltfpack and
# glTF-Transform (test fixtures and make bench peers). NODE_BIN holds their commands.
VALIDATOR_DIR := tests/validator
VALIDATOR := $(VALIDATOR_DIR)/node_modules/.installed
NODE_BIN := $(VALIDATOR_DIR)/node_modules/.bin
# The editable install is a plain path entry (setuptools' compat mode), as a user's site-packages is:
# the default editable mode adds an import hook that costs ~25 ms at every interpreter start-up,
# which the start-up tests and make bench would otherwise time as quatanim's.
EDITABLE := --config-settings editable_mode=compat -e

.DEFAULT_GOAL := help
DOCS_STAMP := $(VENV)/.docs-installed

.PHONY: help install demo test bench clean samples docs

help: ## List the targets
	@awk 'BEGIN {FS = ":.*## "} /^[a-zA-Z_-]+:.*## / {printf "  make %-8s %s\n", $$1, $$2}' $(MAKEFILE_LIST)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet $(EDITABLE) '.[dev,plot,dask,usd]'
	@touch $(STAMP)

$(VALIDATOR): $(VALIDATOR_DIR)/package.json $(VALIDATOR_DIR)/package-lock.json
	cd $(VALIDATOR_DIR) && npm ci --no-audit --no-fund --loglevel=error
	@touch $(VALIDATOR)

install: $(STAMP) $(VALIDATOR) ## Create .venv and install quatanim (editable) with the test, dask and usd extras, and the npm tools

demo: $(STAMP) ## Install if needed, then resample the bundled walk cycle with squad at 30 fps
	$(BIN)/quatanim resample samples/walk_cycle.csv --fps 30 --method squad --loop -o - | head -n 12

test: $(STAMP) $(VALIDATOR) ## Install if needed (Python deps, the Khronos glTF validator, gltfpack, glTF-Transform), then run the whole suite
	$(BIN)/python -m pytest -q

bench: $(STAMP) $(VALIDATOR) ## Benchmarks against scipy, numpy-quaternion, gltfpack and glTF-Transform (prints ratios, writes bench-results.json)
	$(BIN)/python -m pip install --quiet $(EDITABLE) '.[dev,bench]'
	$(BIN)/python tests/bench/bench.py --json bench-results.json

$(DOCS_STAMP): $(STAMP) pyproject.toml
	$(BIN)/python -m pip install --quiet $(EDITABLE) '.[dev,plot,dask,usd,docs]'
	@touch $(DOCS_STAMP)

docs: $(DOCS_STAMP) ## Build the manual (mkdocs.yml, docs/) strictly into site/; open site/index.html
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet --site-dir site
	@echo "The manual: $(CURDIR)/site/index.html"

samples: $(STAMP) ## Regenerate the bundled samples (CSV, glTF/GLB) and the manual's pictures from their scripts
	$(BIN)/python samples/make_csv_samples.py
	$(BIN)/python samples/make_samples.py
	$(BIN)/python samples/make_skinned.py
	$(BIN)/python samples/make_images.py

clean: ## Remove the virtualenv, caches and validator install
	rm -rf $(VENV) .pytest_cache .hypothesis $(VALIDATOR_DIR)/node_modules bench-results.json site
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
