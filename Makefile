# cappa: two commands on a fresh Debian machine.
#   make render   set up .venv (and Mesa's EGL if missing), render scenes/cappadocia.yaml to out/
#   make test     the whole test suite (CPU tier and GL tier on EGL)
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
APT_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri

.PHONY: setup render test lint docs bench assets goldens clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	@sh tools/ensure-system.sh $(APT_PACKAGES)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	@touch $(STAMP)

render: $(STAMP)
	$(BIN)/cappa render scenes/cappadocia.yaml -o out/cappadocia.mp4

test: $(STAMP)
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

docs: $(STAMP)
	$(BIN)/python docs/make_docs.py

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

goldens: $(STAMP)  # after a deliberate change to the picture, and a look at it
	$(BIN)/python -m pytest -q tests/test_golden.py --update-goldens

assets: $(STAMP)
	$(BIN)/python assets/make_assets.py

clean:
	rm -rf $(VENV) out .pytest_cache
