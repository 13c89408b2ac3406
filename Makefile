# Gain-surface design toolchain. `make help` lists the targets.
# Every target sets up its own environment (.venv) from pyproject.toml on first use.
# Each output is rebuilt when what shapes it changed (design/stages.py: the code of the stage that makes
# it, its data, its command), the same map that keys the per-point cache.

PYTHON  ?= python3
VENV    := .venv
PY      := $(VENV)/bin/python
STAMP   := $(VENV)/.installed-stamp
AXES    := pitch roll

OURS    := $(foreach a,$(AXES),surfaces/$(a).json surfaces/$(a)_points.csv)
PAPER   := $(foreach a,$(AXES),surfaces/paper/$(a).json)
HEADERS := $(foreach a,$(AXES),surfaces/$(a).h)
LOGS    := $(foreach a,$(AXES),examples/logs/$(a)_stairs_3kg.csv)
MC      := reports/montecarlo.json
COUPLED := reports/coupled.json
CALIBRATION := reports/calibration.json
FRONT   := reports/front.json
REPORTS := reports/pitch.pdf reports/roll.pdf reports/reproduction.pdf reports/overview.png
FIGURES := docs/figures.md

# Up to date by content, not by file times (design/stages.py): one question, asked only when a goal
# makes outputs, names the units whose outputs are not made from today's inputs; only those rebuild.
# Asking touches no output and no file's time; each recipe runs its unit's command and records it when
# it succeeded. GNU Make 4.3 or later (grouped targets &:, .SHELLSTATUS).
OFFLINE_GOALS := help test test-fast check reproduce clean distclean
ifneq ($(if $(MAKECMDGOALS),$(filter-out $(OFFLINE_GOALS),$(MAKECMDGOALS)),all),)
STALE := $(shell $(PYTHON) design/stages.py --stale)$(if $(filter 0,$(.SHELLSTATUS)),,$(error design/stages.py --stale failed: see above))
endif
force = $(if $(filter $(1),$(STALE)),FORCE)
RUN   = $(PY) design/stages.py --run

.DEFAULT_GOAL := all
.PHONY: all help surfaces montecarlo coupled calibration front reports test test-fast bench reproduce check example example-c clean distclean FORCE
# every output is written whole (renamed over) and recorded only when its command succeeded:
# one interrupted is kept, not deleted
.PRECIOUS: $(OURS) $(PAPER) $(HEADERS) $(LOGS) $(MC) $(COUPLED) $(CALIBRATION) $(FRONT) $(REPORTS) $(FIGURES)

all: surfaces ## regenerate the gain surfaces (same as `make surfaces`)

help: ## list the targets
	@grep -E '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | awk -F ':.*## ' '{printf "  %-12s %s\n", $$1, $$2}'

# (make -B remakes every target: the environment is kept when it is newer than what it is made from)
$(STAMP): pyproject.toml constraints.txt
	@if [ -f $@ ] && [ $@ -nt pyproject.toml ] && [ $@ -nt constraints.txt ]; then exit 0; fi; \
	echo "$(PYTHON) -m venv $(VENV) (and install -c constraints.txt)"; \
	$(PYTHON) -m venv $(VENV) && \
	$(PY) -m pip install --quiet --upgrade pip && \
	$(PY) -m pip install --quiet -c constraints.txt -e '.[dev,dask,sim]' && \
	touch $@

surfaces: $(OURS) $(PAPER) $(HEADERS) $(LOGS) ## sweep both axes, fit and export surfaces/<axis>.json and .h (cached per point), the example logs

$(OURS) &: $(call force,surfaces) | $(STAMP)
	$(RUN) surfaces

# per axis: the paper's surfaces, the C header of ours, an example sensor log (the stair profile
# with Table 2's 3 kg box, noisy sensors, through the runtime)
define AXIS_RULES
surfaces/paper/$(1).json: $(call force,paper-$(1)) | $(STAMP)
	$(RUN) paper-$(1)
surfaces/$(1).h: $(call force,header-$(1)) | surfaces/$(1).json $(STAMP)
	$(RUN) header-$(1)
examples/logs/$(1)_stairs_3kg.csv: $(call force,log-$(1)) | surfaces/$(1).json $(STAMP)
	$(RUN) log-$(1)
endef
$(foreach a,$(AXES),$(eval $(call AXIS_RULES,$(a))))

montecarlo: $(MC) ## Monte Carlo of the whole chain over random luggage: reports/montecarlo.json (about 14 min)

$(MC): $(call force,montecarlo) | $(OURS) $(STAMP)
	$(RUN) montecarlo

coupled: $(COUPLED) ## both axes on the coupled 2-DOF gimbal against the one-axis runs: reports/coupled.json (about 7 min)

$(COUPLED): $(call force,coupled) | $(OURS) $(STAMP)
	$(RUN) coupled

calibration: $(CALIBRATION) ## fit the plant's unknowns to the paper's Table 2: reports/calibration.json (about 16 min)

$(CALIBRATION): $(call force,calibration) | $(PAPER) $(OURS) $(STAMP)
	$(RUN) calibration

front: $(FRONT) ## the loading sag against the corner Ms over a grid of PIDs: reports/front.json (about 1 min)

$(FRONT): $(call force,front) | $(OURS) $(STAMP)
	$(RUN) front

reports: $(REPORTS) $(FIGURES) ## render the review PDFs (axis reports, Monte Carlo, reproduction), docs/figures.md

# one process for the three PDFs: Table 2 is computed once for all of them and the validation
# sweeps of both axes share one pool (design/pages/review.py)
$(REPORTS) &: $(call force,reports) | $(OURS) $(PAPER) $(MC) $(COUPLED) $(CALIBRATION) $(FRONT) $(STAMP)
	$(RUN) reports

# the committed outputs' figures as tables, for the docs to quote
$(FIGURES): $(call force,figures) | $(OURS) $(MC) $(COUPLED) $(STAMP)
	$(RUN) figures

FORCE:

check: $(STAMP) ## lint the code (ruff) and validate every surface JSON against the runtime's loader
	$(PY) -m ruff check design tests examples
	$(PY) -m design check $(foreach a,$(AXES),surfaces/$(a).json) $(PAPER)

reproduce: $(STAMP) ## print the paper's Table 1 and Table 2 as reproduced here
	$(PY) -m design reproduce table1
	$(PY) -m design reproduce table2

# a worker per core (pytest-xdist; tests/conftest.py keeps each shared run on one worker) and one BLAS
# thread per process: the workers are the parallelism, OpenBLAS's own threads would only spin against
# them (measured 2026-12-25 on the 2-core machine: 546 s of CPU against 578 s, 4 min 51 s against 5 min 8 s)
# PYTHONDONTWRITEBYTECODE empty: Python caches what it compiles and pytest its rewritten test modules
# (__pycache__, ignored by git); with it set, as some shells do, every worker and every `python -m design`
# a test starts compiled the package again (collection 12 s against 3 s here)
TEST_ENV := OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 PYTHONDONTWRITEBYTECODE=

test: $(STAMP) ## run the test suite (about 5 min on 2 cores; PYTEST_ARGS=... passes options)
	$(TEST_ENV) $(PY) -m pytest -q -n auto --dist loadgroup $(PYTEST_ARGS)

test-fast: $(STAMP) ## the quick part of the suite (the tests not marked slow)
	$(TEST_ENV) $(PY) -m pytest -q -n auto --dist loadgroup -m "not slow" $(PYTEST_ARGS)

example: $(STAMP) ## the Python runtime in a closed loop: a 3 kg box loaded onto pitch, then the robot tilts
	$(PY) examples/closed_loop.py

CC ?= cc
example-c: ## compile, link and run the C runtime's closed-loop example against surfaces/pitch.h
	@mkdir -p build
	$(CC) -std=c99 -O2 -Wall -Wextra -pedantic -Idesign/runtime/c -Isurfaces -o build/closed_loop \
	    examples/c/closed_loop.c design/runtime/c/gimbal.c -lm
	./build/closed_loop

bench: $(STAMP) ## benchmarks (about 10 min): reports/bench.json and a table; not part of `make test`
	$(PY) -m design bench --out reports/bench.json

clean: ## remove the per-point cache and Python caches
	rm -rf .cache .pytest_cache
	find . -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean ## also remove the virtual environment
	rm -rf $(VENV)
