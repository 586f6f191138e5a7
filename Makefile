# msev developer commands. `make setup` once, then `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
JOBS ?= 2
# the extras `make setup` installs: dev (tests, lint, the notebook); EXTRAS=dev,ray adds Ray (CI does)
EXTRAS ?= dev
SHELL := bash

.PHONY: setup test test-fast lint format bench paper compare check-claims clean

setup:  ## create .venv and install msev with its extras (EXTRAS=dev; dev,ray for Ray), pinned by constraints.txt
	@echo "setup: 1/3 $(VENV) with $$($(PY) --version)"
	@$(PY) -m venv $(VENV)
	@echo "setup: 2/3 pip"
	@$(BIN)/python -m pip install --quiet --quiet --upgrade pip
	@echo "setup: 3/3 msev[$(EXTRAS)] and its dependencies, pinned (1-3 min on a new machine)"
	@set -o pipefail; $(BIN)/python -m pip install --progress-bar off -c constraints.txt -e '.[$(EXTRAS)]' 2>&1 \
	  | tee $(VENV)/pip.log \
	  | awk '/^(Collecting|Requirement already satisfied)/ { n++; if (n % 25 == 0) { print "setup:     " n " packages resolved"; fflush() } } \
	         /^Installing collected packages/ { print "setup:     installing " (n ? n : "the") " packages"; fflush() }' \
	  || { echo "setup: pip failed; its last lines (all of them in $(VENV)/pip.log):"; tail -n 25 $(VENV)/pip.log; exit 1; }
	@$(BIN)/msev --version

lint:  ## ruff lint and format check
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

test: lint  ## lint, then the whole test suite on $(JOBS) workers
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 $(BIN)/python -m pytest -n $(JOBS) -q

test-fast: lint  ## lint, then the test suite without the tests marked slow, on $(JOBS) workers
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 $(BIN)/python -m pytest -n $(JOBS) -q -m "not slow"

format:
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

bench:  ## benchmark scripts: print ratios measured in one run; every script runs, then the failed ones are named
	@failed=""; for f in bench/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || failed="$$failed $$f"; done; \
	if [ -n "$$failed" ]; then echo "bench: requirement not met in:$$failed"; exit 1; fi

clean:
	rm -rf build dist *.egg-info .pytest_cache .ruff_cache

PLANT ?= aerosonde
AIRCRAFT ?=
PAPER_ARGS = $(if $(filter jsbsim,$(PLANT)),plant=jsbsim $(if $(AIRCRAFT),plant.aircraft=$(AIRCRAFT)))
PAPER_DIR = runs/paper$(if $(filter jsbsim,$(PLANT)),-jsbsim-$(or $(AIRCRAFT),c172x))

paper:  ## the runs of the paper's figures 3-17 (conf/experiment/paper.yaml) into runs/paper/ (complete jobs kept: delete the folder to run all again), and their report; PLANT=jsbsim AIRCRAFT=f16: on a JSBSim aircraft, into runs/paper-jsbsim-f16/
	$(BIN)/msev run -m +experiment=paper $(PAPER_ARGS) hydra.sweep.dir=$(PAPER_DIR) resume=true; rc=$$?; \
	MPLBACKEND=Agg $(BIN)/msev report $(PAPER_DIR) || exit 1; \
	for n in 03 04 05 06 07 08 09 10 11 12 13 14 15 16 17; do \
	  ls $(PAPER_DIR)/report/fig$${n}_*.png >/dev/null 2>&1 || { echo "make paper: fig$$n missing"; exit 1; }; \
	done; \
	exit $$rc

check-claims:  ## the paper's claims over 10 seeds, with the thresholds of docs/model.md; PLANT=jsbsim AIRCRAFT=c172x,f16: the claim 'adaptive beats fixed after the plant changes' on those JSBSim aircraft
	$(BIN)/python -m msev_cli.claims --seeds 10 $(if $(filter jsbsim,$(PLANT)),--aircraft $(or $(AIRCRAFT),c172x))

.PHONY: docs-numbers
docs-numbers:  ## the tables of results in README.md and docs/ from fresh runs, rewritten between their <!-- numbers:NAME --> markers (bench/docs_numbers.py; 12 min on the 2 loaded cores); CHECK=1: write nothing, exit 1 if one is stale
	$(BIN)/python bench/docs_numbers.py --jobs $(JOBS) $(if $(CHECK),--check)

JSBSIM = $(filter jsbsim,$(PLANT))
# on a JSBSim aircraft (9 cases x 20 seeds, 9 min a setting on 2 cores) calm air without integral action unless given
COMPARE_DISTURBANCES ?= $(if $(JSBSIM),none,none dryden)
COMPARE_INTEGRAL ?= $(if $(JSBSIM),none,none constant)
SCENARIO ?= calm
COMPARE_AIRCRAFT = $(or $(AIRCRAFT),c172x)
COMPARE_ARGS = $(if $(JSBSIM),plant=jsbsim plant.aircraft=$(COMPARE_AIRCRAFT) controller=jsbsim_$(COMPARE_AIRCRAFT))
COMPARE_ROOT = runs/compare$(if $(JSBSIM),/jsbsim-$(COMPARE_AIRCRAFT))

compare:  ## every controller, tuned, on the held-out seeds 100-119 (conf/experiment/compare.yaml) in calm air and Dryden turbulence (COMPARE_DISTURBANCES), without and with integral action (COMPARE_INTEGRAL, model.integral), into runs/compare/<disturbance>[-integral][-<scenario>]/ (complete jobs kept), and a report of each; SCENARIO=elevator_loss: after that plant change (conf/scenario/); PLANT=jsbsim AIRCRAFT=f16: on that JSBSim aircraft with its preset controller=jsbsim_f16, into runs/compare/jsbsim-f16/ (calm air only unless COMPARE_DISTURBANCES)
	@rc=0; for d in $(COMPARE_DISTURBANCES); do for i in $(COMPARE_INTEGRAL); do \
	  dir=$(COMPARE_ROOT)/$$d$$([ "$$i" = none ] || echo "-integral")$$([ "$(SCENARIO)" = calm ] || echo "-$(SCENARIO)"); \
	  echo "== make compare: $(COMPARE_ARGS) disturbance=$$d model.integral=$$i scenario=$(SCENARIO) into $$dir"; \
	  $(BIN)/msev run -m +experiment=compare $(COMPARE_ARGS) disturbance=$$d model.integral=$$i scenario=$(SCENARIO) hydra.sweep.dir=$$dir \
	    hydra/launcher=joblib resume=true || rc=1; \
	  MPLBACKEND=Agg $(BIN)/msev report $$dir || exit 1; \
	done; done; exit $$rc
