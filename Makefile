# make test      : create .venv, install uavrl with its test extras, run the default (fast) suite
# make test-slow : the slow tests too
# make bench     : evaluator speed -> runs/bench/evaluate.json
# make demo      : evaluate the default design (the README's main command)
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
export WANDB_MODE ?= disabled

.PHONY: install test test-slow bench demo clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	# torch first: 2.13.0 is the CPU build on this machine's disk; a newer one would pull CUDA wheels
	$(BIN)/python -m pip install -q "torch==2.13.0" || $(BIN)/python -m pip install -q "torch>=2.4,<=2.14.1"
	$(BIN)/python -m pip install -q -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

bench: $(STAMP)
	$(BIN)/python -m uavrl.bench

demo: $(STAMP)
	$(BIN)/python -m uavrl.evaluate coverage.grid_n=41 coverage.dt=0.5

clean:
	rm -rf $(VENV) runs .pytest_cache .hypothesis
