# pneu-twin: `make demo` runs the main job, `make test` runs the tests.
# Both bootstrap the workspace first (a no-op when nothing changed).
SHELL := /bin/bash
.DEFAULT_GOAL := help
RUN := source scripts/env.sh &&

.PHONY: help bootstrap demo test test-slow bench lock clean

help:
	@echo "make demo   - run the main job (bootstraps first)"
	@echo "make test   - run the test suite (bootstraps first)"
	@echo "make test-slow - run the long checks the suite leaves out (marked slow)"
	@echo "make bench  - run the benchmarks"
	@echo "make lock   - regenerate requirements-lock.txt from requirements.txt"
	@echo "make clean  - remove .venv, build/, install/, log/, out/"

bootstrap:
	@bash scripts/bootstrap.sh

demo: bootstrap
	@$(RUN) pneu demo

test: bootstrap
	@$(RUN) python -m pytest

test-slow: bootstrap
	@$(RUN) python -m pytest -m slow

bench: bootstrap
	@$(RUN) python benchmarks/run_all.py

lock:
	@bash scripts/lock.sh

clean:
	rm -rf .venv build install log out
