# The two commands of the README: `make demo` and `make test`. Each creates .venv if missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
SEED ?= 1

.PHONY: demo test fuzz bench bench-gym bench-generation lint clean results defaults eda neat-vs-rtneat

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# Install stamps: reinstall when pyproject.toml changes.
$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $@ $(VENV)/.installed

$(VENV)/.installed-bench: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test,bench]"
	touch $@ $(VENV)/.installed-test $(VENV)/.installed

demo: $(VENV)/.installed
	@echo "rtneat run xor3: the first run on a machine compiles rtneat's core first (about a minute on 2 cores; later runs load it)"
	$(BIN)/rtneat run xor3 --seed $(SEED) --out runs/demo-xor3 --overwrite

test: $(VENV)/.installed-test
	$(BIN)/python -m pytest

# The fuzz suite with many more cases, plus its slow ones: signals at start-up, a full tmpfs, a
# read-only mount and concurrent writers (the mounts need root; without it they skip, saying so).
FUZZ_EXAMPLES ?= 200
fuzz: $(VENV)/.installed-test
	RTNEAT_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(BIN)/python -m pytest tests/test_fuzz_cli.py -m "slow or not slow"

bench: $(VENV)/.installed-bench
	$(BIN)/python bench/run.py $(ARGS)

bench-gym: $(VENV)/.installed-bench  # CartPole-v1 over 10 seeds against neat-python 2.0
	$(BIN)/python bench/gym_solve.py $(ARGS)

bench-generation: $(VENV)/.installed-bench  # one XOR3 generation at |P| = 1,000 against neat-python 2.0
	$(BIN)/python bench/generation.py $(ARGS)

bench-process: $(VENV)/.installed-bench  # whole `rtneat` processes against neat-python ones
	$(BIN)/python bench/whole_process.py $(ARGS)

lint: $(VENV)/.installed-test
	$(BIN)/python -m pip install --quiet "ruff>=0.17,<0.18" "mypy>=1.10"
	$(BIN)/ruff check src tests bench
	$(BIN)/ruff format --check src tests bench
	$(BIN)/mypy

clean:
	rm -rf $(VENV) runs .pytest_cache .hypothesis

# The thesis's XOR3 experiments (§5.1) over 30 seeds, with statistics: writes docs/results/xor3/.
# Its xor3-tuned is the one it ran (docs/results/xor3/xor3-tuned.toml), not today's.
XOR3_EXPERIMENTS := xor3 xor3-explore-10 xor3-explore-20 xor3-explore-40 \
	xor3-exploit-0-10 xor3-exploit-10-30 xor3-exploit-20-60 \
	xor3-combined-1 xor3-combined-2 xor3-combined-3 \
	xor3-eda-0-10 xor3-eda-10-30 xor3-eda-20-60 docs/results/xor3/xor3-tuned.toml
SEEDS ?= 30
results: $(VENV)/.installed
	$(BIN)/rtneat sweep $(XOR3_EXPERIMENTS) --seeds $(SEEDS) --set run.reproductions=5000 --out runs/results-xor3
	$(BIN)/rtneat report runs/results-xor3 --baseline xor3
	mkdir -p docs/results/xor3
	cp runs/results-xor3/report.md runs/results-xor3/*.png docs/results/xor3/
	@echo "docs/results/xor3/report.md"

# Generational NEAT against rtNEAT on the truth tables (issue 22 item 5, its truth-table part):
# both algorithms on rtneat's defaults, 20 seeds, 5000 births; writes docs/results/neat-vs-rtneat/.
NVR_TASKS := xor2 xor3 parity3
neat-vs-rtneat: $(VENV)/.installed
	for t in $(NVR_TASKS); do \
	  $(BIN)/rtneat sweep docs/results/neat-vs-rtneat/$$t-rtneat.toml docs/results/neat-vs-rtneat/$$t-neat.toml \
	    --seeds 20 --out runs/neat-vs-rtneat/$$t && \
	  $(BIN)/rtneat report runs/neat-vs-rtneat/$$t --baseline $$t-rtneat && \
	  mkdir -p docs/results/neat-vs-rtneat/$$t && \
	  cp runs/neat-vs-rtneat/$$t/report.md runs/neat-vs-rtneat/$$t/*.png docs/results/neat-vs-rtneat/$$t/ || exit 1; \
	done

# rtneat's own defaults (issue 14): a random search and a refinement on the development tasks
# (tuning seeds), then the defaults against the thesis's parameters on every task over 20 other
# seeds: writes docs/results/defaults/. Rerunning continues the sweeps in runs/defaults/.
defaults: $(VENV)/.installed
	$(BIN)/python bench/tune_defaults.py all
	@echo "docs/results/defaults/report.md"

# The thesis's EDA question (issue 14, item 5): readings of §4.4 (EDA gated per agent by table 3's
# probability, weights only, power 0.1) on XOR3 against the baseline: writes docs/results/eda/.
eda: $(VENV)/.installed
	$(BIN)/python bench/eda_readings.py
	@echo "docs/results/eda/report.md"
