# `make demo` and `make test` each install what they need into .venv first.
VENV   ?= .venv
PYTHON ?= python3
PY     := $(VENV)/bin/python
export MUJOCO_GL ?= egl

.PHONY: install demo test bench clean

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# the CPU build of torch first: a bare `torch` requirement would pull a multi-GB CUDA build
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e ".[test]"
	touch $@

install: $(VENV)/.installed

demo: install
	$(VENV)/bin/vis2plan demo --out runs/demo

test: install
	$(PY) -m pytest -q

bench: install
	$(PY) benchmarks/play_speed.py
	$(PY) benchmarks/skill_success.py
	$(PY) benchmarks/symbolize_quality.py
	$(PY) benchmarks/symbolize_speed.py
	$(PY) benchmarks/planner_speed.py
	$(PY) benchmarks/plan_quality.py
	$(PY) benchmarks/plan_speed.py
	$(PY) benchmarks/policy_speed.py --run runs/bench-grounding
	$(PY) benchmarks/success.py

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info
