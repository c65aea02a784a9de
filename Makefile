# Two entry points for a fresh machine: `make run` and `make test`. Both create .venv when it is missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# The main job: the paper's experiment 2, an hour of play with case-based coordination and with the implicit
# team alone, compared as in the paper's Figure 3 (game.png), played by the daemons over Zenoh (fieldsim,
# retrieverd, two robotd) in lockstep. The library is checked first.
run: $(STAMP)
	$(BIN)/casecoord cases validate
	$(BIN)/casecoord game --minutes 60 --mode both --engine zenoh --plot game.png --json out/game.json

lint: $(STAMP)
	$(BIN)/ruff check .

test: $(STAMP) lint
	$(BIN)/python -m pytest -q

# Benchmarks run in their own environment, which also holds the peer library they compare against (cbrkit).
BENCH_VENV := .venv-bench
$(BENCH_VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(BENCH_VENV)
	$(BENCH_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(BENCH_VENV)/bin/python -m pip install --quiet -e . cbrkit==0.14.2
	touch $@

bench: $(BENCH_VENV)/.installed
	$(BENCH_VENV)/bin/python bench/retrieval.py
	$(BENCH_VENV)/bin/python bench/fieldsim.py
	$(BENCH_VENV)/bin/python bench/game.py
	$(BENCH_VENV)/bin/python bench/daemons.py
	$(BENCH_VENV)/bin/python bench/fuzz.py
	$(BENCH_VENV)/bin/python bench/budget.py
	$(BENCH_VENV)/bin/python bench/reliability.py

clean:
	rm -rf $(VENV) $(BENCH_VENV) out .pytest_cache .ruff_cache .hypothesis
