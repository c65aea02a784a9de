# Two entry points for a fresh machine: `make run` and `make test`. Both create .venv when it is missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test test-quick lint chromium accel bytecode bench lock wheelhouse deploy-test clean

# A venv with uv in it (requirements-bootstrap.lock: pinned, hash-checked), which installs the locked versions in a
# few seconds where pip takes half a minute. Quiet: errors only.
$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
BOOTSTRAP = $(1)/bin/python -m pip install -qq --require-hashes -r requirements-bootstrap.lock
$(BIN)/uv: requirements-bootstrap.lock | $(BIN)/python
	$(call BOOTSTRAP,$(VENV))
	touch $@

# The exact, hashed versions of requirements-dev.lock, then casecoord itself (editable) on top of them.
UV = $(1)/bin/uv pip install -q --compile-bytecode --python $(1)/bin/python
$(STAMP): pyproject.toml requirements-dev.lock $(BIN)/uv
	$(call UV,$(VENV)) --require-hashes -r requirements-dev.lock
	$(call UV,$(VENV)) --no-deps -e .
	touch $(STAMP)

# The lab's hot modules (perception, physics, the robots' skills and state machine, the engine) compiled with
# mypyc into build/accel: a game in process runs about twice as fast, with the same results. Compiled again when a
# source changed; when it cannot be (no C compiler), the pure Python modules run. casecoord/accel.py says how.
accel: $(STAMP)
	-$(BIN)/casecoord accel build

# The checkout's modules compiled to bytecode (__pycache__, what changed since the last time; under a second). Python
# writes it itself on import, unless PYTHONDONTWRITEBYTECODE is set, as on this project's machines: then every
# daemon and command compiles casecoord anew at each start (a robotd starts in 0.6 s instead of 0.45 s).
COMPILE := -m compileall -q -j0 casecoord robotd retrieverd fieldsim lab bench tests
bytecode: $(STAMP)
	$(BIN)/python $(COMPILE) > /dev/null

# The main job: the paper's experiment 2, an hour of play with case-based coordination and with the implicit
# team alone, compared as in the paper's Figure 3 (game.png), played by the daemons over Zenoh (fieldsim,
# retrieverd, two robotd) in lockstep, with a replay to watch (out/game.html). The library is checked first.
run: $(STAMP) accel bytecode
	$(BIN)/casecoord cases validate
	$(BIN)/casecoord game --minutes 60 --mode both --engine zenoh --plot game.png --json out/game.json \
		--replay out/game.html

# ruff, and the layers of docs/architecture.md as import-linter contracts (pyproject.toml's [tool.importlinter])
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/lint-imports --no-cache --no-logo

# The whole suite, one worker per CPU (pytest-xdist); the tests that use the shipped configs' fixed ports (the docs'
# commands, the SPL team's `casecoord up`) share one worker (their xdist_group), so they never run at once.
test: $(STAMP) lint chromium accel bytecode
	$(BIN)/python -m pytest -q -n auto --dist loadgroup

# The quick tier, after every change (under 90 s): the pure cores, the command line's parsing, the docs' parse
# checks; not the daemons, the browser or the long runs (docs/development.md)
test-quick: $(STAMP) accel bytecode
	$(BIN)/python -m pytest -q -n auto -m "not daemons and not browser and not slow"

# The replay page's test (tests/watch/test_replay_browser.py) drives Debian's chromium with Playwright, which never
# downloads a browser of its own. Installs it as root when it is missing; otherwise says how.
chromium:
	@if [ -x /usr/bin/chromium ]; then :; \
	elif [ "$$(id -u)" = 0 ]; then \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium; \
	else \
		echo "chromium is missing: run as root: apt-get install -y --no-install-recommends chromium"; exit 1; \
	fi

# deploy/wheelhouse: every wheel of requirements.lock and casecoord's own, for offline installs and image builds
# (deploy/systemd/install.sh --wheelhouse, CASECOORD_WHEELHOUSE=deploy/wheelhouse docker compose ... --build).
wheelhouse: $(STAMP)
	$(BIN)/python -m lab.ops.deploy wheelhouse

# The deploy files run for real, as root: the compose trial in containers and the systemd units under systemd,
# built offline (lab/ops/deploy.py; docs/deployment.md). Needs root; installs docker.io, docker-compose and
# debootstrap from Debian's packages when they are missing.
deploy-test: $(STAMP)
	$(BIN)/python -m lab.ops.deploy test

# Benchmarks run in their own environment, which also holds the peer library they compare against (cbrkit); the
# dev lock brings Dask, which bench/reliability.py's sweep runs on.
BENCH_VENV := .venv-bench
$(BENCH_VENV)/.installed: pyproject.toml requirements-dev.lock requirements-bootstrap.lock
	$(PYTHON) -m venv $(BENCH_VENV)
	$(call BOOTSTRAP,$(BENCH_VENV))
	$(call UV,$(BENCH_VENV)) --require-hashes -r requirements-dev.lock
	$(call UV,$(BENCH_VENV)) --no-deps -e .
	$(call UV,$(BENCH_VENV)) cbrkit==0.14.2
	touch $@

bench: $(BENCH_VENV)/.installed
	-$(BENCH_VENV)/bin/casecoord accel build
	$(BENCH_VENV)/bin/python $(COMPILE) > /dev/null
	$(BENCH_VENV)/bin/python -m bench.cli
	$(BENCH_VENV)/bin/python -m bench.retrieval
	$(BENCH_VENV)/bin/python -m bench.fieldsim
	$(BENCH_VENV)/bin/python -m bench.game
	$(BENCH_VENV)/bin/python -m bench.daemons
	$(BENCH_VENV)/bin/python -m bench.scale
	$(BENCH_VENV)/bin/python -m bench.fuzz
	$(BENCH_VENV)/bin/python -m bench.budget
	$(BENCH_VENV)/bin/python -m bench.reliability

# requirements.lock (run time) and requirements-dev.lock (with the dev tools) from pyproject.toml's ranges, with
# pip-tools in a venv of its own; the versions already locked are kept while pyproject allows them. Upgrade one:
# make lock UPGRADE="--upgrade-package numpy". requirements-bootstrap.lock is uv at UV_VERSION, with its hashes.
UV_VERSION := 0.13.15
BOOT_HEAD := \# uv, which make installs the locked versions with (seconds where pip takes half a minute), pinned with its\n\# hashes. Regenerate with `make lock` (the version: UV_VERSION in the Makefile).\n\n
LOCK_VENV := .venv-lock
LOCK_HEAD := \# The exact versions casecoord is tested and shipped with, with their hashes. make, CI and the deploy images\n\# install these; pyproject.toml holds the compatible ranges. Regenerate with `make lock` (pip-tools, from\n\# pyproject.toml; versions already here are kept unless pyproject rules them out).\n\n
LOCK_ARGS = --quiet --strip-extras --generate-hashes --allow-unsafe --no-header --no-emit-index-url \
            --no-emit-find-links $(UPGRADE)
lock:
	test -x $(LOCK_VENV)/bin/pip-compile || ($(PYTHON) -m venv $(LOCK_VENV) && \
		$(LOCK_VENV)/bin/python -m pip install --quiet pip-tools==7.7.0)
	$(LOCK_VENV)/bin/pip-compile $(LOCK_ARGS) -o requirements.lock pyproject.toml
	$(LOCK_VENV)/bin/pip-compile $(LOCK_ARGS) --extra dev -o requirements-dev.lock pyproject.toml
	for f in requirements.lock requirements-dev.lock; do printf '$(LOCK_HEAD)' | cat - $$f > $$f.new && mv $$f.new $$f; done
	echo uv==$(UV_VERSION) | $(LOCK_VENV)/bin/pip-compile $(LOCK_ARGS) -o requirements-bootstrap.lock -
	printf '$(BOOT_HEAD)' | cat - requirements-bootstrap.lock > requirements-bootstrap.lock.new && \
		mv requirements-bootstrap.lock.new requirements-bootstrap.lock

clean:
	rm -rf $(VENV) $(BENCH_VENV) $(LOCK_VENV) out build deploy/wheelhouse .pytest_cache .ruff_cache .hypothesis
