# todirl — set-up, the main job, tests and benchmarks.
# Every target installs what it needs into .venv/ first (torch==2.13.0 before
# the project, so pip takes the CPU wheel), and graphviz's `dot` where it is
# missing and we are root.

VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
OUT    ?= out/demo

.PHONY: setup demo test test-fast bench lint docs clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q "torch==2.13.0"
	$(PY) -m pip install -q -e ".[dev,gym,minigrid,rl]"
	@if ! command -v dot >/dev/null 2>&1; then \
	  if [ "$$(id -u)" = "0" ]; then \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq graphviz; \
	  else echo "note: graphviz's 'dot' is missing; install it (apt-get install graphviz) for rendering"; fi; \
	fi
	touch $(STAMP)

demo: setup
	$(VENV)/bin/todirl demo --out $(OUT)

test: setup
	$(PY) -m pytest -q -n 2

test-fast: setup   # the edit loop: everything but the tests marked slow (under a minute)
	$(PY) -m pytest -q -n 2 -m "not slow"

bench: setup
	$(PY) -m pip install -q -e ".[bench]"
	@if ! command -v mona >/dev/null 2>&1 && [ "$$(id -u)" = "0" ]; then \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq mona; fi
	$(PY) -m benchmarks

lint: setup   # ruff on the whole tree; mypy on the packages, tests, benchmarks and examples ([tool.mypy] files)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy

docs: setup   # the docs pages and the API reference from the docstrings, into site/
	$(VENV)/bin/mkdocs build --strict

clean:
	rm -rf $(VENV) out site .pytest_cache .hypothesis
