# Two commands do all the set-up on a fresh machine:
#   make repro   create .venv, install pinned dependencies, run the whole DVC pipeline
#   make test    the same set-up, then the test suite
#   make test-fast  the same set-up, then the unit tests (no DVC runs, no training through the stages)
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
# One thread per process: measured ~10x faster than two for these small networks on 2 cores.
export OMP_NUM_THREADS ?= 1
export MKL_NUM_THREADS ?= 1
export PYTHONUNBUFFERED = 1
# dvc.yaml's commands call `python`: the virtual environment's.
export PATH := $(CURDIR)/$(VENV)/bin:$(PATH)

.PHONY: venv repro test test-fast bench bench-imu bench-env bench-reward bench-allocation bench-agent params import-endrei clean-venv

venv: $(STAMP)

# --no-compile: Python compiles the modules it imports on first use, not all of torch's at install (half the install time)
$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q --no-compile -c constraints.txt -e '.[test,bench]'
	touch $(STAMP)

repro: $(STAMP)
	$(BIN)/python -m pipeline.config --check
	$(BIN)/dvc repro

test: $(STAMP)
	$(BIN)/python -m pytest -q

# The tests but those marked slow, dvc or training (pyproject.toml's markers): the unit tests.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow and not dvc and not training"

bench: bench-imu bench-env bench-reward bench-allocation bench-agent

# the wrist tremor estimator beside ParaDigMa (the bench extra installs it)
bench-imu: $(STAMP)
	$(BIN)/python -m bench.imu
	$(BIN)/python -m bench.wrist

bench-env: $(STAMP)
	$(BIN)/python -m bench.physics
	$(BIN)/python -m bench.env

# whether the reward pays the baselines for suppression, and the layout's suppression-deviation frontier
bench-reward: $(STAMP)
	$(BIN)/python -m bench.reward $(REWARD)

# the baselines on the cases with several axes at each weighing of the tremor axes (sim.env.axis_balance)
bench-allocation: $(STAMP)
	$(BIN)/python -m bench.allocation

# updates/s and controller latency, then a whole default-budget training run (a few minutes)
bench-agent: $(STAMP)
	$(BIN)/python -m bench.agent
	$(BIN)/python -m bench.training

# Rewrite params.yaml from conf/ (DVC does this itself on `dvc exp run`).
params: $(STAMP)
	$(BIN)/python -m pipeline.config

# The paper's eight recordings (Endrei et al. 2025) as subject raw/endrei2025; then add endrei2025
# to data.subjects (conf/data/default.yaml) and `make params`.
ENDREI_SRC ?= ../shared/data/endrei2025

import-endrei: $(STAMP)
	$(BIN)/python -m pipeline.imu.endrei --src $(ENDREI_SRC) --out raw/endrei2025

clean-venv:
	rm -rf $(VENV)
