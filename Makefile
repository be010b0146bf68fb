# Two commands do all the set-up on a fresh machine:
#   make repro   create .venv, install pinned dependencies, run the whole DVC pipeline
#   make test    the same set-up, then the test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
# One thread per process: measured ~10x faster than two for these small networks on 2 cores.
export OMP_NUM_THREADS ?= 1
export MKL_NUM_THREADS ?= 1
export PYTHONUNBUFFERED = 1

.PHONY: venv repro test bench bench-imu bench-env bench-agent params check-params clean-venv

venv: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[test]'
	touch $(STAMP)

repro: $(STAMP)
	$(BIN)/python -m pipeline.config --check
	$(BIN)/dvc repro

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: bench-imu bench-env bench-agent

bench-imu: $(STAMP)
	$(BIN)/python -m bench.imu

bench-env: $(STAMP)
	$(BIN)/python -m bench.env

bench-agent: $(STAMP)
	$(BIN)/python -m bench.agent

# Rewrite params.yaml from conf/ (DVC does this itself on `dvc exp run`).
params: $(STAMP)
	$(BIN)/python -m pipeline.config

clean-venv:
	rm -rf $(VENV)
