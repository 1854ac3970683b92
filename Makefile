# Fresh machine: `make test` or `make run` creates .venv and installs everything first.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
export MUJOCO_GL ?= disable

.PHONY: run test bench install clean

# pip byte-compiles the installed files one at a time; compileall does it on every core (2 min 25 s
# -> 1 min 32 s here). Uncompiled, every process would compile its imports again where
# PYTHONDONTWRITEBYTECODE is set. compileall's errors are pip's too: files in newer Pythons' syntax
# (torch's py312 tests), which pip skips as well.
$(BIN)/.installed: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q --no-compile -e '.[test]' --config-settings editable_mode=compat
	$(BIN)/python -m compileall -qq -j 0 $(VENV)/lib || true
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
