# The two commands of the README. Both set everything up first (idempotent).
SHELL := /bin/bash
VENV := .venv
export PATH := $(CURDIR)/$(VENV)/bin:$(PATH)
export OMP_WAIT_POLICY := passive

.PHONY: setup run test lint

setup:
	bash scripts/setup.sh

# The main job on the embedded default.
run: setup
	snakemake --cores 2

# The whole test suite.
test: setup
	python -m pytest -q tests

lint: setup
	snakemake --lint
