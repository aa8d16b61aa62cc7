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

.PHONY: run demo test experiment bench soak clean
run: $(BIN)/sqkf
	$(BIN)/sqkf run

demo: $(BIN)/sqkf
	$(BIN)/sqkf demo

test: $(BIN)/sqkf
	$(BIN)/python -m pytest -q

experiment: $(BIN)/sqkf
	$(BIN)/sqkf experiment thesis --optimal 100
	$(BIN)/sqkf experiment thesis --learners sqkf-state --untrained 100 --train 1000 --trained 100 --out results/literal

bench: $(BIN)/sqkf
	$(BIN)/python benchmarks/bench_kalman.py
	$(BIN)/python benchmarks/bench_entry_filter.py
	$(BIN)/python benchmarks/bench_trainer.py
	$(BIN)/python benchmarks/bench_rpc.py
	$(BIN)/python benchmarks/floor.py
	$(BIN)/python benchmarks/bench_vs_rmi.py
	$(BIN)/python benchmarks/footprint.py
	$(BIN)/python benchmarks/bench_monitor.py
	$(BIN)/python benchmarks/bench_physics.py
	$(BIN)/python benchmarks/bench_vision.py
	$(BIN)/python benchmarks/vision_trials.py
	$(BIN)/python benchmarks/bench_load.py

soak: $(BIN)/sqkf
	$(BIN)/python benchmarks/soak.py

clean:
	rm -rf $(VENV) results
