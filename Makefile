# `make` runs the main job, `make test` the tests; both set up .venv themselves.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
DESIGN ?= design/hovercraft.toml
CLI := $(BIN)/hovercraft-codegen
ARM_CC := arm-none-eabi-gcc
QEMU := qemu-system-arm
# The compiler flags live in one place, hovercraft_codegen.toolchain.BuildConfig (read once
# the venv exists, hence `=`).
FLAGS = $(shell $(BIN)/python -m hovercraft_codegen.runtime.build --flags $(1))

.PHONY: all verify generate build simulate-demo test check-c bench toolchain pil docs mutation clean

all: verify generate build simulate-demo

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# Debian's cross compiler for the float32 Cortex-M4F build, QEMU for the processor in the
# loop, cppcheck (MISRA C:2012 addon) and clang-tidy for check-c (installed once, as root).
# Without QEMU the PIL test skips and says so; without an analyser check-c skips it and says so.
toolchain:
	@command -v $(ARM_CC) >/dev/null 2>&1 || { \
	  echo "installing gcc-arm-none-eabi"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
	    gcc-arm-none-eabi libnewlib-arm-none-eabi >/dev/null; }
	@command -v $(QEMU) >/dev/null 2>&1 || { \
	  echo "installing qemu-system-arm"; \
	  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
	    qemu-system-arm gcc-arm-none-eabi libnewlib-arm-none-eabi >/dev/null; } || \
	  echo "qemu-system-arm could not be installed: the processor-in-the-loop test will skip"; }
	@command -v cppcheck >/dev/null 2>&1 && command -v clang-tidy >/dev/null 2>&1 || { \
	  echo "installing cppcheck and clang-tidy"; \
	  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
	    cppcheck clang-tidy >/dev/null; } || \
	  echo "cppcheck or clang-tidy could not be installed: check-c will skip them"; }

# A failing condition of the design is a finding (exit 1), not a make error; exit 2 is.
verify: $(STAMP)
	$(CLI) verify $(DESIGN) || [ $$? -eq 1 ]

generate: $(STAMP)
	$(CLI) generate $(DESIGN) --out generated

# The generated C under the strict flags, and the float32 variant for a Cortex-M4F.
build: generate toolchain
	mkdir -p build/c
	gcc $(call FLAGS,strict) -c generated/hovercraft.c -o build/c/hovercraft.o
	$(ARM_CC) $(call FLAGS,embedded) -fstack-usage -c generated/hovercraft_f32.c -o build/c/hovercraft_f32.o
	arm-none-eabi-size build/c/hovercraft_f32.o

simulate-demo: $(STAMP)
	$(CLI) simulate $(DESIGN) --scenario experiment --duration 120 --out out/demo

# The Cortex-M4F firmware flying the simulated plant on QEMU's mps2-an386, against the host.
pil: $(STAMP) toolchain generate
	$(CLI) pil $(DESIGN) --scenario nominal --duration 60 --out out/pil

# Static analysis of every C file the project emits against quality/deviations.toml
# (hovercraft_codegen.quality): exit 1 names each new finding's file, line and rule.
check-c: $(STAMP) toolchain
	$(BIN)/python -m hovercraft_codegen.quality generated $(DESIGN)

# pytest-xdist: one worker per core (at most 4: each cold worker builds its own caches' share)
test: $(STAMP) toolchain check-c
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -q -n auto --maxprocesses 4

# The documentation site (Sphinx; docs/), warnings as errors, into build/docs.
docs: $(STAMP)
	$(BIN)/sphinx-build -W --keep-going -q -b html docs build/docs

bench: $(STAMP) toolchain
	$(BIN)/python benchmarks/bench.py

# The mutation campaign (docs/testing.md; not part of `make test`: it takes hours over every
# package). mutmut 3 runs the mutants named by MUTANTS (globs of mutant names; default all of
# the stages listed in pyproject's [tool.mutmut]) or, with MUTATION_SAMPLE=N, N drawn at random
# from each package (MUTATION_SEED), each against the fast tests that reach it, with its own
# cache (tests/mutants.py) under MUTATION_CACHE, then writes the report page. The sample's
# first `mutmut run` names a mutant that does not exist: it generates them all and runs the
# stats, then stops (mutmut asserts that nothing matched; its log in build/). Each campaign
# starts from a new mutants/: mutmut 3 does not copy again the files it leaves unmutated, so
# a kept folder would test the stages against stale copies of the rest; and a new cache, so
# that the stats run computes every derivation and sees which tests reach it.
MUTANTS ?=
MUTATION_SAMPLE ?=
MUTATION_SEED ?= 0
MUTATION_CACHE ?= $(CURDIR)/build/mutation-cache
MUTATION_CHILDREN ?= 2
MUTMUT = HOVERCRAFT_CODEGEN_CACHE=$(MUTATION_CACHE) $(BIN)/mutmut run --max-children $(MUTATION_CHILDREN)
mutation: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test,mutation]'
	rm -rf mutants $(MUTATION_CACHE)
	mkdir -p build
	start=$$(date +%s); names='$(MUTANTS)'; \
	if [ -n "$(MUTATION_SAMPLE)" ]; then \
	  $(MUTMUT) 'hovercraft_codegen.no_module.x_none__mutmut_0' > build/mutation-prepare.log 2>&1; \
	  grep -q 'nothing matches' build/mutation-prepare.log || { tail -20 build/mutation-prepare.log; exit 1; }; \
	  names=$$($(BIN)/python benchmarks/mutation.py --sample $(MUTATION_SAMPLE) --seed $(MUTATION_SEED)) || exit 1; \
	fi; \
	$(MUTMUT) $$names && \
	$(BIN)/python benchmarks/mutation.py --page docs/mutation-run.md --seconds $$(( $$(date +%s) - start )) \
	  $(if $(MUTATION_SAMPLE),--sampled $(MUTATION_SAMPLE) --seed $(MUTATION_SEED))

clean:
	rm -rf $(VENV) build out mutants
