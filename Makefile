# Set-up is part of every target: a fresh clone needs only python3 (>=3.10) and make.
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= validation_output

.PHONY: setup validate test bench

$(VENV)/.installed: pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dem,notebooks,test]'
	touch $@

setup: $(VENV)/.installed

validate: setup
	$(VENV)/bin/rheo validate --out $(OUT)

test: setup
	$(PY) -m pytest

bench: setup
	$(PY) benchmarks/bench_model.py
