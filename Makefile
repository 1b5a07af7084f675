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
	$(PIP) install --quiet -e ".[train,dev,video,human,distributed]"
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

# The documentation site (mkdocs.yml; tests/test_docs.py builds it with --strict) and its browser check, which
# drives Debian's chromium: installed only where /usr/bin/chromium is missing.
.PHONY: docs
$(VENV)/.docs: $(VENV)/.full
	$(PIP) install --quiet -e ".[docs]"
	touch $@

/usr/bin/chromium:
	apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y chromium

test: $(VENV)/.docs /usr/bin/chromium

docs: $(VENV)/.docs
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict
