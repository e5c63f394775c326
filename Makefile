# The two set-up commands of the README: `make demo` (the main job) and `make test` (the test suite).
# Both create or reuse .venv first (scripts/setup.sh), so each works from a fresh clone.
SHELL := /bin/bash
VENV ?= .venv
BIN := $(VENV)/bin
export MUJOCO_GL ?= egl

.PHONY: setup demo test lint

setup:
	@bash scripts/setup.sh

demo: setup
	$(BIN)/lerobot-door-demo

test: setup
	$(BIN)/python -m pytest -q

lint: setup
	$(BIN)/ruff check . && $(BIN)/ruff format --check .
