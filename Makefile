# Two entry points that set everything up on a fresh machine (Python 3.10+ with venv):
#   make bench   - the main job: a bench run of the simulated robot (embedded default scene)
#   make test    - the test suite
VENV ?= .venv
PYTHON ?= python3
PY := $(VENV)/bin/python

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,tools,dev,can-udp,dynamic]'
	touch $@

.PHONY: setup test bench lint benchmark
setup: $(VENV)/.installed

test: $(VENV)/.installed
	$(PY) -m pytest -q

bench: $(VENV)/.installed
	$(VENV)/bin/tensegrity bench

lint: $(VENV)/.installed
	$(VENV)/bin/ruff check .

benchmark: $(VENV)/.installed
	$(VENV)/bin/tensegrity benchmark
