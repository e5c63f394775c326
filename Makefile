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

# Two pytest workers (`TEST_WORKERS=0` runs in one process); most of the suite's time is fresh Pythons of
# the LeRobot CLIs, one core each. `loadgroup` keeps the tests that share a fixture (xdist_group) together.
TEST_WORKERS ?= 2

test: setup
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadgroup

lint: setup
	$(BIN)/ruff check . && $(BIN)/ruff format --check .
