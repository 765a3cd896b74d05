# cappa: two commands on a fresh Debian machine.
#   make render   set up .venv (and Mesa's EGL if missing), render scenes/cappadocia.yaml to out/
#   make test     the whole test suite (every tier; EGL required: a missing one fails, not skips),
#                 in 2 worker processes (pytest-xdist)
#   make test-fast  the tier to run while working: in-process tests, GL included, no command-line
#                 runs and none of the slow ones (tests/conftest.py says what the tiers are)
# `make setup` installs what rendering needs; `make dev` adds the test and lint tools (pytest,
# pytest-xdist, ruff, mypy, imageio, dask's distributed), which test, lint and bench install by
# themselves.
# `make lint` is ruff and the type check (`make typecheck`: mypy, configured in pyproject.toml).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEV_STAMP := $(VENV)/.installed-dev
APT_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri

.PHONY: setup dev render test test-fast lint typecheck docs bench assets goldens clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	@sh tools/ensure-system.sh $(APT_PACKAGES)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e .
	@touch $(STAMP)

dev: $(DEV_STAMP)

$(DEV_STAMP): $(STAMP)
	$(BIN)/pip install -q -e '.[dev]'
	@touch $(DEV_STAMP)

render: $(STAMP)
	$(BIN)/cappa render scenes/cappadocia.yaml -o out/cappadocia.mp4

test: $(DEV_STAMP)
	CAPPA_REQUIRE_GL=1 $(BIN)/python -m pytest -q -n 2

test-fast: $(DEV_STAMP)
	$(BIN)/python -m pytest -q -m "not cli and not slow"

lint: typecheck
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

typecheck: $(DEV_STAMP)
	$(BIN)/mypy

docs: $(STAMP)
	$(BIN)/python docs/make_docs.py

bench: $(DEV_STAMP)
	$(BIN)/python benchmarks/run.py

goldens: $(DEV_STAMP)  # after a deliberate change to the picture, and a look at it
	$(BIN)/python -m pytest -q tests/test_golden.py --update-goldens

assets: $(STAMP)
	$(BIN)/python assets/make_assets.py

clean:
	rm -rf $(VENV) out .pytest_cache
