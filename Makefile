# Two entry points (README): `make run` runs the main job, `make test` the test suite.
# Both create .venv on first use from pyproject.toml, with only Python >= 3.11 needed.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

$(BIN)/sqkf: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test,plots]'
	touch $(BIN)/sqkf

.PHONY: run demo test test-quick picture docs experiment bench soak clean bytecode tests-ready
# every process of the system starts as a new interpreter: compile the project once (a machine
# with PYTHONDONTWRITEBYTECODE set would otherwise compile every module at every start)
bytecode: $(BIN)/sqkf
	$(BIN)/python -m compileall -q -j 0 $(wildcard */)  # the top folders: not .venv, which pip compiled

# numba's cache filled once, so that the suite's parallel workers and the processes they start load
# every kernel instead of each compiling it (sqkf/kernel_cache.py; a few seconds once warm). And pytest
# rewrites each test module's asserts on import, keeping the result only where bytecode may be written:
# with PYTHONDONTWRITEBYTECODE set, each of the suite's workers spent 4 s of CPU rewriting them all
# again. One collection writes them, on the second core while the kernels compile on the first.
PYTEST = PYTHONDONTWRITEBYTECODE= $(BIN)/python -m pytest
tests-ready: bytecode
	$(PYTEST) -q --collect-only -p no:cacheprovider >/dev/null 2>&1 & pid=$$!; \
	$(BIN)/python -m sqkf.kernel_cache; status=$$?; wait $$pid; exit $$status  # the suite itself reports a collection error

run: bytecode
	$(BIN)/sqkf run

demo: $(BIN)/sqkf
	$(BIN)/sqkf demo --out results/demo

# two workers more than there are cores: the process tests spend part of their time waiting on other processes
# (the partition tests most of it, on cut links), and the spare workers fill it; with four more (6 here) the suite
# took a quarter more CPU for the same tests (its processes contend for the cores) and ended later. Tests are handed
# out one at a time in the order tests/conftest.py gives, the long ones early, and a group of tests that share a
# running system (xdist_group: the Ray head's) whole, first (docs/development.md)
TEST_WORKERS ?= $(shell echo $$(( $$(nproc) + 2 )))
PARALLEL = -n $(TEST_WORKERS) --dist loadgroup

test: tests-ready
	$(PYTEST) -q $(PARALLEL)

# the edit loop: the unit tests only (no process, no network), in parallel
test-quick: tests-ready
	$(PYTEST) -q $(PARALLEL) tests/unit

# the README's picture: a trained team's round over Zenoh, recorded and drawn
picture: bytecode
	mkdir -p results/picture
	$(BIN)/sqkf run --rounds 1 --seed 7 --record results/picture/round.mcap
	$(BIN)/sqkf render results/picture/round.mcap --out docs/round.png

# the documentation site, checked as the tests check it; `mkdocs serve` to read it
docs: $(BIN)/sqkf
	NO_MKDOCS_2_WARNING=1 $(BIN)/python -m mkdocs build --strict

experiment: $(BIN)/sqkf
	$(BIN)/sqkf experiment thesis --optimal 100 --out results
	$(BIN)/sqkf experiment thesis --learners sqkf-eta0.2,sqkf-annealed,sqkf+planner-annealed,sqkf+planner-mapped --optimal 100 --out results
	$(BIN)/sqkf experiment thesis --learners sqkf-state --untrained 100 --train 1000 --trained 100 --out results/literal
	$(BIN)/sqkf experiment thesis --learners independent,sqkf,sqkf-eta0.2,sqkf-annealed,sqkf+planner,sqkf+planner-annealed,sqkf+planner-mapped \
		--world-config deploy/worlds/dynamic.json --optimal 100 --out results/dynamic

bench: bytecode
	$(BIN)/python benchmarks/bench_kalman.py
	$(BIN)/python benchmarks/bench_entry_filter.py
	$(BIN)/python benchmarks/bench_trainer.py
	$(BIN)/python benchmarks/bench_rpc.py
	$(BIN)/python benchmarks/bench_thread_state.py
	$(BIN)/python benchmarks/floor.py
	@if [ -n "$$SQKF_RMI_ANCHOR" ]; then \
	  $(BIN)/python benchmarks/bench_vs_rmi.py && $(BIN)/python benchmarks/footprint.py; \
	else echo "bench_vs_rmi, footprint: skipped (set SQKF_RMI_ANCHOR to the RMI anchor's folder)"; fi
	$(BIN)/python benchmarks/bench_monitor.py
	$(BIN)/python benchmarks/bench_physics.py
	$(BIN)/python benchmarks/bench_vision.py
	$(BIN)/python benchmarks/vision_trials.py
	$(BIN)/python benchmarks/bench_load.py
	$(BIN)/python benchmarks/bench_cluster.py

soak: $(BIN)/sqkf
	$(BIN)/python benchmarks/soak.py

clean:
	rm -rf $(VENV) results
