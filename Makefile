# `make` runs the main job, `make test` the tests; both set up .venv themselves.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
DESIGN ?= design/hovercraft.toml
CLI := $(BIN)/hovercraft-codegen

.PHONY: all verify test clean

all: verify

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# A failing condition of the design is a finding (exit 1), not a make error; exit 2 is.
verify: $(STAMP)
	$(CLI) verify $(DESIGN) || [ $$? -eq 1 ]

test: $(STAMP)
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) build out
