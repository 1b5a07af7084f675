# Quick start: `make demo` (about 2 min) and `make test` work on a fresh machine with only Python.
# Installs take their versions from constraints.txt, so a user's numbers are the README's; `make test CONSTRAINTS=`
# (empty) installs the newest versions the extras allow instead (in a fresh venv: `make clean` first).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
# The CPU wheel of torch; without this pin pip pulls a multi-GB CUDA build.
TORCH  := torch==2.13.0
CONSTRAINTS ?= constraints.txt
PIPC   := $(PIP) install --quiet $(if $(CONSTRAINTS),-c $(CONSTRAINTS))
# pytest workers (pytest-xdist): both cores of the 2-core machines this runs on
WORKERS ?= 2

.PHONY: demo demo-full test bench lock lint clean

$(VENV)/.core: pyproject.toml $(CONSTRAINTS)
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIPC) -e .
	touch $@

$(VENV)/.full: $(VENV)/.core
	$(PIPC) $(TORCH)
	$(PIPC) -e ".[train,dev,video,human,distributed,jax,fast]"
	touch $@

demo: $(VENV)/.full  # the demo compares the shipped SB3 models too, so it needs the train extra
	$(PY) -m baselines.bench.demo

demo-full: $(VENV)/.full  # 30 episodes per cell and every policy's GIF: about 15 min on two cores
	$(PY) -m baselines.bench.demo --episodes 30 --gifs all

test: $(VENV)/.full
	$(PY) -m ruff check .
	$(PY) -m pytest -n $(WORKERS) --dist loadgroup

bench: $(VENV)/.core
	$(PY) bench/bench_env.py

lock: $(VENV)/.full  # rewrite constraints.txt from the venv, after a deliberate upgrade
	$(PY) -m pip freeze --exclude-editable | grep -v '^-e ' > constraints.txt

lint: $(VENV)/.full
	$(PY) -m ruff check .

clean:
	rm -rf $(VENV) build *.egg-info

# The documentation site (mkdocs.yml; tests/test_docs.py builds it with --strict) and its browser check, which
# drives Debian's chromium: installed only where /usr/bin/chromium is missing.
.PHONY: docs
$(VENV)/.docs: $(VENV)/.full
	$(PIPC) -e ".[docs]"
	touch $@

/usr/bin/chromium:
	apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y chromium

test: $(VENV)/.docs /usr/bin/chromium

docs: $(VENV)/.docs
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict
