# The two commands: `make demo` (the main job) and `make test`. Both install what they need on first use.
SHELL := /bin/bash
VENV := .venv
HMR := $(VENV)/bin/hmr
PY := $(VENV)/bin/python

.PHONY: demo test setup bench clean test-fast test-all

setup:
	@bash tools/bootstrap.sh

demo: setup
	@$(PY) tools/demo.py

# make test: everything but the studies (pytest marker slow: full-length thesis runs); make test-all: all
test: setup
	@$(PY) -m pytest -q -p no:cacheprovider --durations=15 -m "not slow" tests

test-all: setup
	@$(PY) -m pytest -q -p no:cacheprovider tests

test-fast: setup
	@$(PY) -m pytest -q -p no:cacheprovider -m "not dds and not slow" tests

bench: setup
	@$(PY) bench/lockstep_bench.py

clean:
	rm -rf ros_ws/build bags/*/ bench/out
