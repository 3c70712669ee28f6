# vlv: `make help` lists the targets.
PY      ?= python3.11
VENV    ?= .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed

.DEFAULT_GOAL := help
.PHONY: help install test test-claims test-fast lint format run bench gpu-check clean

help: ## show this help
	@grep -E '^[a-zA-Z_-]+:.*?## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*?## "}; {printf "  \033[36m%-10s\033[0m %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -qq --upgrade pip
	$(BIN)/pip install -qq -e '.[dev]'
	touch $(STAMP)

install: $(STAMP) ## create .venv and install vlv (editable) with the dev extra

# Two worker processes (pytest-xdist); tests sharing a module fixture stay on one worker (loadgroup).
PYTEST_PAR := -n 2 --dist loadgroup --durations=25

test: install ## run the whole test suite (tiny scale, includes slow end-to-end smoke runs), slowest printed
	WANDB_MODE=offline $(BIN)/pytest -q -m "not claim" $(PYTEST_PAR)

test-claims: install ## re-execute the experiments' claims at their own sizes (minutes each)
	WANDB_MODE=offline $(BIN)/pytest -q -m claim $(PYTEST_PAR)

test-fast: install ## run the tests not marked slow
	WANDB_MODE=offline $(BIN)/pytest -q -m "not slow and not claim" $(PYTEST_PAR)

lint: install ## ruff check of src/ and tests/, the one-way import layers (lint-imports), mypy over src/vlv (pyproject.toml)
	$(BIN)/ruff check src tests
	$(BIN)/lint-imports
	$(BIN)/mypy

format: install ## ruff format + fix
	$(BIN)/ruff format src tests && $(BIN)/ruff check --fix src tests

run: install ## the main job: vlv_yt end to end at scale=small
	WANDB_MODE=offline $(BIN)/python -m vlv.train +experiment=vlv_yt

bench: install ## all benchmarks (sim, data, labels, learn, nav, rl); `make bench ARGS=--quick` at their smallest sizes
	$(BIN)/python -m vlv.bench all $(ARGS)

gpu-check: install ## on a CUDA machine: learner benchmark on the GPU + a short scale=paper learner run
	PY=$(BIN)/python bash scripts/gpu_check.sh

clean: ## remove caches and run outputs (keeps .venv)
	rm -rf outputs multirun/* .cache wandb
