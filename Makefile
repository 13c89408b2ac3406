# Gain-surface design toolchain. `make help` lists the targets.
# Every target sets up its own environment (.venv) from pyproject.toml on first use.
# Each output depends on the files of the stage that makes it, as design/stages.py lists them
# (the same list keys the per-point cache): editing a module rebuilds only what it shapes.

PYTHON  ?= python3
VENV    := .venv
PY      := $(VENV)/bin/python
STAMP   := $(VENV)/.installed-stamp
AXES    := pitch roll
TOMLS   := $(foreach a,$(AXES),design/axes/$(a).toml)
# a stage's files; if design/stages.py fails (a module that does not parse), make stops here
stage    = $(shell $(PYTHON) design/stages.py $(1))$(if $(filter 0,$(.SHELLSTATUS)),,$(error design/stages.py $(1) failed: see above))

# up to date by content: outputs made from today's inputs (design/stages.lock) get a time just after
# those inputs', the others the epoch (design/stages.py), so a fresh clone is up to date and an
# edited comment rebuilds nothing; each recipe records what it made its outputs from
STALE := $(shell $(PYTHON) design/stages.py --sync)$(if $(filter 0,$(.SHELLSTATUS)),,$(error design/stages.py --sync failed: see above))
RECORD = $(PYTHON) design/stages.py --record

SURFACES_CODE := $(call stage,surfaces)
PAPER_CODE    := $(call stage,paper)
HEADERS_CODE  := $(call stage,headers)
LOGS_CODE     := $(call stage,logs)
REPORTS_CODE  := $(call stage,reports)
MC_CODE       := $(call stage,montecarlo)
COUPLED_CODE  := $(call stage,coupled)

OURS    := $(foreach a,$(AXES),surfaces/$(a).json surfaces/$(a)_points.csv)
PAPER   := $(foreach a,$(AXES),surfaces/paper/$(a).json)
HEADERS := $(foreach a,$(AXES),surfaces/$(a).h)
LOGS    := $(foreach a,$(AXES),examples/logs/$(a)_stairs_3kg.csv)
MC      := reports/montecarlo.json
COUPLED := reports/coupled.json
REPORTS := reports/pitch.pdf reports/roll.pdf reports/reproduction.pdf reports/overview.png

.DEFAULT_GOAL := all
.PHONY: all help surfaces montecarlo coupled reports test test-fast bench reproduce check clean distclean

all: surfaces ## regenerate the gain surfaces (same as `make surfaces`)

help: ## list the targets
	@grep -E '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | awk -F ':.*## ' '{printf "  %-12s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev,dask,sim]'
	touch $@

surfaces: $(OURS) $(PAPER) $(HEADERS) $(LOGS) ## sweep both axes, fit and export surfaces/<axis>.json and .h (cached per point), the example logs

$(OURS) &: $(SURFACES_CODE) $(TOMLS) | $(STAMP)
	$(PY) -m design surfaces --axis $(AXES)
	$(RECORD) surfaces

$(PAPER) &: $(PAPER_CODE) $(TOMLS) | $(STAMP)
	$(PY) -m design paper-surfaces --axis $(AXES)
	$(RECORD) paper

# the C runtime's header of a surface file, written from the JSON and the generator's code
surfaces/%.h: surfaces/%.json $(HEADERS_CODE) | $(STAMP)
	$(PY) -m design export-c surfaces/$*.json
	$(RECORD) headers

# an example sensor log per axis: the stair profile with Table 2's 3 kg box, noisy sensors, through the runtime
examples/logs/%_stairs_3kg.csv: surfaces/%.json $(TOMLS) $(LOGS_CODE) | $(STAMP)
	$(PY) -m design simulate --axis $* --case 3kg-offset --profile stairs --sensors noisy --log $@
	$(RECORD) logs

montecarlo: $(MC) ## Monte Carlo of the whole chain over random luggage: reports/montecarlo.json (about 3 min)

$(MC): $(OURS) $(TOMLS) $(MC_CODE) | $(STAMP)
	$(PY) -m design montecarlo --out $@
	$(RECORD) montecarlo

coupled: $(COUPLED) ## both axes on the coupled 2-DOF gimbal against the one-axis runs: reports/coupled.json (about 2 min)

$(COUPLED): $(OURS) $(TOMLS) design/axes/coupled.toml $(COUPLED_CODE) | $(STAMP)
	$(PY) -m design coupled --out $@
	$(RECORD) coupled

reports: $(REPORTS) ## render the review PDFs (axis reports with validation and Monte Carlo, reproduction)

# one process for the three PDFs: Table 2 is computed once for all of them and the validation
# sweeps of both axes share one pool (design/pages/review.py)
$(REPORTS) &: $(OURS) $(PAPER) $(TOMLS) $(MC) $(COUPLED) $(REPORTS_CODE) | $(STAMP)
	$(PY) -m design report --axis $(AXES) --reproduction
	$(RECORD) reports

check: $(STAMP) ## lint the code (ruff) and validate every surface JSON against the runtime's loader
	$(PY) -m ruff check design tests examples
	$(PY) -m design check $(foreach a,$(AXES),surfaces/$(a).json) $(PAPER)

reproduce: $(STAMP) ## print the paper's Table 1 and Table 2 as reproduced here
	$(PY) -m design reproduce table1
	$(PY) -m design reproduce table2

test: $(STAMP) ## run the test suite
	$(PY) -m pytest -q

test-fast: $(STAMP) ## the quick part of the suite (the tests not marked slow)
	$(PY) -m pytest -q -m "not slow"

bench: $(STAMP) ## benchmarks (about 10 min): reports/bench.json and a table; not part of `make test`
	$(PY) -m design bench --out reports/bench.json

clean: ## remove the per-point cache and Python caches
	rm -rf .cache .pytest_cache
	find . -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean ## also remove the virtual environment
	rm -rf $(VENV)
