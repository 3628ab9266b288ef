# make test        : create .venv, install uavrl with every optional part and the test extras (.[all,test]), run the default (fast) suite
# make lint        : ruff's checks (pyflakes, pycodestyle) and its format check over uavrl/ and tests/
# make test-slow   : the slow tests (the quick comparison and reproduction, the browser check, ...)
# make demo        : evaluate the default design on a small grid (the README's main command)
# make reproduce   : the paper's tables and figures -> runs/reproduce/REPORT.md (QUICK=1: the quick preset, ~2.5 min)
# make compare     : every solver on every problem -> runs/compare/COMPARE.md (QUICK=1: the quick preset, ~2.5 min)
# make plan        : the fleet planner -> runs/plan/PLAN.md (QUICK=1: the quick preset, ~1 min)
# make amortize    : one policy across scenarios, its context-blind twin and their held-out judgement
#                    -> runs/amortize-study/judge/judge.md (about 17 min; QUICK=1: the quick presets, ~1 min)
# make bench       : evaluator and update-step speed -> runs/bench/<time>/bench.json
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
JOBS    ?= 2
export WANDB_MODE ?= disabled

.PHONY: install lint test test-slow browser bench demo reproduce compare plan amortize clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	# torch first: 2.13.0 is the CPU build on this machine's disk; a newer one would pull CUDA wheels
	$(BIN)/python -m pip install -q "torch==2.13.0" || $(BIN)/python -m pip install -q "torch>=2.4,<=2.14.1"
	$(BIN)/python -m pip install -q -e ".[all,test]"
	touch $(STAMP)

install: $(STAMP)

lint: $(STAMP)
	$(BIN)/ruff check uavrl tests
	$(BIN)/ruff format --check uavrl tests

test: $(STAMP)
	$(BIN)/python -m pytest -q -n $(JOBS)

test-slow: $(STAMP) browser
	$(BIN)/python -m pytest -q -m slow -n $(JOBS)

# Debian's chromium and chromium-driver for the browser check of report.html (tests/test_reproduce.py):
# installed quietly where missing and apt-get is there; never fails the make, says why not (the test then skips)
browser:
	@if [ -x /usr/bin/chromium ] && [ -x /usr/bin/chromedriver ]; then :; \
	elif ! command -v apt-get >/dev/null 2>&1; then \
	  echo "browser: no apt-get here: install chromium and chromedriver yourself (the browser test is skipped)"; \
	else \
	  if [ "$$(id -u)" = 0 ]; then su=""; elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then su="sudo -n"; \
	  else su=none; fi; \
	  if [ "$$su" = none ]; then \
	    echo "browser: not root and no password-less sudo: cannot apt-get install chromium chromium-driver (the browser test is skipped)"; \
	  else \
	    log=$$(mktemp "$${TMPDIR:-/tmp}/apt-browser.XXXXXX"); \
	    echo "browser: installing Debian's chromium and chromium-driver (apt-get)"; \
	    if { $$su env DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium chromium-driver \
	         || { $$su apt-get update -q && $$su env DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium chromium-driver; }; \
	       } >"$$log" 2>&1; then rm -f "$$log"; \
	    else echo "browser: apt-get could not install chromium chromium-driver ($$(tail -n 1 "$$log"); log: $$log): the browser test is skipped"; fi; \
	  fi; \
	fi

bench: $(STAMP)
	$(BIN)/python -m uavrl.bench

demo: $(STAMP)
	$(BIN)/python -m uavrl.evaluate coverage.grid_n=41 coverage.dt=0.5

plan: $(STAMP)
	$(BIN)/python -m uavrl.plan $(if $(QUICK),plan=quick,)

reproduce: $(STAMP)
	$(BIN)/python -m uavrl.reproduce $(if $(QUICK),reproduce=quick,)

compare: $(STAMP)
	$(BIN)/python -m uavrl.compare $(if $(QUICK),compare=quick,)

STUDY := runs/amortize-study$(if $(QUICK),-quick,)
amortize: $(STAMP)
	$(BIN)/python -m uavrl.amortize hydra.run.dir=$(STUDY)/policy resume=auto $(if $(QUICK),train=amortize_quick,)
	$(BIN)/python -m uavrl.amortize blind=true hydra.run.dir=$(STUDY)/blind resume=auto $(if $(QUICK),train=amortize_quick,)
	$(BIN)/python -m uavrl.amortize judge policy=$(STUDY)/policy blind_policy=$(STUDY)/blind \
	  hydra.run.dir=$(STUDY)/judge resume=auto $(if $(QUICK),heldout=10 budget=200 refine=50,)

clean:
	rm -rf $(VENV) runs .pytest_cache .hypothesis
