# One task runner. Every target creates .venv on first use; torch (CPU wheel) goes in first.
# pip install builds the student C kernel (drive_il/learning/_kernels.c) in place: editing it reinstalls.
PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip

.PHONY: demo test test-all lint bench clean

# pip -qq prints errors only: a machine's global pip config may name extra indexes that lack a package,
# and pip warns once per package for each (ten lines of noise in make demo's output).
$(VENV)/.installed: pyproject.toml drive_il/learning/_kernels.c
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --quiet --upgrade pip
	$(PIP) install --quiet --quiet torch==2.13.0
	$(PIP) install --quiet --quiet -e '.[test]'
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
	rm -rf $(VENV) .pytest_cache .ruff_cache build drive_il/learning/_kernels.*.so
