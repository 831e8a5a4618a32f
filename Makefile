SHELL := /bin/bash
.ONESHELL:
.PHONY: setup demo test test-fast bench study clean

# All set-up from nothing (idempotent; a second run takes about a second).
setup:
	bash tools/setup.sh

# The main job on the bundled default data.
demo: setup
	source ./env.sh
	bash tools/demo.sh

# All tests (unit and launch-free integration tests over real DDS, code style, import contracts),
# on two workers; the tests that run the whole graph go one after the other on one of them.
test: setup
	source ./env.sh
	python -m pytest -n 2 --dist loadgroup

# Unit tests only: no processes, no whole-route runs.
test-fast: setup
	source ./env.sh
	python -m pytest -n 2 --dist loadgroup -m 'not slow and not processes and not linter'

# Benchmarks: figures as JSON under bench/results/ and a table on stdout.
bench: setup
	source ./env.sh
	python bench/run.py

# The bundled example fleet study (doc/studies.md): 24 closed-loop runs on a local Dask cluster, its table
# and report under results/studies/example/.
study: setup
	source ./env.sh
	ros2 run aux_bringup study --spec src/aux_bringup/config/study_example.yaml --output results/studies/example

clean:
	rm -rf build install log .venv results bench/results
