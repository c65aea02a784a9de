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

# The main job. Until the game exists (a later issue) it is a short demonstration: check the case library,
# retrieve a case for a midfield situation with its explanation, draw the chosen case, and play ten scripted
# minutes on the simulated field with a replay.
run: $(STAMP)
	$(BIN)/casecoord cases validate
	$(BIN)/casecoord retrieve --ball 100 50 --robot 1 -150 0 0 --robot 2 700 800 -90 --top 3 \
		--why-not att-box-shot-cover
	$(BIN)/casecoord cases show mid-centre-give-and-go --png out/demo/mid-centre-give-and-go.png
	$(BIN)/casecoord sim --minutes 10 --seed 1 --replay out/demo/replay.html --log out/demo/events.jsonl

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

clean:
	rm -rf $(VENV) $(BENCH_VENV) out .pytest_cache .ruff_cache .hypothesis
