# lfd_ros: the two commands are `make demo` (set-up + main job) and `make test` (lint + pytest).
PYTHON ?= $(shell command -v python3.11 2>/dev/null || command -v python3)
VENV   := .venv
RUN    := . ./lfd_env.sh &&

.PHONY: setup lint test demo bench clean
ROBOT  ?= default
DEMO_ARGS ?=

setup:
	@$(PYTHON) scripts/setup_env.py
	@$(RUN) python -m lfd_ros.core.dtw build

lint: setup
	@$(RUN) ruff check . && mypy

test: setup lint
	@$(RUN) python -m pytest -q test

demo: setup
	@$(RUN) lfd demo --fresh --out out --robot $(ROBOT) \
	  $(if $(TASK),--task $(TASK)) $(if $(JVRC1_DIR),--jvrc1-dir $(JVRC1_DIR)) $(DEMO_ARGS)

bench: setup
	@$(RUN) for b in benchmarks/bench_*.py; do echo "== $$b"; python $$b || exit 1; done

clean:
	rm -rf build $(VENV) lfd_env.sh .mypy_cache .ruff_cache
