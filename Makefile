# make run   - set up .venv if needed, run the default experiment (synthetic world, location, EfficientNet-Lite0)
# make test  - set up, run the test suite (all but the tests marked `long`)
# make test-long - the `long` tests: whole jobs under signals, sweeps on real launchers/services (CI runs both)
# VENV=path  - keep the virtualenv elsewhere (CI keeps it in ~/.cache/vpcframe-venv)
# ARGS=...   - Hydra overrides for make run, e.g. make run ARGS="strategy=time strategy.K=30"
# PYTEST_ARGS=... - extra pytest arguments, e.g. make test PYTEST_ARGS="-m 'not slow'"
# make lint  - ruff over the package, tests, benchmarks and plugins (rules in pyproject.toml)

PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.vpcframe-installed
ARGS ?=
PYTEST_ARGS ?=

# The stamp holds the checkout the venv's editable install points at. A venv shared between
# checkouts (VENV=~/.cache/...) is reinstalled when used from another one, so that its entry
# points and the example plugin always come from this checkout.
ifneq ($(shell cat $(STAMP) 2>/dev/null),$(CURDIR))
$(shell rm -f $(STAMP))
endif

.PHONY: setup run test test-long lint bench clean-outputs

$(STAMP): pyproject.toml plugins/vpcframe-synthetic/pyproject.toml plugins/vpcframe-xy-kmeans/pyproject.toml \
		plugins/vpcframe-example/pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# torch is admitted as a range (<=2.14.1) so pip takes the wheels on local disk.
	$(BIN)/python -m pip install --quiet -e '.[dev]' -e plugins/vpcframe-synthetic \
		-e plugins/vpcframe-xy-kmeans -e plugins/vpcframe-example
	@echo '$(CURDIR)' > $(STAMP)

setup: $(STAMP)

run: setup
	$(BIN)/vpcframe $(ARGS)

test: setup
	$(BIN)/python -m pytest -m 'not long' $(PYTEST_ARGS)

test-long: setup
	$(BIN)/python -m pytest -m long $(PYTEST_ARGS)

lint: setup
	$(BIN)/ruff check vpcframe tests bench plugins

bench: setup
	for script in bench/bench_*.py; do $(BIN)/python $$script || exit 1; done

clean-outputs:
	rm -rf outputs/runs outputs/multiruns outputs/mlflow.db
