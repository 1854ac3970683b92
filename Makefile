# Fresh machine: `make test` or `make run` creates .venv and installs everything first.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
export MUJOCO_GL ?= disable

.PHONY: run test bench install clean

$(BIN)/.installed: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	# --no-compile: pip byte-compiles every installed file (1 min 10 s here, mostly modules nothing
	# imports); Python compiles the ones a run imports on first use (about 2 s) and keeps them
	$(BIN)/pip install -q --no-compile -e '.[test]' --config-settings editable_mode=compat
	touch $@

install: $(BIN)/.installed

run: install
	$(BIN)/python run.py curriculum=three_stage reward=shaped $(ARGS)

# two workers (pytest-xdist), each taking the next test as it frees: about half the wall time here
WORKERS ?= 2
test: install
	$(BIN)/python -m pytest -n $(WORKERS) --dist worksteal $(ARGS)

bench: install
	$(BIN)/python benchmarks/throughput.py $(ARGS)

clean:
	rm -rf $(VENV)
