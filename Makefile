# Quick start: `make demo` and `make test` work on a fresh machine with only Python.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
# The CPU wheel of torch; without this pin pip pulls a multi-GB CUDA build.
TORCH  := torch==2.13.0

.PHONY: demo test bench lint clean

$(VENV)/.core: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet -e .
	touch $@

$(VENV)/.full: $(VENV)/.core
	$(PIP) install --quiet $(TORCH)
	$(PIP) install --quiet -e ".[train,dev,video,human,distributed,jax,fast]"
	touch $@

demo: $(VENV)/.full  # the demo compares the shipped SB3 models too, so it needs the train extra
	$(PY) -m baselines.demo

test: $(VENV)/.full
	$(PY) -m ruff check .
	$(PY) -m pytest

bench: $(VENV)/.core
	$(PY) bench/bench_env.py

lint: $(VENV)/.full
	$(PY) -m ruff check .

clean:
	rm -rf $(VENV) build *.egg-info
