# rlcourse — `make course` sets up a fresh machine and runs the main job; `make test` runs the test suite.
PYTHON ?= python3
VENV := $(CURDIR)/.venv
BIN := $(VENV)/bin
# nbgrader calls its `alembic` executable through PATH
export PATH := $(BIN):$(PATH)

.PHONY: course setup test bench exercises validate lectures release clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet -c constraints.txt -e '.[test]'
	touch $@

course: setup            ## build exercises/ from solutions/, grade every reference solution, print the table
	$(BIN)/rlcourse build exercises
	$(BIN)/rlcourse validate --solutions-only

test: setup              ## lint and format check, then the whole suite (notebooks executed, exercises current, validate, bad inputs)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest -q -n 2 --dist worksteal --durations=25

bench: setup             ## every benchmark, with its figures beside goal and reference
	$(BIN)/pip install --quiet -c constraints.txt -e '.[test,bench]'   # stable-baselines3 for the DQN comparison
	$(BIN)/rlcourse bench

exercises: setup
	$(BIN)/rlcourse build exercises

validate: setup
	$(BIN)/rlcourse validate

lectures: setup
	$(BIN)/rlcourse build lectures

release: setup
	$(BIN)/rlcourse build release

clean:
	rm -rf build .pytest_cache
