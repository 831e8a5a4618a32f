SHELL := /bin/bash
.ONESHELL:
.PHONY: setup demo test test-fast bench study mutation clean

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

# Mutation testing of the core modules (doc/testing.md): mutmut, one module at a time under nice 19, each
# mutant against its module's fast tests; prints the score per module and the survivors. Not part of CI.
# MUTATION_MODULES=audit,cooling,...  MUTATION_MAX_S=900 (per module)  MUTATION_JOBS=2  MUTATION_SHOW=5
mutation: setup
	source ./env.sh
	python tools/mutation.py

clean:
	rm -rf build install log .venv results bench/results
