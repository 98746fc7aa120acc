# One task runner. Every target creates .venv on first use; torch (CPU wheel) goes in first.
PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip

.PHONY: demo test test-all lint bench clean

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet torch==2.13.0
	$(PIP) install --quiet -e '.[test]'
	touch $@

demo: $(VENV)/.installed
	$(VENV)/bin/drive-il run highway --out logs/demo --resume

test: $(VENV)/.installed
	$(PY) -m pytest

test-all: $(VENV)/.installed
	$(PY) -m pytest -m ''

lint: $(VENV)/.installed
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

bench: $(VENV)/.installed
	$(PY) benchmarks/sim_throughput.py
	$(PY) benchmarks/sumo_throughput.py
	$(PY) benchmarks/expert_quality.py --scenarios highway,merge,roundabout,highway-continuous --episodes 20 --lookahead-episodes 5
	$(PY) benchmarks/expert_budget.py --episodes 10
	$(PY) benchmarks/logging.py
	$(PY) benchmarks/student_cost.py
	$(PY) benchmarks/rollout_scaling.py

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
