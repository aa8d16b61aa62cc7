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

.PHONY: run demo test experiment bench soak clean bytecode
# every process of the system starts as a new interpreter: compile the project once (a machine
# with PYTHONDONTWRITEBYTECODE set would otherwise compile every module at every start)
bytecode: $(BIN)/sqkf
	$(BIN)/python -m compileall -q -j 0 -x '/\.' .

run: bytecode
	$(BIN)/sqkf run

demo: $(BIN)/sqkf
	$(BIN)/sqkf demo --out results/demo

test: bytecode
	$(BIN)/python -m pytest -q

experiment: $(BIN)/sqkf
	$(BIN)/sqkf experiment thesis --optimal 100 --out results
	$(BIN)/sqkf experiment thesis --learners sqkf-state --untrained 100 --train 1000 --trained 100 --out results/literal

bench: bytecode
	$(BIN)/python benchmarks/bench_kalman.py
	$(BIN)/python benchmarks/bench_entry_filter.py
	$(BIN)/python benchmarks/bench_trainer.py
	$(BIN)/python benchmarks/bench_rpc.py
	$(BIN)/python benchmarks/floor.py
	@if [ -n "$$SQKF_RMI_ANCHOR" ]; then \
	  $(BIN)/python benchmarks/bench_vs_rmi.py && $(BIN)/python benchmarks/footprint.py; \
	else echo "bench_vs_rmi, footprint: skipped (set SQKF_RMI_ANCHOR to the RMI anchor's folder)"; fi
	$(BIN)/python benchmarks/bench_monitor.py
	$(BIN)/python benchmarks/bench_physics.py
	$(BIN)/python benchmarks/bench_vision.py
	$(BIN)/python benchmarks/vision_trials.py
	$(BIN)/python benchmarks/bench_load.py

soak: $(BIN)/sqkf
	$(BIN)/python benchmarks/soak.py

clean:
	rm -rf $(VENV) results
