SHELL := /bin/bash
.ONESHELL:
.PHONY: setup demo test bench clean

# All set-up from nothing (idempotent; a second run takes about a second).
setup:
	bash tools/setup.sh

# The main job on the bundled default data.
demo: setup
	source ./env.sh
	bash tools/demo.sh

# All tests (unit and launch-free integration tests over real DDS).
test: setup
	source ./env.sh
	python -m pytest

# Benchmarks: figures as JSON under bench/results/ and a table on stdout.
bench: setup
	source ./env.sh
	python bench/run.py

clean:
	rm -rf build install log .venv results bench/results
